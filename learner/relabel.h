#pragma once
// Goal and horizon relabelling (paper appendix A.1; docs/reference.md §1.2). Pure functions
// over a ReplayBuffer and an injected Rng.

#include <algorithm>
#include <cstdint>
#include <vector>

#include "common/config.h"
#include "common/rng.h"
#include "common/status.h"
#include "learner/batch.h"
#include "learner/replay_buffer.h"

namespace tdm::learner {

// Index k of the goal observation s_k for transition t (s_t -> s_{t+1}) of an episode
// with `length` transitions: uniform in [t+1, length], so s_{t+1} can be picked and no
// past or present state ever is. Requires 0 <= t < length.
int SampleFutureGoalIndex(int t, int length, common::Rng& rng);

// The `which`-th (0-based, < min(stored, length - t)) of the future goal indices fixed for the
// transition with global replay index `global`, at t of an episode with `length` transitions:
// min(stored, length - t) distinct indices in [t+1, length], uniform among such sets, drawn
// from a hash of `global` and the run's seed. So each transition has the same few goals for as
// long as it is stored, as if they were drawn when its episode ended, with nothing stored and
// nothing lost on a snapshot (global indices and the seed survive one), and runs of other
// seeds draw other sets. Requires 0 <= t < length, 1 <= stored <= common::kMaxStoredGoals.
int StoredFutureGoalIndex(uint64_t run_seed, int64_t global, int t, int length, int stored, int which);

// How many future goals that transition keeps: min(stored, length - t), its `which` range.
inline int StoredGoalCount(int t, int length, int stored) { return std::min(stored, length - t); }

// tau ~ U{0, ..., tau_max}, independent of the goal. Requires tau_max >= 0.
int SampleTau(int tau_max, common::Rng& rng);

// Where a row's goal came from (for tests and stats).
struct GoalProvenance {
  int64_t transition = 0;    // global index of the sampled transition
  int64_t goal_source = -1;  // global index whose G(s') is the goal; -1 = the rollout goal
};

// Fills `batch` with `batch_size` samples, transitions uniform over the stored ones.
// The first round(rollout_goal_fraction * batch_size) rows keep their rollout goal; the
// others take a goal by `config.strategy`: kFuture = G(s_k) with k from
// SampleFutureGoalIndex in the same episode, kStored = G(s_k) with k one of the
// transition's StoredFutureGoalIndex set, drawn uniformly, kBuffer = G(s') of a uniformly
// drawn stored transition, kRollout = the rollout goal. `run_seed` (ExperimentConfig::seed)
// salts kStored's sets. Each row's tau is SampleTau(tau_max), except that a kFuture or kStored
// row takes min(tau_max, goal_source - transition), its goal's own offset from s', with
// probability config.tau_from_goal_offset (one more draw per such row when that is > 0).
// FailedPrecondition if the buffer is empty.
// `provenance`, when not null, receives one entry per row.
Status SampleBatch(const ReplayBuffer& replay, const common::RelabelConfig& config, uint64_t run_seed, int batch_size,
                   common::Rng& rng, Batch* batch, std::vector<GoalProvenance>* provenance = nullptr);

}  // namespace tdm::learner
