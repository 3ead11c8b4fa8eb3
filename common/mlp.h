#pragma once
// A float32 multilayer perceptron with analytic backward, laid out for speed at the
// paper's shapes (batch 64-10,000, 2 x 300 hidden).
//
// Layout: activations are Eigen column-major matrices of shape (features, batch), so each
// sample's features are contiguous (batch-major memory: row b of a row-major B x F matrix).
// All parameters live in one flat vector (per layer: W as (out x in) column-major, then
// b), so Adam, polyak averaging and checkpoints are single passes over one buffer.
//
// Forward and Backward never allocate once a workspace has been sized for a batch. Bias and
// ReLU (and the ReLU mask going back) are fused into each GEMM's store; softplus, tanh, their
// derivatives and the bias gradients are one pass each, at the ISA the GEMM kernel runs
// (common/elementwise.h).
//
// Thread-safety: an Mlp is read-only during Forward/Backward, so several threads may run
// passes on one Mlp concurrently, each with its own MlpWorkspace. Writing the parameters
// (an optimizer step) must not overlap a pass.

#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "common/config.h"
#include "common/rng.h"

namespace tdm::common {

using MatrixXf = Eigen::MatrixXf;
using VectorXf = Eigen::VectorXf;

struct MlpShape {
  int input_dim = 0;
  std::vector<int> hidden;  // widths; empty = a single affine layer
  int output_dim = 0;
  Activation activation = Activation::kRelu;
  OutputActivation output_activation = OutputActivation::kLinear;
  // Each hidden layer's pre-activation is normalised per sample over its units (zero mean, unit
  // variance, eps kLayerNormEps) before the activation: layer norm without a gain or bias, so
  // the parameters are those of the plain network (the next layer's weights carry the scale).
  bool layer_norm = false;

  int num_layers() const { return static_cast<int>(hidden.size()) + 1; }
  int in_dim(int layer) const { return layer == 0 ? input_dim : hidden[layer - 1]; }
  int out_dim(int layer) const { return layer == num_layers() - 1 ? output_dim : hidden[layer]; }
  // Multiply-adds of one forward pass for one sample.
  int64_t ForwardMacsPerSample() const;
};

class Mlp {
 public:
  // Parameters start at zero; call InitRlkit (or set params()) before use.
  explicit Mlp(MlpShape shape);
  Mlp(const Mlp&) = default;
  Mlp& operator=(const Mlp&) = default;
  Mlp(Mlp&&) = default;
  Mlp& operator=(Mlp&&) = default;

  // The reference implementation's initialisation (docs/reference.md §1.1): hidden weights
  // U(+-1/sqrt(out_features)) (rlkit's fanin_init quirk), hidden biases `hidden_bias`
  // (rlkit: 0.1), last layer weights and biases U(+-last_init).
  static constexpr float kRlkitLastInit = 3e-3f;
  static constexpr float kRlkitHiddenBias = 0.1f;
  void InitRlkit(Rng& rng, float last_init = kRlkitLastInit, float hidden_bias = kRlkitHiddenBias);

  const MlpShape& shape() const { return shape_; }
  int num_layers() const { return shape_.num_layers(); }
  int64_t num_params() const { return params_.size(); }

  VectorXf& params() { return params_; }
  const VectorXf& params() const { return params_; }
  Eigen::Map<MatrixXf> weight(int layer);
  Eigen::Map<const MatrixXf> weight(int layer) const;
  Eigen::Map<VectorXf> bias(int layer);
  Eigen::Map<const VectorXf> bias(int layer) const;
  int64_t weight_offset(int layer) const { return weight_offset_[layer]; }
  int64_t bias_offset(int layer) const { return bias_offset_[layer]; }

 private:
  MlpShape shape_;
  VectorXf params_;
  std::vector<int64_t> weight_offset_;
  std::vector<int64_t> bias_offset_;
};

// Scratch for passes of one network at one batch size. Owned by one thread.
struct MlpWorkspace {
  // Sizes every buffer for `batch` samples (allocates only when the batch grows).
  void Resize(const MlpShape& shape, int batch);
  int batch() const { return batch_; }
  // Network output after the output activation: (output_dim x batch).
  const MatrixXf& output() const { return activations.back(); }
  // Output before the output activation (equals output() for a linear output).
  const MatrixXf& pre_output() const { return pre_output_; }

  std::vector<MatrixXf> activations;  // [l] = layer l's output after its activation
  MatrixXf pre_output_;               // output layer before tanh (tanh nets only)
  std::vector<MatrixXf> deltas;       // [l] = dL/d(pre-activation of layer l)
  // layer_norm only, per hidden layer l: the normalised pre-activation and each sample's
  // 1 / sqrt(var + eps)
  std::vector<MatrixXf> normalized;
  std::vector<VectorXf> inv_std;
  int batch_ = 0;
};

inline constexpr float kLayerNormEps = 1e-5f;

// In place, per column (sample): z <- (z - mean) / sqrt(var + eps), the mean and variance over
// the rows (MlpShape::layer_norm). `inv_std`, if not null, receives each column's 1 / sqrt(var + eps).
void LayerNormColumns(MatrixXf* z, VectorXf* inv_std);

// y = net(x) for x of shape (input_dim x B); the result is ws->output(). Resizes ws.
void Forward(const Mlp& net, const MatrixXf& x, MlpWorkspace* ws);

enum class OutputGradient {
  kPostActivation,  // d_output = dL/dy, y the network output
  kPreActivation,   // d_output = dL/dz, z the output before tanh (lets callers add penalties on z)
};

// Backward pass after Forward(net, x, ws) with the same x. `d_output` is (output_dim x B).
// If `param_grad` is not null it is overwritten with dL/dparams (size num_params(), same
// layout as params()). If `input_grad` is not null it receives dL/dx for input rows
// [input_begin, input_begin + input_rows) as an (input_rows x B) matrix (the actor update
// needs dQ/da only). Requires ws sized by the matching Forward.
void Backward(const Mlp& net, const MatrixXf& x, MlpWorkspace* ws, const MatrixXf& d_output, OutputGradient kind,
              VectorXf* param_grad, MatrixXf* input_grad = nullptr, int input_begin = 0, int input_rows = 0);

}  // namespace tdm::common
