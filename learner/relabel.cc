#include "learner/relabel.h"

#include <cmath>

#include "common/check.h"

namespace tdm::learner {

int SampleFutureGoalIndex(int t, int length, common::Rng& rng) {
  TDM_CHECK(t >= 0 && t < length, "SampleFutureGoalIndex: t={} outside [0, {})", t, length);
  return static_cast<int>(rng.UniformInt(t + 1, length));
}

int SampleTau(int tau_max, common::Rng& rng) {
  TDM_CHECK(tau_max >= 0, "SampleTau: tau_max={} < 0", tau_max);
  return static_cast<int>(rng.UniformInt(0, tau_max));
}

Status SampleBatch(const ReplayBuffer& replay, const common::RelabelConfig& config, int batch_size, common::Rng& rng,
                   Batch* batch, std::vector<GoalProvenance>* provenance) {
  if (replay.size() == 0) return FailedPreconditionError("SampleBatch: the replay buffer is empty");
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
        case common::GoalStrategy::kFuture: {
          const int64_t start = replay.episode_start(t);
          const int length = static_cast<int>(replay.episode_end(t) - start + 1);
          const int k = SampleFutureGoalIndex(static_cast<int>(t - start), length, rng);
          source = start + k - 1;  // s_k is the next observation of transition k - 1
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
