#pragma once
// Ornstein-Uhlenbeck exploration noise on normalised actions (rlkit OUStrategy, as every
// paper run used): x <- x + theta * (0 - x) + sigma * N(0, 1) once per env step, reset to 0
// at the start of each episode; the noisy action is clipped to [-1, 1].
// Not thread-safe; the caller owns the Rng.

#include <Eigen/Core>

#include "common/config.h"
#include "common/rng.h"

namespace tdm::actor {

class OuNoise {
 public:
  OuNoise(int action_dim, const common::ExplorationConfig& config);

  void Reset() { state_.setZero(); }
  // Advances the process one step and returns clip(action + x, -1, 1).
  Eigen::VectorXd Apply(const Eigen::VectorXd& action, common::Rng& rng);
  const Eigen::VectorXd& state() const { return state_; }

 private:
  common::ExplorationConfig config_;
  Eigen::VectorXd state_;
};

}  // namespace tdm::actor
