#pragma once
// Adam over one flat parameter vector, with PyTorch's update rule (bias-corrected step
// size, eps added to the corrected sqrt(v)): one fused pass per step, no allocation.
// Not thread-safe; one optimizer per network.

#include <cstdint>

#include <Eigen/Core>

namespace tdm::common {

struct AdamConfig {
  double lr = 1e-3;
  double beta1 = 0.9;
  double beta2 = 0.999;
  double eps = 1e-8;
};

class Adam {
 public:
  Adam(int64_t num_params, const AdamConfig& config);

  // params <- params - lr * m_hat / (sqrt(v_hat) + eps). Requires grad.size() == m().size().
  void Step(Eigen::VectorXf* params, const Eigen::VectorXf& grad);

  const AdamConfig& config() const { return config_; }
  int64_t step_count() const { return step_count_; }
  Eigen::VectorXf& m() { return m_; }
  Eigen::VectorXf& v() { return v_; }
  const Eigen::VectorXf& m() const { return m_; }
  const Eigen::VectorXf& v() const { return v_; }
  void set_step_count(int64_t steps) { step_count_ = steps; }

 private:
  AdamConfig config_;
  int64_t step_count_ = 0;
  Eigen::VectorXf m_;
  Eigen::VectorXf v_;
};

// target <- polyak * target + (1 - polyak) * source, elementwise.
void PolyakAverage(const Eigen::VectorXf& source, float polyak, Eigen::VectorXf* target);

}  // namespace tdm::common
