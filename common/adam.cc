#include "common/adam.h"

#include <cmath>

#include "common/check.h"

namespace tdm::common {

Adam::Adam(int64_t num_params, const AdamConfig& config)
    : config_(config), m_(Eigen::VectorXf::Zero(num_params)), v_(Eigen::VectorXf::Zero(num_params)) {}

void Adam::Step(Eigen::VectorXf* params, const Eigen::VectorXf& grad) {
  TDM_CHECK(grad.size() == m_.size() && params->size() == m_.size(), "Adam::Step: sizes {} {} expected {}",
            grad.size(), params->size(), m_.size());
  ++step_count_;
  const double bc1 = 1.0 - std::pow(config_.beta1, static_cast<double>(step_count_));
  const double bc2 = 1.0 - std::pow(config_.beta2, static_cast<double>(step_count_));
  const float b1 = static_cast<float>(config_.beta1);
  const float b2 = static_cast<float>(config_.beta2);
  const float step_size = static_cast<float>(config_.lr / bc1);
  const float inv_sqrt_bc2 = static_cast<float>(1.0 / std::sqrt(bc2));
  const float eps = static_cast<float>(config_.eps);
  // one pass: the loop body vectorises (no libm calls: sqrt maps to vsqrtps)
  float* p = params->data();
  float* m = m_.data();
  float* v = v_.data();
  const float* g = grad.data();
  const Eigen::Index n = m_.size();
#pragma GCC ivdep
  for (Eigen::Index i = 0; i < n; ++i) {
    const float gi = g[i];
    const float mi = b1 * m[i] + (1.0f - b1) * gi;
    const float vi = b2 * v[i] + (1.0f - b2) * gi * gi;
    m[i] = mi;
    v[i] = vi;
    p[i] -= step_size * mi / (__builtin_sqrtf(vi) * inv_sqrt_bc2 + eps);
  }
}

void PolyakAverage(const Eigen::VectorXf& source, float polyak, Eigen::VectorXf* target) {
  TDM_CHECK(source.size() == target->size(), "PolyakAverage: sizes {} and {}", source.size(), target->size());
  target->array() = polyak * target->array() + (1.0f - polyak) * source.array();
}

}  // namespace tdm::common
