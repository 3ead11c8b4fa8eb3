#include "learner/replay_buffer.h"

#include <fmt/format.h>

#include "common/check.h"

namespace tdm::learner {

ReplayBuffer::ReplayBuffer(const common::EnvSpec& spec, int64_t capacity) : spec_(spec), capacity_(capacity) {
  TDM_CHECK(capacity > 0, "ReplayBuffer capacity must be positive, got {}", capacity);
  const int64_t cap = capacity;
  observation_.resize(spec.observation_dim, cap);
  next_observation_.resize(spec.observation_dim, cap);
  action_.resize(spec.action_dim, cap);
  next_achieved_goal_.resize(spec.goal_dim(), cap);
  rollout_goal_.resize(spec.goal_dim(), cap);
  terminated_.assign(cap, 0);
  episode_start_.assign(cap, 0);
  episode_end_.assign(cap, 0);
}

Status ReplayBuffer::AddEpisode(const common::Episode& episode) {
  // validate whole, before touching storage
  const int length = episode.length();
  const auto where = [&] { return fmt::format("ReplayBuffer::AddEpisode(id={})", episode.id); };
  if (length < 1) return InvalidArgumentError(where() + ": episode has 0 transitions, expected >= 1");
  if (length > capacity_) {
    return InvalidArgumentError(fmt::format("{}: {} transitions exceed the capacity {}", where(), length, capacity_));
  }
  if (episode.observations.rows() != spec_.observation_dim || episode.observations.cols() != length + 1) {
    return InvalidArgumentError(fmt::format("{}: observations are {}x{}, expected {}x{}", where(),
                                            episode.observations.rows(), episode.observations.cols(),
                                            spec_.observation_dim, length + 1));
  }
  if (episode.actions.rows() != spec_.action_dim) {
    return InvalidArgumentError(
        fmt::format("{}: action_dim is {}, expected {}", where(), episode.actions.rows(), spec_.action_dim));
  }
  if (episode.goal.size() != spec_.goal_dim()) {
    return InvalidArgumentError(
        fmt::format("{}: goal_dim is {}, expected {}", where(), episode.goal.size(), spec_.goal_dim()));
  }
  if (!episode.observations.allFinite() || !episode.actions.allFinite() || !episode.goal.allFinite()) {
    return InvalidArgumentError(where() + ": a non-finite number in observations, actions or goal");
  }

  const int64_t start = inserted_;
  const int64_t end = inserted_ + length - 1;
  for (int t = 0; t < length; ++t) {
    const int64_t s = slot(inserted_);
    observation_.col(s) = episode.observations.col(t).cast<float>();
    next_observation_.col(s) = episode.observations.col(t + 1).cast<float>();
    action_.col(s) = episode.actions.col(t).cast<float>();
    for (int i = 0; i < spec_.goal_dim(); ++i) {
      next_achieved_goal_(i, s) = static_cast<float>(episode.observations(spec_.goal.indices[i], t + 1));
    }
    rollout_goal_.col(s) = episode.goal.cast<float>();
    terminated_[s] = (episode.terminated && t == length - 1) ? 1 : 0;
    episode_start_[s] = start;
    episode_end_[s] = end;
    ++inserted_;
  }
  size_ = std::min(capacity_, size_ + length);
  ++episodes_;
  return OkStatus();
}

}  // namespace tdm::learner
