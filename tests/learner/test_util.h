#pragma once
// Small helpers shared by the learner tests.

#include "common/env_spec.h"
#include "common/episode.h"
#include "common/rng.h"

namespace tdm::learner::testing {

// obs_dim 3, action_dim 2, goal = obs dims {0, 2} with weights {1, 0.5}.
inline common::EnvSpec SmallSpec() {
  common::EnvSpec spec;
  spec.name = "small";
  spec.observation_dim = 3;
  spec.action_dim = 2;
  spec.horizon = 50;
  spec.goal.indices = {0, 2};
  spec.goal.weights = {1.0, 0.5};
  spec.goal.metric_dims = {0, 1};
  return spec;
}

// An episode whose observation s_t has every entry equal to `base + t` (so a goal
// value identifies the step it came from) and rollout goal (-base, -base).
inline common::Episode CountingEpisode(const common::EnvSpec& spec, int64_t id, int length, double base,
                                       bool terminated = false) {
  common::Episode e;
  e.id = id;
  e.observations.resize(spec.observation_dim, length + 1);
  for (int t = 0; t <= length; ++t) e.observations.col(t).setConstant(base + t);
  e.actions = Eigen::MatrixXd::Constant(spec.action_dim, length, 0.1);
  e.goal = Eigen::VectorXd::Constant(spec.goal_dim(), -base);
  e.terminated = terminated;
  e.truncated = !terminated;
  e.truncation_reason = terminated ? "" : "time_limit";
  return e;
}

}  // namespace tdm::learner::testing
