#include "common/env_spec.h"

#include <cmath>

namespace tdm::common {

double MetricDistance(const GoalSpec& spec, const Eigen::VectorXd& achieved, const Eigen::VectorXd& goal) {
  double sum = 0.0;
  for (int i : spec.metric_dims) {
    const double d = achieved[i] - goal[i];
    sum += spec.MetricWeight(i) * d * d;
  }
  return std::sqrt(sum);
}

bool StageOneEnded(const StageGoalSpec& stages, const Eigen::VectorXd& achieved) {
  double gap2 = 0.0;
  for (size_t i = 0; i < stages.hand_dims.size(); ++i) {
    const double e = achieved[stages.hand_dims[i]] - achieved[stages.object_dims[i]];
    gap2 += e * e;
  }
  return std::sqrt(gap2) <= stages.threshold;
}

}  // namespace tdm::common
