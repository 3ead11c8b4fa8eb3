#include "planner/tdm_evaluator.h"

#include <gtest/gtest.h>

#include "common/tdm_networks.h"

namespace tdm::planner {
namespace {

common::EnvSpec SmallSpec() {
  common::EnvSpec spec;
  spec.name = "small";
  spec.observation_dim = 5;
  spec.action_dim = 3;
  spec.goal.indices = {1, 2, 3, 4};
  spec.goal.weights = {1, 0.5, 2, 1};
  spec.goal.metric_dims = {0, 1};
  return spec;
}

// The reference: full inputs through common::Forward, then p = g + (f - g) / (scale w).
void Reference(const common::EnvSpec& spec, const common::Mlp& policy, const common::Mlp& critic,
               const Eigen::MatrixXf& states, const Eigen::MatrixXf& goals, int tau, double scale,
               Eigen::MatrixXf* actions, Eigen::MatrixXf* predicted) {
  const int o = spec.observation_dim, g = spec.goal_dim(), a = spec.action_dim;
  const int n = static_cast<int>(goals.cols());
  Eigen::MatrixXf pin(o + g + 1, n), cin(o + a + g + 1, n);
  for (int c = 0; c < n; ++c) {
    const Eigen::VectorXf s = states.col(states.cols() == 1 ? 0 : c);
    pin.col(c) << s, goals.col(c), static_cast<float>(tau);
  }
  common::MlpWorkspace wp, wc;
  common::Forward(policy, pin, &wp);
  *actions = wp.output();
  for (int c = 0; c < n; ++c) cin.col(c) << pin.col(c).head(o), actions->col(c), goals.col(c), static_cast<float>(tau);
  common::Forward(critic, cin, &wc);
  predicted->resize(g, n);
  for (int j = 0; j < g; ++j) {
    predicted->row(j) =
        goals.row(j) + (wc.output().row(j) - goals.row(j)) / static_cast<float>(scale * spec.goal.weights[j]);
  }
}

struct Case {
  common::Activation activation;
  int threads;
  bool shared_state;
  bool layer_norm = false;  // the hidden layers normalised (network.layer_norm)
};

class TdmEvaluatorTest : public ::testing::TestWithParam<Case> {};

TEST_P(TdmEvaluatorTest, MatchesFullForwardPasses) {
  const Case param = GetParam();
  const common::EnvSpec spec = SmallSpec();
  common::NetworkConfig net;
  net.hidden = {32, 24};
  net.activation = param.activation;
  net.layer_norm = param.layer_norm;
  common::Mlp policy(common::TdmPolicyShape(spec, net)), critic(common::TdmCriticShape(spec, net));
  common::Rng rng(11);
  policy.InitRlkit(rng, 0.5f);
  critic.InitRlkit(rng, 0.5f);
  const int n = 517;  // 8 full blocks of 64 and a tail of 5
  Eigen::MatrixXf goals = Eigen::MatrixXf::Random(spec.goal_dim(), n);
  Eigen::MatrixXf states = Eigen::MatrixXf::Random(spec.observation_dim, param.shared_state ? 1 : n);
  CriticScaling scaling;
  scaling.reward_scale = 2.0;
  scaling.goal_weights = spec.goal.weights;
  TdmEvaluator evaluator(spec, scaling, param.threads, 64);
  Eigen::MatrixXf actions, predicted, want_actions, want_predicted;
  std::vector<char> done;
  for (int tau : {0, 7}) {
    ASSERT_TRUE(evaluator.Evaluate(policy, critic, states, goals, tau, &actions, &predicted, std::nullopt, &done));
    Reference(spec, policy, critic, states, goals, tau, 2.0, &want_actions, &want_predicted);
    EXPECT_LT((actions - want_actions).cwiseAbs().maxCoeff(), 1e-5f) << "tau " << tau;
    EXPECT_LT((predicted - want_predicted).cwiseAbs().maxCoeff(), 1e-4f) << "tau " << tau;
    for (char d : done) ASSERT_EQ(d, 1);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Shapes, TdmEvaluatorTest,
    ::testing::Values(Case{common::Activation::kRelu, 1, true}, Case{common::Activation::kRelu, 2, true},
                      Case{common::Activation::kRelu, 2, false}, Case{common::Activation::kSoftplus, 1, false},
                      Case{common::Activation::kSoftplus, 2, true}, Case{common::Activation::kRelu, 2, true, true},
                      Case{common::Activation::kSoftplus, 1, false, true}));

// bf16 weights and activations (fp32 sums): outputs within a few bf16 ulps of the fp32 passes
TEST(TdmEvaluatorBf16Test, CloseToTheFp32Passes) {
  if (!Bf16GemmAvailable()) GTEST_SKIP() << "built without AVX-512 BF16";
  const common::EnvSpec spec = SmallSpec();
  for (auto activation : {common::Activation::kRelu, common::Activation::kSoftplus}) {
    for (bool shared : {true, false}) {
      common::NetworkConfig net;
      net.hidden = {48, 40};  // not multiples of 32: padded rows and columns
      net.activation = activation;
      common::Mlp policy(common::TdmPolicyShape(spec, net)), critic(common::TdmCriticShape(spec, net));
      common::Rng rng(21);
      policy.InitRlkit(rng, 0.5f);
      critic.InitRlkit(rng, 0.5f);
      const int n = 101;  // not a multiple of the 12-column tile
      Eigen::MatrixXf goals = Eigen::MatrixXf::Random(spec.goal_dim(), n);
      Eigen::MatrixXf states = Eigen::MatrixXf::Random(spec.observation_dim, shared ? 1 : n);
      CriticScaling scaling;
      scaling.goal_weights = spec.goal.weights;
      TdmEvaluator evaluator(spec, scaling, 2, 24, Precision::kBf16);
      evaluator.Pack(policy, critic);
      Eigen::MatrixXf actions, predicted, want_actions, want_predicted;
      ASSERT_TRUE(evaluator.Evaluate(policy, critic, states, goals, 3, &actions, &predicted));
      Reference(spec, policy, critic, states, goals, 3, 1.0, &want_actions, &want_predicted);
      // bf16 keeps 8 mantissa bits (relative 2^-9 per rounding); a few roundings per layer
      const float scale_a = want_actions.cwiseAbs().maxCoeff(), scale_p = want_predicted.cwiseAbs().maxCoeff();
      EXPECT_LT((actions - want_actions).cwiseAbs().maxCoeff(), 0.03f * scale_a) << "shared " << shared;
      EXPECT_LT((predicted - want_predicted).cwiseAbs().maxCoeff(), 0.03f * scale_p) << "shared " << shared;
      EXPECT_GT((actions - want_actions).cwiseAbs().maxCoeff(), 0.0f) << "really bf16";
    }
  }
}

TEST(TdmEvaluatorDeadlineTest, APassedDeadlineSkipsEveryBlock) {
  const common::EnvSpec spec = SmallSpec();
  common::NetworkConfig net;
  net.hidden = {16};
  common::Mlp policy(common::TdmPolicyShape(spec, net)), critic(common::TdmCriticShape(spec, net));
  TdmEvaluator evaluator(spec, CriticScaling{}, 2, 32);
  Eigen::MatrixXf goals = Eigen::MatrixXf::Zero(spec.goal_dim(), 100), actions, predicted;
  std::vector<char> done;
  EXPECT_FALSE(evaluator.Evaluate(policy, critic, Eigen::MatrixXf::Zero(spec.observation_dim, 1), goals, 3, &actions,
                                  &predicted, Clock::now() - std::chrono::milliseconds(1), &done));
  ASSERT_EQ(done.size(), 100u);
  for (char d : done) EXPECT_EQ(d, 0);
}

}  // namespace
}  // namespace tdm::planner
