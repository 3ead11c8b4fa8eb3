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

}  // namespace tdm::common
