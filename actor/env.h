#pragma once
// Env: the one interface the rollout loop knows. MujocoEnv (actor/mujoco), the hardware
// bridge (actor/hardware) and test envs are interchangeable behind it.
// Reset and Step may return Unavailable when the env cannot run right now (a robot that does
// not answer, an e-stop): the actor node waits and retries; every other error is fatal.
// Not thread-safe: one rollout thread owns an Env.

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "common/drop_counters.h"
#include "common/env_spec.h"
#include "common/rng.h"
#include "common/status.h"

namespace tdm::actor {

struct StepResult {
  Eigen::VectorXd observation;    // after the step; never contains the goal
  double reward = 0.0;            // the task's own reward (logging only; TDM relabels)
  bool terminated = false;        // a true terminal state: no bootstrap past it
  bool truncated = false;         // time limit, sim instability, fault: the episode ends here
  std::string truncation_reason;  // "time_limit", "sim_bad_qacc", "sim_bad_qvel", ...
};

// How fresh the weights that produce the next actions are (the actor node says, before each
// step). Envs that drive real hardware refuse to act on stale weights; simulators ignore it.
struct WeightsInfo {
  int64_t acting_version = 0;          // weights version of the policy choosing the actions
  int64_t latest_version = 0;          // the learner's newest version, as last announced
  double seconds_since_learner = 0.0;  // since the last learner control message
};

// The check every Env's Step makes of its input: `action` has spec.action_dim entries, all
// finite. InvalidArgument "<where>: action has size N, expected M" or "<where>: action[i] is v,
// expected a finite value" otherwise.
Status ValidateAction(const common::EnvSpec& spec, const Eigen::VectorXd& action, const std::string& where);

class Env {
 public:
  virtual ~Env() = default;

  // Dims, goal space, horizon and control period. Valid for the Env's lifetime.
  virtual const common::EnvSpec& spec() const = 0;

  // Starts an episode from the task's reset distribution, seeded by `seed`.
  // Returns the first observation.
  virtual Result<Eigen::VectorXd> Reset(uint64_t seed) = 0;

  // Applies `action` (normalised, each entry in [-1, 1]; values outside are clipped) for one
  // control period. InvalidArgument if action.size() != spec().action_dim or an entry is
  // not finite (the state is then unchanged). The step at which the horizon is reached
  // returns truncated with reason "time_limit".
  virtual Result<StepResult> Step(const Eigen::VectorXd& action) = 0;

  // A rollout goal from the task's goal distribution (goal-space vector). Pure given rng.
  virtual Eigen::VectorXd SampleGoal(common::Rng& rng) const = 0;

  // Tells the env the goal the current episode pursues (for its own logged reward and for
  // display only; learning never reads it). Envs without such a use ignore it.
  virtual void SetGoal(const Eigen::VectorXd& goal) { (void)goal; }

  // The freshness of the weights acting from the next Step on. Default: ignored.
  virtual void SetWeightsInfo(const WeightsInfo& info) { (void)info; }

  // Where the env counts rejected input (robot status packets, say); the actor node passes its
  // own, so the drops reach its stats. Must outlive the env. Default: the env drops nothing.
  virtual void UseDropCounters(common::DropCounters* drops) { (void)drops; }

  // The env's own counters (name, value) for the actor's stats. Default: none.
  virtual std::vector<std::pair<std::string, double>> Counters() const { return {}; }

  // Goal features G(s) of an observation. Pure.
  Eigen::VectorXd GoalOf(const Eigen::VectorXd& observation) const {
    return common::GoalOfObservation(spec().goal, observation);
  }
};

}  // namespace tdm::actor
