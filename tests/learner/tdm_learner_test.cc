#include "learner/tdm_learner.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <tuple>
#include <vector>

#include <gtest/gtest.h>

#include "common/gemm.h"
#include "learner/relabel.h"
#include "test_util.h"

namespace tdm::learner {
namespace {

common::EnvSpec TinySpec() {
  common::EnvSpec spec;
  spec.name = "tiny";
  spec.observation_dim = 1;
  spec.action_dim = 1;
  spec.goal.indices = {0};
  spec.goal.weights = {1.0};
  spec.goal.metric_dims = {0};
  return spec;
}

// Linear policy a = tanh(wp . [s, g, tau] + bp) and linear critic f = wc . [s, a, g, tau] + bc,
// so one update can be followed by hand.
class HandSizedUpdate : public ::testing::Test {
 protected:
  void SetUp() override {
    config_.policy.hidden = {};
    config_.critic.hidden = {};
    config_.optim.batch_size = 2;
    config_.optim.policy_lr = 0.01;
    config_.optim.critic_lr = 0.1;
    config_.optim.polyak = 0.9;
    config_.optim.reward_scale = 1.0;
    config_.run.threads = 1;
    common::Rng rng(0);
    auto created = TdmLearner::Create(TinySpec(), config_, rng);
    ASSERT_TRUE(created.ok()) << created.status().ToString();
    learner_ = std::move(created).value();
    learner_->mutable_policy().weight(0) << 0.1f, 0.2f, 0.0f;
    learner_->mutable_policy().bias(0) << 0.0f;
    learner_->mutable_critic().weight(0) << 0.5f, 1.0f, 0.3f, 0.1f;
    learner_->mutable_critic().bias(0) << 0.0f;
    learner_->mutable_target_policy() = learner_->policy();
    learner_->mutable_target_critic() = learner_->critic();

    batch_.Resize(1, 1, 1, 2);
    batch_.observation << 0.5f, -0.5f;
    batch_.action << 0.2f, -0.4f;
    batch_.next_observation << 0.7f, -0.3f;
    batch_.next_achieved_goal << 0.7f, -0.3f;
    batch_.goal << 1.0f, 0.2f;
    batch_.tau << 0.0f, 2.0f;
    batch_.terminated << 0.0f, 0.0f;
  }
  // A learner of config_ with the fixture's hand-set networks; `adjust` changes its policy
  // first, and the targets copy the result.
  std::unique_ptr<TdmLearner> HandSizedLearner(const std::function<void(common::Mlp&)>& adjust = nullptr) {
    common::Rng rng(0);
    auto learner = std::move(TdmLearner::Create(TinySpec(), config_, rng)).value();
    learner->mutable_policy() = learner_->policy();
    if (adjust) adjust(learner->mutable_policy());
    learner->mutable_critic() = learner_->critic();
    learner->mutable_target_policy() = learner->policy();
    learner->mutable_target_critic() = learner->critic();
    return learner;
  }

  common::ExperimentConfig config_;
  std::unique_ptr<TdmLearner> learner_;
  Batch batch_;
};

// Adam's first step: p - lr * g / (|g| + eps).
double FirstAdamStep(double p, double g, double lr) { return p - lr * g / (std::abs(g) + 1e-8); }

TEST_F(HandSizedUpdate, CriticStepMatchesHandComputedNumbers) {
  UpdateStats stats = learner_->Update(batch_);
  // targets: sample 0 has tau = 0 -> y0 = -|0.7 - 1.0| = -0.3.
  // sample 1 bootstraps at tau - 1 = 1: a' = tanh(0.1*-0.3 + 0.2*0.2) = tanh(0.01),
  // f' = 0.5*-0.3 + a' + 0.3*0.2 + 0.1*1 = 0.01 + tanh(0.01); y1 = -|f' - 0.2|.
  const double y1 = -std::abs(0.01 + std::tanh(0.01) - 0.2);
  EXPECT_NEAR(stats.target_mean, (-0.3 + y1) / 2, 1e-6);
  // predictions: f0 = 0.25 + 0.2 + 0.3 = 0.75 -> Q0 = -0.25; f1 = -0.25 - 0.4 + 0.06 + 0.2 = -0.39 -> Q1 = -0.59
  EXPECT_NEAR(stats.q_mean, -0.42, 1e-6);
  // Huber(delta 1) of d = (0.05, -0.59 - y1), mean over 2
  const double d0 = 0.05, d1 = -0.59 - y1;
  EXPECT_NEAR(stats.critic_loss, (0.5 * d0 * d0 + 0.5 * d1 * d1) / 2, 1e-6);
  // dL/df = (d / 2) * (-sign(f - g)) = d / 2 (both f below g); grads wrt [s, a, g, tau] and bias
  const double g0 = d0 / 2, g1 = d1 / 2;
  const double grad_w[4] = {g0 * 0.5 + g1 * -0.5, g0 * 0.2 + g1 * -0.4, g0 * 1.0 + g1 * 0.2, g0 * 0.0 + g1 * 2.0};
  const double w0[4] = {0.5, 1.0, 0.3, 0.1};
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(learner_->critic().weight(0)(0, i), FirstAdamStep(w0[i], grad_w[i], 0.1), 1e-6) << i;
  }
  EXPECT_NEAR(learner_->critic().bias(0)[0], FirstAdamStep(0.0, g0 + g1, 0.1), 1e-6);
  // polyak 0.9: target = 0.9 * old + 0.1 * new
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(learner_->target_critic().weight(0)(0, i), 0.9 * w0[i] + 0.1 * learner_->critic().weight(0)(0, i),
                1e-6);
  }
  EXPECT_FALSE(stats.critic_skipped);
}

TEST_F(HandSizedUpdate, PolicyStepMatchesHandComputedNumbers) {
  UpdateStats stats = learner_->Update(batch_);
  // a_i = tanh(0.1 s_i + 0.2 g_i); f_i = 0.5 s_i + a_i + 0.3 g_i + 0.1 tau_i (pre-update critic)
  const double s[2] = {0.5, -0.5}, g[2] = {1.0, 0.2}, tau[2] = {0, 2};
  double loss = 0, grad_w[3] = {0, 0, 0}, grad_b = 0;
  for (int i = 0; i < 2; ++i) {
    const double a = std::tanh(0.1 * s[i] + 0.2 * g[i]);
    const double f = 0.5 * s[i] + a + 0.3 * g[i] + 0.1 * tau[i];
    loss += std::abs(f - g[i]) / 2;  // -mean Q
    // dL/df = sign(f - g) / 2; df/da = 1; da/dpre = 1 - a^2
    const double dpre = (f > g[i] ? 1.0 : -1.0) / 2 * 1.0 * (1 - a * a);
    grad_w[0] += dpre * s[i];
    grad_w[1] += dpre * g[i];
    grad_w[2] += dpre * tau[i];
    grad_b += dpre;
  }
  EXPECT_NEAR(stats.policy_loss, loss, 1e-6);
  const double w0[3] = {0.1, 0.2, 0.0};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(learner_->policy().weight(0)(0, i), FirstAdamStep(w0[i], grad_w[i], 0.01), 1e-6) << i;
  }
  EXPECT_NEAR(learner_->policy().bias(0)[0], FirstAdamStep(0.0, grad_b, 0.01), 1e-6);
  EXPECT_EQ(learner_->counters().updates, 1);
}

// The authors' plotted cheetah critic, Q = -|f| (no goal subtracted): the same labels, but Q
// and both gradients go through sign(f) in place of sign(f - g).
TEST_F(HandSizedUpdate, NormCriticStepsOnMinusTheAbsoluteOutput) {
  config_.critic_structure = common::CriticStructure::kNorm;
  std::unique_ptr<TdmLearner> learner = HandSizedLearner();
  UpdateStats stats = learner->Update(batch_);
  // y0 = -|0.7 - 1.0| = -0.3 as before; y1 = -|f'| with f' = 0.01 + tanh(0.01) (no - g)
  const double y1 = -std::abs(0.01 + std::tanh(0.01));
  EXPECT_NEAR(stats.target_mean, (-0.3 + y1) / 2, 1e-6);
  // f0 = 0.75 -> Q0 = -0.75; f1 = -0.39 -> Q1 = -0.39 (a VECTORIZED critic reads -0.25 / -0.59)
  EXPECT_NEAR(stats.q_mean, -0.57, 1e-6);
  const double d0 = -0.75 - -0.3, d1 = -0.39 - y1;
  EXPECT_NEAR(stats.critic_loss, (0.5 * d0 * d0 + 0.5 * d1 * d1) / 2, 1e-6);
  // dL/df = (d / 2) * -sign(f): f0 > 0, f1 < 0
  const double g0 = -d0 / 2, g1 = d1 / 2;
  const double grad_w[4] = {g0 * 0.5 + g1 * -0.5, g0 * 0.2 + g1 * -0.4, g0 * 1.0 + g1 * 0.2, g0 * 0.0 + g1 * 2.0};
  const double w0[4] = {0.5, 1.0, 0.3, 0.1};
  for (int i = 0; i < 4; ++i) {
    EXPECT_NEAR(learner->critic().weight(0)(0, i), FirstAdamStep(w0[i], grad_w[i], 0.1), 1e-6) << i;
  }
  // the policy: loss = mean |f_i| at a_pi, dL/dpre = sign(f_i) / 2 * (1 - a^2)
  const double s[2] = {0.5, -0.5}, g[2] = {1.0, 0.2}, tau[2] = {0, 2};
  double loss = 0, grad_p[3] = {0, 0, 0};
  for (int i = 0; i < 2; ++i) {
    const double a = std::tanh(0.1 * s[i] + 0.2 * g[i]);
    const double f = 0.5 * s[i] + a + 0.3 * g[i] + 0.1 * tau[i];
    loss += std::abs(f) / 2;
    const double dpre = (f > 0 ? 1.0 : -1.0) / 2 * (1 - a * a);
    grad_p[0] += dpre * s[i];
    grad_p[1] += dpre * g[i];
    grad_p[2] += dpre * tau[i];
  }
  EXPECT_NEAR(stats.policy_loss, loss, 1e-6);
  const double p0[3] = {0.1, 0.2, 0.0};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(learner->policy().weight(0)(0, i), FirstAdamStep(p0[i], grad_p[i], 0.01), 1e-6) << i;
  }
}

// NORM per goal dim, on two dims: a NORM critic f and a VECTORIZED one f + g (the identity added
// on the goal inputs) have the same Q everywhere, so one update must move both alike, each row of
// f by its own sign. A rule that mixed the rows (a scalar's shared gradient) would break this.
TEST(TdmLearner, NormCriticOnTwoDimsStepsAsTheVectorizedCriticOfFPlusG) {
  common::EnvSpec spec;
  spec.name = "tiny2";
  spec.observation_dim = 2;
  spec.action_dim = 2;
  spec.goal.indices = {0, 1};
  spec.goal.weights = {1.0, 0.5};
  spec.goal.metric_dims = {0, 1};
  common::ExperimentConfig config;
  config.policy.hidden = {};
  config.critic.hidden = {};
  config.optim.batch_size = 6;
  config.optim.reward_scale = 2.0;
  config.run.threads = 1;
  auto make = [&](common::CriticStructure structure) {
    config.critic_structure = structure;
    common::Rng rng(5);
    auto created = TdmLearner::Create(spec, config, rng);
    EXPECT_TRUE(created.ok()) << created.status().ToString();
    return std::move(created).value();
  };
  std::unique_ptr<TdmLearner> norm = make(common::CriticStructure::kNorm);
  std::unique_ptr<TdmLearner> vectorized = make(common::CriticStructure::kVectorized);
  common::Rng rng(11);
  for (int i = 0; i < norm->critic().weight(0).size(); ++i)
    norm->mutable_critic().weight(0).data()[i] = static_cast<float>(rng.Uniform(-0.5, 0.5));
  norm->mutable_critic().bias(0) << 0.1f, -0.2f;
  vectorized->mutable_critic() = norm->critic();
  // critic input [s0 s1 a0 a1 g0 g1 tau]: f + g
  vectorized->mutable_critic().weight(0)(0, 4) += 1.0f;
  vectorized->mutable_critic().weight(0)(1, 5) += 1.0f;
  vectorized->mutable_policy() = norm->policy();
  for (TdmLearner* l : {norm.get(), vectorized.get()}) {
    l->mutable_target_policy() = l->policy();
    l->mutable_target_critic() = l->critic();
  }
  Batch batch;
  batch.Resize(2, 2, 2, 6);
  for (Eigen::MatrixXf* m : {&batch.observation, &batch.action, &batch.next_observation, &batch.goal})
    for (int i = 0; i < m->size(); ++i) m->data()[i] = static_cast<float>(rng.Uniform(-1, 1));
  batch.next_achieved_goal = batch.next_observation;
  batch.tau << 0, 1, 3, 0, 2, 5;
  batch.terminated.setZero();
  const UpdateStats a = norm->Update(batch);
  const UpdateStats b = vectorized->Update(batch);
  EXPECT_NEAR(a.q_mean, b.q_mean, 1e-5);
  EXPECT_NEAR(a.target_mean, b.target_mean, 1e-5);
  EXPECT_NEAR(a.critic_loss, b.critic_loss, 1e-5);
  EXPECT_NEAR(a.policy_loss, b.policy_loss, 1e-5);
  Eigen::MatrixXf moved = vectorized->critic().weight(0);
  moved(0, 4) -= 1.0f;
  moved(1, 5) -= 1.0f;
  EXPECT_TRUE(moved.isApprox(norm->critic().weight(0), 1e-5f)) << moved << "\n\n" << norm->critic().weight(0);
  EXPECT_TRUE(vectorized->critic().bias(0).isApprox(norm->critic().bias(0), 1e-5f));
  EXPECT_TRUE(vectorized->policy().params().isApprox(norm->policy().params(), 1e-5f));
  // and the update really moved the critic (the relation is not that of two frozen nets)
  EXPECT_GT((norm->critic().params() - norm->target_critic().params()).norm(), 0.0f);
}

// The hinge pre-tanh penalty: w * mean_b sum_j max(0, |z| - margin)^2 acts on sample 0 only
// (z0 = 3.45 past the margin 3.3, z1 = 3.19 inside it). Checked on the loss and on Adam's first
// moment, 0.1 g, since Adam's first step moves by lr * sign(g) whatever the gradient's size.
TEST_F(HandSizedUpdate, HingePenaltyActsOnlyPastItsMargin) {
  config_.optim.policy_pre_activation_weight = 0.5;
  config_.optim.policy_pre_activation_margin = 3.3;
  auto learner = HandSizedLearner([](common::Mlp& policy) { policy.bias(0) << 3.2f; });
  UpdateStats stats = learner->Update(batch_);
  const double s[2] = {0.5, -0.5}, g[2] = {1.0, 0.2}, tau[2] = {0, 2};
  double loss = 0, grad_b = 0, grad_w0 = 0;
  for (int i = 0; i < 2; ++i) {
    const double z = 0.1 * s[i] + 0.2 * g[i] + 3.2;
    const double a = std::tanh(z);
    const double f = 0.5 * s[i] + a + 0.3 * g[i] + 0.1 * tau[i];
    const double excess = std::max(0.0, std::abs(z) - 3.3);
    loss += std::abs(f - g[i]) / 2 + 0.5 * excess * excess / 2;
    const double dpre = (f > g[i] ? 1.0 : -1.0) / 2 * (1 - a * a) + 2 * 0.5 / 2 * excess;
    grad_b += dpre;
    grad_w0 += dpre * s[i];
  }
  EXPECT_NEAR(stats.policy_loss, loss, 1e-6);
  const Eigen::VectorXf& m = learner->policy_optimizer().m();
  // parameters are laid out weight then bias: [w_s, w_g, w_tau, b]
  EXPECT_NEAR(m[3], 0.1 * grad_b, 1e-7);
  EXPECT_NEAR(m[0], 0.1 * grad_w0, 1e-7);
  EXPECT_GT(std::abs(grad_b), 0.05) << "the hinge's pull (0.15) dominates the tanh-damped Q gradient";

  // a margin no output reaches is the same as no penalty, bit for bit
  config_.optim.policy_pre_activation_margin = 100;
  auto far = HandSizedLearner();
  config_.optim.policy_pre_activation_weight = 0;
  auto none = HandSizedLearner();
  for (TdmLearner* l : {far.get(), none.get()}) (void)l->Update(batch_);
  EXPECT_EQ(far->policy().params(), none->policy().params());
}

// The batch-mean hinge: w * sum_j max(0, |mean_b z_j| - margin)^2. With bias 3.2 the outputs are
// z0 = 3.45 and z1 = 3.19, mean 3.32: past the margin 3.3 by 0.02, and both samples get the same
// pull. With opposite signs (a bang-bang policy) the mean is inside the margin: no penalty.
TEST_F(HandSizedUpdate, BatchMeanHingeTaxesOnlyAnOutputStuckOneWay) {
  config_.optim.policy_pre_activation_weight = 0.5;
  config_.optim.policy_pre_activation_margin = 3.3;
  config_.optim.policy_pre_activation_on_batch_mean = true;
  auto learner = HandSizedLearner([](common::Mlp& policy) { policy.bias(0) << 3.2f; });
  UpdateStats stats = learner->Update(batch_);
  const double s[2] = {0.5, -0.5}, g[2] = {1.0, 0.2}, tau[2] = {0, 2};
  double z[2], zbar = 0;
  for (int i = 0; i < 2; ++i) zbar += (z[i] = 0.1 * s[i] + 0.2 * g[i] + 3.2) / 2;
  const double excess = std::max(0.0, std::abs(zbar) - 3.3);
  ASSERT_GT(excess, 0.0);
  double loss = 0.5 * excess * excess, grad_b = 0, grad_w0 = 0;
  for (int i = 0; i < 2; ++i) {
    const double a = std::tanh(z[i]);
    const double f = 0.5 * s[i] + a + 0.3 * g[i] + 0.1 * tau[i];
    loss += std::abs(f - g[i]) / 2;
    const double dpre = (f > g[i] ? 1.0 : -1.0) / 2 * (1 - a * a) + 2 * 0.5 * excess / 2;
    grad_b += dpre;
    grad_w0 += dpre * s[i];
  }
  EXPECT_NEAR(stats.policy_loss, loss, 1e-6);
  const Eigen::VectorXf& m = learner->policy_optimizer().m();
  EXPECT_NEAR(m[3], 0.1 * grad_b, 1e-7);
  EXPECT_NEAR(m[0], 0.1 * grad_w0, 1e-7);

  // saturated both ways (z = +-3.5 by the sign of s): the per-sample hinge pulls, the batch mean does not
  auto update_with = [&](bool batch_mean) {
    config_.optim.policy_pre_activation_on_batch_mean = batch_mean;
    auto l = HandSizedLearner([](common::Mlp& policy) { policy.weight(0) << 7.0f, 0.0f, 0.0f; });  // z = 7 s = +-3.5
    return l->Update(batch_).policy_loss;
  };
  const double per_sample = update_with(false), batch_mean = update_with(true);
  config_.optim.policy_pre_activation_weight = 0;
  const double none = update_with(false);
  EXPECT_NEAR(batch_mean, none, 1e-9) << "a bang-bang policy pays nothing";
  EXPECT_NEAR(per_sample - none, 0.5 * 0.2 * 0.2 * 2 / 2, 1e-5) << "each sample 0.2 past the margin";
}

// optim.policy_tanh_inward_straight_through: where the step moves an action toward 0 (dL/da has
// a's sign), dL/dz = dL/da; elsewhere the usual dL/da (1 - a^2). The fixture's policy has one of
// each: z0 = 0.25 with f0 < g0 pushes a0 up, away from 0; z1 = -0.01 with f1 < g1 pushes a1 up,
// toward 0. Saturated near +1 (bias 3.2) both steps pull inward, with the critic's full gradient.
TEST_F(HandSizedUpdate, TheInwardPullPassesTheTanhUndamped) {
  config_.optim.policy_tanh_inward_straight_through = true;
  const double s[2] = {0.5, -0.5}, g[2] = {1.0, 0.2}, tau[2] = {0, 2};
  auto expected_grads = [&](double bias, int* inward_count) {
    double grad_b = 0, grad_w0 = 0;
    *inward_count = 0;
    for (int i = 0; i < 2; ++i) {
      const double a = std::tanh(0.1 * s[i] + 0.2 * g[i] + bias);
      const double f = 0.5 * s[i] + a + 0.3 * g[i] + 0.1 * tau[i];
      const double dloss_da = (f > g[i] ? 1.0 : -1.0) / 2;
      const bool inward = dloss_da * a > 0;
      *inward_count += inward;
      const double dpre = inward ? dloss_da : dloss_da * (1 - a * a);
      grad_b += dpre;
      grad_w0 += dpre * s[i];
    }
    return std::make_pair(grad_b, grad_w0);
  };
  int inward = 0;
  auto mixed = HandSizedLearner();
  (void)mixed->Update(batch_);
  const auto [grad_b, grad_w0] = expected_grads(0.0, &inward);
  ASSERT_EQ(inward, 1) << "the fixture's policy has one inward and one outward sample";
  const Eigen::VectorXf& m = mixed->policy_optimizer().m();  // Adam's first moment, 0.1 g
  EXPECT_NEAR(m[3], 0.1 * grad_b, 1e-7);
  EXPECT_NEAR(m[0], 0.1 * grad_w0, 1e-7);

  auto saturated = HandSizedLearner([](common::Mlp& policy) { policy.bias(0) << 3.2f; });
  (void)saturated->Update(batch_);
  const auto [sat_b, sat_w0] = expected_grads(3.2, &inward);
  ASSERT_EQ(inward, 2);
  EXPECT_NEAR(saturated->policy_optimizer().m()[3], 0.1 * sat_b, 1e-7);
  EXPECT_NEAR(saturated->policy_optimizer().m()[0], 0.1 * sat_w0, 1e-7);
  EXPECT_NEAR(sat_b, 1.0, 1e-9) << "two samples, each pulled back with the full 1/2";

  // off, the same saturated policy gets the tanh-damped gradient only (1 - a^2 < 0.01)
  config_.optim.policy_tanh_inward_straight_through = false;
  auto damped = HandSizedLearner([](common::Mlp& policy) { policy.bias(0) << 3.2f; });
  (void)damped->Update(batch_);
  EXPECT_LT(std::abs(damped->policy_optimizer().m()[3]), 0.1 * 0.01);
}

// optim.policy_delay_updates: the critic learns alone for that many updates, then both do.
TEST_F(HandSizedUpdate, ThePolicyWaitsForTheCriticsHeadStart) {
  config_.optim.policy_delay_updates = 2;
  common::Rng rng(0);
  auto learner = std::move(TdmLearner::Create(TinySpec(), config_, rng)).value();
  learner->mutable_policy() = learner_->policy();
  learner->mutable_critic() = learner_->critic();
  learner->mutable_target_policy() = learner_->policy();
  learner->mutable_target_critic() = learner_->critic();
  const Eigen::VectorXf policy0 = learner->policy().params(), critic0 = learner->critic().params();
  for (int update = 0; update < 2; ++update) {
    const UpdateStats stats = learner->Update(batch_);
    EXPECT_EQ(stats.policy_grad_norm, 0.0);
  }
  EXPECT_EQ(learner->policy().params(), policy0) << "no policy step during the head start";
  EXPECT_NE(learner->critic().params(), critic0);
  const UpdateStats third = learner->Update(batch_);
  EXPECT_GT(third.policy_grad_norm, 0.0);
  EXPECT_NE(learner->policy().params(), policy0);
  EXPECT_EQ(learner->counters().updates, 3);
}

// The robust variant's twin critics: the target takes the elementwise min of both target
// critics' Q, and both critics regress to it. Sample 1 bootstraps (tau 2): critic 1's target
// gives f' = 0.01 + tanh(0.01) (Q' = -|f' - 0.2| = -0.18); the twin, biased by -0.5, gives
// Q2' = -|f' - 0.7| = -0.68, the lower one.
TEST_F(HandSizedUpdate, TwinCriticsTakeTheLowerTargetAndBothLearn) {
  config_.optim.twin_critics = true;
  common::Rng rng(0);
  auto learner = std::move(TdmLearner::Create(TinySpec(), config_, rng)).value();
  ASSERT_NE(learner->trained_critic2(), nullptr);
  learner->mutable_policy() = learner_->policy();
  learner->mutable_critic() = learner_->critic();
  learner->mutable_target_policy() = learner_->policy();
  learner->mutable_target_critic() = learner_->critic();
  *learner->mutable_critic2() = learner_->critic();
  learner->mutable_critic2()->bias(0) << -0.5f;
  *learner->mutable_target_critic2() = *learner->mutable_critic2();
  const Eigen::VectorXf critic2_before = learner->trained_critic2()->params();
  const UpdateStats stats = learner->Update(batch_);
  const double f_next = 0.01 + std::tanh(0.01);
  EXPECT_NEAR(stats.target_mean, (-0.3 + -std::abs(f_next - 0.7)) / 2, 1e-6);
  EXPECT_NE(learner->trained_critic2()->params(), critic2_before) << "the twin learns too";

  // the twin above the first critic: the first one's target counts
  learner = std::move(TdmLearner::Create(TinySpec(), config_, rng)).value();
  learner->mutable_policy() = learner_->policy();
  learner->mutable_critic() = learner_->critic();
  learner->mutable_target_policy() = learner_->policy();
  learner->mutable_target_critic() = learner_->critic();
  *learner->mutable_critic2() = learner_->critic();
  learner->mutable_critic2()->bias(0) << 0.18f;  // f2' = f' + 0.18 = 0.2 + ~0: Q2' ~ 0 > -0.18
  *learner->mutable_target_critic2() = *learner->mutable_critic2();
  EXPECT_NEAR(learner->Update(batch_).target_mean, (-0.3 + -std::abs(f_next - 0.2)) / 2, 1e-6);
  EXPECT_EQ(learner_->trained_critic2(), nullptr) << "no twin unless asked for";
}

// optim.policy_update_period: the policy and the polyak targets move on every 2nd update only;
// the critic on every one.
TEST_F(HandSizedUpdate, DelayedPolicyStepsMoveThePolicyAndTargetsEveryPeriod) {
  config_.optim.policy_update_period = 2;
  common::Rng rng(0);
  auto learner = std::move(TdmLearner::Create(TinySpec(), config_, rng)).value();
  std::vector<bool> policy_moved, target_moved, critic_moved;
  for (int update = 0; update < 4; ++update) {
    const Eigen::VectorXf policy = learner->policy().params(), critic = learner->critic().params();
    const Eigen::VectorXf target = learner->target_policy().params();
    const UpdateStats stats = learner->Update(batch_);
    policy_moved.push_back(learner->policy().params() != policy);
    target_moved.push_back(learner->target_policy().params() != target);
    critic_moved.push_back(learner->critic().params() != critic);
    EXPECT_EQ(stats.policy_grad_norm > 0, update % 2 == 0) << update;
  }
  EXPECT_EQ(policy_moved, (std::vector<bool>{true, false, true, false}));
  EXPECT_EQ(target_moved, (std::vector<bool>{true, false, true, false}));
  EXPECT_EQ(critic_moved, (std::vector<bool>{true, true, true, true}));
}

// optim.target_policy_noise: clipped Gaussian noise on pi'(s') changes the target; the same
// seed draws the same noise; a clip of 1e-7 leaves the noise-free target.
TEST_F(HandSizedUpdate, TargetPolicyNoiseIsSeededAndClipped) {
  auto target_after_updates = [&](double noise, double clip, uint64_t seed) {
    common::ExperimentConfig config = config_;
    config.optim.target_policy_noise = noise;
    config.optim.target_noise_clip = clip;
    common::Rng rng(seed);
    auto learner = std::move(TdmLearner::Create(TinySpec(), config, rng)).value();
    learner->mutable_policy() = learner_->policy();
    learner->mutable_critic() = learner_->critic();
    learner->mutable_target_policy() = learner_->policy();
    learner->mutable_target_critic() = learner_->critic();
    std::vector<double> targets;
    for (int update = 0; update < 3; ++update) targets.push_back(learner->Update(batch_).target_mean);
    return targets;
  };
  const std::vector<double> none = target_after_updates(0.0, 0.5, 0);
  const std::vector<double> noisy = target_after_updates(0.3, 0.5, 0);
  EXPECT_EQ(noisy, target_after_updates(0.3, 0.5, 0)) << "same seed, same noise";
  EXPECT_NE(noisy, target_after_updates(0.3, 0.5, 1)) << "another seed, other noise";
  for (int i = 0; i < 3; ++i) EXPECT_NE(noisy[i], none[i]) << i;
  const std::vector<double> clipped = target_after_updates(0.3, 1e-7, 0);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(clipped[i], none[i], 1e-6) << i;
}

TEST_F(HandSizedUpdate, NonFiniteBatchSkipsBothStepsAndKeepsParameters) {
  const Eigen::VectorXf policy_before = learner_->policy().params();
  const Eigen::VectorXf critic_before = learner_->critic().params();
  batch_.observation(0, 1) = std::nanf("");
  UpdateStats stats = learner_->Update(batch_);
  EXPECT_TRUE(stats.critic_skipped);
  EXPECT_TRUE(stats.policy_skipped);
  EXPECT_EQ(learner_->policy().params(), policy_before);
  EXPECT_EQ(learner_->critic().params(), critic_before);
  EXPECT_EQ(learner_->counters().critic_nonfinite, 1);
  EXPECT_EQ(learner_->counters().policy_nonfinite, 1);
  EXPECT_EQ(learner_->critic_optimizer().step_count(), 0);
}

TEST_F(HandSizedUpdate, HardTargetUpdateCopiesEveryNUpdates) {
  config_.optim.target_update = common::TargetUpdate::kHard;
  config_.optim.hard_update_period = 3;
  common::Rng rng(0);
  auto learner = std::move(TdmLearner::Create(TinySpec(), config_, rng)).value();
  const Eigen::VectorXf initial = learner->target_critic().params();
  learner->Update(batch_);
  learner->Update(batch_);
  EXPECT_EQ(learner->target_critic().params(), initial);
  learner->Update(batch_);
  EXPECT_EQ(learner->target_critic().params(), learner->critic().params());
  EXPECT_EQ(learner->target_policy().params(), learner->policy().params());
}

// The one-sample normalisation the hand-computed tests use: x_n = (x - mean) * scale.
InputNormalization TinyNormalization() {
  InputNormalization n;
  n.obs_mean = Eigen::VectorXf::Constant(1, 0.1f);
  n.obs_scale = Eigen::VectorXf::Constant(1, 2.0f);
  n.action_mean = Eigen::VectorXf::Constant(1, -0.1f);
  n.action_scale = Eigen::VectorXf::Constant(1, 0.5f);
  n.goal_mean = Eigen::VectorXf::Constant(1, 0.3f);
  n.goal_scale = Eigen::VectorXf::Constant(1, 4.0f);
  return n;
}

// With an input normalisation both steps see (x - mean) * scale for s, a and g (tau raw), the
// critic's Q keeps the raw goal (Q = -|f - g|), and the policy's gradient through the critic's
// action input carries the action scale.
TEST_F(HandSizedUpdate, StepsOnNormalisedInputsMatchHandComputedNumbers) {
  ASSERT_TRUE(learner_->SetInputNormalization(TinyNormalization()).ok());
  const UpdateStats stats = learner_->Update(batch_);
  auto sn = [](double s) { return (s - 0.1) * 2; };
  auto an = [](double a) { return (a + 0.1) * 0.5; };
  auto gn = [](double g) { return (g - 0.3) * 4; };
  const double s[2] = {0.5, -0.5}, a[2] = {0.2, -0.4}, s1[2] = {0.7, -0.3}, g[2] = {1.0, 0.2}, tau[2] = {0, 2};
  auto policy = [&](double obs, double goal) { return std::tanh(0.1 * sn(obs) + 0.2 * gn(goal)); };
  auto critic = [&](double obs, double act, double goal, double t) {
    return 0.5 * sn(obs) + 1.0 * an(act) + 0.3 * gn(goal) + 0.1 * t;
  };

  // policy step (pre-update critic): dL/da = sign(f - g) / 2 * 1.0 * 0.5 (the action scale)
  double policy_loss = 0, policy_grad[3] = {0, 0, 0};
  for (int i = 0; i < 2; ++i) {
    const double act = policy(s[i], g[i]);
    const double f = critic(s[i], act, g[i], tau[i]);
    policy_loss += std::abs(f - g[i]) / 2;
    const double dpre = (f > g[i] ? 1.0 : -1.0) / 2 * 1.0 * 0.5 * (1 - act * act);
    policy_grad[0] += dpre * sn(s[i]);
    policy_grad[1] += dpre * gn(g[i]);
    policy_grad[2] += dpre * tau[i];
  }
  EXPECT_NEAR(stats.policy_loss, policy_loss, 1e-6);
  const double wp[3] = {0.1, 0.2, 0.0};
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(learner_->trained_policy().weight(0)(0, i), FirstAdamStep(wp[i], policy_grad[i], 0.01), 1e-6) << i;
    // Adam's first step moves by lr * sign(g) whatever |g|; its first moment, (1 - beta1) g, shows g
    EXPECT_NEAR(learner_->policy_optimizer().m()[i], 0.1 * policy_grad[i], 1e-7) << i;
  }

  // critic step: y0 = -|0.7 - 1.0| (the reward reads raw goals); y1 bootstraps at tau - 1 = 1
  const double y[2] = {-0.3, -std::abs(critic(s1[1], policy(s1[1], g[1]), g[1], 1.0) - g[1])};
  EXPECT_NEAR(stats.target_mean, (y[0] + y[1]) / 2, 1e-6);
  double q_sum = 0, critic_grad[4] = {0, 0, 0, 0};
  for (int i = 0; i < 2; ++i) {
    const double f = critic(s[i], a[i], g[i], tau[i]);
    const double q = -std::abs(f - g[i]);
    q_sum += q;
    const double dldf = (q - y[i]) / 2 * -(f > g[i] ? 1.0 : -1.0);  // Huber within delta: d / 2
    const double in[4] = {sn(s[i]), an(a[i]), gn(g[i]), tau[i]};
    for (int j = 0; j < 4; ++j) critic_grad[j] += dldf * in[j];
  }
  EXPECT_NEAR(stats.q_mean, q_sum / 2, 1e-6);
  const double wc[4] = {0.5, 1.0, 0.3, 0.1};
  for (int j = 0; j < 4; ++j) {
    EXPECT_NEAR(learner_->trained_critic().weight(0)(0, j), FirstAdamStep(wc[j], critic_grad[j], 0.1), 1e-6) << j;
    EXPECT_NEAR(learner_->critic_optimizer().m()[j], 0.1 * critic_grad[j], 1e-7) << j;
  }

  // what actors run: the same functions of raw inputs, the map folded into the first layer
  const Eigen::Map<const Eigen::MatrixXf> w = learner_->trained_policy().weight(0);
  EXPECT_NEAR(learner_->policy().weight(0)(0, 0), w(0, 0) * 2, 1e-6);
  EXPECT_NEAR(learner_->policy().weight(0)(0, 1), w(0, 1) * 4, 1e-6);
  EXPECT_NEAR(learner_->policy().weight(0)(0, 2), w(0, 2), 1e-6);
  EXPECT_NEAR(learner_->policy().bias(0)[0],
              learner_->trained_policy().bias(0)[0] - w(0, 0) * 2 * 0.1 - w(0, 1) * 4 * 0.3, 1e-6);
}

TEST_F(HandSizedUpdate, SetInputNormalizationRefusesWhatItCannotUse) {
  struct Case {
    std::function<void(InputNormalization*)> spoil;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {[](InputNormalization* n) { n->obs_mean = Eigen::VectorXf::Zero(2); }, "obs: 2 means and 1 scales (expected 1"},
      {[](InputNormalization* n) { n->action_scale[0] = 0; }, "action_scale[0]: 0 (expected in (0, 10000])"},
      {[](InputNormalization* n) { n->goal_scale[0] = -1; }, "goal_scale[0]: -1 (expected in (0, 10000])"},
      {[](InputNormalization* n) { n->obs_scale[0] = 1e5f; }, "obs_scale[0]: 100000 (expected in (0, 10000])"},
      {[](InputNormalization* n) { n->goal_mean[0] = std::nanf(""); },
       "goal_mean[0]: nan (expected in [-1e+06, 1e+06])"},
      {[](InputNormalization* n) { n->action_mean[0] = -2e6f; },
       "action_mean[0]: -2000000 (expected in [-1e+06, 1e+06])"},
      {[](InputNormalization* n) { n->obs_scale[0] = INFINITY; }, "obs_scale[0]: inf"},
  };
  const Eigen::VectorXf policy_before = learner_->policy().params();
  for (const Case& c : cases) {
    InputNormalization n = TinyNormalization();
    c.spoil(&n);
    const Status status = learner_->SetInputNormalization(n);
    EXPECT_EQ(status.code(), StatusCode::kInvalidArgument) << c.expected;
    EXPECT_NE(status.message().find(c.expected), std::string::npos) << status.message();
  }
  EXPECT_FALSE(learner_->has_input_normalization());
  EXPECT_EQ(&learner_->policy(), &learner_->trained_policy()) << "raw inputs: actors run the trained network";
  EXPECT_EQ(learner_->policy().params(), policy_before);
}

TEST(InputNormalization, MeansAndInverseDeviationsOfTheSamples) {
  Eigen::MatrixXf obs(2, 4), actions(1, 4), goals(1, 2);
  obs << 1, 3, 1, 3,  //
      5, 5, 5, 5;     // a constant feature is centred, and scaled by 1 / kMinInputDeviation at most
  actions << 0, 4, 0, 4;
  goals << -6, 6;
  const Result<InputNormalization> n = ComputeInputNormalization(obs, actions, goals);
  ASSERT_TRUE(n.ok()) << n.status().ToString();
  EXPECT_FLOAT_EQ(n->obs_mean[0], 2);
  EXPECT_FLOAT_EQ(n->obs_scale[0], 1);
  EXPECT_FLOAT_EQ(n->obs_mean[1], 5);
  EXPECT_FLOAT_EQ(n->obs_scale[1], 100);
  EXPECT_FLOAT_EQ(n->action_mean[0], 2);
  EXPECT_FLOAT_EQ(n->action_scale[0], 0.5f);
  EXPECT_FLOAT_EQ(n->goal_mean[0], 0);
  EXPECT_FLOAT_EQ(n->goal_scale[0], 1.0f / 6);

  obs(0, 2) = std::nanf("");
  const Result<InputNormalization> nan = ComputeInputNormalization(obs, actions, goals);
  ASSERT_FALSE(nan.ok());
  EXPECT_NE(nan.status().message().find("obs: a non-finite sample"), std::string::npos) << nan.status().ToString();
  obs(0, 2) = 1;
  const Result<InputNormalization> empty = ComputeInputNormalization(obs, actions, Eigen::MatrixXf(1, 0));
  ASSERT_FALSE(empty.ok());
  EXPECT_NE(empty.status().message().find("goal: no samples"), std::string::npos) << empty.status().ToString();
}

// The replay and networks of the multi-update tests: ten counting episodes of 30 steps, 2 x 32
// nets, batch 16.
void AddCountingEpisodes(const common::EnvSpec& spec, ReplayBuffer* replay) {
  for (int i = 0; i < 10; ++i) EXPECT_TRUE(replay->AddEpisode(testing::CountingEpisode(spec, i, 30, 0.01 * i)).ok());
}

common::ExperimentConfig SmallNetworksConfig() {
  common::ExperimentConfig config;
  config.critic.hidden = {32, 32};
  config.policy.hidden = {32, 32};
  config.optim.batch_size = 16;
  return config;
}

// Deep networks too: the folded copies on raw inputs compute what the trained networks compute
// on normalised ones, after updates (the copies follow every change).
TEST(InputNormalization, FoldedNetworksOnRawInputsEqualTrainedOnesOnNormalisedInputs) {
  const auto spec = testing::SmallSpec();
  ReplayBuffer replay(spec, 500);
  AddCountingEpisodes(spec, &replay);
  common::ExperimentConfig config = SmallNetworksConfig();
  config.run.threads = 1;
  common::Rng rng(9);
  auto learner = std::move(TdmLearner::Create(spec, config, rng)).value();
  InputNormalization n;
  auto vec = [](std::vector<float> v) { return Eigen::VectorXf(Eigen::Map<Eigen::VectorXf>(v.data(), v.size())); };
  n.obs_mean = vec({10, -2, 0.5f});
  n.obs_scale = vec({0.1f, 3, 1});
  n.action_mean = vec({0.2f, -0.3f});
  n.action_scale = vec({1.5f, 2});
  n.goal_mean = vec({10, 0.5f});
  n.goal_scale = vec({0.1f, 1});
  ASSERT_TRUE(learner->SetInputNormalization(n).ok());
  common::Rng sample_rng(3);
  Batch batch;
  const Eigen::MatrixXf raw = Eigen::MatrixXf::Random(PolicyInputDim(spec), 7) * 5;
  const Eigen::MatrixXf raw_critic = Eigen::MatrixXf::Random(CriticInputDim(spec), 7) * 5;
  Eigen::VectorXf policy_mean(PolicyInputDim(spec)), policy_scale(PolicyInputDim(spec));
  policy_mean << n.obs_mean, n.goal_mean, 0;
  policy_scale << n.obs_scale, n.goal_scale, 1;
  Eigen::VectorXf critic_mean(CriticInputDim(spec)), critic_scale(CriticInputDim(spec));
  critic_mean << n.obs_mean, n.action_mean, n.goal_mean, 0;
  critic_scale << n.obs_scale, n.action_scale, n.goal_scale, 1;
  const Eigen::MatrixXf normalized = ((raw.colwise() - policy_mean).array().colwise() * policy_scale.array()).matrix();
  const Eigen::MatrixXf normalized_critic =
      ((raw_critic.colwise() - critic_mean).array().colwise() * critic_scale.array()).matrix();
  for (int round = 0; round < 3; ++round) {
    for (int i = 0; i < 5; ++i) {
      ASSERT_TRUE(SampleBatch(replay, config.relabel, 0, 16, sample_rng, &batch).ok());
      learner->Update(batch);
    }
    common::MlpWorkspace a, b;
    common::Forward(learner->policy(), raw, &a);
    common::Forward(learner->trained_policy(), normalized, &b);
    EXPECT_LT((a.output() - b.output()).cwiseAbs().maxCoeff(), 1e-5f) << "round " << round;
    common::Forward(learner->critic(), raw_critic, &a);
    common::Forward(learner->trained_critic(), normalized_critic, &b);
    EXPECT_LT((a.output() - b.output()).cwiseAbs().maxCoeff(), 1e-4f) << "round " << round;
    EXPECT_GT(b.output().cwiseAbs().maxCoeff(), 1e-3f) << "a check on outputs that are not all 0";
  }
}

// network.hidden_bias_init sets each network's hidden biases (and only those) at the start:
// the Oct-2017 softplus critics started at 0, rlkit's networks at 0.1.
TEST(TdmLearner, HiddenBiasesStartAtTheConfiguredValue) {
  const auto spec = testing::SmallSpec();
  common::ExperimentConfig config;
  config.critic.hidden = {8, 8};
  config.policy.hidden = {8, 8};
  config.critic.hidden_bias_init = 0.0;
  config.policy.hidden_bias_init = -0.25;
  common::Rng rng(4);
  Result<std::unique_ptr<TdmLearner>> created = TdmLearner::Create(spec, config, rng);
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  std::unique_ptr<TdmLearner> learner = std::move(created).value();
  for (const auto& [net, value] :
       {std::pair<const common::Mlp*, float>{&learner->critic(), 0.0f}, {&learner->policy(), -0.25f}}) {
    const int last = net->num_layers() - 1;
    for (int l = 0; l < last; ++l) EXPECT_TRUE((net->bias(l).array() == value).all()) << "layer " << l;
    EXPECT_LE(net->bias(last).cwiseAbs().maxCoeff(), common::Mlp::kRlkitLastInit) << "the last layer keeps U(+-3e-3)";
    EXPECT_GT(net->bias(last).cwiseAbs().maxCoeff(), 0.0f);
  }
  EXPECT_EQ(learner->target_critic().params(), learner->critic().params());
}

// A config that skipped validation cannot start a network outside [-1, 1].
TEST(TdmLearner, CreateRefusesAHiddenBiasInitOutOfRange) {
  common::ExperimentConfig config;
  config.critic.hidden = {8};
  config.policy.hidden = {8};
  config.policy.hidden_bias_init = 3;
  common::Rng rng(4);
  Result<std::unique_ptr<TdmLearner>> created = TdmLearner::Create(testing::SmallSpec(), config, rng);
  ASSERT_FALSE(created.ok());
  EXPECT_NE(created.status().message().find("policy.hidden_bias_init 3 (expected in [-1, 1])"), std::string::npos)
      << created.status().ToString();
}

// The two-core update runs the critic step on a worker thread; it must compute exactly
// what the one-core update computes.
TEST(TdmLearner, TwoThreadsGiveBitIdenticalResults) {
  const auto spec = testing::SmallSpec();
  ReplayBuffer replay(spec, 500);
  AddCountingEpisodes(spec, &replay);
  common::ExperimentConfig config = SmallNetworksConfig();
  for (const bool normalized : {false, true}) {  // with an input normalisation as well
    std::unique_ptr<TdmLearner> learners[2];
    for (int t = 0; t < 2; ++t) {
      config.run.threads = t + 1;
      common::Rng rng(9);
      learners[t] = std::move(TdmLearner::Create(spec, config, rng)).value();
      if (normalized) {
        InputNormalization n;
        n.obs_mean = n.obs_scale = Eigen::VectorXf::LinSpaced(spec.observation_dim, 0.5f, 2.0f);
        n.action_mean = n.action_scale = Eigen::VectorXf::LinSpaced(spec.action_dim, 0.5f, 3.0f);
        n.goal_mean = n.goal_scale = Eigen::VectorXf::LinSpaced(spec.goal_dim(), 0.25f, 4.0f);
        ASSERT_TRUE(learners[t]->SetInputNormalization(n).ok());
      }
    }
    common::Rng sample_rng(3);
    Batch batch;
    for (int i = 0; i < 30; ++i) {
      ASSERT_TRUE(SampleBatch(replay, config.relabel, 0, 16, sample_rng, &batch).ok());
      UpdateStats a = learners[0]->Update(batch);
      UpdateStats b = learners[1]->Update(batch);
      EXPECT_EQ(a.critic_loss, b.critic_loss) << "normalized " << normalized;
      EXPECT_EQ(a.policy_loss, b.policy_loss) << "normalized " << normalized;
    }
    EXPECT_EQ(learners[0]->policy().params(), learners[1]->policy().params());
    EXPECT_EQ(learners[0]->critic().params(), learners[1]->critic().params());
    EXPECT_EQ(learners[0]->target_critic().params(), learners[1]->target_critic().params());
  }
}

// Every kernel this CPU runs (GEMM and elementwise passes together, as TDM_GEMM_KERNEL selects
// them) gives the same 30 updates as the generic kernel up to rounding: the kernels sum the
// products in other orders, so the results are not bit-identical, but they must not drift.
struct KernelRun {
  std::vector<double> critic_loss, policy_loss;
  Eigen::VectorXf policy, critic;
};

KernelRun RunUpdatesWith(common::GemmKernel kernel, common::Activation activation, common::CriticLoss loss) {
  const auto spec = testing::SmallSpec();
  ReplayBuffer replay(spec, 500);
  AddCountingEpisodes(spec, &replay);
  common::ExperimentConfig config = SmallNetworksConfig();
  config.critic.activation = config.policy.activation = activation;
  config.optim.loss = loss;
  config.run.threads = 1;
  EXPECT_TRUE(common::SetGemmKernel(kernel).ok());
  common::Rng rng(9);
  auto learner = std::move(TdmLearner::Create(spec, config, rng)).value();
  common::Rng sample_rng(3);
  Batch batch;
  KernelRun run;
  for (int i = 0; i < 30; ++i) {
    EXPECT_TRUE(SampleBatch(replay, config.relabel, 0, 16, sample_rng, &batch).ok());
    const UpdateStats stats = learner->Update(batch);
    run.critic_loss.push_back(stats.critic_loss);
    run.policy_loss.push_back(stats.policy_loss);
  }
  run.policy = learner->policy().params();
  run.critic = learner->critic().params();
  return run;
}

class EveryKernel : public ::testing::TestWithParam<std::tuple<common::Activation, common::CriticLoss>> {};

TEST_P(EveryKernel, GivesTheGenericKernelsUpdatesWithinRounding) {
  const auto [activation, loss] = GetParam();
  const common::GemmKernel before = common::ActiveGemmKernel();
  const KernelRun want = RunUpdatesWith(common::GemmKernel::kGeneric, activation, loss);
  for (common::GemmKernel kernel : common::RunnableGemmKernels()) {
    const KernelRun got = RunUpdatesWith(kernel, activation, loss);
    const char* name = common::GemmKernelName(kernel);
    // losses within 1e-5 relative, parameters within 1e-6 of the generic run's (the kernels
    // measured 1e-7 here); a drift (a wrong derivative, a lost tail element) is far larger:
    // one Adam step moves a parameter by up to lr = 1e-3
    for (size_t i = 0; i < want.critic_loss.size(); ++i) {
      EXPECT_NEAR(got.critic_loss[i], want.critic_loss[i], 1e-5 * std::abs(want.critic_loss[i])) << name << " " << i;
      EXPECT_NEAR(got.policy_loss[i], want.policy_loss[i], 1e-5 * std::abs(want.policy_loss[i])) << name << " " << i;
    }
    EXPECT_LT((got.policy - want.policy).cwiseAbs().maxCoeff(), 1e-6f) << name;
    EXPECT_LT((got.critic - want.critic).cwiseAbs().maxCoeff(), 1e-6f) << name;
  }
  ASSERT_TRUE(common::SetGemmKernel(before).ok());
}

INSTANTIATE_TEST_SUITE_P(Networks, EveryKernel,
                         ::testing::Combine(::testing::Values(common::Activation::kRelu, common::Activation::kSoftplus),
                                            ::testing::Values(common::CriticLoss::kHuber, common::CriticLoss::kMse)),
                         [](const auto& info) {
                           const bool relu = std::get<0>(info.param) == common::Activation::kRelu;
                           const bool huber = std::get<1>(info.param) == common::CriticLoss::kHuber;
                           return std::string(relu ? "Relu" : "Softplus") + (huber ? "Huber" : "Mse");
                         });

TEST(TdmLearner, CreateRejectsConfigsThatDoNotFitTheSpec) {
  common::ExperimentConfig config;
  config.run.threads = 3;
  config.optim.batch_size = 0;
  common::Rng rng(0);
  auto spec = TinySpec();
  spec.goal.weights = {1.0, 2.0};
  auto result = TdmLearner::Create(spec, config, rng);
  ASSERT_FALSE(result.ok());
  const std::string& m = result.status().message();
  EXPECT_NE(m.find("run.threads 3"), std::string::npos) << m;
  EXPECT_NE(m.find("optim.batch_size 0"), std::string::npos) << m;
  EXPECT_NE(m.find("goal.weights has 2 entries (expected 1)"), std::string::npos) << m;
}

}  // namespace
}  // namespace tdm::learner
