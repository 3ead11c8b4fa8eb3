// The model-based baseline's dynamics learner on a known linear system s' = A s + B a: after
// training on random transitions it predicts held-out next states with under 2% of the
// variance of the state change unexplained (a no-change model leaves 100%). Fixed seeds.

#include "learner/dynamics_learner.h"

#include <gtest/gtest.h>

#include "common/rng.h"

namespace tdm::learner {
namespace {

TEST(DynamicsStats, PerDimMeanAndStdWithAFloorForConstantDims) {
  Eigen::MatrixXf obs(2, 4), act(1, 4), next(2, 4);
  obs << 0, 1, 2, 3, 5, 5, 5, 5;
  act << -1, 1, -1, 1;
  next << 1, 2, 3, 4, 5, 5, 5, 5;
  auto stats = ComputeDynamicsStats(obs, act, next);
  ASSERT_TRUE(stats.ok());
  EXPECT_FLOAT_EQ(stats->obs_mean[0], 1.5f);
  EXPECT_NEAR(stats->obs_std[0], std::sqrt(1.25f), 1e-6);
  EXPECT_FLOAT_EQ(stats->obs_std[1], 1.0f);  // constant: floored to 1
  EXPECT_FLOAT_EQ(stats->delta_mean[0], 1.0f);
  EXPECT_FLOAT_EQ(stats->delta_std[0], 1.0f);  // constant change of 1: floored
  EXPECT_FLOAT_EQ(stats->action_std[0], 1.0f);
  EXPECT_FALSE(ComputeDynamicsStats(obs, act.leftCols(2), next).ok());
}

// The model-based baseline's network starts its hidden biases at critic.hidden_bias_init.
TEST(DynamicsLearner, HiddenBiasesStartAtTheCriticsConfiguredValue) {
  common::EnvSpec spec;
  spec.observation_dim = 3;
  spec.action_dim = 2;
  common::ExperimentConfig config;
  config.critic.hidden = {8, 8};
  config.critic.hidden_bias_init = 0.0;
  common::Rng init(2);
  Result<std::unique_ptr<DynamicsLearner>> created = DynamicsLearner::Create(spec, config, init);
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  const common::Mlp& net = (*created)->network();
  for (int l = 0; l + 1 < net.num_layers(); ++l) EXPECT_TRUE((net.bias(l).array() == 0.0f).all()) << "layer " << l;
  config.critic.hidden_bias_init = -2;
  Result<std::unique_ptr<DynamicsLearner>> refused = DynamicsLearner::Create(spec, config, init);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("critic.hidden_bias_init -2"), std::string::npos);
}

TEST(DynamicsLearner, FitsAKnownLinearSystem) {
  common::EnvSpec spec;
  spec.observation_dim = 3;
  spec.action_dim = 2;
  common::ExperimentConfig config;
  config.critic.hidden = {64, 64};
  config.optim.critic_lr = 1e-3;
  Eigen::Matrix3f a;
  a << 0.9f, 0.1f, 0.0f, -0.1f, 0.95f, 0.05f, 0.0f, 0.2f, 0.8f;
  Eigen::Matrix<float, 3, 2> b;
  b << 0.5f, 0.0f, 0.1f, 0.3f, -0.2f, 0.4f;
  common::Rng rng(3);
  auto sample = [&](int n, Eigen::MatrixXf* s, Eigen::MatrixXf* u, Eigen::MatrixXf* next) {
    s->resize(3, n);
    u->resize(2, n);
    for (int c = 0; c < n; ++c) {
      for (int i = 0; i < 3; ++i) (*s)(i, c) = static_cast<float>(rng.Uniform(-2, 2));
      for (int i = 0; i < 2; ++i) (*u)(i, c) = static_cast<float>(rng.Uniform(-1, 1));
    }
    *next = a * *s + b * *u;
  };
  Eigen::MatrixXf s, u, next;
  sample(4000, &s, &u, &next);
  common::Rng init(5);
  auto learner = std::move(DynamicsLearner::Create(spec, config, init)).value();
  learner->SetStats(*ComputeDynamicsStats(s, u, next));

  Batch batch;
  batch.Resize(3, 2, 1, 128);
  for (int step = 0; step < 3000; ++step) {
    for (int c = 0; c < 128; ++c) {
      const int k = static_cast<int>(rng.UniformInt(0, 3999));
      batch.observation.col(c) = s.col(k);
      batch.action.col(c) = u.col(k);
      batch.next_observation.col(c) = next.col(k);
    }
    learner->Update(batch);
  }
  Eigen::MatrixXf ts, tu, tnext;
  sample(1000, &ts, &tu, &tnext);
  const Eigen::MatrixXf pred = learner->Predict(ts, tu);
  const Eigen::MatrixXf delta = tnext - ts;
  const double unexplained = (pred - tnext).squaredNorm() / (delta.colwise() - delta.rowwise().mean()).squaredNorm();
  EXPECT_LT(unexplained, 0.02) << "fraction of the state change's variance left unexplained";
  EXPECT_EQ(learner->nonfinite(), 0);
  EXPECT_EQ(learner->updates(), 3000);
}

}  // namespace
}  // namespace tdm::learner
