#include "actor/exploration.h"

namespace tdm::actor {

OuNoise::OuNoise(int action_dim, const common::ExplorationConfig& config)
    : config_(config), state_(Eigen::VectorXd::Zero(action_dim)) {}

Eigen::VectorXd OuNoise::Apply(const Eigen::VectorXd& action, common::Rng& rng) {
  for (int i = 0; i < state_.size(); ++i) {
    state_[i] += config_.ou_theta * (0.0 - state_[i]) + config_.ou_sigma * rng.Normal();
  }
  return (action + state_).cwiseMax(-1.0).cwiseMin(1.0);
}

}  // namespace tdm::actor
