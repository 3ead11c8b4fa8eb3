// Every GEMM kernel this machine runs (generic, avx2, avx512) against a plain double-precision
// triple loop, on awkward shapes: rows not a multiple of either kernel's 16/32-row panels,
// columns not a multiple of its 6/12-column tiles, k not a multiple of its 8/16 transpose
// blocks, and the MLP's real shapes. A kernel the CPU cannot run is reported as skipped.
#include "common/gemm.h"

#include <algorithm>
#include <cstdlib>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include <Eigen/Core>

namespace tdm::common {
namespace {

struct Shape {
  int m, n, k;
};

// C = op(A) op(B) in double, element by element
Eigen::MatrixXd Reference(const Eigen::MatrixXf& a, const Eigen::MatrixXf& b) {
  Eigen::MatrixXd c = Eigen::MatrixXd::Zero(a.rows(), b.cols());
  for (int j = 0; j < b.cols(); ++j) {
    for (int i = 0; i < a.rows(); ++i) {
      double sum = 0;
      for (int p = 0; p < a.cols(); ++p) sum += static_cast<double>(a(i, p)) * b(p, j);
      c(i, j) = sum;
    }
  }
  return c;
}

class GemmKernels : public ::testing::TestWithParam<std::tuple<GemmKernel, Shape>> {};

TEST_P(GemmKernels, MatchesAPlainProductForEveryVariant) {
  const auto [kernel, s] = GetParam();
  if (!GemmKernelRuns(kernel)) GTEST_SKIP() << GemmKernelName(kernel) << " cannot run on this CPU or build";
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(s.m, s.k), b = Eigen::MatrixXf::Random(s.k, s.n);
  Eigen::VectorXf bias = Eigen::VectorXf::Random(s.m);
  Eigen::MatrixXf mask = Eigen::MatrixXf::Random(s.m, s.n);
  const Eigen::MatrixXf at = a.transpose(), bt = b.transpose();
  const Eigen::MatrixXf product = Reference(a, b).cast<float>();
  for (bool ta : {false, true}) {
    for (bool tb : {false, true}) {
      for (GemmEpilogue e :
           {GemmEpilogue::kNone, GemmEpilogue::kBias, GemmEpilogue::kBiasRelu, GemmEpilogue::kReluMask}) {
        // C lives inside a larger buffer: rows past m must stay untouched
        Eigen::MatrixXf big = Eigen::MatrixXf::Constant(s.m + 3, s.n, 123.0f);
        GemmArgs g;
        g.m = s.m;
        g.n = s.n;
        g.k = s.k;
        g.a = ta ? at.data() : a.data();
        g.lda = ta ? s.k : s.m;
        g.transpose_a = ta;
        g.b = tb ? bt.data() : b.data();
        g.ldb = tb ? s.n : s.k;
        g.transpose_b = tb;
        g.c = big.data();
        g.ldc = s.m + 3;
        g.epilogue = e;
        g.bias = bias.data();
        g.mask = mask.data();
        g.ldm = s.m;
        GemmWith(kernel, g);
        Eigen::MatrixXf expected = product;
        if (e == GemmEpilogue::kBias) expected.colwise() += bias;
        if (e == GemmEpilogue::kBiasRelu) expected = (expected.colwise() + bias).cwiseMax(0.0f);
        if (e == GemmEpilogue::kReluMask) expected = (mask.array() > 0).select(expected, 0.0f);
        const float err = (big.topRows(s.m) - expected).cwiseAbs().maxCoeff();
        const std::string where = std::string(GemmKernelName(kernel)) + " m" + std::to_string(s.m) + " n" +
                                  std::to_string(s.n) + " k" + std::to_string(s.k) + " ta" + std::to_string(ta) +
                                  " tb" + std::to_string(tb) + " e" + std::to_string(static_cast<int>(e));
        EXPECT_LT(err, 2e-6f * std::max(8, s.k)) << where;
        EXPECT_EQ((big.bottomRows(3).array() != 123.0f).count(), 0) << where << ": rows past m written";
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, GemmKernels,
    ::testing::Combine(::testing::Values(GemmKernel::kGeneric, GemmKernel::kAvx2, GemmKernel::kAvx512),
                       ::testing::Values(Shape{1, 1, 1}, Shape{5, 3, 7}, Shape{16, 12, 4}, Shape{17, 13, 300},
                                         Shape{15, 7, 9}, Shape{23, 11, 17}, Shape{9, 5, 300}, Shape{33, 25, 9},
                                         Shape{47, 19, 31}, Shape{300, 128, 300}, Shape{300, 64, 42},
                                         Shape{7, 128, 300}, Shape{300, 300, 128}, Shape{42, 128, 300},
                                         Shape{300, 250, 41})),
    [](const auto& info) {
      const Shape s = std::get<1>(info.param);
      return std::string(GemmKernelName(std::get<0>(info.param))) + "_" + std::to_string(s.m) + "x" +
             std::to_string(s.n) + "x" + std::to_string(s.k);
    });

TEST(Gemm, LeadingDimensionsLargerThanRowsAreHonoured) {
  for (GemmKernel kernel : RunnableGemmKernels()) {
    Eigen::MatrixXf big_a = Eigen::MatrixXf::Random(40, 10), big_b = Eigen::MatrixXf::Random(20, 15);
    Eigen::MatrixXf big_c = Eigen::MatrixXf::Zero(50, 15);
    GemmArgs g;
    g.m = 33;
    g.n = 15;
    g.k = 10;
    g.a = big_a.data();
    g.lda = 40;
    g.b = big_b.data();
    g.ldb = 20;
    g.c = big_c.data();
    g.ldc = 50;
    GemmWith(kernel, g);
    const Eigen::MatrixXf expected = big_a.topRows(33) * big_b.topRows(10);
    EXPECT_LT((big_c.topRows(33) - expected).cwiseAbs().maxCoeff(), 1e-4f) << GemmKernelName(kernel);
    EXPECT_EQ(big_c.bottomRows(17).cwiseAbs().maxCoeff(), 0.0f) << GemmKernelName(kernel);  // rows past m untouched
  }
}

TEST(Gemm, KernelsAreNamedParsedAndSetOnlyWhereTheyRun) {
  for (GemmKernel k : {GemmKernel::kGeneric, GemmKernel::kAvx2, GemmKernel::kAvx512}) {
    Result<GemmKernel> parsed = ParseGemmKernel(GemmKernelName(k));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, k);
  }
  Result<GemmKernel> bad = ParseGemmKernel("sse9");
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("expected generic, avx2 or avx512"), std::string::npos);
  EXPECT_TRUE(GemmKernelRuns(GemmKernel::kGeneric)) << "the generic kernel runs everywhere";
  const GemmKernel before = ActiveGemmKernel();
  EXPECT_TRUE(GemmKernelRuns(before));
  if (std::getenv("TDM_GEMM_KERNEL") == nullptr) {
    EXPECT_EQ(RunnableGemmKernels().back(), before) << "without TDM_GEMM_KERNEL the best kernel is chosen";
  }
  for (GemmKernel k : {GemmKernel::kGeneric, GemmKernel::kAvx2, GemmKernel::kAvx512}) {
    const Status set = SetGemmKernel(k);
    EXPECT_EQ(set.ok(), GemmKernelRuns(k)) << GemmKernelName(k);
    if (set.ok()) {
      EXPECT_EQ(ActiveGemmKernel(), k);
    }
  }
  ASSERT_TRUE(SetGemmKernel(before).ok());
}

}  // namespace
}  // namespace tdm::common
