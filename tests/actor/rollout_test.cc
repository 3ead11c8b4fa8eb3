#include "actor/rollout.h"

#include <gtest/gtest.h>

#include "line_env.h"

namespace tdm::actor {
namespace {

using testing::LineEnv;

// A policy whose network outputs tanh(bias) = constant action.
Policy ConstantPolicy(const common::EnvSpec& spec, float pre_activation) {
  common::Mlp net(common::MlpShape{spec.observation_dim + spec.goal_dim() + 1,
                                   {},
                                   spec.action_dim,
                                   common::Activation::kRelu,
                                   common::OutputActivation::kTanh});
  net.bias(0).setConstant(pre_activation);
  return Policy(spec, net);
}

common::ExplorationConfig NoNoise() {
  common::ExplorationConfig c;
  c.ou_sigma = 0.0;
  return c;
}

TEST(Rollout, TauCyclesFromTauMaxDownToZero) {
  std::vector<int> seen;
  int tau = 2;
  for (int i = 0; i < 7; ++i) {
    seen.push_back(tau);
    tau = NextRolloutTau(tau, 2);
  }
  EXPECT_EQ(seen, (std::vector<int>{2, 1, 0, 2, 1, 0, 2}));
}

TEST(Rollout, EpisodeHoldsEveryTransitionAndEndsAtTheTimeLimit) {
  LineEnv env(5);
  Policy policy = ConstantPolicy(env.spec(), 100.0f);  // action 1
  RolloutWorker worker(&env, NoNoise(), 3, 1, /*episode_id_base=*/1000);
  std::optional<common::Episode> episode;
  for (int i = 0; i < 5; ++i) {
    auto outcome = worker.Step(policy);
    ASSERT_TRUE(outcome.ok());
    EXPECT_EQ(outcome->episode_done, i == 4);
    if (outcome->episode_done) episode = outcome->episode;
  }
  ASSERT_TRUE(episode.has_value());
  EXPECT_EQ(episode->length(), 5);
  EXPECT_EQ(episode->observations.cols(), 6);
  EXPECT_NEAR(episode->observations(0, 5), 0.5, 1e-6);
  EXPECT_TRUE(episode->truncated);
  EXPECT_FALSE(episode->terminated);
  EXPECT_EQ(episode->truncation_reason, "time_limit");
  EXPECT_EQ(episode->id, 1000);
  EXPECT_EQ(worker.counters().env_steps, 5);
}

TEST(Rollout, SimulatorResetStepIsDroppedNotStored) {
  LineEnv env(5);
  env.fail_at_step = 3;
  Policy policy = ConstantPolicy(env.spec(), 100.0f);
  RolloutWorker worker(&env, NoNoise(), 3, 1);
  std::optional<common::Episode> episode;
  for (int i = 0; i < 3; ++i) {
    auto outcome = worker.Step(policy);
    ASSERT_TRUE(outcome.ok());
    if (outcome->episode_done) {
      episode = outcome->episode;
      EXPECT_NEAR(outcome->final_distance, std::abs(0.2 - episode->goal[0]), 1e-6);  // last real state
    }
  }
  ASSERT_TRUE(episode.has_value());
  EXPECT_EQ(episode->length(), 2);  // steps 1 and 2; the reset step 3 is gone
  EXPECT_NEAR(episode->observations(0, 2), 0.2, 1e-6);
  EXPECT_TRUE(episode->truncated);
  EXPECT_EQ(episode->truncation_reason, "sim_bad_qacc");
  EXPECT_EQ(worker.counters().dropped_steps, 1);
  EXPECT_EQ(worker.counters().sim_truncations, 1);
  EXPECT_EQ(worker.counters().env_steps, 2);
}

TEST(Rollout, TrueTerminalIsMarkedTerminated) {
  LineEnv env(5);
  env.terminal_at_step = 2;
  Policy policy = ConstantPolicy(env.spec(), 0.0f);
  RolloutWorker worker(&env, NoNoise(), 3, 1);
  ASSERT_FALSE(worker.Step(policy)->episode_done);
  auto outcome = worker.Step(policy);
  ASSERT_TRUE(outcome.ok());
  ASSERT_TRUE(outcome->episode.has_value());
  EXPECT_TRUE(outcome->episode->terminated);
  EXPECT_FALSE(outcome->episode->truncated);
}

TEST(Rollout, EvaluationTauCountsDownOrLagsOneStepAsTheAuthors) {
  LineEnv env(6);
  Policy policy = ConstantPolicy(env.spec(), 0.0f);
  auto taus = [&](bool lag) {
    std::vector<int> seen;
    common::Rng rng(1);
    auto eval = Evaluate(
        env, policy, 1, 2, rng, [&seen](const EvalStep& step) { seen.push_back(step.tau); }, lag);
    EXPECT_TRUE(eval.ok());
    return seen;
  };
  EXPECT_EQ(taus(false), (std::vector<int>{2, 1, 0, 2, 1, 0}));
  EXPECT_EQ(taus(true), (std::vector<int>{2, 2, 1, 0, 2, 1}));  // steps 0 and 1 both see tau_max
}

TEST(Rollout, EvaluateReportsMeanAndStdOfFinalDistances) {
  LineEnv env(4);
  Policy policy = ConstantPolicy(env.spec(), 100.0f);  // reaches 0.4 after 4 steps
  common::Rng rng(5), ref(5);
  auto eval = Evaluate(env, policy, 3, 2, rng);
  ASSERT_TRUE(eval.ok());
  ASSERT_EQ(eval->final_distances.size(), 3u);
  double mean = 0;
  for (int e = 0; e < 3; ++e) {
    ref.NextSeed();  // the reset seed
    const double goal = ref.Uniform(0.5, 1.0);
    EXPECT_NEAR(eval->final_distances[e], goal - 0.4, 1e-6);
    mean += (goal - 0.4) / 3;
  }
  EXPECT_NEAR(eval->mean, mean, 1e-9);
  EXPECT_GE(eval->stddev, 0.0);
}

// the positions after each step are 0.1, 0.2, 0.3, 0.4: the second half averages goal - 0.35; a
// step the simulator failed is not a state the policy was in, and is left out (0.1, 0.2: goal - 0.2)
TEST(Rollout, EvaluateAveragesTheDistanceOverEachEpisodesSecondHalf) {
  for (const int fail_at : {0, 3}) {
    LineEnv env(4);
    env.fail_at_step = fail_at;
    Policy policy = ConstantPolicy(env.spec(), 100.0f);
    common::Rng rng(5), ref(5);
    auto eval = Evaluate(env, policy, 3, 2, rng);
    ASSERT_TRUE(eval.ok());
    const double mean_position = fail_at == 0 ? 0.35 : 0.2;  // steps 3-4, or 2 of the 1-2 before the failure
    double want = 0;
    for (int e = 0; e < 3; ++e) {
      ref.NextSeed();
      want += (ref.Uniform(0.5, 1.0) - mean_position) / 3;
    }
    EXPECT_NEAR(eval->late_distance_mean, want, 1e-6) << "fail_at_step " << fail_at;
  }
}

TEST(Policy, SetParamsRejectsWrongSizeAndNonFinite) {
  LineEnv env;
  Policy policy = ConstantPolicy(env.spec(), 0.0f);
  Eigen::VectorXf wrong = Eigen::VectorXf::Zero(3);
  EXPECT_EQ(policy.SetParams(wrong, 1).code(), StatusCode::kInvalidArgument);
  Eigen::VectorXf nan = policy.network().params();
  nan[0] = std::nanf("");
  EXPECT_FALSE(policy.SetParams(nan, 2).ok());
  EXPECT_EQ(policy.version(), 0);
  Eigen::VectorXf good = Eigen::VectorXf::Constant(policy.network().num_params(), 0.5f);
  EXPECT_TRUE(policy.SetParams(good, 7).ok());
  EXPECT_EQ(policy.version(), 7);
}

}  // namespace
}  // namespace tdm::actor
