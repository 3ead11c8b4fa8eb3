#pragma once
// Ornstein-Uhlenbeck exploration noise on normalised actions (rlkit OUStrategy, as every
// paper run used): x <- x + theta * (0 - x) + sigma * N(0, 1) once per env step, reset to 0
// at the start of each episode (unless exploration.ou_reset_each_episode is false: the
// authors' cheetah and ant runs let it run on); the noisy action is clipped to [-1, 1].
// Not thread-safe; the caller owns the Rng.

#include <Eigen/Core>

#include "common/config.h"
#include "common/rng.h"
#include "common/status.h"

namespace tdm::actor {

class OuNoise {
 public:
  OuNoise(int action_dim, const common::ExplorationConfig& config);

  void Reset() { state_.setZero(); }
  // An episode begins: Reset, unless the config lets the process run on across episodes.
  void BeginEpisode() {
    if (config_.ou_reset_each_episode) Reset();
  }
  // Sets the process's state (a resumed run's); InvalidArgument for a wrong size or a value
  // that is not finite or beyond 1e4 (no OU process of a run reaches it), and nothing changes.
  Status SetState(const Eigen::VectorXd& state);
  // Advances the process one step and returns clip(action + x, -1, 1).
  Eigen::VectorXd Apply(const Eigen::VectorXd& action, common::Rng& rng);
  const Eigen::VectorXd& state() const { return state_; }

 private:
  common::ExplorationConfig config_;
  Eigen::VectorXd state_;
};

}  // namespace tdm::actor
