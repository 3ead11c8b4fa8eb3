#include "common/mlp.h"

#include <cmath>

#include "common/check.h"

namespace tdm::common {
namespace {

// z <- act(z + b) in one pass per column.
void BiasActivation(const Eigen::Map<const VectorXf>& b, Activation activation, MatrixXf* z) {
  const int rows = static_cast<int>(z->rows());
  for (Eigen::Index c = 0; c < z->cols(); ++c) {
    Eigen::Map<VectorXf> col(z->col(c).data(), rows);
    if (activation == Activation::kRelu) {
      col = (col + b).cwiseMax(0.0f);
    } else {
      // softplus(u) = max(u, 0) + log1p(exp(-|u|)), stable for large |u|
      col.array() += b.array();
      col = col.array().max(0.0f) + (-col.array().abs()).exp().log1p();
    }
  }
}

// delta <- delta .* act'(h), with h = act(z) the stored activation.
void ActivationBackward(const MatrixXf& h, Activation activation, MatrixXf* delta) {
  if (activation == Activation::kRelu) {
    *delta = (h.array() > 0.0f).select(delta->array(), 0.0f);
  } else {
    // softplus'(z) = sigmoid(z) = 1 - exp(-softplus(z))
    delta->array() *= 1.0f - (-h.array()).exp();
  }
}

}  // namespace

int64_t MlpShape::ForwardMacsPerSample() const {
  int64_t macs = 0;
  for (int l = 0; l < num_layers(); ++l) macs += int64_t{in_dim(l)} * out_dim(l);
  return macs;
}

Mlp::Mlp(MlpShape shape) : shape_(std::move(shape)) {
  TDM_CHECK(shape_.input_dim > 0 && shape_.output_dim > 0, "Mlp dims must be positive, got {} -> {}",
            shape_.input_dim, shape_.output_dim);
  int64_t offset = 0;
  for (int l = 0; l < shape_.num_layers(); ++l) {
    TDM_CHECK(shape_.out_dim(l) > 0, "Mlp layer {} width must be positive", l);
    weight_offset_.push_back(offset);
    offset += int64_t{shape_.out_dim(l)} * shape_.in_dim(l);
    bias_offset_.push_back(offset);
    offset += shape_.out_dim(l);
  }
  params_ = VectorXf::Zero(offset);
}

void Mlp::InitRlkit(Rng& rng, float last_init, float hidden_bias) {
  const int last = num_layers() - 1;
  for (int l = 0; l < num_layers(); ++l) {
    auto w = weight(l);
    auto b = bias(l);
    const double bound = l == last ? last_init : 1.0 / std::sqrt(static_cast<double>(shape_.out_dim(l)));
    for (Eigen::Index i = 0; i < w.size(); ++i) w.data()[i] = static_cast<float>(rng.Uniform(-bound, bound));
    for (Eigen::Index i = 0; i < b.size(); ++i) {
      b[i] = l == last ? static_cast<float>(rng.Uniform(-last_init, last_init)) : hidden_bias;
    }
  }
}

Eigen::Map<MatrixXf> Mlp::weight(int l) {
  return {params_.data() + weight_offset_[l], shape_.out_dim(l), shape_.in_dim(l)};
}
Eigen::Map<const MatrixXf> Mlp::weight(int l) const {
  return {params_.data() + weight_offset_[l], shape_.out_dim(l), shape_.in_dim(l)};
}
Eigen::Map<VectorXf> Mlp::bias(int l) { return {params_.data() + bias_offset_[l], shape_.out_dim(l)}; }
Eigen::Map<const VectorXf> Mlp::bias(int l) const {
  return {params_.data() + bias_offset_[l], shape_.out_dim(l)};
}

void MlpWorkspace::Resize(const MlpShape& shape, int batch) {
  const int layers = shape.num_layers();
  activations.resize(layers);
  deltas.resize(layers);
  for (int l = 0; l < layers; ++l) {
    activations[l].resize(shape.out_dim(l), batch);
    deltas[l].resize(shape.out_dim(l), batch);
  }
  if (shape.output_activation == OutputActivation::kTanh) pre_output_.resize(shape.output_dim, batch);
  batch_ = batch;
}

void Forward(const Mlp& net, const MatrixXf& x, MlpWorkspace* ws) {
  const MlpShape& shape = net.shape();
  TDM_CHECK(x.rows() == shape.input_dim, "Forward: input has {} rows, expected {}", x.rows(), shape.input_dim);
  ws->Resize(shape, static_cast<int>(x.cols()));
  const int last = shape.num_layers() - 1;
  const MatrixXf* input = &x;
  for (int l = 0; l <= last; ++l) {
    MatrixXf& out = ws->activations[l];
    if (l < last) {
      out.noalias() = net.weight(l) * (*input);
      BiasActivation(net.bias(l), shape.activation, &out);
    } else if (shape.output_activation == OutputActivation::kTanh) {
      ws->pre_output_.noalias() = net.weight(l) * (*input);
      ws->pre_output_.colwise() += net.bias(l);
      out = ws->pre_output_.array().tanh();
    } else {
      out.noalias() = net.weight(l) * (*input);
      out.colwise() += net.bias(l);
    }
    input = &out;
  }
}

void Backward(const Mlp& net, const MatrixXf& x, MlpWorkspace* ws, const MatrixXf& d_output, OutputGradient kind,
              VectorXf* param_grad, MatrixXf* input_grad, int input_begin, int input_rows) {
  const MlpShape& shape = net.shape();
  const int last = shape.num_layers() - 1;
  TDM_CHECK(ws->batch() == x.cols() && d_output.cols() == x.cols() && d_output.rows() == shape.output_dim,
            "Backward: shapes do not match the last Forward (batch {}, x {}, d_output {}x{})", ws->batch(), x.cols(),
            d_output.rows(), d_output.cols());
  if (param_grad != nullptr) param_grad->resize(net.num_params());

  // output layer delta
  MatrixXf& top = ws->deltas[last];
  if (kind == OutputGradient::kPostActivation && shape.output_activation == OutputActivation::kTanh) {
    top = d_output.array() * (1.0f - ws->output().array().square());
  } else {
    top = d_output;
  }

  for (int l = last; l >= 0; --l) {
    const MatrixXf& input = l == 0 ? x : ws->activations[l - 1];
    const MatrixXf& delta = ws->deltas[l];
    // parameter gradients: dW = delta * input^T, db = sum over the batch
    if (param_grad != nullptr) {
      Eigen::Map<MatrixXf> dw(param_grad->data() + net.weight_offset(l), shape.out_dim(l), shape.in_dim(l));
      dw.noalias() = delta * input.transpose();
      Eigen::Map<VectorXf> db(param_grad->data() + net.bias_offset(l), shape.out_dim(l));
      db = delta.rowwise().sum();
    }
    // propagate to the layer below, or to the requested input rows
    if (l > 0) {
      MatrixXf& below = ws->deltas[l - 1];
      below.noalias() = net.weight(l).transpose() * delta;
      ActivationBackward(ws->activations[l - 1], shape.activation, &below);
    } else if (input_grad != nullptr) {
      TDM_CHECK(input_begin >= 0 && input_rows >= 0 && input_begin + input_rows <= shape.input_dim,
                "Backward: input rows [{}, {}) outside [0, {})", input_begin, input_begin + input_rows,
                shape.input_dim);
      input_grad->resize(input_rows, x.cols());
      input_grad->noalias() = net.weight(0).middleCols(input_begin, input_rows).transpose() * delta;
    }
  }
}

}  // namespace tdm::common
