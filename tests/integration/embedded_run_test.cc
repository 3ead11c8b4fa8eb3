// The distributed runtime in one process over LCM memq://: the real learner and actor
// nodes, the real codec and LcmBus, the real MuJoCo point2d task. Fixed seeds; learning
// tolerance: under a tenth of a random policy's final distance (as tdm-train's test).

#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

#include <gtest/gtest.h>

#include "actor/mujoco/tasks.h"
#include "apps/embedded.h"
#include "bad_batches.h"
#include "common/proto/config_io.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/lcm_bus.h"
#include "lcmtypes/weights.h"
#include "learner/run/checkpoint_io.h"
#include "planner/node/planner_node.h"

namespace tdm::learner {
namespace {

// A Bus that forwards to another and can drop chosen outgoing messages (lost packets).
class LossyBus : public common::Bus {
 public:
  explicit LossyBus(common::Bus* inner) : inner_(inner) {}
  Status Publish(std::string_view channel, const std::vector<uint8_t>& bytes) override {
    if (drop && drop(channel, bytes)) {
      ++dropped;
      return OkStatus();
    }
    return inner_->Publish(channel, bytes);
  }
  Result<common::Subscription> Subscribe(std::string_view channel, Handler handler) override {
    return inner_->Subscribe(channel, std::move(handler));
  }
  Result<int> HandleFor(std::chrono::milliseconds timeout) override { return inner_->HandleFor(timeout); }

  std::function<bool(std::string_view, const std::vector<uint8_t>&)> drop;
  int dropped = 0;

 private:
  common::Bus* inner_;
};

class EmbeddedRun : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() / ("tdm_embedded_test_" + std::to_string(::getpid()));
    auto config = common::LoadConfigFile(std::string(TDM_SOURCE_DIR) + "/deploy/configs/point2d.pbtxt",
                                         {"run.output_dir=" + dir_.string()}, actor::TaskNames());
    ASSERT_TRUE(config.ok()) << config.status().ToString();
    config_ = *config;
    auto bus = wire::LcmBus::Create("memq://", &bus_drops_);
    ASSERT_TRUE(bus.ok()) << bus.status().ToString();
    lcm_ = std::move(bus).value();
    bus_ = std::make_unique<LossyBus>(lcm_.get());
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }

  Result<std::unique_ptr<LearnerNode>> CreateLearner(bool resume = false) {
    LearnerNodeOptions options;
    options.run_id = "test-run";
    // every Tick runs all the updates due: which weights an actor acts on then depends on the
    // update count, not on how fast this machine does them (the learning bars hold on any)
    options.max_tick_s = 1e9;
    options.run_dir = (dir_ / config_.run.name).string();
    options.config_text = common::ToText(config_);
    options.resume = resume;
    auto spec_env = std::move(actor::MakeTask("point2d", config_.task.horizon)).value();
    return LearnerNode::Create(config_, spec_env->spec(), options,
                               std::move(actor::MakeTask("point2d", config_.task.horizon)).value(), bus_.get());
  }
  std::unique_ptr<LearnerNode> MakeLearner(bool resume = false) {
    auto learner = CreateLearner(resume);
    EXPECT_TRUE(learner.ok()) << learner.status().ToString();
    return std::move(learner).value();
  }
  std::unique_ptr<actor::ActorNode> MakeActor(int id, int max_batch = 200, int steps_per_tick = 25,
                                              double resend_bytes_per_s = 16e6) {
    actor::ActorNodeOptions options;
    options.resend_bytes_per_s = resend_bytes_per_s;
    options.actor_id = id;
    options.run_id = "test-run";
    options.seed = 100 + id;
    options.max_batch_transitions = max_batch;
    options.steps_per_tick = steps_per_tick;
    auto actor = actor::ActorNode::Create(
        config_, options, std::move(actor::MakeTask("point2d", config_.task.horizon)).value(), bus_.get());
    EXPECT_TRUE(actor.ok()) << actor.status().ToString();
    return std::move(actor).value();
  }
  static std::function<bool()> Within(double seconds) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    return [deadline] { return std::chrono::steady_clock::now() > deadline; };
  }

  std::filesystem::path dir_;
  common::ExperimentConfig config_;
  common::DropCounters bus_drops_;
  std::unique_ptr<wire::LcmBus> lcm_;
  std::unique_ptr<LossyBus> bus_;
};

TEST_F(EmbeddedRun, LearnerAndThreeActorsLearnPoint2d) {
  auto learner = MakeLearner();
  std::vector<std::unique_ptr<actor::ActorNode>> actors;
  for (int i = 0; i < 3; ++i) actors.push_back(MakeActor(i));
  std::vector<actor::ActorNode*> ptrs;
  for (auto& a : actors) ptrs.push_back(a.get());
  ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), ptrs, Within(120)).ok());
  ASSERT_TRUE(learner->done());

  // it learned (a random policy ends ~0.91 away on point2d; tdm-train reaches ~0.01)
  ASSERT_FALSE(learner->rows().empty());
  EXPECT_LT(learner->rows().back().final_distance_mean, 0.09);
  // every step an actor took reached the replay; the ratio held
  int64_t actor_steps = 0, actor_episodes = 0;
  for (auto& a : actors) {
    actor_steps += a->counters().env_steps;
    actor_episodes += a->counters().episodes;
    EXPECT_GT(a->counters().env_steps, 0) << "every actor contributed";
    EXPECT_EQ(a->drops().Total(), 0) << a->drops().Summary();
  }
  EXPECT_EQ(learner->counters().steps_received, actor_steps);
  EXPECT_EQ(learner->counters().episodes_stored, actor_episodes);
  EXPECT_EQ(learner->replay().total_inserted(), actor_steps);
  EXPECT_EQ(learner->drops().Total(), 0) << learner->drops().Summary();
  EXPECT_EQ(learner->learner().counters().updates, learner->target_updates());
  // overshoot past the budget is at most one episode per actor
  EXPECT_GE(actor_steps, config_.run.env_steps);
  EXPECT_LE(actor_steps, config_.run.env_steps + 3 * config_.task.horizon);
}

// Actors exploring through the planner service (eq. 8; point2d has no free goal dims, so the
// single candidate is the task goal and the plans equal the policy's): it learns as direct does.
TEST_F(EmbeddedRun, ActorsPlanThroughThePlannerService) {
  config_.control.mode = common::PlanMode::kGoalSampling;
  config_.control.use_planner_service = true;
  config_.control.plan_timeout_ms = 500;  // generous: this test is about the path, not the latency
  config_.planner.threads = 1;
  auto learner = MakeLearner();
  auto actor_a = MakeActor(0), actor_b = MakeActor(1);
  planner::PlannerNodeOptions options;
  options.run_id = "test-run";
  auto spec_env = std::move(actor::MakeTask("point2d", config_.task.horizon)).value();
  auto planner = planner::PlannerNode::Create(config_, spec_env->spec(), options, bus_.get());
  ASSERT_TRUE(planner.ok()) << planner.status().ToString();
  ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {actor_a.get(), actor_b.get()}, Within(120), [&] {
                (*planner)->Tick();
              }).ok());
  ASSERT_TRUE(learner->done());
  EXPECT_LT(learner->rows().back().final_distance_mean, 0.09);
  for (auto* a : {actor_a.get(), actor_b.get()}) {
    const actor::RemotePlannerCounters& c = a->remote_planner()->counters();
    EXPECT_EQ(c.plans, a->counters().env_steps) << "every step was planned";
    EXPECT_EQ(c.fallbacks(), 0);
    EXPECT_EQ(a->drops().Total(), 0) << a->drops().Summary();
  }
  EXPECT_EQ((*planner)->counters().replies_ok, actor_a->counters().env_steps + actor_b->counters().env_steps);
  EXPECT_GT((*planner)->weights_version(), 0);
  EXPECT_EQ((*planner)->drops().Total(), 0) << (*planner)->drops().Summary();
}

// The model-based baseline in the distributed runtime: the actors act uniformly while no model
// exists (the first 20 episodes, its normalisation), the learner trains the dynamics model and
// publishes it as network "dynamics", the planner service plans through it (512 x 15 random
// shooting) and the actors explore with those plans. Tolerance: tdm-train's model-based run
// on point2d ends at 0.03-0.04 after 2000 steps; a random policy ends ~0.91-1.3 away.
TEST_F(EmbeddedRun, ModelBasedTrainsThroughThePlannerService) {
  auto overlay = common::LoadConfigFiles({std::string(TDM_SOURCE_DIR) + "/deploy/configs/point2d.pbtxt",
                                          std::string(TDM_SOURCE_DIR) + "/deploy/configs/algorithms/model_based.pbtxt"},
                                         {"run.output_dir=" + dir_.string(), "control.use_planner_service=true",
                                          "control.plan_timeout_ms=500", "planner.threads=1", "run.env_steps=2000"},
                                         actor::TaskNames());
  ASSERT_TRUE(overlay.ok()) << overlay.status().ToString();
  config_ = *overlay;
  auto learner = MakeLearner();
  auto actor = MakeActor(0);
  planner::PlannerNodeOptions options;
  options.run_id = "test-run";
  auto spec_env = std::move(actor::MakeTask("point2d", config_.task.horizon)).value();
  auto planner = planner::PlannerNode::Create(config_, spec_env->spec(), options, bus_.get());
  ASSERT_TRUE(planner.ok()) << planner.status().ToString();
  ASSERT_TRUE(
      apps::RunEmbedded(bus_.get(), learner.get(), {actor.get()}, Within(120), [&] { (*planner)->Tick(); }).ok());
  ASSERT_TRUE(learner->done());
  ASSERT_NE(learner->dynamics(), nullptr);
  EXPECT_TRUE(learner->dynamics()->has_stats());
  // one update per env step after the normalisation episodes, none before (as tdm-train)
  const int64_t normalization_steps = 20 * config_.task.horizon;
  EXPECT_EQ(learner->Updates(), config_.run.env_steps - normalization_steps);
  EXPECT_EQ(learner->Updates(), learner->target_updates());
  std::printf("model-based, distributed: final distance %.4f\n", learner->rows().back().final_distance_mean);
  EXPECT_LT(learner->rows().back().final_distance_mean, 0.1);
  // the planner had the model and planned most steps; the uniform fallback covered the rest
  const actor::RemotePlannerCounters& c = actor->remote_planner()->counters();
  EXPECT_GT((*planner)->weights_version(), 0);
  EXPECT_GT((*planner)->counters().weights_applied, 0);
  EXPECT_GE(c.fallback_status, normalization_steps) << "the normalisation episodes were not the planner's";
  EXPECT_GT(c.plans, config_.run.env_steps / 2);
  EXPECT_EQ(c.plans + c.fallbacks(), actor->counters().env_steps);
  EXPECT_EQ(learner->drops().Total(), 0) << learner->drops().Summary();
  EXPECT_EQ((*planner)->drops().Total(), 0) << (*planner)->drops().Summary();

  // a resumed model-based run keeps its model and normalisation and goes on to a larger budget
  learner.reset();
  config_.run.env_steps = 2500;
  auto resumed = MakeLearner(/*resume=*/true);
  ASSERT_NE(resumed, nullptr);
  EXPECT_TRUE(resumed->dynamics()->has_stats());
  EXPECT_EQ(resumed->Updates(), 2000 - normalization_steps);
}

// A model-based learner needs the planner service: its actors cannot plan in process.
TEST_F(EmbeddedRun, ModelBasedWithoutThePlannerServiceIsRefused) {
  auto overlay = common::LoadConfigFiles({std::string(TDM_SOURCE_DIR) + "/deploy/configs/point2d.pbtxt",
                                          std::string(TDM_SOURCE_DIR) + "/deploy/configs/algorithms/model_based.pbtxt"},
                                         {"run.output_dir=" + dir_.string()}, actor::TaskNames());
  ASSERT_TRUE(overlay.ok()) << overlay.status().ToString();
  config_ = *overlay;
  auto learner = CreateLearner();
  ASSERT_FALSE(learner.ok());
  EXPECT_NE(learner.status().message().find("use_planner_service false with algorithm MODEL_BASED"), std::string::npos)
      << learner.status().message();
}

// The input normalisation needs a random-action phase that only tdm-train has: a distributed or
// embedded learner refuses the config at the start, naming the field, rather than train networks
// its actors would run on other inputs.
TEST_F(EmbeddedRun, InputNormalizationIsRefusedOutsideTdmTrain) {
  config_.optim.input_normalization_episodes = 20;
  auto learner = CreateLearner();
  ASSERT_FALSE(learner.ok());
  EXPECT_NE(learner.status().message().find("optim.input_normalization_episodes: 20 (expected 0 in a distributed"),
            std::string::npos)
      << learner.status().message();
}

// No planner at all: every missing reply falls back to the policy and is counted; after three
// timeouts the actor stops asking for a second at a time, and the run completes and learns.
TEST_F(EmbeddedRun, WithoutAPlannerActorsFallBackToThePolicy) {
  config_.run.env_steps = 2500;  // point2d's critic learns alone for the first 1000
  config_.control.mode = common::PlanMode::kGoalSampling;
  config_.control.use_planner_service = true;
  config_.control.plan_timeout_ms = 5;
  auto learner = MakeLearner();
  auto actor = MakeActor(0);
  ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {actor.get()}, Within(120)).ok());
  ASSERT_TRUE(learner->done());
  const actor::RemotePlannerCounters& c = actor->remote_planner()->counters();
  EXPECT_EQ(c.plans, 0);
  EXPECT_GE(c.fallback_timeout, 3);
  EXPECT_GT(c.fallback_skipped, 0);
  EXPECT_EQ(c.fallbacks(), actor->counters().env_steps);
  EXPECT_NE(actor->remote_planner()->last_error().find("no reply"), std::string::npos);
  // it still learns: 0.065-0.078 on a quiet machine, 0.200 once beside three one-core
  // experiments (the actor then acts on staler weights); the bar leaves room for that
  std::printf("final distance with every step on the policy: %.3f\n", learner->rows().back().final_distance_mean);
  EXPECT_LT(learner->rows().back().final_distance_mean, 0.25);
}

// optim.min_replay_size in the distributed runtime: the node's updates wait until the replay
// holds that many transitions (whole 25-step episodes: exactly 500 here), then run I per stored
// step, as tdm-train's do.
TEST_F(EmbeddedRun, TheLearnersUpdatesWaitForTheMinimumReplaySize) {
  config_.run.env_steps = 1000;
  config_.eval.every_env_steps = 250;
  config_.optim.min_replay_size = 500;
  auto learner = MakeLearner();
  auto actor = MakeActor(0);
  ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {actor.get()}, Within(120)).ok());
  ASSERT_TRUE(learner->done());
  const int64_t stored = learner->replay().total_inserted();
  ASSERT_GE(stored, 1000);
  EXPECT_EQ(learner->Updates(), config_.updates_per_env_step * (stored - 500));
  for (const EvalRow& row : learner->rows()) {
    if (row.env_steps <= 500) {
      EXPECT_EQ(row.updates, 0) << "at " << row.env_steps << " env steps";
    }
  }
}

// The one replay snapshot in a run folder (replay.<inserted>.snapshot); "" if there is not
// exactly one.
std::filesystem::path OnlySnapshot(const std::filesystem::path& run_dir) {
  std::vector<std::filesystem::path> found;
  for (const auto& entry : std::filesystem::directory_iterator(run_dir)) {
    if (IsReplaySnapshotName(entry.path().filename().string())) found.push_back(entry.path());
  }
  EXPECT_EQ(found.size(), 1u) << "replay snapshots in " << run_dir;
  return found.size() == 1 ? found.front() : std::filesystem::path();
}

// A learner resumes only its own run: the same config (up to the budget) and the replay
// snapshot written with its checkpoint. Anything else is refused by name, and a refused resume
// leaves the run's files alone.
TEST_F(EmbeddedRun, TheLearnerResumesOnlyItsOwnRun) {
  config_.run.env_steps = 200;
  config_.eval.every_env_steps = 100;
  config_.eval.episodes = 2;
  const auto run_dir = dir_ / config_.run.name;
  {
    auto learner = MakeLearner();
    auto actor = MakeActor(0);
    ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {actor.get()}, Within(60)).ok());
    ASSERT_TRUE(learner->done());
  }
  std::filesystem::copy_file(OnlySnapshot(run_dir), dir_ / "old.snapshot");
  config_.run.env_steps = 300;  // may change
  // a new bus, as after a restart: memq would hand the new actor the finished learner's stop
  bus_.reset();
  lcm_ = std::move(wire::LcmBus::Create("memq://", &bus_drops_)).value();
  bus_ = std::make_unique<LossyBus>(lcm_.get());
  {
    auto learner = MakeLearner(/*resume=*/true);
    auto actor = MakeActor(0);
    ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {actor.get()}, Within(60)).ok());
    ASSERT_TRUE(learner->done());
    EXPECT_GE(learner->counters().steps_received, 300);
  }
  const std::string kept_config = [&] {
    std::ifstream in(run_dir / "config.pbtxt");
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }();
  EXPECT_EQ(kept_config, common::ToText(config_));
  config_.run.env_steps = 400;

  // another config
  common::ExperimentConfig own = config_;
  config_.optim.policy_lr = 5e-4;
  auto differs = CreateLearner(/*resume=*/true);
  ASSERT_FALSE(differs.ok());
  EXPECT_EQ(differs.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(differs.status().message().find("policy_lr: 0.0005"), std::string::npos) << differs.status().message();
  config_ = own;
  std::ifstream in(run_dir / "config.pbtxt");
  EXPECT_EQ(std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>()), kept_config)
      << "a refused resume must leave the run's config alone";

  // a snapshot from an earlier checkpoint
  const std::filesystem::path own_snapshot = OnlySnapshot(run_dir);
  std::filesystem::copy_file(own_snapshot, dir_ / "own.snapshot");
  std::filesystem::copy_file(dir_ / "old.snapshot", own_snapshot, std::filesystem::copy_options::overwrite_existing);
  auto stale = CreateLearner(/*resume=*/true);
  ASSERT_FALSE(stale.ok());
  EXPECT_EQ(stale.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(stale.status().message().find("expected"), std::string::npos) << stale.status().message();

  // no snapshot at all, where the checkpoint was written with one
  std::filesystem::remove(own_snapshot);
  auto missing = CreateLearner(/*resume=*/true);
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(missing.status().message().find("is missing"), std::string::npos) << missing.status().message();

  // its own snapshot back: accepted
  std::filesystem::copy_file(dir_ / "own.snapshot", own_snapshot);
  auto again = CreateLearner(/*resume=*/true);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  EXPECT_GT((*again)->replay().total_inserted(), 200) << "the second leg's data is restored too";
}

TEST_F(EmbeddedRun, BadMessagesAreDroppedCountedAndTheRunGoesOn) {
  config_.run.env_steps = 600;
  auto learner = MakeLearner();
  auto actor = MakeActor(0);
  bool injected = false;
  auto inject = [&] {
    if (injected || actor->policy_version() < 1) return;  // once the actor follows trained weights
    injected = true;
    for (const auto& [reason, bytes] : testing::BadTransitionBatches("test-run")) {
      (void)lcm_->Publish(wire::kTransitionsChannel, bytes);
    }
    // stale weights (version 0 < the version the actor has applied), and weights of the
    // wrong size
    const int64_t n = learner->learner().policy().num_params();
    const wire::Identity intruder{"test-run", "intruder"};
    for (const auto& chunk :
         wire::ChunkWeights("policy", 0, Eigen::VectorXf::Zero(n), intruder, learner->incarnation())) {
      (void)lcm_->Publish(wire::kWeightsChannel, wire::Encode(chunk));
    }
    // and a newer version from a learner older than ours
    for (const auto& chunk : wire::ChunkWeights("policy", 1 << 30, Eigen::VectorXf::Zero(n), intruder, 1)) {
      (void)lcm_->Publish(wire::kWeightsChannel, wire::Encode(chunk));
    }
    for (const auto& chunk : wire::ChunkWeights("policy", actor->policy_version() + 100000, Eigen::VectorXf::Zero(10),
                                                wire::Identity{"test-run", "intruder"})) {
      (void)lcm_->Publish(wire::kWeightsChannel, wire::Encode(chunk));
    }
  };
  ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {actor.get()}, Within(60), inject).ok());
  ASSERT_TRUE(injected);
  EXPECT_TRUE(learner->done());
  const std::string channel = wire::kTransitionsChannel;
  EXPECT_EQ(learner->drops().Get(channel, "run_id"), 1) << learner->drops().Summary();
  EXPECT_EQ(learner->drops().Get(channel, "decode_failed"), 1) << learner->drops().Summary();
  EXPECT_EQ(learner->drops().Get(channel, "dims"), 1) << learner->drops().Summary();
  EXPECT_EQ(learner->drops().Get(channel, "non_finite"), 1) << learner->drops().Summary();
  EXPECT_EQ(actor->drops().Get(wire::kWeightsChannel, "stale"), 1) << actor->drops().Summary();
  EXPECT_EQ(actor->drops().Get(wire::kWeightsChannel, "dims"), 1) << actor->drops().Summary();
  EXPECT_EQ(actor->drops().Get(wire::kWeightsChannel, "stale_incarnation"), 1) << actor->drops().Summary();
  // the real data was untouched by all that
  EXPECT_EQ(learner->counters().steps_received, actor->counters().env_steps);
}

// What a key holder gone wrong (a buggy or compromised node: signed, so past the AuthBus) used
// to latch, freeze or crash, tried against a live learner and actor: each is dropped or
// bounded and counted, and the run reaches its budget.
//  - weights from a newer "learner" with a NaN: the actor keeps following the real learner (it
//    used to record the incarnation first and freeze for good);
//  - a whole, finite version from a learner "started" in the future (incarnation INT64_MAX - 1),
//    which used to be adopted and silence the real learner for good;
//  - 40 resend requests for [0, INT64_MAX] in one control: one pass over the ring (it used to
//    spin for ever), each batch once;
//  - batches from 300 actor ids: streams capped at 256, the rest counted;
//  - an episode that never ends: cut at the task horizon, counted;
//  - a control with step_budget INT64_MAX: dropped by the actor as implausible;
//  - an episode with a finite observation of 1e30: refused whole as out of bounds.
TEST_F(EmbeddedRun, AKeyHoldersBadValuesNeitherLatchNorFreeze) {
  config_.run.env_steps = 800;
  auto learner = MakeLearner();
  auto actor = MakeActor(0);
  const int64_t n = learner->learner().policy().num_params();
  const wire::Identity insider{"test-run", "learner"};
  const int64_t latest = std::numeric_limits<int64_t>::max();
  int64_t version_at_attack = -1, sent_at_attack = -1;
  bool attacked = false;
  auto attack = [&] {
    if (attacked || actor->policy_version() < 1) return;
    attacked = true;
    version_at_attack = actor->policy_version();
    Eigen::VectorXf nan = learner->learner().policy().params();
    nan[0] = std::numeric_limits<float>::quiet_NaN();
    for (const auto& chunk : wire::ChunkWeights("policy", latest, nan, insider, learner->incarnation() + 1)) {
      (void)lcm_->Publish(wire::kWeightsChannel, wire::Encode(chunk));
    }
    const Eigen::VectorXf plausible = Eigen::VectorXf::Constant(n, 0.01f);
    for (const auto& chunk : wire::ChunkWeights("policy", latest, plausible, insider, latest - 1)) {
      (void)lcm_->Publish(wire::kWeightsChannel, wire::Encode(chunk));
    }
    lcmt_learner_control control{};
    wire::StampHeader(insider, &control);
    control.step_budget = learner->step_budget();
    control.env_steps_received = learner->counters().steps_received;
    // the whole ring asked for 40 times over in one message: each batch goes out once
    sent_at_attack = actor->counters().batches_sent;
    control.num_resend = 40;
    control.resend_actor.assign(40, 0);
    control.resend_incarnation.assign(40, actor->incarnation());
    control.resend_first_seq.assign(40, 0);
    control.resend_last_seq.assign(40, latest);
    (void)lcm_->Publish(wire::kControlChannel, wire::Encode(control));
    // a budget no learner of this run can give: it would switch the rate limiter off
    lcmt_learner_control open = control;
    open.num_resend = 0;
    open.resend_actor.clear();
    open.resend_incarnation.clear();
    open.resend_first_seq.clear();
    open.resend_last_seq.clear();
    open.step_budget = latest;
    (void)lcm_->Publish(wire::kControlChannel, wire::Encode(open));
    // a whole, finite episode of actor 0's shape far outside point2d's arena
    {
      auto batches = testing::BadTransitionBatches("test-run");
      lcmt_transition_batch b;
      ASSERT_GE(b.decode(batches.back().second.data(), 0, static_cast<int>(batches.back().second.size())), 0);
      b.actor_id = 2000;
      b.incarnation = learner->incarnation() + 1;
      b.observation[0][1] = 0.0f;  // the NaN that batch was made with
      b.observation[0][0] = 1e30f;
      b.truncated = {true};
      (void)lcm_->Publish(wire::kTransitionsChannel, wire::Encode(b));
    }
    for (int id = 1000; id < 1300; ++id) {
      auto batches = testing::BadTransitionBatches("test-run");
      lcmt_transition_batch b;
      ASSERT_GE(b.decode(batches.back().second.data(), 0, static_cast<int>(batches.back().second.size())), 0);
      b.actor_id = id;
      b.incarnation = learner->incarnation() + 1;
      b.observation[0][1] = 0.0f;
      b.truncated = {false};
      b.truncation_reason = {""};
      (void)lcm_->Publish(wire::kTransitionsChannel, wire::Encode(b));
      if (id == 1000) {  // and actor 1000's episode goes on past the horizon
        for (int t = 1; t <= config_.task.horizon + 5; ++t) {
          b.seq = t;
          b.step_index = {t};
          (void)lcm_->Publish(wire::kTransitionsChannel, wire::Encode(b));
        }
      }
    }
  };
  const auto start = std::chrono::steady_clock::now();
  ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {actor.get()}, Within(90), attack).ok());
  ASSERT_TRUE(attacked);
  EXPECT_TRUE(learner->done()) << "the run reached its budget";
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(60));
  EXPECT_GT(actor->policy_version(), version_at_attack) << "the actor still follows the real learner";
  EXPECT_EQ(actor->drops().Get(wire::kWeightsChannel, "non_finite"), 1) << actor->drops().Summary();
  EXPECT_EQ(actor->drops().Get(wire::kWeightsChannel, "implausible_incarnation"), 1) << actor->drops().Summary();
  EXPECT_EQ(actor->drops().Get(wire::kWeightsChannel, "stale_incarnation"), 0) << actor->drops().Summary();
  // one pass over what the ring held (a few tail re-sends besides), not 40
  EXPECT_LE(actor->counters().batches_resent, std::min<int64_t>(sent_at_attack, 256) + 10);
  const std::string channel = wire::kTransitionsChannel;
  EXPECT_GE(learner->drops().Get(channel, "too_many_actors"), 1) << learner->drops().Summary();
  EXPECT_EQ(learner->drops().Get(channel, "episode_too_long"), 1) << learner->drops().Summary();
  EXPECT_EQ(learner->drops().Get(channel, "out_of_bounds"), 1) << learner->drops().Summary();
  EXPECT_EQ(actor->drops().Get(wire::kControlChannel, "implausible_budget"), 1) << actor->drops().Summary();
  // the budget held: the actor stepped no further than the run and one episode past it
  const int horizon = std::move(actor::MakeTask("point2d", 0)).value()->spec().horizon;
  EXPECT_LE(actor->counters().env_steps, config_.run.env_steps + horizon);
  // and only stored steps counted toward the run: it ended with its budget of real data
  EXPECT_GE(learner->counters().steps_stored, config_.run.env_steps);
}

// Re-sends have a byte budget: an actor allowed 2 KB/s of re-sends answers a storm of resend
// requests for its whole ring with about that much, counts the rest as resend_budget, and the
// run still completes (what was not re-sent is asked for again).
TEST_F(EmbeddedRun, ReSendsStayWithinTheirByteBudget) {
  config_.run.env_steps = 400;
  auto learner = MakeLearner();
  auto actor = MakeActor(0, 200, 25, /*resend_bytes_per_s=*/2000);
  const wire::Identity insider{"test-run", "learner"};
  int storms = 0;
  auto storm = [&] {
    if (actor->counters().batches_sent < 4 || storms >= 20) return;
    ++storms;
    lcmt_learner_control control{};
    wire::StampHeader(insider, &control);
    control.step_budget = learner->step_budget();
    control.env_steps_received = learner->counters().steps_received;
    control.num_resend = 1;
    control.resend_actor = {0};
    control.resend_incarnation = {actor->incarnation()};
    control.resend_first_seq = {0};
    control.resend_last_seq = {std::numeric_limits<int64_t>::max()};
    (void)lcm_->Publish(wire::kControlChannel, wire::Encode(control));
  };
  const auto start = std::chrono::steady_clock::now();
  ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {actor.get()}, Within(60), storm).ok());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_TRUE(learner->done());
  // one storm per tick once 4 batches are out, at most 20: how many fit depends on the speed
  // of the run, not on the budget
  EXPECT_GE(storms, 5);
  EXPECT_GE(actor->drops().Get(wire::kControlChannel, "resend_budget"), 1) << actor->drops().Summary();
  // a point2d batch of one 25-step episode is ~1.5 KB: 2 KB/s, with a 1 s burst, allows about
  // (1 + seconds) * 2000 bytes of re-sends
  EXPECT_LE(actor->counters().batches_resent, static_cast<int64_t>((1 + seconds) * 2000 / 1000) + 1);
}

TEST_F(EmbeddedRun, LostBatchesAreResentAndRecovered) {
  config_.run.env_steps = 800;
  auto learner = MakeLearner();
  auto actor = MakeActor(0, /*max_batch=*/10);
  int seen = 0;
  bus_->drop = [&](std::string_view channel, const std::vector<uint8_t>&) {
    // lose every 7th first-time transition batch on the way out
    return channel == wire::kTransitionsChannel && ++seen % 7 == 3 && actor->counters().batches_resent < 1000;
  };
  ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {actor.get()}, Within(60)).ok());
  EXPECT_TRUE(learner->done());
  EXPECT_GT(bus_->dropped, 0);
  EXPECT_GT(learner->counters().resend_requests, 0);
  EXPECT_GT(learner->counters().batches_recovered, 0);
  EXPECT_EQ(learner->counters().batches_lost, 0);
  EXPECT_EQ(learner->counters().transitions_dropped, 0);
  EXPECT_EQ(learner->replay().total_inserted(), actor->counters().env_steps);
}

TEST_F(EmbeddedRun, LostLastBatchIsResentWithoutALaterOneToRevealTheGap) {
  config_.run.env_steps = 200;
  auto learner = MakeLearner();
  auto actor = MakeActor(0);
  // lose the very last batch of the run the first time it is sent
  bus_->drop = [&](std::string_view channel, const std::vector<uint8_t>&) {
    return channel == wire::kTransitionsChannel && actor->counters().env_steps >= 200 &&
           actor->counters().batches_resent == 0;
  };
  ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {actor.get()}, Within(30)).ok());
  EXPECT_TRUE(learner->done());
  EXPECT_GE(bus_->dropped, 1);  // the tail of the run (one episode, or two with the overshoot)
  EXPECT_GE(actor->counters().batches_resent, 1);
  EXPECT_EQ(learner->replay().total_inserted(), actor->counters().env_steps);
}

// An earlier run's stop, replayed (same key and run id) to a new run's actor before its
// learner has heard it, does not end it: the stop lists another actor process. The new run's
// own stop, which lists it, does.
TEST_F(EmbeddedRun, AnEarlierRunsStopDoesNotEndTheNextRunsActor) {
  config_.run.env_steps = 300;
  std::vector<uint8_t> old_stop;
  bus_->drop = [&](std::string_view channel, const std::vector<uint8_t>& bytes) {
    if (channel == wire::kControlChannel) {
      std::string reason;
      auto control = wire::DecodeLearnerControl(bytes.data(), bytes.size(), "test-run", &reason);
      if (control.ok() && control->stop) old_stop = bytes;
    }
    return false;
  };
  {
    auto learner = MakeLearner();
    auto actor = MakeActor(0);
    ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {actor.get()}, Within(60)).ok());
    ASSERT_TRUE(learner->done());
    ASSERT_TRUE(actor->stopped());
  }
  ASSERT_FALSE(old_stop.empty()) << "the first run sent a stop";
  bus_->drop = nullptr;

  config_.run.name = "second";
  auto actor = MakeActor(0);
  ASSERT_TRUE(lcm_->Publish(wire::kControlChannel, old_stop).ok());
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(lcm_->HandleFor(std::chrono::milliseconds(1)).ok());
  EXPECT_FALSE(actor->stopped()) << "an earlier run's stop";
  // (the first run's last stops may still be queued too: they are as old)
  EXPECT_GE(actor->drops().Get(wire::kControlChannel, "stop_not_for_this_actor"), 1) << actor->drops().Summary();
  auto learner = MakeLearner();
  ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {actor.get()}, Within(60)).ok());
  EXPECT_TRUE(learner->done());
  EXPECT_TRUE(actor->stopped()) << "its own run's stop lists it";
}

TEST_F(EmbeddedRun, RestartedActorIsRecognisedAndItsPartialEpisodeDiscarded) {
  config_.run.env_steps = 800;
  auto learner = MakeLearner();
  auto first = MakeActor(0, /*max_batch=*/10, /*steps_per_tick=*/1);  // 25-step episodes: 3 batches
  // lose the last batch of the 5th episode, then "kill" the actor before it can resend:
  // the learner holds 20 steps of an episode that will never finish
  int batches = 0;
  bool killed = false;
  bus_->drop = [&](std::string_view channel, const std::vector<uint8_t>&) {
    if (channel != wire::kTransitionsChannel || killed) return false;
    if (++batches == 15) {
      killed = true;
      return true;
    }
    return false;
  };
  ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {first.get()}, [&] { return killed; }).ok());
  ASSERT_TRUE(killed);
  const int64_t first_steps = first->counters().env_steps;
  first.reset();
  auto second = MakeActor(0, /*max_batch=*/10);
  ASSERT_NE(second->incarnation(), 0);
  ASSERT_TRUE(apps::RunEmbedded(bus_.get(), learner.get(), {second.get()}, Within(60)).ok());
  EXPECT_TRUE(learner->done());
  EXPECT_EQ(learner->drops().Get(wire::kTransitionsChannel, "actor_restart"), 1) << learner->drops().Summary();
  EXPECT_EQ(learner->counters().transitions_dropped, 20);
  // every accepted step is in the replay or counted as dropped
  EXPECT_EQ(learner->counters().steps_received,
            learner->replay().total_inserted() + learner->counters().transitions_dropped);
  // the lost batch (5 steps) never reached the learner; everything else did
  EXPECT_EQ(learner->counters().steps_received, first_steps - 5 + second->counters().env_steps);
}

}  // namespace
}  // namespace tdm::learner
