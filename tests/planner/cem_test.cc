#include "planner/cem.h"

#include <string>

#include <gtest/gtest.h>

#include "planner/sample_rng.h"

namespace tdm::planner {
namespace {

// score = -||x - c||^2, maximum 0 at c (inside the box)
BatchObjective Quadratic(const Eigen::VectorXf& c) {
  return [c](const Eigen::MatrixXf& x, Eigen::VectorXf* s) {
    *s = -(x.colwise() - c).colwise().squaredNorm().transpose();
    return true;
  };
}

TEST(CemTest, ImprovesOnAKnownQuadratic) {
  const int dims = 6;
  Eigen::VectorXf c(dims);
  c << 0.3f, -0.7f, 0.1f, 0.55f, -0.2f, 0.9f;
  const Eigen::VectorXf low = Eigen::VectorXf::Constant(dims, -1), high = Eigen::VectorXf::Constant(dims, 1);
  CemOptions options;
  options.initial_population = 1000;
  options.population = 500;
  options.iterations = 0;
  SampleRng rng_a(7), rng_b(7);
  const CemResult shooting = CemMaximize(low, high, options, rng_a, Quadratic(c));
  options.iterations = 6;
  const CemResult cem = CemMaximize(low, high, options, rng_b, Quadratic(c));

  // round 0 is the same uniform sample in both
  EXPECT_EQ(cem.best_score_after_round[0], shooting.best_score);
  ASSERT_EQ(cem.rounds_done, 7);
  for (size_t r = 1; r < cem.best_score_after_round.size(); ++r) {
    EXPECT_GE(cem.best_score_after_round[r], cem.best_score_after_round[r - 1]);
  }
  // random shooting over a 6-d box lands ~0.3 from c; six CEM rounds get within 0.05 of it
  EXPECT_LT(shooting.best_score, -0.02f);
  EXPECT_GT(cem.best_score, -0.0025f);
  EXPECT_LT((cem.best - c).norm(), 0.05f);
  EXPECT_EQ(cem.evaluated, 1000 + 6 * 500);
  EXPECT_TRUE(((cem.best.array() >= -1) && (cem.best.array() <= 1)).all());
}

// The sampling stream's state round-trips through text, the cached normal included, so a
// resumed run draws what the uninterrupted one would; anything else is refused, unchanged.
TEST(SampleRngTest, StateRoundTripsAndBadStatesAreRefused) {
  SampleRng a(11);
  a.Normal();  // leaves a cached second normal
  const std::string state = a.SaveState();
  SampleRng b(99);
  ASSERT_TRUE(b.RestoreState(state).ok());
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(a.Normal(), b.Normal()) << i;
    EXPECT_EQ(a.NextU32(), b.NextU32()) << i;
  }
  SampleRng c(5), untouched(5);
  for (const std::string bad : {"", "1 2 3", "0 0 0 0 0 0", "1 2 3 4 2 0", "1 2 3 4 0 0 extra", "zz 2 3 4 0 0"}) {
    const Status refused = c.RestoreState(bad);
    EXPECT_EQ(refused.code(), StatusCode::kInvalidArgument) << "'" << bad << "'";
    EXPECT_NE(refused.message().find("is not a state"), std::string::npos) << refused.message();
  }
  EXPECT_EQ(c.NextU32(), untouched.NextU32());
}

TEST(CemTest, KeepsSamplesInTheBox) {
  Eigen::VectorXf low(2), high(2);
  low << 0.0f, -2.0f;
  high << 0.5f, -1.0f;
  CemOptions options;
  options.initial_population = 200;
  options.population = 100;
  options.iterations = 3;
  SampleRng rng(1);
  bool inside = true;
  // the optimum (5, 5) lies outside: CEM must push against the box, never past it
  const CemResult result = CemMaximize(low, high, options, rng, [&](const Eigen::MatrixXf& x, Eigen::VectorXf* s) {
    for (int c = 0; c < x.cols(); ++c) {
      inside = inside && x(0, c) >= 0 && x(0, c) <= 0.5f && x(1, c) >= -2 && x(1, c) <= -1;
    }
    *s = -(x.array() - 5.0f).square().colwise().sum().transpose();
    return true;
  });
  EXPECT_TRUE(inside);
  EXPECT_NEAR(result.best[0], 0.5f, 0.02f);
  EXPECT_NEAR(result.best[1], -1.0f, 0.02f);
}

TEST(CemTest, StopsWhenTheObjectiveSaysSo) {
  const Eigen::VectorXf low = Eigen::VectorXf::Zero(1), high = Eigen::VectorXf::Ones(1);
  CemOptions options;
  options.initial_population = 10;
  options.iterations = 5;
  options.population = 10;
  SampleRng rng(3);
  int calls = 0;
  const CemResult result = CemMaximize(low, high, options, rng, [&](const Eigen::MatrixXf& x, Eigen::VectorXf* s) {
    ++calls;
    // the second round is cut short after its first 3 points
    for (int c = 0; c < x.cols(); ++c) (*s)[c] = (calls == 1 || c < 3) ? x(0, c) : -INFINITY;
    return calls < 2;
  });
  EXPECT_EQ(calls, 2);
  EXPECT_TRUE(result.stopped_early);
  EXPECT_EQ(result.rounds_done, 2);
}

TEST(CemTest, ZeroDimensionsEvaluatesOnce) {
  CemOptions options;
  options.iterations = 3;
  SampleRng rng(0);
  int calls = 0;
  const CemResult result = CemMaximize(Eigen::VectorXf(), Eigen::VectorXf(), options, rng,
                                       [&](const Eigen::MatrixXf& x, Eigen::VectorXf* s) {
                                         ++calls;
                                         EXPECT_EQ(x.cols(), 1);
                                         (*s)[0] = 2.5f;
                                         return true;
                                       });
  EXPECT_EQ(calls, 1);
  EXPECT_EQ(result.best_score, 2.5f);
}

TEST(CemTest, RejectsBadOptions) {
  CemOptions options;
  options.elite_fraction = 0;
  const Status status = ValidateCemOptions(options);
  EXPECT_FALSE(status.ok());
  EXPECT_NE(status.message().find("cem.elite_fraction is 0"), std::string::npos) << status.message();
}

}  // namespace
}  // namespace tdm::planner
