#include "common/gemm.h"

#include <gtest/gtest.h>

#include <Eigen/Core>

namespace tdm::common {
namespace {

struct Shape {
  int m, n, k;
};

class GemmShapes : public ::testing::TestWithParam<Shape> {};

// Every transpose and epilogue against a plain Eigen product, including tile remainders
// (m not a multiple of 32, n not a multiple of 12) and the MLP's real shapes.
TEST_P(GemmShapes, MatchesEigenForEveryVariant) {
  const Shape s = GetParam();
  Eigen::MatrixXf a = Eigen::MatrixXf::Random(s.m, s.k), b = Eigen::MatrixXf::Random(s.k, s.n);
  Eigen::VectorXf bias = Eigen::VectorXf::Random(s.m);
  Eigen::MatrixXf mask = Eigen::MatrixXf::Random(s.m, s.n);
  const Eigen::MatrixXf at = a.transpose(), bt = b.transpose();
  const Eigen::MatrixXf product = a * b;
  for (bool ta : {false, true}) {
    for (bool tb : {false, true}) {
      for (GemmEpilogue e : {GemmEpilogue::kNone, GemmEpilogue::kBias, GemmEpilogue::kBiasRelu,
                             GemmEpilogue::kReluMask}) {
        Eigen::MatrixXf c = Eigen::MatrixXf::Constant(s.m, s.n, 123.0f);  // must be overwritten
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
        g.c = c.data();
        g.ldc = s.m;
        g.epilogue = e;
        g.bias = bias.data();
        g.mask = mask.data();
        g.ldm = s.m;
        Gemm(g);
        Eigen::MatrixXf expected = product;
        if (e == GemmEpilogue::kBias) expected.colwise() += bias;
        if (e == GemmEpilogue::kBiasRelu) expected = (expected.colwise() + bias).cwiseMax(0.0f);
        if (e == GemmEpilogue::kReluMask) expected = (mask.array() > 0).select(expected, 0.0f);
        const float err = (c - expected).cwiseAbs().maxCoeff();
        EXPECT_LT(err, 1e-4f * std::max(1, s.k)) << "m" << s.m << " n" << s.n << " k" << s.k << " ta" << ta << " tb"
                                                 << tb << " e" << static_cast<int>(e);
      }
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Shapes, GemmShapes,
                         ::testing::Values(Shape{1, 1, 1}, Shape{5, 3, 7}, Shape{16, 12, 4}, Shape{17, 13, 300},
                                           Shape{33, 25, 9}, Shape{300, 128, 300}, Shape{300, 64, 42},
                                           Shape{7, 128, 300}, Shape{300, 300, 128}, Shape{42, 128, 300}));

TEST(Gemm, LeadingDimensionsLargerThanRowsAreHonoured) {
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
  Gemm(g);
  const Eigen::MatrixXf expected = big_a.topRows(33) * big_b.topRows(10);
  EXPECT_LT((big_c.topRows(33) - expected).cwiseAbs().maxCoeff(), 1e-4f);
  EXPECT_EQ(big_c.bottomRows(17).cwiseAbs().maxCoeff(), 0.0f);  // rows past m untouched
}

}  // namespace
}  // namespace tdm::common
