// The tdm-planner node over LCM memq://: real codec, real LcmBus, real weights chunks.
// Every request gets one reply naming its id: ok, not ready, invalid (naming the field),
// deadline exceeded, or partial (best effort); undecodable bytes are counted, never answered.

#include "planner/node/planner_node.h"

#include <gtest/gtest.h>

#include <cmath>

#include "common/tdm_networks.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/lcm_bus.h"
#include "test_specs.h"

namespace tdm::planner {
namespace {

using testing::FreeDimsSpec;

class PlannerNodeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config_.policy.hidden = {64, 64};
    config_.critic.hidden = {64, 64};
    config_.planner.threads = 1;
    config_.planner.num_candidates = 1000;
    auto bus = wire::LcmBus::Create("memq://", &bus_drops_);
    ASSERT_TRUE(bus.ok()) << bus.status().ToString();
    bus_ = std::move(bus).value();
    PlannerNodeOptions options;
    options.run_id = "run-a";
    auto node = PlannerNode::Create(config_, spec_, options, bus_.get());
    ASSERT_TRUE(node.ok()) << node.status().ToString();
    node_ = std::move(node).value();
    ASSERT_TRUE(common::Keep(bus_->Subscribe(wire::kPlanReplyChannel,
                                             [this](std::string_view, const uint8_t* d, size_t n) {
                                               auto reply = wire::DecodePlanReply(d, n, "run-a", dims_, nullptr);
                                               ASSERT_TRUE(reply.ok()) << reply.status().ToString();
                                               replies_.push_back(*reply);
                                             }),
                             &subs_)
                    .ok());
  }

  void PublishWeights(int64_t version, bool with_critic = true) {
    common::Mlp policy(common::TdmPolicyShape(spec_, config_.policy)),
        critic(common::TdmCriticShape(spec_, config_.critic));
    common::Rng rng(version);
    policy.InitRlkit(rng);
    critic.InitRlkit(rng);
    const wire::Identity learner{"run-a", "learner"};
    for (const auto& c : wire::ChunkWeights("policy", version, policy.params(), learner, 1)) {
      ASSERT_TRUE(bus_->Publish(wire::kWeightsChannel, wire::Encode(c)).ok());
    }
    if (with_critic) {
      for (const auto& c : wire::ChunkWeights("critic", version, critic.params(), learner, 1)) {
        ASSERT_TRUE(bus_->Publish(wire::kWeightsChannel, wire::Encode(c)).ok());
      }
    }
    Pump();
  }

  lcmt_plan_request Request(const std::string& sender, int64_t id, const std::string& mode = "goal_sampling") {
    lcmt_plan_request m;
    wire::StampHeader(wire::Identity{"run-a", sender}, &m);
    m.planner = "";
    m.request_id = id;
    m.mode = mode;
    m.horizon = 10;
    m.num_candidates = 0;
    m.segment_steps = 0;
    m.use_cem = false;
    m.best_effort = false;
    m.deadline_utime = m.utime + 2'000'000;
    m.obs_dim = 3;
    m.state = {0.1f, 0.2f, 0.3f};
    m.goal_dim = 3;
    m.goal = {0.0f, 0.0f, 0.5f};
    return m;
  }

  void Send(const lcmt_plan_request& m) { ASSERT_TRUE(bus_->Publish(wire::kPlanRequestChannel, wire::Encode(m)).ok()); }

  // the request's handler plans and publishes; the next pumps deliver the replies
  void Pump() {
    for (int i = 0; i < 20; ++i) (void)bus_->HandleFor(std::chrono::milliseconds(1));
  }

  lcmt_plan_reply Only() {
    EXPECT_EQ(replies_.size(), 1u);
    lcmt_plan_reply r = replies_.empty() ? lcmt_plan_reply{} : replies_.back();
    replies_.clear();
    return r;
  }

  common::EnvSpec spec_ = FreeDimsSpec();
  wire::Dims dims_{3, 2, 3};
  common::ExperimentConfig config_;
  common::DropCounters bus_drops_;
  std::unique_ptr<wire::LcmBus> bus_;
  std::unique_ptr<PlannerNode> node_;
  std::vector<lcmt_plan_reply> replies_;
  std::vector<common::Subscription> subs_;  // the test's subscriptions, kept to its end
};

TEST_F(PlannerNodeTest, NotReadyUntilAPolicyAndCriticOfOneVersionArrive) {
  Send(Request("actor-0", 1));
  Pump();
  lcmt_plan_reply r = Only();
  EXPECT_EQ(r.status, 3);
  EXPECT_EQ(r.requester, "actor-0");
  EXPECT_EQ(r.request_id, 1);
  EXPECT_NE(r.error.find("no TDM weights yet"), std::string::npos) << r.error;

  PublishWeights(5, /*with_critic=*/false);  // a policy alone is not enough
  Send(Request("actor-0", 2));
  Pump();
  EXPECT_EQ(Only().status, 3);

  PublishWeights(7);
  Send(Request("actor-0", 3));
  Pump();
  r = Only();
  EXPECT_EQ(r.status, 0) << r.error;
  EXPECT_EQ(r.request_id, 3);
  EXPECT_EQ(r.weights_version, 7);
  EXPECT_EQ(r.action_dim, 2);
  EXPECT_EQ(r.goal_dim, 3);
  EXPECT_EQ(r.predicted_goal.size(), 3u);
  EXPECT_EQ(r.evaluated, 1000);
  EXPECT_GT(r.compute_ms, 0);
  EXPECT_EQ(node_->counters().weights_applied, 1);
}

TEST_F(PlannerNodeTest, MalformedRequestsGetAnErrorNamingTheField) {
  PublishWeights(1);
  lcmt_plan_request wrong_dims = Request("actor-1", 10);
  wrong_dims.obs_dim = 2;
  wrong_dims.state = {0, 0};
  lcmt_plan_request wrong_mode = Request("actor-1", 11, "teleport");
  lcmt_plan_request nan_goal = Request("actor-1", 12);
  nan_goal.goal[1] = std::nanf("");
  lcmt_plan_request zero_horizon = Request("actor-1", 13);
  zero_horizon.horizon = 0;
  const std::pair<lcmt_plan_request, const char*> cases[] = {
      {wrong_dims, "obs_dim is 2, expected 3"},
      {wrong_mode, "mode is 'teleport', expected one of direct"},
      {nan_goal, "goal[1] is nan"},
      {zero_horizon, "horizon is 0"},
  };
  for (const auto& [request, text] : cases) {
    Send(request);
    Pump();
    const lcmt_plan_reply r = Only();
    EXPECT_EQ(r.status, 2) << text;
    EXPECT_EQ(r.request_id, request.request_id);
    EXPECT_NE(r.error.find(text), std::string::npos) << r.error;
  }
  // pusher_stages on a task without stages: valid on the wire, refused by the planner
  Send(Request("actor-1", 14, "pusher_stages"));
  Pump();
  const lcmt_plan_reply stages = Only();
  EXPECT_EQ(stages.status, 2);
  EXPECT_NE(stages.error.find("has no stage heuristic"), std::string::npos) << stages.error;
  EXPECT_EQ(node_->counters().replies_invalid, 5);

  // bytes that are no request at all and requests of another run are counted, never answered
  ASSERT_TRUE(bus_->Publish(wire::kPlanRequestChannel, {1, 2, 3, 4, 5}).ok());
  lcmt_plan_request other_run = Request("actor-1", 15);
  other_run.run_id = "run-b";
  Send(other_run);
  Pump();
  EXPECT_TRUE(replies_.empty());
  EXPECT_EQ(node_->drops().Get(wire::kPlanRequestChannel, "decode_failed"), 1);
  EXPECT_EQ(node_->drops().Get(wire::kPlanRequestChannel, "run_id"), 1);
  // and the planner still plans
  Send(Request("actor-1", 16));
  Pump();
  EXPECT_EQ(Only().status, 0);
}

TEST_F(PlannerNodeTest, DeadlinesAreAnsweredAsSuchOrWithTheBestPlanSoFar) {
  PublishWeights(1);
  lcmt_plan_request expired = Request("actor-2", 20);
  expired.deadline_utime = expired.utime - 1000;
  Send(expired);
  Pump();
  lcmt_plan_reply r = Only();
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.error.find("passed"), std::string::npos) << r.error;
  EXPECT_EQ(r.action_dim, 0);

  // far more candidates than the deadlines allow (~19 kFLOP each at these widths: ~20 GFLOP)
  lcmt_plan_request big = Request("actor-2", 21);
  big.num_candidates = 1'000'000;
  big.deadline_utime = wire::WallClockMicros() + 20'000;
  Send(big);
  Pump();
  r = Only();
  EXPECT_EQ(r.status, 1);
  // "deadline exceeded: ... scored", or "passed before any candidate was scored"
  EXPECT_NE(r.error.find("deadline"), std::string::npos) << r.error;
  EXPECT_EQ(r.action_dim, 0);

  // best effort within half the time the whole plan takes on this machine (timed first, so the
  // window fits a fast machine and a loaded one alike)
  big.request_id = 22;
  big.best_effort = true;
  big.deadline_utime = wire::WallClockMicros() + 60'000'000;
  Send(big);
  Pump();
  r = Only();
  ASSERT_EQ(r.status, 0) << r.error;
  const double full_ms = r.compute_ms;
  if (full_ms < 20) GTEST_SKIP() << "1M candidates take " << full_ms << " ms here: no window to cut";
  big.request_id = 23;
  big.deadline_utime = wire::WallClockMicros() + static_cast<int64_t>(full_ms * 1000 / 2);
  Send(big);
  Pump();
  r = Only();
  EXPECT_EQ(r.status, 4) << r.error;
  EXPECT_EQ(r.action_dim, 2);
  EXPECT_GT(r.evaluated, 0);
  EXPECT_LT(r.evaluated, 1'000'000);
  EXPECT_LT(r.compute_ms, full_ms);
  EXPECT_NE(r.error.find("best plan so far"), std::string::npos) << r.error;
}

TEST_F(PlannerNodeTest, RequestsForAnotherPlannerAreLeftToIt) {
  PublishWeights(2);
  lcmt_plan_request theirs = Request("actor-1", 30);
  theirs.planner = "planner-1";
  Send(theirs);
  Pump();
  EXPECT_TRUE(replies_.empty());
  EXPECT_EQ(node_->counters().requests, 0);
  EXPECT_EQ(node_->drops().Total(), 0);
  lcmt_plan_request ours = Request("actor-2", 31);
  ours.planner = "planner-0";
  Send(ours);
  Pump();
  EXPECT_EQ(Only().status, 0);
}

TEST_F(PlannerNodeTest, SeveralActorsEachGetTheirOwnReplies) {
  PublishWeights(3);
  for (int round = 0; round < 5; ++round) {
    for (int a = 0; a < 4; ++a) Send(Request("actor-" + std::to_string(a), 100 * a + round));
  }
  Pump();
  ASSERT_EQ(replies_.size(), 20u);
  std::map<std::string, std::vector<int64_t>> ids;
  for (const auto& r : replies_) {
    EXPECT_EQ(r.status, 0) << r.error;
    ids[r.requester].push_back(r.request_id);
  }
  ASSERT_EQ(ids.size(), 4u);
  for (int a = 0; a < 4; ++a) {
    const auto& got = ids["actor-" + std::to_string(a)];
    ASSERT_EQ(got.size(), 5u);
    for (int round = 0; round < 5; ++round) EXPECT_EQ(got[round], 100 * a + round) << "in order";
  }
}

}  // namespace

// The model-based baseline's model arrives as network "dynamics" (network and normalisers in
// one vector). model_based answers "not ready" until it does; a version that is the right size
// but no valid model (a zero stddev, a NaN: signed by a key holder or broken in the learner) is
// dropped by name and the last good model keeps planning.
TEST_F(PlannerNodeTest, ModelBasedPlansThroughTheDynamicsFromTheWire) {
  const wire::Identity learner{"run-a", "learner"};
  const common::MlpShape shape = common::DynamicsShape(spec_, config_.critic);
  common::Mlp net(shape);
  common::Rng rng(3);
  net.InitRlkit(rng);
  const int o = spec_.observation_dim, a = spec_.action_dim;
  auto model =
      DynamicsModel::Create(spec_, net, Normalizer::Identity(o), Normalizer::Identity(a), Normalizer::Identity(o), 40);
  ASSERT_TRUE(model.ok()) << model.status().ToString();
  const auto publish = [&](int64_t version, const Eigen::VectorXf& packed) {
    for (const auto& c : wire::ChunkWeights("dynamics", version, packed, learner, 1)) {
      ASSERT_TRUE(bus_->Publish(wire::kWeightsChannel, wire::Encode(c)).ok());
    }
    Pump();
  };

  Send(Request("actor-0", 1, "model_based"));
  Pump();
  EXPECT_EQ(Only().status, 3);

  const Eigen::VectorXf packed = PackDynamics(*model);
  ASSERT_EQ(packed.size(), PackedDynamicsSize(spec_, shape));
  publish(40, packed);
  Send(Request("actor-0", 2, "model_based"));
  Pump();
  lcmt_plan_reply r = Only();
  EXPECT_EQ(r.status, 0) << r.error;
  EXPECT_EQ(node_->weights_version(), 40);

  Eigen::VectorXf zero_std = packed;
  zero_std[packed.size() - 1] = 0.0f;  // the last delta stddev
  publish(41, zero_std);
  Eigen::VectorXf not_finite = packed;
  not_finite[0] = std::nanf("");
  publish(42, not_finite);
  // the NaN is caught by the weights assembler for every network, the zero stddev by the model
  EXPECT_EQ(node_->drops().Get("TDM_WEIGHTS", "rejected_params"), 1) << node_->drops().Summary();
  EXPECT_EQ(node_->drops().Get("TDM_WEIGHTS", "non_finite"), 1) << node_->drops().Summary();
  EXPECT_EQ(node_->weights_version(), 40);
  Send(Request("actor-0", 3, "model_based"));
  Pump();
  EXPECT_EQ(Only().status, 0);
}

TEST(DynamicsPacking, RoundTripsAndRefusesWrongSizes) {
  const common::EnvSpec spec = FreeDimsSpec();
  const common::MlpShape shape = common::DynamicsShape(spec, common::NetworkConfig{{8}, common::Activation::kRelu});
  common::Mlp net(shape);
  common::Rng rng(5);
  net.InitRlkit(rng);
  Normalizer obs{Eigen::VectorXf::Constant(3, 0.5f), Eigen::VectorXf::Constant(3, 2.0f)};
  Normalizer act{Eigen::VectorXf::Constant(2, -0.1f), Eigen::VectorXf::Constant(2, 0.3f)};
  Normalizer delta{Eigen::VectorXf::Constant(3, 0.01f), Eigen::VectorXf::Constant(3, 0.7f)};
  auto model = DynamicsModel::Create(spec, net, obs, act, delta, 9);
  ASSERT_TRUE(model.ok());
  auto back = UnpackDynamics(spec, shape, PackDynamics(*model), 9);
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->network().params(), net.params());
  EXPECT_EQ(back->obs_normalizer().stddev, obs.stddev);
  EXPECT_EQ(back->action_normalizer().mean, act.mean);
  EXPECT_EQ(back->delta_normalizer().stddev, delta.stddev);
  const Eigen::VectorXf short_one = PackDynamics(*model).head(10);
  EXPECT_NE(UnpackDynamics(spec, shape, short_one, 9).status().message().find("10 packed values, expected"),
            std::string::npos);
}

}  // namespace tdm::planner
