#pragma once
// Episode: one finished rollout as the actor hands it to the learner. Only real
// transitions are kept: a step MuJoCo reset (a sim warning) is dropped by the rollout
// and the episode is marked truncated with the reason.

#include <cstdint>
#include <string>

#include <Eigen/Core>

namespace tdm::common {

struct Episode {
  int64_t id = 0;                 // unique per producer (actor id x episode counter)
  Eigen::MatrixXd observations;   // (obs_dim x T+1): s_0 .. s_T
  Eigen::MatrixXd actions;        // (action_dim x T): a_t, normalised to [-1, 1]
  Eigen::VectorXd goal;           // the rollout goal (goal-space), fixed for the episode
  bool terminated = false;        // s_T is a true terminal state (no bootstrap from it)
  bool truncated = false;         // ended by time limit, sim warning or fault
  std::string truncation_reason;  // "time_limit", "sim_bad_qacc", ...

  int length() const { return static_cast<int>(actions.cols()); }
};

}  // namespace tdm::common
