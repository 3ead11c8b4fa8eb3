#include "common/env_spec.h"

#include <cmath>

#include <fmt/format.h>

namespace tdm::common {

bool StageOneEnded(const StageGoalSpec& stages, const Eigen::VectorXd& achieved) {
  double gap2 = 0.0;
  for (size_t i = 0; i < stages.hand_dims.size(); ++i) {
    const double e = achieved[stages.hand_dims[i]] - achieved[stages.object_dims[i]];
    gap2 += e * e;
  }
  return std::sqrt(gap2) <= stages.threshold;
}

std::vector<std::string> ShapedRewardProblems(const ShapedReward& shaped, const GoalSpec& goal, int observation_dim) {
  std::vector<std::string> problems;
  if (!shaped.enabled) return problems;
  if (shaped.hand_indices.empty() || shaped.hand_indices.size() != shaped.object_dims.size()) {
    problems.push_back(fmt::format("shaped_reward.hand_indices/object_dims have sizes {}/{}, expected equal and > 0",
                                   shaped.hand_indices.size(), shaped.object_dims.size()));
  }
  for (int d : shaped.hand_indices) {
    if (d < 0 || d >= observation_dim)
      problems.push_back(fmt::format("shaped_reward.hand_indices has {}, expected in [0, {})", d, observation_dim));
  }
  for (int d : shaped.object_dims) {
    if (d < 0 || d >= goal.dim()) {
      problems.push_back(fmt::format("shaped_reward.object_dims has {}, expected in [0, {})", d, goal.dim()));
    } else if (goal.indices[d] < 0 || goal.indices[d] >= observation_dim) {
      problems.push_back(fmt::format("shaped_reward.object_dims has {}, whose goal index {} is outside [0, {})", d,
                                     goal.indices[d], observation_dim));
    }
  }
  if (!(std::isfinite(shaped.threshold) && shaped.threshold >= 0 && std::isfinite(shaped.bonus))) {
    problems.push_back(fmt::format("shaped_reward threshold {} / bonus {}, expected finite with threshold >= 0",
                                   shaped.threshold, shaped.bonus));
  }
  return problems;
}

}  // namespace tdm::common
