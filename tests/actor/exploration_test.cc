#include "actor/exploration.h"

#include <cmath>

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

TEST(OuNoise, AnEpisodeRestartsTheProcessUnlessItRunsOn) {
  common::ExplorationConfig config;
  common::Rng rng(2);
  OuNoise resetting(2, config);
  resetting.Apply(Eigen::VectorXd::Zero(2), rng);
  ASSERT_GT(resetting.state().norm(), 0.0);
  resetting.BeginEpisode();
  EXPECT_EQ(resetting.state().norm(), 0.0);

  config.ou_reset_each_episode = false;  // the authors' cheetah and ant runs
  OuNoise running_on(2, config);
  running_on.Apply(Eigen::VectorXd::Zero(2), rng);
  const Eigen::VectorXd before = running_on.state();
  running_on.BeginEpisode();
  EXPECT_EQ(running_on.state(), before);
}

TEST(OuNoise, SetStateRefusesAWrongSizeOrValueAndKeepsItsState) {
  OuNoise noise(2, common::ExplorationConfig{});
  const Eigen::Vector2d good(0.3, -0.2);
  ASSERT_TRUE(noise.SetState(good).ok());
  EXPECT_EQ(noise.state(), Eigen::VectorXd(good));
  const Status size = noise.SetState(Eigen::Vector3d(0, 0, 0));
  EXPECT_NE(size.message().find("3 values, expected the action dimension 2"), std::string::npos) << size.message();
  const Status nan = noise.SetState(Eigen::Vector2d(0.1, std::nan("")));
  EXPECT_NE(nan.message().find("state[1]: nan"), std::string::npos) << nan.message();
  EXPECT_FALSE(noise.SetState(Eigen::Vector2d(2e4, 0)).ok());
  EXPECT_EQ(noise.state(), Eigen::VectorXd(good)) << "a refused state changes nothing";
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
