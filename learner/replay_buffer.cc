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

ReplayBuffer::Raw ReplayBuffer::GetRaw(int64_t global) const {
  const int64_t s = slot(global);
  return Raw{observation_.col(s),  action_.col(s),      next_observation_.col(s), next_achieved_goal_.col(s),
             rollout_goal_.col(s), terminated_[s] != 0, episode_start_[s],        episode_end_[s]};
}

Status ReplayBuffer::Restore(int64_t inserted, int64_t episodes, const std::vector<Raw>& transitions) {
  const int64_t size = static_cast<int64_t>(transitions.size());
  if (size > capacity_ || inserted < size || episodes < 0) {
    return InvalidArgumentError(
        fmt::format("ReplayBuffer::Restore: {} transitions, inserted {}, capacity {}", size, inserted, capacity_));
  }
  const int64_t oldest = inserted - size;
  for (int64_t i = 0; i < size; ++i) {
    const Raw& r = transitions[i];
    if (r.observation.size() != spec_.observation_dim || r.next_observation.size() != spec_.observation_dim ||
        r.action.size() != spec_.action_dim || r.next_achieved_goal.size() != spec_.goal_dim() ||
        r.rollout_goal.size() != spec_.goal_dim()) {
      return InvalidArgumentError(fmt::format("ReplayBuffer::Restore: transition {} has the wrong dims", oldest + i));
    }
    // what AddEpisode refuses may not come in through a snapshot either
    for (auto [name, column] : {std::pair<const char*, const Eigen::VectorXf*>{"observation", &r.observation},
                                {"action", &r.action},
                                {"next_observation", &r.next_observation},
                                {"next_achieved_goal", &r.next_achieved_goal},
                                {"rollout_goal", &r.rollout_goal}}) {
      if (!column->allFinite()) {
        return InvalidArgumentError(
            fmt::format("ReplayBuffer::Restore: transition {} {}: a non-finite value, expected "
                        "finite numbers",
                        oldest + i, name));
      }
    }
    // a stored transition's future must be stored too (episode end inside the buffer)
    if (r.episode_start > oldest + i || r.episode_end < oldest + i || r.episode_end >= inserted) {
      return InvalidArgumentError(fmt::format("ReplayBuffer::Restore: transition {} has episode bounds [{}, {}]",
                                              oldest + i, r.episode_start, r.episode_end));
    }
  }
  for (int64_t i = 0; i < size; ++i) {
    const Raw& r = transitions[i];
    const int64_t s = slot(oldest + i);
    observation_.col(s) = r.observation;
    action_.col(s) = r.action;
    next_observation_.col(s) = r.next_observation;
    next_achieved_goal_.col(s) = r.next_achieved_goal;
    rollout_goal_.col(s) = r.rollout_goal;
    terminated_[s] = r.terminated ? 1 : 0;
    episode_start_[s] = r.episode_start;
    episode_end_[s] = r.episode_end;
  }
  inserted_ = inserted;
  size_ = size;
  episodes_ = episodes;
  return OkStatus();
}

}  // namespace tdm::learner
