#include "common/mlp.h"

#include <cmath>

#include <gtest/gtest.h>

#include "common/adam.h"

namespace tdm::common {
namespace {

// A plain double-precision forward of the same network, written independently of
// mlp.cc, so finite differences are taken at eps 1e-6 without float noise or ReLU kinks.
Eigen::MatrixXd RefForward(const Mlp& net, const Eigen::VectorXd& params, const Eigen::MatrixXd& x,
                           bool pre_activation) {
  const MlpShape& s = net.shape();
  Eigen::MatrixXd h = x;
  for (int l = 0; l < s.num_layers(); ++l) {
    Eigen::Map<const Eigen::MatrixXd> w(params.data() + net.weight_offset(l), s.out_dim(l), s.in_dim(l));
    Eigen::Map<const Eigen::VectorXd> b(params.data() + net.bias_offset(l), s.out_dim(l));
    Eigen::MatrixXd z = (w * h).colwise() + b;
    if (l + 1 < s.num_layers() && s.layer_norm) {  // per sample, over the layer's units
      for (Eigen::Index j = 0; j < z.cols(); ++j) {
        const double mean = z.col(j).mean();
        const double var = (z.col(j).array() - mean).square().mean();
        z.col(j) = ((z.col(j).array() - mean) / std::sqrt(var + kLayerNormEps)).matrix();
      }
    }
    if (l + 1 < s.num_layers()) {
      h = s.activation == Activation::kRelu ? z.cwiseMax(0.0).eval() : (z.array().exp() + 1.0).log().matrix().eval();
    } else {
      h = (s.output_activation == OutputActivation::kTanh && !pre_activation) ? z.array().tanh().matrix().eval() : z;
    }
  }
  return h;
}

// L = sum(c .* y): dL/dy = c.
double Loss(const Mlp& net, const Eigen::VectorXd& params, const MatrixXf& x, const MatrixXf& c,
            bool pre_activation = false) {
  return (RefForward(net, params, x.cast<double>(), pre_activation).array() * c.cast<double>().array()).sum();
}

struct Case {
  std::vector<int> hidden;
  Activation activation;
  OutputActivation output;
  bool layer_norm = false;
};

class MlpGradient : public ::testing::TestWithParam<Case> {};

TEST_P(MlpGradient, ParamAndInputGradientsMatchFiniteDifferences) {
  const Case& c = GetParam();
  MlpShape shape{5, c.hidden, 3, c.activation, c.output, c.layer_norm};
  Mlp net(shape);
  Rng rng(11);
  net.InitRlkit(rng, /*last_init=*/0.5f, /*hidden_bias=*/0.05f);
  const int batch = 4;
  MatrixXf x = MatrixXf::Random(5, batch);
  MatrixXf coef = MatrixXf::Random(3, batch);

  MlpWorkspace ws;
  Forward(net, x, &ws);
  VectorXf grad;
  MatrixXf dx;
  Backward(net, x, &ws, coef, OutputGradient::kPostActivation, &grad, &dx, 1, 3);
  ASSERT_EQ(grad.size(), net.num_params());
  ASSERT_EQ(dx.rows(), 3);

  // the float forward agrees with the double reference
  const Eigen::VectorXd p = net.params().cast<double>();
  EXPECT_LT((ws.output().cast<double>() - RefForward(net, p, x.cast<double>(), false)).cwiseAbs().maxCoeff(), 1e-5);

  const double eps = 1e-6;
  for (int64_t i = 0; i < net.num_params(); ++i) {
    Eigen::VectorXd plus = p, minus = p;
    plus[i] += eps;
    minus[i] -= eps;
    const double fd = (Loss(net, plus, x, coef) - Loss(net, minus, x, coef)) / (2.0 * eps);
    EXPECT_NEAR(grad[i], fd, 1e-4 + 1e-3 * std::abs(fd)) << "param " << i;
  }
  for (int r = 0; r < 3; ++r) {
    for (int b = 0; b < batch; ++b) {
      Eigen::MatrixXd xp = x.cast<double>(), xm = x.cast<double>();
      xp(1 + r, b) += eps;
      xm(1 + r, b) -= eps;
      const double fd =
          ((RefForward(net, p, xp, false) - RefForward(net, p, xm, false)).array() * coef.cast<double>().array())
              .sum() /
          (2.0 * eps);
      EXPECT_NEAR(dx(r, b), fd, 1e-4 + 1e-3 * std::abs(fd)) << "input " << 1 + r << "," << b;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, MlpGradient,
                         ::testing::Values(Case{{7, 6}, Activation::kRelu, OutputActivation::kLinear},
                                           Case{{7, 6}, Activation::kRelu, OutputActivation::kTanh},
                                           Case{{8}, Activation::kSoftplus, OutputActivation::kTanh},
                                           Case{{}, Activation::kRelu, OutputActivation::kLinear},
                                           Case{{7, 6}, Activation::kRelu, OutputActivation::kLinear, true},
                                           Case{{8}, Activation::kSoftplus, OutputActivation::kTanh, true}));

// Layer norm: each hidden pre-activation column has mean 0 and variance 1 (up to eps) before the
// activation, whatever the scale of the input; and the output does not change when a hidden
// layer's weights and biases are scaled, which is what the normalisation is for.
TEST(Mlp, LayerNormNormalisesEachSampleAndIgnoresTheLayersScale) {
  Mlp net(MlpShape{4, {6, 5}, 2, Activation::kRelu, OutputActivation::kLinear, /*layer_norm=*/true});
  Rng rng(3);
  net.InitRlkit(rng, 0.5f, 0.05f);
  const MatrixXf x = 100.0f * MatrixXf::Random(4, 3);
  MlpWorkspace ws;
  Forward(net, x, &ws);
  ASSERT_EQ(ws.normalized.size(), 2u);
  for (const MatrixXf& y : ws.normalized) {
    EXPECT_LT(y.colwise().mean().cwiseAbs().maxCoeff(), 1e-5f);
    EXPECT_LT(((y.array().square().colwise().mean()) - 1.0f).abs().maxCoeff(), 1e-3f);
  }
  const MatrixXf before = ws.output();
  Mlp plain(MlpShape{4, {6, 5}, 2, Activation::kRelu, OutputActivation::kLinear});
  plain.params() = net.params();
  MlpWorkspace ws_plain;
  Forward(plain, x, &ws_plain);
  const MatrixXf plain_before = ws_plain.output();
  for (Mlp* m : {&net, &plain}) {
    m->weight(1) *= 7.0f;
    m->bias(1) *= 7.0f;
  }
  Forward(net, x, &ws);
  // (up to eps: 1e-5 against the variance)
  EXPECT_LT((ws.output() - before).cwiseAbs().maxCoeff(), 1e-3f * before.cwiseAbs().maxCoeff());
  // without it the same scaling changes the output
  Forward(plain, x, &ws_plain);
  EXPECT_GT((ws_plain.output() - plain_before).cwiseAbs().maxCoeff(), 0.1f * plain_before.cwiseAbs().maxCoeff());
}

TEST(Mlp, PreActivationGradientSkipsTheTanh) {
  MlpShape shape{3, {4}, 2, Activation::kRelu, OutputActivation::kTanh};
  Mlp net(shape);
  Rng rng(2);
  net.InitRlkit(rng, 0.5f);
  MatrixXf x = MatrixXf::Random(3, 2);
  MatrixXf coef = MatrixXf::Random(2, 2);
  MlpWorkspace ws;
  Forward(net, x, &ws);
  VectorXf grad;
  Backward(net, x, &ws, coef, OutputGradient::kPreActivation, &grad);
  const Eigen::VectorXd p = net.params().cast<double>();
  const double eps = 1e-6;
  for (int64_t i = 0; i < net.num_params(); ++i) {
    Eigen::VectorXd plus = p, minus = p;
    plus[i] += eps;
    minus[i] -= eps;
    const double fd = (Loss(net, plus, x, coef, true) - Loss(net, minus, x, coef, true)) / (2.0 * eps);
    EXPECT_NEAR(grad[i], fd, 1e-4 + 1e-3 * std::abs(fd));
  }
}

TEST(Mlp, ForwardMatchesHandComputedNumbers) {
  // 2 -> 2 (ReLU) -> 1 linear, weights set by hand
  Mlp net(MlpShape{2, {2}, 1, Activation::kRelu, OutputActivation::kLinear});
  net.weight(0) << 1, -1, 2, 0.5;  // rows are output units
  net.bias(0) << 0.5, -3;
  net.weight(1) << 2, -1;
  net.bias(1) << 0.25;
  MatrixXf x(2, 2);
  x << 1, 2, 3, 0;  // two samples: (1, 3) and (2, 0)
  MlpWorkspace ws;
  Forward(net, x, &ws);
  // sample 1: h = relu(1-3+0.5, 2+1.5-3) = (0, 0.5); y = 0 - 0.5 + 0.25 = -0.25
  // sample 2: h = relu(2-0+0.5, 4+0-3) = (2.5, 1); y = 5 - 1 + 0.25 = 4.25
  EXPECT_FLOAT_EQ(ws.output()(0, 0), -0.25f);
  EXPECT_FLOAT_EQ(ws.output()(0, 1), 4.25f);
}

TEST(Mlp, InitFollowsTheReferenceRanges) {
  Mlp net(MlpShape{10, {100, 50}, 4, Activation::kRelu, OutputActivation::kTanh});
  Rng rng(0);
  net.InitRlkit(rng);
  EXPECT_LE(net.weight(0).cwiseAbs().maxCoeff(), 1.0f / std::sqrt(100.0f));
  EXPECT_GT(net.weight(0).cwiseAbs().maxCoeff(), 0.9f / std::sqrt(100.0f));
  EXPECT_LE(net.weight(1).cwiseAbs().maxCoeff(), 1.0f / std::sqrt(50.0f));
  EXPECT_TRUE((net.bias(0).array() == 0.1f).all());
  EXPECT_LE(net.weight(2).cwiseAbs().maxCoeff(), 3e-3f);
  EXPECT_LE(net.bias(2).cwiseAbs().maxCoeff(), 3e-3f);
}

TEST(Adam, StepsMatchHandComputedPyTorchRule) {
  Adam adam(2, AdamConfig{0.1, 0.9, 0.999, 1e-8});
  VectorXf p(2), g(2);
  p << 1.0f, -2.0f;
  g << 0.5f, -4.0f;
  adam.Step(&p, g);
  // first step: m_hat = g, v_hat = g^2 -> p -= lr * g / (|g| + eps) = lr * sign(g)
  EXPECT_NEAR(p[0], 0.9f, 1e-6);
  EXPECT_NEAR(p[1], -1.9f, 1e-6);
  // second step with g2: m = 0.9*0.05 + 0.1*g2 ... computed in double by hand below
  VectorXf g2(2);
  g2 << 1.0f, 0.0f;
  adam.Step(&p, g2);
  const double m0 = 0.9 * 0.05 + 0.1 * 1.0, v0 = 0.999 * 0.00025 + 0.001 * 1.0;
  const double expected0 = 0.9 - 0.1 / (1 - 0.81) * m0 / (std::sqrt(v0) / std::sqrt(1 - 0.998001) + 1e-8);
  EXPECT_NEAR(p[0], expected0, 1e-5);
  const double m1 = 0.9 * -0.4, v1 = 0.999 * 0.016;
  const double expected1 = -1.9 - 0.1 / (1 - 0.81) * m1 / (std::sqrt(v1) / std::sqrt(1 - 0.998001) + 1e-8);
  EXPECT_NEAR(p[1], expected1, 1e-5);
  EXPECT_EQ(adam.step_count(), 2);
}

TEST(Adam, PolyakAverageMixes) {
  VectorXf src(2), tgt(2);
  src << 1, 2;
  tgt << 0, 0;
  PolyakAverage(src, 0.75f, &tgt);
  EXPECT_FLOAT_EQ(tgt[0], 0.25f);
  EXPECT_FLOAT_EQ(tgt[1], 0.5f);
}

}  // namespace
}  // namespace tdm::common
