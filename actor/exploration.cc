#include "actor/exploration.h"

#include <cmath>

#include <fmt/format.h>

namespace tdm::actor {

OuNoise::OuNoise(int action_dim, const common::ExplorationConfig& config)
    : config_(config), state_(Eigen::VectorXd::Zero(action_dim)) {}

Eigen::VectorXd OuNoise::Apply(const Eigen::VectorXd& action, common::Rng& rng) {
  for (int i = 0; i < state_.size(); ++i) {
    state_[i] += config_.ou_theta * (0.0 - state_[i]) + config_.ou_sigma * rng.Normal();
  }
  return (action + state_).cwiseMax(-1.0).cwiseMin(1.0);
}

Status OuNoise::SetState(const Eigen::VectorXd& state) {
  if (state.size() != state_.size()) {
    return InvalidArgumentError(
        fmt::format("OU noise state: {} values, expected the action dimension {}", state.size(), state_.size()));
  }
  for (Eigen::Index i = 0; i < state.size(); ++i) {
    if (!std::isfinite(state[i]) || std::abs(state[i]) > 1e4) {
      return InvalidArgumentError(fmt::format("OU noise state[{}]: {}, expected finite and within 1e4", i, state[i]));
    }
  }
  state_ = state;
  return OkStatus();
}

}  // namespace tdm::actor
