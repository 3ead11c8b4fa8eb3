#pragma once
// The rollout loop over any Env: exploration episodes step by step (so a trainer can
// interleave updates), and noise-free evaluation episodes.
//
// tau during rollouts cycles: it starts at tau_max, counts down each step and wraps to
// tau_max after 0 (docs/reference.md §1.6; the reference "cycle_taus_for_rollout").
// A step the simulator could not take (Env reports truncated with a reason other than
// "time_limit", e.g. a MuJoCo instability reset) is not stored: the episode ends at the
// last real state and keeps the reason.
// Not thread-safe: one owner thread per worker; the Env and Policy must outlive it.

#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "actor/env.h"
#include "actor/exploration.h"
#include "actor/policy.h"
#include "common/config.h"
#include "common/controller.h"
#include "common/episode.h"
#include "common/rng.h"

namespace tdm::actor {

// The tau that follows `tau` within an episode.
int NextRolloutTau(int tau, int tau_max);

struct RolloutCounters {
  int64_t env_steps = 0;           // real transitions taken
  int64_t episodes = 0;            // episodes finished
  int64_t sim_truncations = 0;     // episodes ended because the simulator reset a step
  int64_t dropped_steps = 0;       // steps not stored (the failed step of those episodes)
  int64_t empty_episodes = 0;      // episodes with no real transition (not handed on)
  int64_t non_finite_actions = 0;  // episodes ended because the controller gave a NaN/Inf action
};

struct StepOutcome {
  bool episode_done = false;
  // Set when episode_done and the episode has at least one transition.
  std::optional<common::Episode> episode;
  double final_distance = 0.0;  // task metric at the last real state (episode_done only)
};

class RolloutWorker {
 public:
  // `episode_id_base` makes episode ids unique across actors (id = base + counter).
  RolloutWorker(Env* env, const common::ExplorationConfig& exploration, int tau_max, uint64_t seed,
                int64_t episode_id_base = 0);

  // One env step with `policy` plus OU noise, starting an episode first when none runs.
  // Errors from the Env are returned unchanged (the episode is then abandoned).
  Result<StepOutcome> Step(common::Controller& policy);

  const RolloutCounters& counters() const { return counters_; }
  // For resuming a run between episodes (with rng().RestoreState): the counters carry on.
  // Requires !in_episode() (TDM_CHECK).
  void RestoreCounters(const RolloutCounters& counters);
  common::Rng& rng() { return rng_; }
  // The exploration noise, whose state a resumed run restores when it runs on across episodes.
  OuNoise& noise() { return noise_; }
  // True between the first step of an episode and the step that ends it.
  bool in_episode() const { return in_episode_; }
  // Steps taken in the running episode (0 between episodes).
  int64_t episode_steps() const { return in_episode_ ? static_cast<int64_t>(actions_.size()) : 0; }

 private:
  // Ends the episode at `step` (terminated or truncated): counts it and assembles what it holds.
  StepOutcome EndEpisode(const StepResult& step);
  Status BeginEpisode();

  Env* env_;
  OuNoise noise_;
  int tau_max_;
  common::Rng rng_;
  int64_t episode_id_base_;
  RolloutCounters counters_;
  bool in_episode_ = false;
  int tau_ = 0;
  Eigen::VectorXd observation_;
  Eigen::VectorXd goal_;
  std::vector<Eigen::VectorXd> observations_, actions_;
};

struct EvalResult {
  std::vector<double> final_distances;  // one per episode
  double mean = 0.0;
  double stddev = 0.0;  // population std over episodes
  // each episode's distance averaged over the second half of its steps (the state after each;
  // from step n / 2 of n, rounded down), then over episodes
  double late_distance_mean = 0.0;
  std::vector<std::string> truncation_reasons;  // reasons other than time_limit, if any
};

// One evaluation step, for traces: the state the action was chosen in, the action, tau,
// and the state it led to (episode e, step t counted from 0).
struct EvalStep {
  int episode = 0;
  int step = 0;
  int tau = 0;
  const Eigen::VectorXd* observation = nullptr;
  const Eigen::VectorXd* action = nullptr;
  const Eigen::VectorXd* next_observation = nullptr;
  const Eigen::VectorXd* goal = nullptr;
};
using EvalObserver = std::function<void(const EvalStep&)>;

// Runs `episodes` noise-free episodes with fresh goals; the metric is the task's distance
// at the final state. Seeds come from `rng`. `observer`, if set, sees every real step
// (not sim failures), in order. tau counts down from tau_max each step (cycling back to it
// after 0); with `tau_one_step_lag` it follows one step behind (steps 0 and 1 both see tau_max),
// as the authors' evaluation rollouts did.
Result<EvalResult> Evaluate(Env& env, common::Controller& policy, int episodes, int tau_max, common::Rng& rng,
                            const EvalObserver& observer = nullptr, bool tau_one_step_lag = false);

}  // namespace tdm::actor
