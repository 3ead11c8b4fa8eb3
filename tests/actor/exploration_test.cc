#include "actor/exploration.h"

#include <gtest/gtest.h>

namespace tdm::actor {
namespace {

TEST(OuNoise, FirstStepMatchesHandComputedUpdate) {
  common::ExplorationConfig config;
  config.ou_theta = 0.1;
  config.ou_sigma = 0.2;
  OuNoise noise(2, config);
  common::Rng rng(3), expected_rng(3);
  Eigen::VectorXd action(2);
  action << 0.5, -0.5;
  Eigen::VectorXd out = noise.Apply(action, rng);
  // x starts at 0: x1 = 0.2 * n, with n the first normal draws of the same seed
  const double n0 = expected_rng.Normal(), n1 = expected_rng.Normal();
  EXPECT_NEAR(noise.state()[0], 0.2 * n0, 1e-12);
  EXPECT_NEAR(noise.state()[1], 0.2 * n1, 1e-12);
  EXPECT_NEAR(out[0], std::clamp(0.5 + 0.2 * n0, -1.0, 1.0), 1e-12);
  EXPECT_NEAR(out[1], std::clamp(-0.5 + 0.2 * n1, -1.0, 1.0), 1e-12);
}

TEST(OuNoise, OutputIsClippedAndResetZeroes) {
  common::ExplorationConfig config;
  config.ou_sigma = 5.0;
  OuNoise noise(3, config);
  common::Rng rng(1);
  for (int i = 0; i < 100; ++i) {
    Eigen::VectorXd out = noise.Apply(Eigen::VectorXd::Constant(3, 0.9), rng);
    EXPECT_LE(out.maxCoeff(), 1.0);
    EXPECT_GE(out.minCoeff(), -1.0);
  }
  noise.Reset();
  EXPECT_EQ(noise.state().norm(), 0.0);
}

TEST(OuNoise, StationaryStddevMatchesTheory) {
  // stationary variance of x <- (1 - theta) x + sigma n is sigma^2 / (1 - (1 - theta)^2)
  common::ExplorationConfig config;  // theta 0.1, sigma 0.1
  OuNoise noise(1, config);
  common::Rng rng(7);
  double sum_sq = 0;
  const int n = 200000;
  for (int i = 0; i < 1000; ++i) noise.Apply(Eigen::VectorXd::Zero(1), rng);  // burn in
  for (int i = 0; i < n; ++i) {
    noise.Apply(Eigen::VectorXd::Zero(1), rng);
    sum_sq += noise.state()[0] * noise.state()[0];
  }
  const double expected = 0.01 / (1 - 0.81);
  EXPECT_NEAR(sum_sq / n, expected, 0.05 * expected);  // 5% tolerance, fixed seed
}

}  // namespace
}  // namespace tdm::actor
