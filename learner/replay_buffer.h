#pragma once
// ReplayBuffer: a ring of transitions that remembers which episode each belongs to, so
// relabelling can pick goals from the same episode's future (learner/relabel.h).
//
// Whole episodes are inserted at once; the oldest transitions are overwritten first.
// Because a transition's future lies after it in insertion order, any transition still
// stored has its whole future stored too. Capacity is in transitions.
// Not thread-safe: one owner (the learner thread).

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "common/env_spec.h"
#include "common/episode.h"
#include "common/status.h"

namespace tdm::learner {

class ReplayBuffer {
 public:
  ReplayBuffer(const common::EnvSpec& spec, int64_t capacity);

  // Appends every transition of `episode`. Returns InvalidArgument (and stores nothing)
  // when dims differ from the spec, a number is not finite, the episode is empty, or it is
  // longer than the capacity.
  Status AddEpisode(const common::Episode& episode);

  int64_t size() const { return size_; }
  int64_t capacity() const { return capacity_; }
  int64_t total_inserted() const { return inserted_; }
  int64_t episodes_inserted() const { return episodes_; }
  // Oldest stored global index; valid global indices are [oldest(), total_inserted()).
  int64_t oldest() const { return inserted_ - size_; }
  const common::EnvSpec& spec() const { return spec_; }

  // Accessors by global index (must be stored). Columns are float copies of the episode.
  int64_t slot(int64_t global) const { return global % capacity_; }
  // Global index of the last transition of the episode holding `global`.
  int64_t episode_end(int64_t global) const { return episode_end_[slot(global)]; }
  int64_t episode_start(int64_t global) const { return episode_start_[slot(global)]; }
  auto observation(int64_t g) const { return observation_.col(slot(g)); }
  auto action(int64_t g) const { return action_.col(slot(g)); }
  auto next_observation(int64_t g) const { return next_observation_.col(slot(g)); }
  auto next_achieved_goal(int64_t g) const { return next_achieved_goal_.col(slot(g)); }
  auto rollout_goal(int64_t g) const { return rollout_goal_.col(slot(g)); }
  bool terminated(int64_t g) const { return terminated_[slot(g)] != 0; }

  // Raw storage access for snapshots (learner/run/replay_snapshot.h): one stored
  // transition with its episode bounds, by global index.
  struct Raw {
    Eigen::VectorXf observation, action, next_observation, next_achieved_goal, rollout_goal;
    bool terminated = false;
    int64_t episode_start = 0, episode_end = 0;
  };
  Raw GetRaw(int64_t global) const;
  // Replaces the contents: `transitions` are global indices [inserted - size, inserted)
  // in order. InvalidArgument (buffer unchanged) if sizes, dims or episode bounds do not fit.
  Status Restore(int64_t inserted, int64_t episodes, const std::vector<Raw>& transitions);

 private:
  common::EnvSpec spec_;
  int64_t capacity_;
  int64_t size_ = 0;
  int64_t inserted_ = 0;
  int64_t episodes_ = 0;
  Eigen::MatrixXf observation_, action_, next_observation_, next_achieved_goal_, rollout_goal_;
  std::vector<uint8_t> terminated_;
  std::vector<int64_t> episode_start_, episode_end_;
};

}  // namespace tdm::learner
