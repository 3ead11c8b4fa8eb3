#include "common/mlp.h"

#include <cmath>

#include "common/check.h"
#include "common/elementwise.h"
#include "common/gemm.h"

namespace tdm::common {
int64_t MlpShape::ForwardMacsPerSample() const {
  int64_t macs = 0;
  for (int l = 0; l < num_layers(); ++l) macs += int64_t{in_dim(l)} * out_dim(l);
  return macs;
}

Mlp::Mlp(MlpShape shape) : shape_(std::move(shape)) {
  TDM_CHECK(shape_.input_dim > 0 && shape_.output_dim > 0, "Mlp dims must be positive, got {} -> {}", shape_.input_dim,
            shape_.output_dim);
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
Eigen::Map<const VectorXf> Mlp::bias(int l) const { return {params_.data() + bias_offset_[l], shape_.out_dim(l)}; }

void MlpWorkspace::Resize(const MlpShape& shape, int batch) {
  const int layers = shape.num_layers();
  activations.resize(layers);
  deltas.resize(layers);
  for (int l = 0; l < layers; ++l) {
    activations[l].resize(shape.out_dim(l), batch);
    deltas[l].resize(shape.out_dim(l), batch);
  }
  if (shape.output_activation == OutputActivation::kTanh) pre_output_.resize(shape.output_dim, batch);
  const int normed = shape.layer_norm ? layers - 1 : 0;
  normalized.resize(normed);
  inv_std.resize(normed);
  for (int l = 0; l < normed; ++l) {
    normalized[l].resize(shape.out_dim(l), batch);
    inv_std[l].resize(batch);
  }
  batch_ = batch;
}

void LayerNormColumns(MatrixXf* z, VectorXf* inv_std) {
  const float n = static_cast<float>(z->rows());
  for (Eigen::Index b = 0; b < z->cols(); ++b) {
    auto col = z->col(b);
    const float mean = col.sum() / n;
    col.array() -= mean;
    const float r = 1.0f / std::sqrt(col.squaredNorm() / n + kLayerNormEps);
    col *= r;
    if (inv_std != nullptr) (*inv_std)[b] = r;
  }
}

namespace {

// out (rows x batch) = W(layer) * input, with the epilogue fused into the GEMM's store.
void LayerProduct(const Mlp& net, int layer, const MatrixXf& input, GemmEpilogue epilogue, MatrixXf* out) {
  GemmArgs g;
  g.m = net.shape().out_dim(layer);
  g.n = static_cast<int>(input.cols());
  g.k = net.shape().in_dim(layer);
  g.a = net.weight(layer).data();
  g.lda = g.m;
  g.b = input.data();
  g.ldb = g.k;
  g.c = out->data();
  g.ldc = g.m;
  g.epilogue = epilogue;
  g.bias = net.bias(layer).data();
  Gemm(g);
}

// In place, per column: dL/dy -> dL/dz for y = LayerNormColumns(z), from y and 1 / sqrt(var + eps):
// dL/dz = r (g - mean(g) - y mean(g .* y)), the means over the rows.
void LayerNormBackward(const MatrixXf& y, const VectorXf& inv_std, MatrixXf* grad) {
  const float n = static_cast<float>(y.rows());
  for (Eigen::Index b = 0; b < y.cols(); ++b) {
    auto g = grad->col(b);
    const float mean_g = g.sum() / n;
    const float mean_gy = g.dot(y.col(b)) / n;
    g = inv_std[b] * (g.array() - mean_g - y.col(b).array() * mean_gy).matrix();
  }
}

}  // namespace

void Forward(const Mlp& net, const MatrixXf& x, MlpWorkspace* ws) {
  const MlpShape& shape = net.shape();
  TDM_CHECK(x.rows() == shape.input_dim, "Forward: input has {} rows, expected {}", x.rows(), shape.input_dim);
  ws->Resize(shape, static_cast<int>(x.cols()));
  const int last = shape.num_layers() - 1;
  const MatrixXf* input = &x;
  for (int l = 0; l <= last; ++l) {
    MatrixXf& out = ws->activations[l];
    if (l < last && shape.layer_norm) {
      MatrixXf& normed = ws->normalized[l];
      LayerProduct(net, l, *input, GemmEpilogue::kBias, &normed);
      LayerNormColumns(&normed, &ws->inv_std[l]);
      if (shape.activation == Activation::kRelu) {
        out = normed.cwiseMax(0.0f);
      } else {
        out = normed;
        Elementwise().softplus_forward(out.data(), out.size());
      }
    } else if (l < last) {
      if (shape.activation == Activation::kRelu) {
        LayerProduct(net, l, *input, GemmEpilogue::kBiasRelu, &out);
      } else {
        LayerProduct(net, l, *input, GemmEpilogue::kBias, &out);
        Elementwise().softplus_forward(out.data(), out.size());
      }
    } else if (shape.output_activation == OutputActivation::kTanh) {
      LayerProduct(net, l, *input, GemmEpilogue::kBias, &ws->pre_output_);
      Elementwise().tanh_forward(ws->pre_output_.data(), out.size(), out.data());
    } else {
      LayerProduct(net, l, *input, GemmEpilogue::kBias, &out);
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
    Elementwise().tanh_backward(ws->output().data(), d_output.data(), top.size(), top.data());
  } else {
    top = d_output;
  }

  for (int l = last; l >= 0; --l) {
    const MatrixXf& input = l == 0 ? x : ws->activations[l - 1];
    const MatrixXf& delta = ws->deltas[l];
    const int out_dim = shape.out_dim(l), in_dim = shape.in_dim(l);
    const int batch = static_cast<int>(x.cols());
    // parameter gradients: dW = delta * input^T, db = sum over the batch
    if (param_grad != nullptr) {
      GemmArgs g;
      g.m = out_dim;
      g.n = in_dim;
      g.k = batch;
      g.a = delta.data();
      g.lda = out_dim;
      g.b = input.data();
      g.ldb = in_dim;
      g.transpose_b = true;
      g.c = param_grad->data() + net.weight_offset(l);
      g.ldc = out_dim;
      Gemm(g);
      Elementwise().sum_columns(delta.data(), out_dim, batch, param_grad->data() + net.bias_offset(l));
    }
    // propagate to the layer below (ReLU mask fused), or to the requested input rows
    if (l > 0 || input_grad != nullptr) {
      GemmArgs g;
      g.n = batch;
      g.k = out_dim;
      g.a = net.weight(l).data();
      g.lda = out_dim;
      g.transpose_a = true;
      g.b = delta.data();
      g.ldb = out_dim;
      if (l > 0) {
        MatrixXf& below = ws->deltas[l - 1];
        g.m = in_dim;
        g.c = below.data();
        g.ldc = in_dim;
        if (shape.activation == Activation::kRelu) {
          g.epilogue = GemmEpilogue::kReluMask;
          g.mask = ws->activations[l - 1].data();
          g.ldm = in_dim;
          Gemm(g);
        } else {
          Gemm(g);
          // times softplus'(z), read from the stored h = softplus(z)
          Elementwise().softplus_backward(ws->activations[l - 1].data(), below.size(), below.data());
        }
        // (the mask and softplus' above read the activation of the normalised value, as they should)
        if (shape.layer_norm) LayerNormBackward(ws->normalized[l - 1], ws->inv_std[l - 1], &below);
      } else {
        TDM_CHECK(input_begin >= 0 && input_rows >= 0 && input_begin + input_rows <= shape.input_dim,
                  "Backward: input rows [{}, {}) outside [0, {})", input_begin, input_begin + input_rows,
                  shape.input_dim);
        input_grad->resize(input_rows, batch);
        // rows [begin, begin + rows) of W0^T * delta: columns begin.. of W0, transposed
        g.m = input_rows;
        g.a = net.weight(0).data() + static_cast<size_t>(input_begin) * out_dim;
        g.c = input_grad->data();
        g.ldc = input_rows;
        Gemm(g);
      }
    }
  }
}

}  // namespace tdm::common
