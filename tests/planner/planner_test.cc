#include "planner/planner.h"

#include <cmath>

#include <gtest/gtest.h>

#include "actor/policy.h"
#include "common/tdm_networks.h"
#include "planner/planning_controller.h"
#include "test_specs.h"

namespace tdm::planner {
namespace {

using Eigen::VectorXd;

using testing::FreeDimsSpec;

common::NetworkConfig Affine() {
  common::NetworkConfig net;
  net.hidden = {};
  return net;
}

// Hand-made networks for FreeDimsSpec: a = tanh(0.5 g0, 0.5 g1); f = (g0, g1, a0 + a1).
// So the predicted metric value is tanh(0.5 g0) + tanh(0.5 g1).
std::pair<common::Mlp, common::Mlp> HandMade(const common::EnvSpec& spec) {
  common::Mlp policy(common::TdmPolicyShape(spec, Affine())), critic(common::TdmCriticShape(spec, Affine()));
  policy.weight(0)(0, 3) = 0.5f;  // input [s0 s1 s2 g0 g1 g2 tau]
  policy.weight(0)(1, 4) = 0.5f;
  // critic input [s0 s1 s2 a0 a1 g0 g1 g2 tau]
  critic.weight(0)(0, 5) = 1.0f;
  critic.weight(0)(1, 6) = 1.0f;
  critic.weight(0)(2, 3) = 1.0f;
  critic.weight(0)(2, 4) = 1.0f;
  return {policy, critic};
}

// One evaluator thread, as the tests were written for (a run's config defaults to 2).
PlannerOptions OneThread() {
  PlannerOptions options;
  options.config.threads = 1;
  return options;
}

std::unique_ptr<Planner> MakePlanner(const common::EnvSpec& spec, PlannerOptions options) {
  auto planner = Planner::Create(spec, CriticScaling{}, options);
  EXPECT_TRUE(planner.ok()) << planner.status().ToString();
  return std::move(planner).value();
}

PlanRequest Request(PlanMode mode, VectorXd state, VectorXd goal, int horizon) {
  PlanRequest r;
  r.mode = mode;
  r.state = std::move(state);
  r.goal = std::move(goal);
  r.horizon = horizon;
  return r;
}

TEST(PlannerTest, GoalSamplingKeepsFixedDimsAndPicksTheBestCandidate) {
  const common::EnvSpec spec = FreeDimsSpec();
  auto [policy, critic] = HandMade(spec);
  PlannerOptions options = OneThread();
  options.config.num_candidates = 2000;
  options.block = 128;
  options.keep_candidates = true;
  auto planner = MakePlanner(spec, options);
  ASSERT_TRUE(planner->SetTdmNetworks(policy, critic, 42).ok());
  // the free dims of the task goal (0.9, -0.9) must be ignored; the metric target is 0.4
  const auto plan = planner->Plan(Request(PlanMode::kGoalSampling, VectorXd::Zero(3), VectorXd{{0.9, -0.9, 0.4}}, 10));
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();

  const Eigen::MatrixXf& goals = plan->candidate_goals;
  ASSERT_EQ(goals.cols(), 2000);
  int best = 0;
  for (int c = 0; c < goals.cols(); ++c) {
    ASSERT_EQ(goals(2, c), 0.4f) << "fixed dim changed in candidate " << c;
    ASSERT_TRUE(std::abs(goals(0, c)) <= 1 && std::abs(goals(1, c)) <= 1);
    // the score by hand: -|tanh(0.5 g0) + tanh(0.5 g1) - 0.4|
    const float want = -std::abs(std::tanh(0.5f * goals(0, c)) + std::tanh(0.5f * goals(1, c)) - 0.4f);
    ASSERT_NEAR(plan->candidate_scores[c], want, 1e-5f) << "candidate " << c;
    if (plan->candidate_scores[c] > plan->candidate_scores[best]) best = c;
  }
  EXPECT_GT((goals.row(0).array() - goals(0, 0)).abs().maxCoeff(), 0.5f);  // the free dims really vary
  EXPECT_EQ(plan->score, plan->candidate_scores[best]);
  EXPECT_EQ(plan->plan_goal.cast<float>(), goals.col(best));
  EXPECT_NEAR(plan->action[0], std::tanh(0.5 * goals(0, best)), 1e-6);
  EXPECT_NEAR(plan->action[1], std::tanh(0.5 * goals(1, best)), 1e-6);
  EXPECT_NEAR(plan->predicted_goal[2], plan->action[0] + plan->action[1], 1e-5);
  EXPECT_EQ(plan->weights_version, 42);
  EXPECT_EQ(plan->evaluated, 2000);
  EXPECT_FALSE(plan->deadline_exceeded);
}

TEST(PlannerTest, MultiStepWithOneSegmentIsGoalSampling) {
  const common::EnvSpec spec = FreeDimsSpec();
  auto [policy, critic] = HandMade(spec);
  PlannerOptions options = OneThread();
  options.config.num_candidates = 500;
  for (int k : {10, 13}) {  // K = T and K > T
    auto sampling = MakePlanner(spec, options), multi = MakePlanner(spec, options);
    ASSERT_TRUE(sampling->SetTdmNetworks(policy, critic, 1).ok());
    ASSERT_TRUE(multi->SetTdmNetworks(policy, critic, 1).ok());
    const VectorXd state{{0.1, -0.2, 0.3}}, goal{{0, 0, -0.5}};
    PlanRequest a = Request(PlanMode::kGoalSampling, state, goal, 10);
    PlanRequest b = Request(PlanMode::kMultiStep, state, goal, 10);
    b.segment_steps = k;
    for (bool cem : {false, true}) {
      a.use_cem = b.use_cem = cem;
      const auto pa = sampling->Plan(a), pb = multi->Plan(b);
      ASSERT_TRUE(pa.ok() && pb.ok());
      EXPECT_EQ(pa->action, pb->action) << "K " << k << " cem " << cem;
      EXPECT_EQ(pa->score, pb->score);
      EXPECT_EQ(pa->predicted_goal, pb->predicted_goal);
      EXPECT_EQ(pa->plan_goal, pb->plan_goal);
    }
  }
}

// 1-d: the TDM says each segment covers half the way to its subgoal, p = s + 0.5 (g - s).
common::EnvSpec LineSpec() {
  common::EnvSpec spec;
  spec.name = "line";
  spec.observation_dim = 1;
  spec.action_dim = 1;
  spec.goal.indices = {0};
  spec.goal.weights = {1};
  spec.goal.metric_dims = {0};
  return spec;
}

TEST(PlannerTest, MultiStepChainsSegmentsThroughTheTdm) {
  const common::EnvSpec spec = LineSpec();
  common::Mlp policy(common::TdmPolicyShape(spec, Affine())), critic(common::TdmCriticShape(spec, Affine()));
  policy.weight(0)(0, 1) = 1.0f;  // a = tanh(g - s)
  policy.weight(0)(0, 0) = -1.0f;
  critic.weight(0)(0, 0) = 0.5f;  // f = 0.5 s + 0.5 g  (input [s a g tau])
  critic.weight(0)(0, 2) = 0.5f;
  PlannerOptions options = OneThread();
  options.config.num_candidates = 4000;
  options.config.intermediate_margin = 0.1;
  auto planner = MakePlanner(spec, options);
  ASSERT_TRUE(planner->SetTdmNetworks(policy, critic, 1).ok());
  const VectorXd start{{0.0}}, target{{1.0}};

  // one segment: p = 0.5, score -0.5
  const auto single = planner->Plan(Request(PlanMode::kGoalSampling, start, target, 10));
  ASSERT_TRUE(single.ok());
  EXPECT_NEAR(single->score, -0.5, 1e-6);
  // two segments of 5: the best subgoal is the box edge 1.1, p1 = 0.55, p2 = 0.775
  PlanRequest two = Request(PlanMode::kMultiStep, start, target, 10);
  two.segment_steps = 5;
  const auto p2 = planner->Plan(two);
  ASSERT_TRUE(p2.ok());
  EXPECT_NEAR(p2->score, -0.225, 2e-3);
  EXPECT_GT(p2->plan_goal[0], 1.09);
  EXPECT_NEAR(p2->predicted_goal[0], 0.775, 2e-3);
  EXPECT_NEAR(p2->action[0], std::tanh(p2->plan_goal[0]), 1e-6);
  // five segments of 2 get closer still
  two.segment_steps = 2;
  const auto p5 = planner->Plan(two);
  ASSERT_TRUE(p5.ok());
  EXPECT_GT(p5->score, -0.05);
}

TEST(PlannerTest, CemImprovesGoalSampling) {
  const common::EnvSpec spec = FreeDimsSpec();
  auto [policy, critic] = HandMade(spec);
  PlannerOptions options = OneThread();
  options.config.num_candidates = 20;  // few uniform candidates leave room to improve
  options.config.cem_population = 50;
  options.config.cem_iterations = 4;
  auto plain = MakePlanner(spec, options), refined = MakePlanner(spec, options);
  ASSERT_TRUE(plain->SetTdmNetworks(policy, critic, 1).ok());
  ASSERT_TRUE(refined->SetTdmNetworks(policy, critic, 1).ok());
  double plain_sum = 0, refined_sum = 0;
  for (double target : {0.4, -0.7, 0.85}) {
    PlanRequest r = Request(PlanMode::kGoalSampling, VectorXd::Zero(3), VectorXd{{0, 0, target}}, 5);
    const auto a = plain->Plan(r);
    r.use_cem = true;
    const auto b = refined->Plan(r);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_GE(b->score, a->score) << "target " << target;  // same uniform round, best ever kept
    EXPECT_EQ(b->rounds, 5);
    EXPECT_EQ(b->evaluated, 20 + 4 * 50);
    plain_sum += a->score;
    refined_sum += b->score;
  }
  EXPECT_GT(refined_sum, plain_sum);
  EXPECT_GT(refined_sum / 3, -1e-3);
}

TEST(PlannerTest, ModelBasedShootsThroughTheDynamicsModel) {
  common::EnvSpec spec;
  spec.name = "plane";
  spec.observation_dim = 2;
  spec.action_dim = 2;
  spec.goal.indices = {0, 1};
  spec.goal.weights = {1, 1};
  spec.goal.metric_dims = {0, 1};
  // s' = s + 0.1 a: one affine layer over [s; a] (identity normalisers) predicting the delta
  common::Mlp net(common::MlpShape{4, {}, 2});
  net.weight(0)(0, 2) = 0.1f;
  net.weight(0)(1, 3) = 0.1f;
  auto model =
      DynamicsModel::Create(spec, net, Normalizer::Identity(2), Normalizer::Identity(2), Normalizer::Identity(2), 9);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  PlannerOptions options = OneThread();
  auto planner = MakePlanner(spec, options);
  EXPECT_EQ(planner->Plan(Request(PlanMode::kModelBased, VectorXd::Zero(2), VectorXd{{0.5, -0.3}}, 15)).status().code(),
            StatusCode::kFailedPrecondition);
  planner->SetDynamics(std::move(model).value());
  const auto plan = planner->Plan(Request(PlanMode::kModelBased, VectorXd::Zero(2), VectorXd{{0.5, -0.3}}, 15));
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_EQ(plan->evaluated, 512);
  EXPECT_EQ(plan->weights_version, 9);
  // the best of 512 random 15-step sequences heads toward the target and ends nearer than it began
  EXPECT_GT(plan->action[0], 0);
  EXPECT_LT(plan->action[1], 0);
  EXPECT_LT(-plan->score, 0.35);  // started 0.58 away
  EXPECT_NEAR(plan->score, -(plan->predicted_goal - VectorXd{{0.5, -0.3}}).norm(), 1e-5);
  // and CEM over the sequences does at least as well
  PlanRequest refined = Request(PlanMode::kModelBased, VectorXd::Zero(2), VectorXd{{0.5, -0.3}}, 15);
  refined.use_cem = true;
  const auto cem = planner->Plan(refined);
  ASSERT_TRUE(cem.ok());
  EXPECT_EQ(cem->rounds, 1 + options.config.cem_iterations);
}

// On a task with a shaped reward (the pusher baseline env's), model_based minimises minus that
// reward: with the object's distance to its goal out of reach, the hand's approach term alone
// decides, so the plan heads the hand to the object.
TEST(PlannerTest, ModelBasedOnAShapedRewardApproachesTheObject) {
  common::EnvSpec spec;
  spec.name = "hand_and_object";
  spec.observation_dim = 4;  // hand xy, object xy
  spec.action_dim = 2;
  spec.goal.indices = {2, 3};  // the object's xy
  spec.goal.weights = {1, 1};
  spec.goal.metric_dims = {0, 1};
  spec.shaped_reward.enabled = true;
  spec.shaped_reward.hand_indices = {0, 1};
  spec.shaped_reward.object_dims = {0, 1};
  // the hand moves by 0.1 a per step; the object stays
  common::Mlp net(common::MlpShape{6, {}, 4});
  net.weight(0)(0, 4) = 0.1f;
  net.weight(0)(1, 5) = 0.1f;
  auto model =
      DynamicsModel::Create(spec, net, Normalizer::Identity(4), Normalizer::Identity(2), Normalizer::Identity(4), 1);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  auto planner = MakePlanner(spec, OneThread());
  planner->SetDynamics(std::move(model).value());
  // hand at the origin, the object 0.6 away along -y, its goal far off: only the hand's term
  // differs between sequences (the bonus, paid within 0.1, would be 2 - 7.5 < 0)
  const VectorXd state{{0.0, 0.0, 0.0, -0.6}};
  const auto plan = planner->Plan(Request(PlanMode::kModelBased, state, VectorXd{{5.0, 5.0}}, 15));
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_LT(plan->action[1], -0.3) << "toward the object";
  EXPECT_LT(std::abs(plan->action[0]), std::abs(plan->action[1]));
  // the object on the other side: the plan turns with it (not a draw that happened to point -y)
  const VectorXd mirrored{{0.0, 0.0, 0.6, 0.0}};
  const auto turned = planner->Plan(Request(PlanMode::kModelBased, mirrored, VectorXd{{5.0, 5.0}}, 15));
  ASSERT_TRUE(turned.ok());
  EXPECT_GT(turned->action[0], 0.3) << "toward the object";
  EXPECT_LT(std::abs(turned->action[1]), std::abs(turned->action[0]));
  // and a planner refuses a shaped reward whose dims are outside the spec, by name
  common::EnvSpec bad = spec;
  bad.shaped_reward.hand_indices = {0, 7};
  auto refused = Planner::Create(bad, CriticScaling{}, OneThread());
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("shaped_reward.hand_indices has 7"), std::string::npos)
      << refused.status().ToString();
}

TEST(PlannerTest, PusherStagesPicksTheStageGoal) {
  common::EnvSpec spec;
  spec.name = "pusher_like";
  spec.observation_dim = 4;  // hand xy, puck xy
  spec.action_dim = 2;
  spec.goal.indices = {0, 1, 2, 3};
  spec.goal.weights = {1, 1, 1, 1};
  spec.goal.metric_dims = {2, 3};
  spec.stages.enabled = true;
  spec.stages.hand_dims = {0, 1};
  spec.stages.object_dims = {2, 3};
  spec.stages.threshold = 0.1;
  common::Mlp policy(common::TdmPolicyShape(spec, Affine())), critic(common::TdmCriticShape(spec, Affine()));
  auto planner = MakePlanner(spec, OneThread());
  ASSERT_TRUE(planner->SetTdmNetworks(policy, critic, 1).ok());
  const VectorXd target{{0, 0, -0.5, 0.2}};
  // stage 1: the hand is far from the puck: hand and puck both aim at the puck
  auto far = planner->Plan(Request(PlanMode::kPusherStages, VectorXd{{0, 0, 0.5, 0.5}}, target, 10));
  ASSERT_TRUE(far.ok());
  EXPECT_EQ(far->plan_goal.cast<float>(), (Eigen::VectorXf{{0.5f, 0.5f, 0.5f, 0.5f}}));
  // stage 2: within 0.1: the hand stays on the puck, the puck aims at the target
  auto near = planner->Plan(Request(PlanMode::kPusherStages, VectorXd{{0.45, 0.5, 0.5, 0.5}}, target, 10));
  ASSERT_TRUE(near.ok());
  EXPECT_EQ(near->plan_goal.cast<float>(), (Eigen::VectorXf{{0.5f, 0.5f, -0.5f, 0.2f}}));
  // with a lead, stage 2's hand goal moves that fraction of the way from the puck to its target;
  // stage 1 is unchanged
  PlannerOptions leading = OneThread();
  leading.config.stage_hand_lead = 0.25;
  auto led = MakePlanner(spec, leading);
  ASSERT_TRUE(led->SetTdmNetworks(policy, critic, 1).ok());
  auto led_near = led->Plan(Request(PlanMode::kPusherStages, VectorXd{{0.45, 0.5, 0.5, 0.5}}, target, 10));
  ASSERT_TRUE(led_near.ok());
  EXPECT_TRUE(led_near->plan_goal.isApprox(VectorXd{{0.25, 0.425, -0.5, 0.2}}, 1e-6))
      << led_near->plan_goal.transpose();
  auto led_far = led->Plan(Request(PlanMode::kPusherStages, VectorXd{{0, 0, 0.5, 0.5}}, target, 10));
  ASSERT_TRUE(led_far.ok());
  EXPECT_EQ(led_far->plan_goal.cast<float>(), (Eigen::VectorXf{{0.5f, 0.5f, 0.5f, 0.5f}}));

  auto other = MakePlanner(FreeDimsSpec(), OneThread());
  auto [p2, c2] = HandMade(FreeDimsSpec());
  ASSERT_TRUE(other->SetTdmNetworks(p2, c2, 1).ok());
  const auto rejected = other->Plan(Request(PlanMode::kPusherStages, VectorXd::Zero(3), VectorXd::Zero(3), 5));
  EXPECT_EQ(rejected.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(rejected.status().message().find("has no stage heuristic"), std::string::npos);
}

TEST(PlannerTest, MalformedRequestsAreRejectedByName) {
  const common::EnvSpec spec = FreeDimsSpec();
  auto planner = MakePlanner(spec, OneThread());
  // no weights yet
  const auto not_ready = planner->Plan(Request(PlanMode::kDirect, VectorXd::Zero(3), VectorXd::Zero(3), 5));
  EXPECT_EQ(not_ready.status().code(), StatusCode::kFailedPrecondition);
  auto [policy, critic] = HandMade(spec);
  ASSERT_TRUE(planner->SetTdmNetworks(policy, critic, 1).ok());

  struct Bad {
    PlanRequest request;
    std::string message;
  };
  PlanRequest nan_goal = Request(PlanMode::kDirect, VectorXd::Zero(3), VectorXd{{0, NAN, 0}}, 5);
  PlanRequest too_many = Request(PlanMode::kMultiStep, VectorXd::Zero(3), VectorXd::Zero(3), 100);
  too_many.segment_steps = 1;
  PlanRequest negative = Request(PlanMode::kGoalSampling, VectorXd::Zero(3), VectorXd::Zero(3), 5);
  negative.num_candidates = -4;
  PlanRequest huge = Request(PlanMode::kMultiStep, VectorXd::Zero(3), VectorXd::Zero(3), 100);
  huge.segment_steps = 4;  // 25 segments: 77 sampled values per candidate
  huge.num_candidates = 1 << 20;
  const Bad cases[] = {
      {Request(PlanMode::kDirect, VectorXd::Zero(2), VectorXd::Zero(3), 5), "state has 2 values, expected 3"},
      {nan_goal, "goal has a non-finite value"},
      {Request(PlanMode::kGoalSampling, VectorXd::Zero(3), VectorXd::Zero(3), 0),
       "horizon is 0, expected in [1, 10000]"},
      {too_many, "gives 100 segments, expected <= 32"},
      {negative, "num_candidates is -4"},
      {huge, "x 77 sampled values each"},
  };
  for (const Bad& bad : cases) {
    const auto plan = planner->Plan(bad.request);
    EXPECT_EQ(plan.status().code(), StatusCode::kInvalidArgument) << bad.message;
    EXPECT_NE(plan.status().message().find(bad.message), std::string::npos) << plan.status().message();
  }
  // wrong networks are refused and the old ones stay
  common::Mlp wrong(common::MlpShape{5, {}, 2, common::Activation::kRelu, common::OutputActivation::kTanh});
  EXPECT_FALSE(planner->SetTdmNetworks(wrong, critic, 2).ok());
  EXPECT_EQ(planner->tdm_version(), 1);
}

// A NORM critic (Q = -|f|) predicts no state: the modes that score predicted states are refused,
// and the direct mode still acts as the policy.
TEST(PlannerTest, NormCriticPlansOnlyThroughThePolicy) {
  const common::EnvSpec spec = FreeDimsSpec();
  CriticScaling norm;
  norm.structure = common::CriticStructure::kNorm;
  auto created = Planner::Create(spec, norm, OneThread());
  ASSERT_TRUE(created.ok()) << created.status().ToString();
  std::unique_ptr<Planner> planner = std::move(created).value();
  auto [policy, critic] = HandMade(spec);
  ASSERT_TRUE(planner->SetTdmNetworks(policy, critic, 1).ok());
  for (PlanMode mode : {PlanMode::kGoalSampling, PlanMode::kMultiStep}) {
    const auto plan = planner->Plan(Request(mode, VectorXd::Zero(3), VectorXd::Zero(3), 5));
    EXPECT_EQ(plan.status().code(), StatusCode::kInvalidArgument) << PlanModeName(mode);
    EXPECT_NE(plan.status().message().find("but the critic is NORM"), std::string::npos) << plan.status().message();
  }
  const auto direct = planner->Plan(Request(PlanMode::kDirect, VectorXd::Zero(3), VectorXd{{0.8, -0.4, 0}}, 5));
  ASSERT_TRUE(direct.ok()) << direct.status().ToString();
  EXPECT_NEAR(direct->action[0], std::tanh(0.4), 1e-6);
  EXPECT_NEAR(direct->action[1], std::tanh(-0.2), 1e-6);
}

TEST(PlannerTest, DeadlineStopsWithTheBestSoFar) {
  const common::EnvSpec spec = FreeDimsSpec();
  common::NetworkConfig net;
  net.hidden = {256, 256};
  common::Mlp policy(common::TdmPolicyShape(spec, net)), critic(common::TdmCriticShape(spec, net));
  common::Rng rng(3);
  policy.InitRlkit(rng);
  critic.InitRlkit(rng);
  PlannerOptions options = OneThread();
  options.max_candidates = 400000;
  auto planner = MakePlanner(spec, options);
  ASSERT_TRUE(planner->SetTdmNetworks(policy, critic, 1).ok());
  PlanRequest r = Request(PlanMode::kGoalSampling, VectorXd::Zero(3), VectorXd::Zero(3), 5);
  r.num_candidates = 400000;  // 0.27 MFLOP each: about 0.7 s of work
  r.deadline = Clock::now() + std::chrono::milliseconds(150);
  const auto plan = planner->Plan(r);
  ASSERT_TRUE(plan.ok()) << plan.status().ToString();
  EXPECT_TRUE(plan->deadline_exceeded);
  EXPECT_GT(plan->evaluated, 0);
  EXPECT_LT(plan->evaluated, 400000);
  EXPECT_LT(plan->compute_ms, 1000);
  EXPECT_EQ(plan->action.size(), 2);

  // multi_step goes through all its segments a wave at a time, so it has a best plan too
  r.mode = PlanMode::kMultiStep;
  r.segment_steps = 2;  // 3 segments: about 2 s of work; a first wave fits in 300 ms even on a loaded machine
  r.deadline = Clock::now() + std::chrono::milliseconds(300);
  const auto multi = planner->Plan(r);
  ASSERT_TRUE(multi.ok()) << multi.status().ToString();
  EXPECT_TRUE(multi->deadline_exceeded);
  EXPECT_GT(multi->evaluated, 0);
  EXPECT_LT(multi->evaluated, 400000);
  EXPECT_EQ(multi->action.size(), 2);

  r.deadline = Clock::now() - std::chrono::milliseconds(1);
  EXPECT_EQ(planner->Plan(r).status().code(), StatusCode::kDeadlineExceeded);
}

TEST(PlanningControllerTest, DirectActsAsThePolicyAndFallsBackWithoutWeights) {
  const common::EnvSpec spec = FreeDimsSpec();
  common::NetworkConfig net;
  net.hidden = {32, 32};
  common::Mlp policy(common::TdmPolicyShape(spec, net)), critic(common::TdmCriticShape(spec, net));
  common::Rng rng(5);
  policy.InitRlkit(rng, 0.3f);
  critic.InitRlkit(rng, 0.3f);
  actor::Policy fallback(spec, policy);
  ASSERT_TRUE(fallback.SetParams(policy.params(), 3).ok());
  auto planner = MakePlanner(spec, OneThread());
  PlanningController controller(planner.get(), PlanningControllerOptions{}, &fallback);
  const VectorXd s{{0.2, -0.1, 0.4}}, g{{0.5, 0.5, -0.3}};
  // before any weights: the fallback acts
  EXPECT_EQ(controller.Act(s, g, 4), fallback.Act(s, g, 4));
  EXPECT_EQ(controller.fallbacks(), 1);
  EXPECT_EQ(controller.version(), 3);
  ASSERT_TRUE(planner->SetTdmNetworks(policy, critic, 7).ok());
  for (int tau : {0, 4, 14}) {
    const VectorXd planned = controller.Act(s, g, tau), direct = fallback.Act(s, g, tau);
    EXPECT_LT((planned - direct).cwiseAbs().maxCoeff(), 1e-5) << "tau " << tau;
  }
  EXPECT_EQ(controller.plans(), 3);
  EXPECT_EQ(controller.version(), 7);
}

}  // namespace
// A planner built in code is held to the ranges of a config file's planner block, with the
// config's messages, every problem at once.
TEST(Planner, OptionsOutsideTheConfigRangesAreAllRefused) {
  PlannerOptions options = OneThread();
  options.config.threads = 3;
  options.config.cem_elite_fraction = 0;
  options.config.intermediate_margin = std::nan("");
  options.config.stage_hand_lead = 1.5;
  options.block = 0;
  auto planner = Planner::Create(FreeDimsSpec(), CriticScaling{}, options);
  ASSERT_FALSE(planner.ok());
  const std::string message = planner.status().message();
  for (const char* line : {"planner.threads: 3 (expected 1 or 2)", "planner.cem_elite_fraction: 0 (expected in (0, 1])",
                           "planner.intermediate_margin: nan (expected >= 0, finite)",
                           "planner.stage_hand_lead: 1.5 (expected in [0, 1])", "planner block: 0 (expected >= 1)"}) {
    EXPECT_NE(message.find(line), std::string::npos) << line << "\n" << message;
  }
}

}  // namespace tdm::planner
