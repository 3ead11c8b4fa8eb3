// Every elementwise kernel this machine runs (generic, avx2, avx512) against plain
// double-precision references, on awkward lengths: 0, 1, below one vector of each ISA (7, 15),
// just past one (17, 33) and many vectors with a tail (1003). Then the approximations of tanh,
// softplus and sigmoid over sweeps with their special values, against the bounds documented in
// common/elementwise_loops.h, and the three kernels against each other (they agree bit for bit).
// A kernel the CPU cannot run is reported as skipped. Each tolerance is stated where it is used.
#include "common/elementwise.h"

#include <cfloat>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/rng.h"

namespace tdm::common {
namespace {

constexpr int64_t kLengths[] = {0, 1, 7, 15, 17, 33, 1003};
constexpr double kUlp = 1.0 / (1 << 23);  // float epsilon, 1.19e-7
constexpr double kDenormalStep = FLT_TRUE_MIN;
const float kInf = std::numeric_limits<float>::infinity();
const float kNan = std::numeric_limits<float>::quiet_NaN();

// the documented bounds (common/elementwise_loops.h)
constexpr double kTanhBound = 2.5e-7;
constexpr double kSoftplusBound = 4e-7;
constexpr double kSigmoidBound = 2.5e-7;

std::vector<float> Uniform(int64_t n, double low, double high, uint64_t seed) {
  Rng rng(seed);
  std::vector<float> v(n);
  for (float& x : v) x = static_cast<float>(rng.Uniform(low, high));
  return v;
}

double Softplus(double x) { return std::max(x, 0.0) + std::log1p(std::exp(-std::fabs(x))); }

// |got - want| within `relative` of |want| where want is a normal float, else within one
// denormal step (results that small carry fewer than 24 bits)
::testing::AssertionResult Near(float got, double want, double relative, float x) {
  const double err = std::fabs(static_cast<double>(got) - want);
  const double allowed = std::fabs(want) >= FLT_MIN ? relative * std::fabs(want) : kDenormalStep;
  if (err <= allowed) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "at x = " << x << ": got " << got << ", want " << want << ", error " << err
                                       << " > " << allowed;
}

// tanh, softplus and sigmoid inputs: a fine grid over everything that is not saturated, and
// both signs of a logarithmic grid down through the denormals
std::vector<float> Sweep(double low, double high) {
  std::vector<float> x;
  for (double v = low; v <= high; v += 1.0 / 2048) x.push_back(static_cast<float>(v));
  for (double e = -45.8; e <= 2.0; e += 0.01) {
    const float v = static_cast<float>(std::pow(10.0, e));
    if (v >= low && v <= high) x.push_back(v);
    if (-v >= low && -v <= high) x.push_back(-v);
  }
  return x;
}

std::string Scientific(double v) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.2e", v);
  return text;
}

class Kernels : public ::testing::TestWithParam<GemmKernel> {
 protected:
  void SetUp() override {
    if (!GemmKernelRuns(GetParam())) GTEST_SKIP() << GemmKernelName(GetParam()) << " cannot run on this CPU or build";
  }
  const ElementwiseKernels& k() const { return ElementwiseWith(GetParam()); }
};

TEST_P(Kernels, AdamStepMatchesTheDoubleReference) {
  AdamCoefficients c;
  c.beta1 = 0.9f;
  c.beta2 = 0.999f;
  c.step_size = static_cast<float>(1e-3 / (1 - std::pow(0.9, 3)));
  c.inv_sqrt_bias_correction2 = static_cast<float>(1 / std::sqrt(1 - std::pow(0.999, 3)));
  c.eps = 1e-8f;
  for (int64_t n : kLengths) {
    const std::vector<float> grad = Uniform(n, -1, 1, 1), p0 = Uniform(n, -1, 1, 2), m0 = Uniform(n, -0.1, 0.1, 3),
                             v0 = Uniform(n, 0, 0.01, 4);
    std::vector<float> p = p0, m = m0, v = v0;
    k().adam_step(c, grad.data(), n, p.data(), m.data(), v.data());
    for (int64_t i = 0; i < n; ++i) {
      // m and v: within 4 ulps of the sum of their two terms' magnitudes
      const double m_terms[2] = {c.beta1 * static_cast<double>(m0[i]), (1.0 - c.beta1) * grad[i]};
      const double v_terms[2] = {c.beta2 * static_cast<double>(v0[i]),
                                 (1.0 - c.beta2) * static_cast<double>(grad[i]) * grad[i]};
      EXPECT_NEAR(m[i], m_terms[0] + m_terms[1], 4 * kUlp * (std::fabs(m_terms[0]) + std::fabs(m_terms[1]))) << n;
      EXPECT_NEAR(v[i], v_terms[0] + v_terms[1], 4 * kUlp * (v_terms[0] + v_terms[1])) << n;
      // the parameter, from the kernel's own m and v: within 2 ulps of p plus 1e-6 of the step
      const double step = c.step_size * static_cast<double>(m[i]) /
                          (std::sqrt(static_cast<double>(v[i])) * c.inv_sqrt_bias_correction2 + c.eps);
      EXPECT_NEAR(p[i], p0[i] - step, 2 * kUlp * std::fabs(p0[i]) + 1e-6 * std::fabs(step)) << n;
    }
  }
}

TEST_P(Kernels, PolyakAverageMatchesTheDoubleReference) {
  for (int64_t n : kLengths) {
    const std::vector<float> source = Uniform(n, -2, 2, 5), target0 = Uniform(n, -2, 2, 6);
    std::vector<float> target = target0;
    k().polyak_average(source.data(), 0.995f, n, target.data());
    for (int64_t i = 0; i < n; ++i) {
      // within 2 ulps of the sum of the two terms' magnitudes
      const double a = 0.995f * static_cast<double>(target0[i]), b = (1.0 - 0.995f) * source[i];
      EXPECT_NEAR(target[i], a + b, 2 * kUlp * (std::fabs(a) + std::fabs(b))) << n;
    }
  }
}

TEST_P(Kernels, SoftplusForwardMatchesTheDoubleReference) {
  for (int64_t n : kLengths) {
    const std::vector<float> x = Uniform(n, -20, 20, 7);
    std::vector<float> y = x;
    k().softplus_forward(y.data(), n);
    for (int64_t i = 0; i < n; ++i) EXPECT_TRUE(Near(y[i], Softplus(x[i]), kSoftplusBound, x[i])) << n;
  }
}

TEST_P(Kernels, SoftplusBackwardMatchesTheDoubleReference) {
  for (int64_t n : kLengths) {
    std::vector<float> h = Uniform(n, -20, 20, 8);
    for (float& v : h) v = static_cast<float>(Softplus(v));
    const std::vector<float> delta0 = Uniform(n, -1, 1, 9);
    std::vector<float> delta = delta0;
    k().softplus_backward(h.data(), n, delta.data());
    for (int64_t i = 0; i < n; ++i) {
      // the sigmoid's bound plus the product's rounding (half an ulp)
      const double want = delta0[i] * -std::expm1(-static_cast<double>(h[i]));
      EXPECT_TRUE(Near(delta[i], want, kSigmoidBound + 0.5 * kUlp, h[i])) << n;
    }
  }
}

TEST_P(Kernels, TanhForwardMatchesTheDoubleReference) {
  for (int64_t n : kLengths) {
    const std::vector<float> z = Uniform(n, -5, 5, 10);
    std::vector<float> y(n);
    k().tanh_forward(z.data(), n, y.data());
    for (int64_t i = 0; i < n; ++i) EXPECT_TRUE(Near(y[i], std::tanh(static_cast<double>(z[i])), kTanhBound, z[i]));
    std::vector<float> in_place = z;
    k().tanh_forward(in_place.data(), n, in_place.data());
    EXPECT_EQ(in_place, y) << "in place gives the same";
  }
}

TEST_P(Kernels, TanhBackwardMatchesTheDoubleReference) {
  for (int64_t n : kLengths) {
    const std::vector<float> y = Uniform(n, -1, 1, 11), dy = Uniform(n, -3, 3, 12);
    std::vector<float> dz(n);
    k().tanh_backward(y.data(), dy.data(), n, dz.data());
    for (int64_t i = 0; i < n; ++i) {
      // 1 - y^2 <= 1 carries the rounding of y^2 (absolute), then the product's: 2 ulps of |dy|
      const double want = dy[i] * (1.0 - static_cast<double>(y[i]) * y[i]);
      EXPECT_NEAR(dz[i], want, 2 * kUlp * std::fabs(dy[i])) << n;
    }
  }
}

TEST_P(Kernels, HuberLossMatchesTheDoubleReference) {
  for (int64_t n : kLengths) {
    // |d| up to 4 crosses delta = 1.5 both ways
    const std::vector<float> prediction = Uniform(n, -2, 2, 13), target = Uniform(n, -2, 2, 14);
    std::vector<float> grad(n, 123.0f);
    const float delta = 1.5f;
    const double loss = k().huber_loss(prediction.data(), target.data(), n, delta, grad.data());
    double want_loss = 0;
    for (int64_t i = 0; i < n; ++i) {
      const double d = static_cast<double>(prediction[i]) - target[i];
      const double a = std::fabs(d);
      want_loss += a <= delta ? 0.5 * d * d : delta * (a - 0.5 * delta);
      // d's rounding and the division's: 2 ulps of |clamp(d)| / n
      const double want_grad = std::max(-1.5, std::min(1.5, d)) / static_cast<double>(n);
      EXPECT_NEAR(grad[i], want_grad, 2 * kUlp * std::fabs(want_grad)) << n;
    }
    if (n == 0) {
      EXPECT_EQ(loss, 0.0) << "the mean of nothing is 0, not NaN";
    } else {
      // each term is rounded to float once or twice before the double sum: 4 ulps relative
      EXPECT_NEAR(loss, want_loss / n, 4 * kUlp * want_loss / n) << n;
    }
  }
}

TEST_P(Kernels, SumColumnsMatchesTheDoubleReference) {
  for (int64_t rows : kLengths) {
    for (int64_t cols : {0, 1, 5, 128}) {
      const std::vector<float> x = Uniform(rows * cols, -1, 1, 15);
      std::vector<float> sums(rows, 123.0f);
      k().sum_columns(x.data(), rows, cols, sums.data());
      for (int64_t i = 0; i < rows; ++i) {
        double want = 0, magnitude = 0;
        for (int64_t j = 0; j < cols; ++j) {
          want += x[i + j * rows];
          magnitude += std::fabs(x[i + j * rows]);
        }
        // a running float sum of `cols` terms: (cols - 1) half-ulps of the sum of magnitudes
        EXPECT_NEAR(sums[i], want, 0.5 * kUlp * std::max<int64_t>(cols - 1, 0) * magnitude) << rows << "x" << cols;
      }
    }
  }
}

// One bad value anywhere (first, last, inside a vector, in the tail) is found; the extreme
// finite values, denormals and signed zeros are finite.
TEST_P(Kernels, AllFiniteFindsEveryNonFiniteValueAnywhere) {
  const float edge[] = {FLT_MAX, -FLT_MAX, FLT_MIN, FLT_TRUE_MIN, -FLT_TRUE_MIN, 0.0f, -0.0f};
  // quiet and signalling NaNs of both signs and other payloads
  const float bad[] = {kInf,
                       -kInf,
                       kNan,
                       -kNan,
                       __builtin_bit_cast(float, 0x7f800001u),
                       __builtin_bit_cast(float, 0xffffffffu),
                       __builtin_bit_cast(float, 0x7fa00000u)};
  for (int64_t n : kLengths) {
    std::vector<float> x = Uniform(n, -1e30, 1e30, 16);
    for (int64_t i = 0; i < n; ++i) x[i] = i % 3 == 0 ? edge[i % 7] : x[i];
    EXPECT_TRUE(k().all_finite(x.data(), n)) << n;
    for (int64_t at = 0; at < n; ++at) {
      for (float b : bad) {
        const float saved = x[at];
        x[at] = b;
        EXPECT_FALSE(k().all_finite(x.data(), n)) << n << " " << at << " " << b;
        x[at] = saved;
      }
    }
  }
}

TEST_P(Kernels, TanhIsWithinItsBoundEverywhere) {
  const std::vector<float> x = Sweep(-12, 12);
  std::vector<float> y(x.size());
  k().tanh_forward(x.data(), static_cast<int64_t>(x.size()), y.data());
  double worst = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double want = std::tanh(static_cast<double>(x[i]));
    ASSERT_TRUE(Near(y[i], want, kTanhBound, x[i]));
    worst = std::max(worst, std::fabs(y[i] - want) / std::fabs(want));
  }
  RecordProperty("tanh_max_relative_error", Scientific(worst));
  // saturation, zeros, denormals, infinities and NaN
  const std::vector<float> special = {9.1f, -9.1f, 20.0f,        FLT_MAX,       -FLT_MAX, kInf, -kInf,
                                      0.0f, -0.0f, FLT_TRUE_MIN, -FLT_TRUE_MIN, 3e-39f,   kNan};
  std::vector<float> out(special.size());
  k().tanh_forward(special.data(), static_cast<int64_t>(special.size()), out.data());
  EXPECT_EQ(out[0], 1.0f);
  EXPECT_EQ(out[1], -1.0f);
  EXPECT_EQ(out[2], 1.0f);
  EXPECT_EQ(out[3], 1.0f);
  EXPECT_EQ(out[4], -1.0f);
  EXPECT_EQ(out[5], 1.0f);
  EXPECT_EQ(out[6], -1.0f);
  EXPECT_EQ(out[7], 0.0f);
  EXPECT_FALSE(std::signbit(out[7]));
  EXPECT_TRUE(std::signbit(out[8])) << "tanh(-0) = -0";
  EXPECT_EQ(out[9], FLT_TRUE_MIN) << "tanh(x) = x for denormal x";
  EXPECT_EQ(out[10], -FLT_TRUE_MIN);
  EXPECT_EQ(out[11], 3e-39f);
  EXPECT_TRUE(std::isnan(out[12])) << "a diverged network stays visible";
}

TEST_P(Kernels, SoftplusIsWithinItsBoundEverywhere) {
  const std::vector<float> x = Sweep(-110, 110);
  std::vector<float> y = x;
  k().softplus_forward(y.data(), static_cast<int64_t>(y.size()));
  double worst = 0;
  for (size_t i = 0; i < x.size(); ++i) {
    const double want = Softplus(x[i]);
    ASSERT_TRUE(Near(y[i], want, kSoftplusBound, x[i]));
    if (want >= FLT_MIN) worst = std::max(worst, std::fabs(y[i] - want) / want);
  }
  RecordProperty("softplus_max_relative_error", Scientific(worst));
  std::vector<float> special = {0.0f,    -0.0f,   FLT_TRUE_MIN, -FLT_TRUE_MIN, 100.0f, -100.0f, -104.0f,
                                -200.0f, FLT_MAX, -FLT_MAX,     kInf,          -kInf,  kNan};
  k().softplus_forward(special.data(), static_cast<int64_t>(special.size()));
  EXPECT_TRUE(Near(special[0], std::log(2.0), kSoftplusBound, 0.0f));
  EXPECT_TRUE(Near(special[1], std::log(2.0), kSoftplusBound, -0.0f));
  EXPECT_TRUE(Near(special[2], std::log(2.0), kSoftplusBound, FLT_TRUE_MIN));
  EXPECT_TRUE(Near(special[3], std::log(2.0), kSoftplusBound, -FLT_TRUE_MIN));
  EXPECT_EQ(special[4], 100.0f);
  EXPECT_TRUE(Near(special[5], std::exp(-100.0), kSoftplusBound, -100.0f)) << "e^-100 = 3.7e-44, a denormal";
  EXPECT_EQ(special[6], 0.0f) << "e^-104 is below half the smallest denormal";
  EXPECT_EQ(special[7], 0.0f);
  EXPECT_EQ(special[8], FLT_MAX);
  EXPECT_EQ(special[9], 0.0f);
  EXPECT_EQ(special[10], kInf);
  EXPECT_EQ(special[11], 0.0f);
  EXPECT_TRUE(std::isnan(special[12])) << "a diverged network stays visible";
}

TEST_P(Kernels, SigmoidFromSoftplusIsWithinItsBoundEverywhere) {
  // h = softplus(z) >= 0; sigmoid(z) = 1 - e^-h, and near h = 0 it is h itself
  const std::vector<float> h = Sweep(0, 110);
  std::vector<float> y(h.size(), 1.0f);
  k().softplus_backward(h.data(), static_cast<int64_t>(h.size()), y.data());
  double worst = 0;
  for (size_t i = 0; i < h.size(); ++i) {
    const double want = -std::expm1(-static_cast<double>(h[i]));
    ASSERT_TRUE(Near(y[i], want, kSigmoidBound, h[i]));
    if (want >= FLT_MIN) worst = std::max(worst, std::fabs(y[i] - want) / want);
  }
  RecordProperty("sigmoid_max_relative_error", Scientific(worst));
  const std::vector<float> special = {0.0f, FLT_TRUE_MIN, 1e-30f, kInf, kNan};
  std::vector<float> out(special.size(), 1.0f);
  k().softplus_backward(special.data(), static_cast<int64_t>(special.size()), out.data());
  EXPECT_EQ(out[0], 0.0f);
  EXPECT_EQ(out[1], FLT_TRUE_MIN);
  EXPECT_EQ(out[2], 1e-30f);
  EXPECT_EQ(out[3], 1.0f);
  EXPECT_TRUE(std::isnan(out[4]));
}

INSTANTIATE_TEST_SUITE_P(EveryKernel, Kernels,
                         ::testing::Values(GemmKernel::kGeneric, GemmKernel::kAvx2, GemmKernel::kAvx512),
                         [](const auto& info) { return std::string(GemmKernelName(info.param)); });

// The three copies are one source compiled without FP contraction: they must agree bit for
// bit (NaN with NaN), special values included.
TEST(Elementwise, KernelsAgreeBitForBit) {
  std::vector<float> x = Uniform(1003, -30, 30, 16);
  const float special[] = {0.0f, -0.0f, FLT_TRUE_MIN, 3e-39f, FLT_MAX, -FLT_MAX, kInf, -kInf, kNan, 0.4999f, 0.5f};
  std::copy(std::begin(special), std::end(special), x.begin() + 500);
  const std::vector<float> y = Uniform(1003, -1, 1, 17);
  const int64_t n = static_cast<int64_t>(x.size());
  auto outputs = [&](const ElementwiseKernels& k) {
    std::vector<std::vector<float>> out;
    std::vector<float> a = x;
    k.softplus_forward(a.data(), n);
    out.push_back(a);
    std::vector<float> b = y;
    k.softplus_backward(a.data(), n, b.data());
    out.push_back(b);
    k.tanh_forward(x.data(), n, a.data());
    out.push_back(a);
    k.tanh_backward(y.data(), x.data(), n, a.data());
    out.push_back(a);
    std::vector<float> p = y, m = y, v(n, 0.01f);
    k.adam_step(AdamCoefficients{}, y.data(), n, p.data(), m.data(), v.data());
    out.insert(out.end(), {p, m, v});
    const double loss = k.huber_loss(y.data(), x.data(), n, 1.0f, a.data());
    out.push_back(a);
    out.push_back({static_cast<float>(loss)});
    return out;
  };
  const auto want = outputs(ElementwiseWith(GemmKernel::kGeneric));
  for (GemmKernel kernel : RunnableGemmKernels()) {
    const auto got = outputs(ElementwiseWith(kernel));
    for (size_t o = 0; o < want.size(); ++o) {
      for (size_t i = 0; i < want[o].size(); ++i) {
        const bool same = std::memcmp(&got[o][i], &want[o][i], sizeof(float)) == 0 ||
                          (std::isnan(got[o][i]) && std::isnan(want[o][i]));
        ASSERT_TRUE(same) << GemmKernelName(kernel) << " output " << o << " element " << i << ": " << got[o][i]
                          << " vs generic " << want[o][i];
      }
    }
  }
}

TEST(Elementwise, FollowsTheGemmKernel) {
  const GemmKernel before = ActiveGemmKernel();
  EXPECT_STREQ(Elementwise().name, GemmKernelName(before));
  for (GemmKernel kernel : RunnableGemmKernels()) {
    ASSERT_TRUE(SetGemmKernel(kernel).ok());
    EXPECT_STREQ(Elementwise().name, GemmKernelName(kernel));
    EXPECT_STREQ(ElementwiseWith(kernel).name, GemmKernelName(kernel));
  }
  ASSERT_TRUE(SetGemmKernel(before).ok());
}

}  // namespace
}  // namespace tdm::common
