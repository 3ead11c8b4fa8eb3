#include "common/adam.h"

#include <cmath>

#include "common/check.h"
#include "common/elementwise.h"

namespace tdm::common {

Adam::Adam(int64_t num_params, const AdamConfig& config)
    : config_(config), m_(Eigen::VectorXf::Zero(num_params)), v_(Eigen::VectorXf::Zero(num_params)) {}

void Adam::Step(Eigen::VectorXf* params, const Eigen::VectorXf& grad) {
  TDM_CHECK(grad.size() == m_.size() && params->size() == m_.size(), "Adam::Step: sizes {} {} expected {}", grad.size(),
            params->size(), m_.size());
  ++step_count_;
  const double bc1 = 1.0 - std::pow(config_.beta1, static_cast<double>(step_count_));
  const double bc2 = 1.0 - std::pow(config_.beta2, static_cast<double>(step_count_));
  AdamCoefficients c;
  c.beta1 = static_cast<float>(config_.beta1);
  c.beta2 = static_cast<float>(config_.beta2);
  c.step_size = static_cast<float>(config_.lr / bc1);
  c.inv_sqrt_bias_correction2 = static_cast<float>(1.0 / std::sqrt(bc2));
  c.eps = static_cast<float>(config_.eps);
  // one pass over p, m, v and g at the active kernel's vector width
  Elementwise().adam_step(c, grad.data(), m_.size(), params->data(), m_.data(), v_.data());
}

void PolyakAverage(const Eigen::VectorXf& source, float polyak, Eigen::VectorXf* target) {
  TDM_CHECK(source.size() == target->size(), "PolyakAverage: sizes {} and {}", source.size(), target->size());
  Elementwise().polyak_average(source.data(), polyak, source.size(), target->data());
}

}  // namespace tdm::common
