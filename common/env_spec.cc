#include "common/env_spec.h"

#include <cmath>

namespace tdm::common {

bool StageOneEnded(const StageGoalSpec& stages, const Eigen::VectorXd& achieved) {
  double gap2 = 0.0;
  for (size_t i = 0; i < stages.hand_dims.size(); ++i) {
    const double e = achieved[stages.hand_dims[i]] - achieved[stages.object_dims[i]];
    gap2 += e * e;
  }
  return std::sqrt(gap2) <= stages.threshold;
}

}  // namespace tdm::common
