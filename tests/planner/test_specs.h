#pragma once
// Small task specs shared by the planner tests.

#include "common/env_spec.h"

namespace tdm::planner::testing {

// obs 3 = goal 3 (weights 1); goal dims 0, 1 free in [-1, 1]; the metric is dim 2.
inline common::EnvSpec FreeDimsSpec() {
  common::EnvSpec spec;
  spec.name = "free3";
  spec.observation_dim = 3;
  spec.action_dim = 2;
  spec.goal.indices = {0, 1, 2};
  spec.goal.weights = {1, 1, 1};
  spec.goal.free_dims = {0, 1};
  spec.goal.free_low = {-1, -1};
  spec.goal.free_high = {1, 1};
  spec.goal.metric_dims = {2};
  return spec;
}

}  // namespace tdm::planner::testing
