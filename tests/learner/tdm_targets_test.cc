#include "learner/tdm_targets.h"

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "common/rng.h"
#include "learner/tdm_learner.h"

namespace tdm::learner {
namespace {

using common::CriticStructure;

Eigen::VectorXd V(std::initializer_list<double> values) {
  Eigen::VectorXd v(values.size());
  int i = 0;
  for (double x : values) v[i++] = x;
  return v;
}

TEST(TdmLabel, TauZeroIsTerminalWithWeightedScaledL1Reward) {
  // next goal (1, 2), goal (0.5, 3), weights (1, 0.5), scale 10
  TdmLabel label = ComputeTdmLabel(V({1, 2}), V({0.5, 3}), 0, false, V({1, 0.5}), 10.0, CriticStructure::kVectorized);
  EXPECT_TRUE(label.done);
  ASSERT_EQ(label.reward.size(), 2);
  EXPECT_DOUBLE_EQ(label.reward[0], -10.0 * 1.0 * 0.5);  // -5
  EXPECT_DOUBLE_EQ(label.reward[1], -10.0 * 0.5 * 1.0);  // -5
  TdmLabel scalar = ComputeTdmLabel(V({1, 2}), V({0.5, 3}), 0, false, V({1, 0.5}), 10.0, CriticStructure::kScalar);
  ASSERT_EQ(scalar.reward.size(), 1);
  EXPECT_DOUBLE_EQ(scalar.reward[0], -10.0);
}

TEST(TdmLabel, TauAboveZeroBootstrapsWithZeroReward) {
  TdmLabel label = ComputeTdmLabel(V({1, 2}), V({0.5, 3}), 4, false, V({1, 1}), 1.0, CriticStructure::kVectorized);
  EXPECT_FALSE(label.done);
  EXPECT_EQ(label.reward, V({0, 0}));
}

TEST(TdmLabel, EnvTerminalEndsAtAnyTauButTruncationDoesNot) {
  // a true terminal (ant fell) stops the bootstrap and pays the distance
  TdmLabel terminal = ComputeTdmLabel(V({1}), V({3}), 7, true, V({1}), 2.0, CriticStructure::kVectorized);
  EXPECT_TRUE(terminal.done);
  EXPECT_DOUBLE_EQ(terminal.reward[0], -4.0);
  // a truncated episode's last transition is stored with terminated = false: it bootstraps
  TdmLabel truncated = ComputeTdmLabel(V({1}), V({3}), 7, false, V({1}), 2.0, CriticStructure::kVectorized);
  EXPECT_FALSE(truncated.done);
}

TEST(TdmLabels, BatchedMatchesTheSingleSampleFormula) {
  Batch batch;
  batch.Resize(2, 1, 2, 4);
  batch.next_achieved_goal << 1, 2, 3, 4, -1, 0, 1, 2;
  batch.goal << 0, 0, 1, 1, 1, 1, 0, 0;
  batch.tau << 0, 3, 0, 1;
  batch.terminated << 0, 0, 0, 1;
  Eigen::VectorXf weights(2);
  weights << 1.0f, 0.25f;
  for (auto structure : {CriticStructure::kVectorized, CriticStructure::kScalar, CriticStructure::kNorm}) {
    Eigen::MatrixXf reward;
    Eigen::VectorXf done;
    ComputeTdmLabels(batch, weights, 3.0f, structure, &reward, &done);
    for (int c = 0; c < 4; ++c) {
      TdmLabel ref = ComputeTdmLabel(batch.next_achieved_goal.col(c).cast<double>(), batch.goal.col(c).cast<double>(),
                                     static_cast<int>(batch.tau[c]), batch.terminated[c] != 0, weights.cast<double>(),
                                     3.0, structure);
      EXPECT_EQ(done[c], ref.done ? 1.0f : 0.0f);
      ASSERT_EQ(reward.rows(), TdmRows(structure, 2));
      for (int r = 0; r < reward.rows(); ++r) EXPECT_FLOAT_EQ(reward(r, c), static_cast<float>(ref.reward[r]));
    }
  }
}

// DDPG's dense reward and the sparse reward of DDPG-sparse and HER, on the task metric (here the
// first two of three goal dims); done only at a true terminal, never at tau 0.
TEST(BaselineLabels, DenseAndSparseRewardsOnTheMetricDims) {
  Batch batch;
  batch.Resize(3, 1, 3, 3);
  // columns are samples: G(s') and g
  batch.next_achieved_goal.col(0) << 3, 4, 9;  // 5 from its goal on dims 0, 1
  batch.goal.col(0) << 0, 0, 0;
  batch.next_achieved_goal.col(1) << 0.02f, 0, 0;
  batch.goal.col(1) << 0, 0, 0;
  batch.next_achieved_goal.col(2) << 1, 1, 1;
  batch.goal.col(2) << 1, 1, 7;  // dim 2 is not in the metric: ignored
  batch.tau << 0, 0, 0;
  batch.terminated << 0, 0, 1;
  common::EnvSpec metric;  // metric on goal dims 0 and 1, unweighted
  metric.goal.indices = {0, 1, 2};
  metric.goal.weights = {1, 1, 1};
  metric.goal.metric_dims = {0, 1};
  Eigen::MatrixXf reward;
  Eigen::VectorXf done;
  BaselineReward dense;
  dense.threshold = 0.05f;
  dense.scale = 2.0f;
  BaselineReward sparse = dense;
  sparse.sparse = true;
  ComputeBaselineLabels(batch, metric, dense, &reward, &done);
  ASSERT_EQ(reward.rows(), 1);
  EXPECT_FLOAT_EQ(reward(0, 0), -2.0f * 5.0f);  // dense: -scale * ||(3, 4)||
  EXPECT_FLOAT_EQ(reward(0, 1), -2.0f * 0.02f);
  EXPECT_FLOAT_EQ(reward(0, 2), 0.0f);  // at the goal
  EXPECT_EQ(done[0], 0.0f);             // tau 0 ends nothing for a baseline
  EXPECT_EQ(done[2], 1.0f);             // a true terminal does
  ComputeBaselineLabels(batch, metric, sparse, &reward, &done);
  EXPECT_FLOAT_EQ(reward(0, 0), -2.0f);  // sparse: -scale outside the threshold
  EXPECT_FLOAT_EQ(reward(0, 1), 0.0f);   // 0.02 <= 0.05: reached
  EXPECT_FLOAT_EQ(reward(0, 2), 0.0f);
}

// The ceiling of a sound critic: no reward of TDM or of the distance and sparse baselines is
// positive; the shaped reward's best step is its bonus, paid at every step.
TEST(LargestReturn, ZeroUnlessAShapedBonusCanBePaid) {
  common::ExperimentConfig config;
  config.optim.reward_scale = 3;
  config.optim.discount = 0.99;
  common::EnvSpec spec;
  for (const auto a : {common::Algorithm::kTdm, common::Algorithm::kDdpg, common::Algorithm::kDdpgSparse,
                       common::Algorithm::kHer, common::Algorithm::kModelBased}) {
    config.algorithm = a;
    EXPECT_EQ(LargestReturn(config, spec), 0.0) << static_cast<int>(a);
  }
  spec.shaped_reward.enabled = true;
  spec.shaped_reward.bonus = 2;
  config.algorithm = common::Algorithm::kDdpg;
  EXPECT_NEAR(LargestReturn(config, spec), 3 * 2 / 0.01, 1e-6);
  config.optim.discount = 1;
  EXPECT_EQ(LargestReturn(config, spec), std::numeric_limits<double>::infinity());
  for (const auto a : {common::Algorithm::kTdm, common::Algorithm::kDdpgSparse, common::Algorithm::kHer}) {
    config.algorithm = a;  // their rewards ignore the shaping
    EXPECT_EQ(LargestReturn(config, spec), 0.0) << static_cast<int>(a);
  }
}

// The shaped reward of a baseline env (the pusher's, docs/reference.md §5.5): DDPG's dense reward
// becomes scale * (-d_h + (d_h <= threshold ? 2 - d_o : 0)), from the hand in s' and the object
// in G(s'); the sparse rewards stay on the metric. The threshold 0.625 and the hand offsets are
// exact in float, so the sample at the threshold tests the "<=".
TEST(BaselineLabels, AShapedRewardReplacesTheDenseMetric) {
  common::EnvSpec spec;  // obs: hand xy (0, 1), object xy (2, 3); goal = the object's xy
  spec.observation_dim = 4;
  spec.goal.indices = {2, 3};
  spec.goal.weights = {1, 1};
  spec.goal.metric_dims = {0, 1};
  spec.shaped_reward.enabled = true;
  spec.shaped_reward.hand_indices = {0, 1};
  spec.shaped_reward.object_dims = {0, 1};
  spec.shaped_reward.threshold = 0.625;
  spec.shaped_reward.bonus = 2.0;
  ASSERT_TRUE(common::ShapedRewardProblems(spec.shaped_reward, spec.goal, spec.observation_dim).empty());
  Batch batch;
  batch.Resize(4, 1, 2, 3);
  batch.next_observation.col(0) << 0.375f, 0.5625f, 0, 0;   // hand 0.676 from the object: no bonus
  batch.next_observation.col(1) << 0.375f, 0.5f, 0, 0;      // hand exactly 0.625 away: paid
  batch.next_observation.col(2) << 1.0f, 1.0f, 1.0f, 1.0f;  // hand on the object, object at the goal
  for (int c = 0; c < 3; ++c) batch.next_achieved_goal.col(c) = batch.next_observation.col(c).tail(2);
  batch.goal.col(0) << 3, 4;
  batch.goal.col(1) << 0.6f, 0.8f;  // the object 1.0 from its goal
  batch.goal.col(2) << 1, 1;
  batch.tau << 0, 0, 0;
  batch.terminated << 0, 0, 0;
  BaselineReward dense;
  dense.scale = 2.0f;
  Eigen::MatrixXf reward;
  Eigen::VectorXf done;
  ComputeBaselineLabels(batch, spec, dense, &reward, &done);
  EXPECT_FLOAT_EQ(reward(0, 0), 2.0f * -static_cast<float>(std::sqrt(0.375 * 0.375 + 0.5625 * 0.5625)));
  EXPECT_FLOAT_EQ(reward(0, 1), 2.0f * (-0.625f + 2.0f - 1.0f));
  EXPECT_FLOAT_EQ(reward(0, 2), 2.0f * 2.0f);
  BaselineReward sparse = dense;
  sparse.sparse = true;
  sparse.threshold = 0.05f;
  ComputeBaselineLabels(batch, spec, sparse, &reward, &done);
  EXPECT_FLOAT_EQ(reward(0, 0), -2.0f);  // 5 from the goal
  EXPECT_FLOAT_EQ(reward(0, 2), 0.0f);   // at the goal
}

// A shaped reward whose dims fall outside the spec is named, never indexed.
TEST(BaselineLabels, AShapedRewardOutsideTheSpecIsRefusedByName) {
  common::EnvSpec spec;
  spec.observation_dim = 4;
  spec.goal.indices = {2, 3};
  spec.goal.weights = {1, 1};
  spec.goal.metric_dims = {0, 1};
  spec.shaped_reward.enabled = true;
  spec.shaped_reward.hand_indices = {0, 4};  // 4 is past the observation
  spec.shaped_reward.object_dims = {0, 2};   // 2 is past the goal
  spec.shaped_reward.threshold = -1;
  const std::vector<std::string> problems =
      common::ShapedRewardProblems(spec.shaped_reward, spec.goal, spec.observation_dim);
  ASSERT_EQ(problems.size(), 3u);
  EXPECT_NE(problems[0].find("hand_indices has 4, expected in [0, 4)"), std::string::npos) << problems[0];
  EXPECT_NE(problems[1].find("object_dims has 2, expected in [0, 2)"), std::string::npos) << problems[1];
  EXPECT_NE(problems[2].find("threshold -1"), std::string::npos) << problems[2];
  common::ExperimentConfig config;
  config.algorithm = common::Algorithm::kDdpg;
  common::Rng rng(1);
  auto learner = TdmLearner::Create(spec, config, rng);
  ASSERT_FALSE(learner.ok());
  EXPECT_NE(learner.status().message().find("hand_indices has 4"), std::string::npos) << learner.status().ToString();
}

TEST(TdTargets, MasksTheBootstrapWhereDone) {
  Eigen::MatrixXf reward(2, 3), next_q(2, 3), y;
  reward << -1, 0, 0, -2, 0, 0;
  next_q << -5, -0.5, -3, -6, -1.5, -4;
  Eigen::VectorXf done(3);
  done << 1, 0, 0;
  TdTargets(reward, done, next_q, 0.5f, &y);
  Eigen::MatrixXf expected(2, 3);
  expected << -1, -0.25, -1.5, -2, -0.75, -2;
  EXPECT_TRUE(y.isApprox(expected));
}

TEST(TdmQ, VectorizedAndScalarForms) {
  Eigen::MatrixXf f(2, 2), g(2, 2), q;
  f << 1, 0, 2, 5;
  g << 0, 0, 4, 1;
  TdmQ(f, g, CriticStructure::kVectorized, &q);
  Eigen::MatrixXf expected(2, 2);
  expected << -1, 0, -2, -4;
  EXPECT_EQ(q, expected);
  TdmQ(f, g, CriticStructure::kScalar, &q);
  ASSERT_EQ(q.rows(), 1);
  EXPECT_EQ(q(0, 0), -3);
  EXPECT_EQ(q(0, 1), -4);
  TdmQ(f, g, CriticStructure::kNorm, &q);  // -|f|: the goal plays no part
  expected << -1, 0, -2, -5;
  EXPECT_EQ(q, expected);
}

TEST(TdmLabel, NormCriticGetsTheVectorizedRewardPerDim) {
  TdmLabel norm = ComputeTdmLabel(V({1, 2}), V({0.5, 3}), 0, false, V({1, 0.5}), 10.0, CriticStructure::kNorm);
  TdmLabel vectorized =
      ComputeTdmLabel(V({1, 2}), V({0.5, 3}), 0, false, V({1, 0.5}), 10.0, CriticStructure::kVectorized);
  EXPECT_EQ(norm.reward, vectorized.reward);
  EXPECT_EQ(TdmRows(CriticStructure::kNorm, 3), 3);
  EXPECT_EQ(TdmRows(CriticStructure::kScalar, 3), 1);
}

}  // namespace
}  // namespace tdm::learner
