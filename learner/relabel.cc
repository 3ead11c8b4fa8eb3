#include "learner/relabel.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>

#include <fmt/format.h>

#include "common/check.h"

namespace tdm::learner {

int SampleFutureGoalIndex(int t, int length, common::Rng& rng) {
  TDM_CHECK(t >= 0 && t < length, "SampleFutureGoalIndex: t={} outside [0, {})", t, length);
  return static_cast<int>(rng.UniformInt(t + 1, length));
}

namespace {

// SplitMix64: a small counter-based generator, enough to turn an index into a few draws.
struct SplitMix64 {
  uint64_t state;
  uint64_t Next() {
    uint64_t z = (state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
  }
  // Uniform in [0, n) by rejection (no modulo bias). Requires n > 0.
  uint64_t Below(uint64_t n) {
    const uint64_t limit = UINT64_MAX - UINT64_MAX % n;
    uint64_t x;
    do {
      x = Next();
    } while (x >= limit);
    return x % n;
  }
};

}  // namespace

int StoredFutureGoalIndex(uint64_t run_seed, int64_t global, int t, int length, int stored, int which) {
  TDM_CHECK(t >= 0 && t < length, "StoredFutureGoalIndex: t={} outside [0, {})", t, length);
  TDM_CHECK(stored >= 1 && stored <= common::kMaxStoredGoals, "StoredFutureGoalIndex: stored={} outside [1, {}]",
            stored, common::kMaxStoredGoals);
  const int futures = length - t;  // k in [t+1, length]
  const int m = StoredGoalCount(t, length, stored);
  TDM_CHECK(which >= 0 && which < m, "StoredFutureGoalIndex: which={} outside [0, {})", which, m);
  // Floyd's sampling of m distinct offsets in [0, futures), in a fixed order per `global`
  SplitMix64 salt{run_seed};
  SplitMix64 gen{static_cast<uint64_t>(global) * 0xD1B54A32D192ED03ull + salt.Next()};
  std::array<int, common::kMaxStoredGoals> picked{};
  int count = 0;
  for (int j = futures - m; j < futures; ++j) {
    const int r = static_cast<int>(gen.Below(static_cast<uint64_t>(j) + 1));
    const bool seen = std::find(picked.begin(), picked.begin() + count, r) != picked.begin() + count;
    picked[count++] = seen ? j : r;
  }
  return t + 1 + picked[which];
}

int SampleTau(int tau_max, common::Rng& rng) {
  TDM_CHECK(tau_max >= 0, "SampleTau: tau_max={} < 0", tau_max);
  return static_cast<int>(rng.UniformInt(0, tau_max));
}

Status SampleBatch(const ReplayBuffer& replay, const common::RelabelConfig& config, uint64_t run_seed, int batch_size,
                   common::Rng& rng, Batch* batch, std::vector<GoalProvenance>* provenance) {
  if (replay.size() == 0) return FailedPreconditionError("SampleBatch: the replay buffer is empty");
  if (config.strategy == common::GoalStrategy::kStored &&
      (config.stored_goals < 1 || config.stored_goals > common::kMaxStoredGoals)) {
    return InvalidArgumentError(fmt::format("SampleBatch: relabel.stored_goals {} (expected in [1, {}])",
                                            config.stored_goals, common::kMaxStoredGoals));
  }
  const common::EnvSpec& spec = replay.spec();
  batch->Resize(spec.observation_dim, spec.action_dim, spec.goal_dim(), batch_size);
  if (provenance != nullptr) provenance->assign(batch_size, GoalProvenance{});
  const int num_rollout = static_cast<int>(std::lround(config.rollout_goal_fraction * batch_size));
  const int64_t oldest = replay.oldest();
  const int64_t newest = replay.total_inserted() - 1;

  for (int row = 0; row < batch_size; ++row) {
    // the transition
    const int64_t t = rng.UniformInt(oldest, newest);
    batch->observation.col(row) = replay.observation(t);
    batch->action.col(row) = replay.action(t);
    batch->next_observation.col(row) = replay.next_observation(t);
    batch->next_achieved_goal.col(row) = replay.next_achieved_goal(t);
    batch->terminated[row] = replay.terminated(t) ? 1.0f : 0.0f;
    batch->tau[row] = static_cast<float>(SampleTau(config.tau_max, rng));

    // its goal
    int64_t source = -1;
    if (row >= num_rollout) {
      switch (config.strategy) {
        case common::GoalStrategy::kFuture:
        case common::GoalStrategy::kStored: {
          const int64_t start = replay.episode_start(t);
          const int length = static_cast<int>(replay.episode_end(t) - start + 1);
          const int step = static_cast<int>(t - start);
          int k;
          if (config.strategy == common::GoalStrategy::kFuture) {
            k = SampleFutureGoalIndex(step, length, rng);
          } else {
            const int stored = StoredGoalCount(step, length, config.stored_goals);
            k = StoredFutureGoalIndex(run_seed, t, step, length, config.stored_goals,
                                      static_cast<int>(rng.UniformInt(0, stored - 1)));
          }
          source = start + k - 1;  // s_k is the next observation of transition k - 1
          // the goal's own horizon: s_k is k - step - 1 steps after s' = s_{step + 1}
          if (config.tau_from_goal_offset > 0 && rng.Uniform() < config.tau_from_goal_offset) {
            batch->tau[row] = static_cast<float>(std::min(config.tau_max, k - step - 1));
          }
          break;
        }
        case common::GoalStrategy::kBuffer: source = rng.UniformInt(oldest, newest); break;
        case common::GoalStrategy::kRollout: break;
      }
    }
    if (source >= 0) {
      batch->goal.col(row) = replay.next_achieved_goal(source);
    } else {
      batch->goal.col(row) = replay.rollout_goal(t);
    }
    if (provenance != nullptr) (*provenance)[row] = GoalProvenance{t, source};
  }
  return OkStatus();
}

}  // namespace tdm::learner
