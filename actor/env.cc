#include "actor/env.h"

#include <cmath>

#include <fmt/format.h>

namespace tdm::actor {

Status ValidateAction(const common::EnvSpec& spec, const Eigen::VectorXd& action, const std::string& where) {
  if (action.size() != spec.action_dim) {
    return InvalidArgumentError(
        fmt::format("{}: action has size {}, expected {}", where, action.size(), spec.action_dim));
  }
  for (Eigen::Index i = 0; i < action.size(); ++i) {
    if (!std::isfinite(action[i])) {
      return InvalidArgumentError(fmt::format("{}: action[{}] is {}, expected a finite value", where, i, action[i]));
    }
  }
  return OkStatus();
}

}  // namespace tdm::actor
