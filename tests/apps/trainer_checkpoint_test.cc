// Checkpoints and resume of tdm-train: what a checkpoint restores, what it refuses, and a
// resumed run equal to the uninterrupted one (the real point2d task and deploy config).

#include "apps/trainer.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>

#include <gtest/gtest.h>

#include "actor/mujoco/tasks.h"
#include "apps/trained_run.h"
#include "common/gemm.h"
#include "common/proto/checkpoint.pb.h"
#include "common/proto/config_io.h"
#include "learner/run/checkpoint_io.h"
#include "learner/run/progress.h"
#include "trainer_test_util.h"

namespace tdm::apps {

using learner::CheckpointExtras;
using learner::DynamicsLearner;
using learner::EvalRow;
using learner::ReadCheckpoint;
using learner::ReadProgressCsv;
using learner::TdmLearner;
using learner::WriteCheckpoint;
using trainer_testing::MakeTrainer;
using trainer_testing::Point2dConfig;
using trainer_testing::TrainerTest;
namespace {

// Row i of a resumed run against the same row of the uninterrupted one: the counters exactly,
// the evaluation and the update statistics to the csv's 6 digits (rows before the resume were
// read back from it); a column with no value (NaN) must have none in both.
void ExpectSameRow(const EvalRow& a, const EvalRow& b, size_t i) {
  EXPECT_EQ(a.env_steps, b.env_steps) << "row " << i;
  EXPECT_EQ(a.updates, b.updates) << "row " << i;
  EXPECT_EQ(a.episodes, b.episodes) << "row " << i;
  EXPECT_EQ(a.replay_size, b.replay_size) << "row " << i;
  EXPECT_NEAR(a.final_distance_mean, b.final_distance_mean, 1e-6) << "row " << i;
  EXPECT_NEAR(a.critic_loss, b.critic_loss, 5e-6 * std::abs(a.critic_loss)) << "row " << i;
  EXPECT_NEAR(a.q_mean, b.q_mean, 5e-6 * std::abs(a.q_mean)) << "row " << i;
  for (auto [x, y] :
       {std::pair{a.q_min, b.q_min}, std::pair{a.critic_grad_norm, b.critic_grad_norm},
        std::pair{a.policy_grad_norm, b.policy_grad_norm}, std::pair{a.pre_tanh_saturated, b.pre_tanh_saturated},
        std::pair{a.replay_age_mean, b.replay_age_mean}, std::pair{a.tau_mean, b.tau_mean},
        std::pair{a.late_distance_mean, b.late_distance_mean}}) {
    if (std::isnan(x)) {
      EXPECT_TRUE(std::isnan(y)) << "row " << i;
    } else {
      EXPECT_NEAR(x, y, 1e-5 * std::abs(x)) << "row " << i;
    }
  }
}

// `config` (run.name N) run straight to 400 env steps as N_straight, and as N_legs in two legs:
// 200 steps, then --resume to 400; evaluations and checkpoints every 100. Nulls if a leg fails.
std::pair<std::unique_ptr<Trainer>, std::unique_ptr<Trainer>> StraightAndInTwoLegs(common::ExperimentConfig config) {
  const std::string name = config.run.name;
  config.eval.every_env_steps = 100;
  config.run.checkpoint_every_env_steps = 100;
  config.run.env_steps = 400;
  config.run.name = name + "_straight";
  auto straight = MakeTrainer(config);
  const Status straight_status = straight->Run();
  EXPECT_TRUE(straight_status.ok()) << straight_status.ToString();
  config.run.name = name + "_legs";
  config.run.env_steps = 200;
  const Status first = MakeTrainer(config)->Run();
  EXPECT_TRUE(first.ok()) << first.ToString();
  config.run.env_steps = 400;
  auto resumed = MakeTrainer(config);
  const Status second = resumed->Run(/*resume=*/true);
  EXPECT_TRUE(second.ok()) << second.ToString();
  if (!straight_status.ok() || !first.ok() || !second.ok()) return {nullptr, nullptr};
  return {std::move(straight), std::move(resumed)};
}

TEST_F(TrainerTest, CheckpointRestoresNetworksOptimizerAndCounters) {
  common::ExperimentConfig config = Point2dConfig(dir_.string(), "ckpt");
  config.run.env_steps = 300;
  auto trainer = MakeTrainer(config);
  ASSERT_TRUE(trainer->Run().ok());
  const std::string path = (dir_ / "ckpt" / "checkpoint.pb").string();

  common::Rng rng(77);
  auto env = std::move(actor::MakeTask("point2d", 25)).value();
  auto fresh = std::move(TdmLearner::Create(env->spec(), config, rng)).value();
  CheckpointExtras extras;
  ASSERT_TRUE(ReadCheckpoint(path, fresh.get(), &extras).ok());
  const TdmLearner& trained = trainer->learner();
  EXPECT_EQ(fresh->policy().params(), trained.policy().params());
  EXPECT_EQ(fresh->target_critic().params(), trained.target_critic().params());
  EXPECT_EQ(fresh->critic_optimizer().v(), trained.critic_optimizer().v());
  EXPECT_EQ(fresh->critic_optimizer().step_count(), trained.critic_optimizer().step_count());
  EXPECT_EQ(fresh->counters().updates, trained.counters().updates);
  EXPECT_EQ(extras.env_steps, 300);
  EXPECT_FALSE(extras.learner_rng_state.empty());
  EXPECT_FALSE(std::filesystem::exists(path + ".tmp"));

  // a learner of another shape is refused and left untouched
  config.critic.hidden = {32};
  auto other = std::move(TdmLearner::Create(env->spec(), config, rng)).value();
  const Eigen::VectorXf before = other->critic().params();
  Status s = ReadCheckpoint(path, other.get(), &extras);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("critic.layer_widths"), std::string::npos) << s.message();
  EXPECT_EQ(other->critic().params(), before);

  // garbage is data loss
  std::ofstream(dir_ / "garbage.pb") << "not a checkpoint";
  EXPECT_EQ(ReadCheckpoint((dir_ / "garbage.pb").string(), other.get(), &extras).code(), StatusCode::kDataLoss);
}

// Every one-bit flip anywhere in checkpoint.pb is refused by its checksum, leaving the learner
// as it was (17 of 47 such flips used to resume silently); a NaN in Adam's state written by a
// diverged run is refused at load, naming the array, not two seconds into the resumed run.
TEST_F(TrainerTest, CorruptedOrNonFiniteCheckpointsAreRefused) {
  common::ExperimentConfig config = Point2dConfig(dir_.string(), "flip");
  config.run.env_steps = 100;
  auto trainer = MakeTrainer(config);
  ASSERT_TRUE(trainer->Run().ok());
  const std::filesystem::path path = dir_ / "flip" / "checkpoint.pb";
  std::ifstream in(path, std::ios::binary);
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_GT(good.size(), 1000u);
  common::Rng rng(5);
  auto env = std::move(actor::MakeTask("point2d", 25)).value();
  auto fresh = std::move(TdmLearner::Create(env->spec(), config, rng)).value();
  const Eigen::VectorXf before = fresh->policy().params();
  CheckpointExtras extras;
  const std::filesystem::path flipped = dir_ / "flipped.pb";
  int refused = 0;
  constexpr int kFlips = 47;
  for (int f = 0; f < kFlips; ++f) {
    std::string bytes = good;
    const size_t at = static_cast<size_t>(rng.UniformInt(0, static_cast<int>(bytes.size()) - 1));
    bytes[at] = static_cast<char>(bytes[at] ^ (1 << rng.UniformInt(0, 7)));
    std::ofstream(flipped, std::ios::binary | std::ios::trunc) << bytes;
    const Status s = ReadCheckpoint(flipped.string(), fresh.get(), &extras);
    refused += s.code() == StatusCode::kDataLoss || s.code() == StatusCode::kInvalidArgument;
    EXPECT_FALSE(s.ok()) << "flip at byte " << at << " of " << bytes.size() << " was read";
  }
  EXPECT_EQ(refused, kFlips);
  EXPECT_EQ(fresh->policy().params(), before) << "a refused checkpoint changes nothing";

  auto diverged = std::move(TdmLearner::Create(env->spec(), config, rng)).value();
  diverged->critic_optimizer().m()[3] = std::numeric_limits<float>::quiet_NaN();
  const std::string nan_path = (dir_ / "nan.pb").string();
  ASSERT_TRUE(WriteCheckpoint(nan_path, *diverged, CheckpointExtras{}).ok());
  const Status s = ReadCheckpoint(nan_path, fresh.get(), &extras);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("critic.adam_m[3]: nan"), std::string::npos) << s.message();
  EXPECT_EQ(fresh->policy().params(), before);

  // an attacker's file: well-formed, with a valid checksum, and values no run holds. Each is
  // refused naming the field; none changes the learner
  proto::Checkpoint base;
  ASSERT_TRUE(base.ParseFromString(good.substr(0, good.size() - 8)));
  const std::vector<std::pair<std::function<void(proto::Checkpoint*)>, std::string>> crafted = {
      {[](proto::Checkpoint* c) { c->mutable_policy()->set_params(5, 1e30f); }, "policy.params[5]: 1e+30"},
      {[](proto::Checkpoint* c) { c->mutable_critic()->set_adam_v(0, 1e30f); }, "critic.adam_v[0]: 1e+30"},
      {[](proto::Checkpoint* c) { c->set_env_steps(1'000'000'000'000'000); }, "env_steps: 1000000000000000"},
      {[](proto::Checkpoint* c) { c->set_updates(c->env_steps() * 5 + 1); }, "updates: 501"},
      {[](proto::Checkpoint* c) { c->set_episodes(-1); }, "episodes: -1"},
      {[](proto::Checkpoint* c) { c->set_replay_inserted(c->env_steps() + 1); }, "replay_inserted: 101"},
      {[](proto::Checkpoint* c) { c->set_open_episode_steps(25); }, "open_episode_steps: 25"},
      {[](proto::Checkpoint* c) { c->mutable_update_averages()->set_count(501); }, "update_averages.count: 501"},
      {[](proto::Checkpoint* c) {
         auto* a = c->mutable_update_averages();
         a->set_count(2);
         a->set_health_count(3);
       },
       "update_averages.health_count: 3"},
      {[](proto::Checkpoint* c) {
         auto* a = c->mutable_update_averages();
         a->set_count(1);
         a->set_health_count(1);
         a->set_q_min(-1);
         a->set_saturated_sum(2);  // a share of 2 over one update
       },
       "update_averages.saturated_sum: 2"},
      {[](proto::Checkpoint* c) {
         auto* a = c->mutable_update_averages();
         a->set_count(1);
         a->set_critic_loss_sum(std::numeric_limits<double>::quiet_NaN());  // the run had no non-finite update
       },
       "update_averages.critic_loss_sum: nan"},
      {[](proto::Checkpoint* c) { c->mutable_update_averages()->set_q_min(-5); }, "update_averages.q_min: -5"},
  };
  const std::string crafted_path = (dir_ / "crafted.pb").string();
  for (const auto& [edit, expected] : crafted) {
    proto::Checkpoint c = base;
    edit(&c);
    std::ofstream(crafted_path, std::ios::binary | std::ios::trunc) << learner::WithChecksum(c.SerializeAsString());
    const Status refused_value = ReadCheckpoint(crafted_path, fresh.get(), &extras);
    EXPECT_EQ(refused_value.code(), StatusCode::kInvalidArgument) << expected;
    EXPECT_NE(refused_value.message().find(expected), std::string::npos) << refused_value.message();
  }
  EXPECT_EQ(fresh->policy().params(), before);
  // no silent downgrade: the same good message without its checksum trailer is refused
  std::ofstream(crafted_path, std::ios::binary | std::ios::trunc) << base.SerializeAsString();
  const Status bare = ReadCheckpoint(crafted_path, fresh.get(), &extras);
  EXPECT_EQ(bare.code(), StatusCode::kDataLoss);
  EXPECT_NE(bare.message().find("no checksum trailer"), std::string::npos) << bare.message();
}

// A run stopped at a checkpoint and resumed to a larger budget gives the numbers of the run
// that never stopped: the same evaluations, losses and final networks, bit for bit.
TEST_F(TrainerTest, ResumedRunMatchesTheUninterruptedOne) {
  common::ExperimentConfig config = Point2dConfig(dir_.string(), "straight");
  config.run.env_steps = 600;
  config.eval.every_env_steps = 100;
  config.run.checkpoint_every_env_steps = 100;
  auto straight = MakeTrainer(config);
  ASSERT_TRUE(straight->Run().ok());

  config.run.name = "legs";
  config.run.env_steps = 300;  // an episode boundary (horizon 25)
  ASSERT_TRUE(MakeTrainer(config)->Run().ok());
  // a crash after writing a newer snapshot and before its checkpoint leaves a stray one;
  // the checkpoint's own snapshot is still there under its own name
  ASSERT_TRUE(std::filesystem::exists(dir_ / "legs" / "replay.300.snapshot"));
  std::filesystem::copy_file(dir_ / "legs" / "replay.300.snapshot", dir_ / "legs" / "replay.325.snapshot");
  config.run.env_steps = 600;
  config.run.threads = 2;  // may change between legs, and so may the folder's place
  std::filesystem::create_directories(dir_ / "moved");
  std::filesystem::rename(dir_ / "legs", dir_ / "moved" / "legs");
  config.run.output_dir = (dir_ / "moved").string();
  auto resumed = MakeTrainer(config);
  const Status status = resumed->Run(/*resume=*/true);
  ASSERT_TRUE(status.ok()) << status.ToString();

  ASSERT_EQ(resumed->rows().size(), straight->rows().size());
  for (size_t i = 0; i < straight->rows().size(); ++i) ExpectSameRow(straight->rows()[i], resumed->rows()[i], i);
  EXPECT_EQ(resumed->learner().policy().params(), straight->learner().policy().params());
  EXPECT_EQ(resumed->learner().critic_optimizer().m(), straight->learner().critic_optimizer().m());
  // its checkpoints replaced the stray and the old snapshot: one is left, the last one's
  std::vector<std::string> snapshots;
  for (const auto& entry : std::filesystem::directory_iterator(dir_ / "moved" / "legs")) {
    const std::string name = entry.path().filename().string();
    if (name.find("snapshot") != std::string::npos) snapshots.push_back(name);
  }
  EXPECT_EQ(snapshots, std::vector<std::string>{"replay.600.snapshot"});

  // a first leg that ends inside an episode (340, horizon 25) keeps its checkpoint at the
  // last boundary (325, between two rows), so the extension still equals the straight run, row
  // for row, the update statistics of the row after the checkpoint (300-400) included
  config.run.name = "odd";
  config.run.env_steps = 340;
  ASSERT_TRUE(MakeTrainer(config)->Run().ok());
  config.run.env_steps = 600;
  auto extended = MakeTrainer(config);
  const Status extended_status = extended->Run(/*resume=*/true);
  ASSERT_TRUE(extended_status.ok()) << extended_status.ToString();
  ASSERT_EQ(extended->rows().size(), straight->rows().size()) << "the 340 row is redone past, not kept";
  for (size_t i = 0; i < straight->rows().size(); ++i) ExpectSameRow(straight->rows()[i], extended->rows()[i], i);
  EXPECT_EQ(extended->learner().policy().params(), straight->learner().policy().params());
  // progress.csv holds the whole curve once
  auto csv = ReadProgressCsv((dir_ / "moved" / "legs" / "progress.csv").string());
  ASSERT_TRUE(csv.ok()) << csv.status().ToString();
  ASSERT_EQ(csv->size(), straight->rows().size());
  EXPECT_EQ(csv->back().env_steps, 600);
}

// The robust variant (twin critics, target noise, delayed policy steps) resumes bit-identically:
// the twin travels in the checkpoint and the target noise depends only on the update count.
// A checkpoint with a twin is refused by a learner without one, naming the field.
TEST_F(TrainerTest, RobustVariantResumesLikeTheUninterruptedRun) {
  common::ExperimentConfig config = Point2dConfig(dir_.string(), "robust");
  config.optim.twin_critics = true;
  config.optim.target_policy_noise = 0.2;
  config.optim.policy_update_period = 2;
  auto [straight, resumed] = StraightAndInTwoLegs(config);
  ASSERT_TRUE(straight && resumed);
  EXPECT_EQ(resumed->learner().policy().params(), straight->learner().policy().params());
  ASSERT_NE(resumed->learner().trained_critic2(), nullptr);
  EXPECT_EQ(resumed->learner().trained_critic2()->params(), straight->learner().trained_critic2()->params());
  EXPECT_EQ(resumed->learner().target_critic2()->params(), straight->learner().target_critic2()->params());
  EXPECT_NE(straight->learner().trained_critic2()->params(), straight->learner().trained_critic().params());

  common::ExperimentConfig plain = config;
  plain.optim.twin_critics = false;
  common::Rng rng(3);
  auto env = std::move(actor::MakeTask("point2d", 25)).value();
  auto learner = std::move(TdmLearner::Create(env->spec(), plain, rng)).value();
  CheckpointExtras extras;
  const Status refused = ReadCheckpoint((dir_ / "robust_legs" / "checkpoint.pb").string(), learner.get(), &extras);
  EXPECT_FALSE(refused.ok());
  EXPECT_NE(refused.message().find("critic2: present, expected none"), std::string::npos) << refused.message();
}

// The authors' cheetah and ant runs never reset their OU noise: the checkpoint carries its
// state, so such a run resumed is the run never stopped, and a bad state in it is refused.
TEST_F(TrainerTest, NoiseRunningOnAcrossEpisodesResumesLikeTheUninterruptedRun) {
  common::ExperimentConfig config = Point2dConfig(dir_.string(), "ou");
  config.exploration.ou_reset_each_episode = false;
  auto [straight, resumed] = StraightAndInTwoLegs(config);
  ASSERT_TRUE(straight && resumed);
  EXPECT_EQ(resumed->learner().policy().params(), straight->learner().policy().params());
  EXPECT_EQ(resumed->learner().critic().params(), straight->learner().critic().params());
  ASSERT_EQ(resumed->rows().size(), straight->rows().size());
  EXPECT_EQ(resumed->rows().back().final_distance_mean, straight->rows().back().final_distance_mean);

  // the same run with the noise restarting at each episode is another run
  config.exploration.ou_reset_each_episode = true;
  config.run.env_steps = 400;
  config.run.name = "ou_reset";
  auto resetting = MakeTrainer(config);
  ASSERT_TRUE(resetting->Run().ok());
  EXPECT_NE(resetting->learner().critic().params(), straight->learner().critic().params());

  // a checkpoint whose noise state has the wrong size, or a value no run reaches, is refused
  const std::string path = (dir_ / "ou_legs" / "checkpoint.pb").string();
  common::Rng rng(3);
  auto env = std::move(actor::MakeTask("point2d", 25)).value();
  auto learner = std::move(TdmLearner::Create(env->spec(), config, rng)).value();
  CheckpointExtras extras;
  ASSERT_TRUE(ReadCheckpoint(path, learner.get(), &extras).ok());
  ASSERT_EQ(extras.ou_noise_state.size(), 2u);
  for (const std::vector<double>& bad : {std::vector<double>{0.1, 0.2, 0.3}, std::vector<double>{0.1, 1e9}}) {
    extras.ou_noise_state = bad;
    ASSERT_TRUE(WriteCheckpoint(path, *learner, extras).ok());
    CheckpointExtras read;
    const Status refused = ReadCheckpoint(path, learner.get(), &read);
    EXPECT_FALSE(refused.ok());
    EXPECT_NE(refused.message().find("ou_noise_state"), std::string::npos) << refused.message();
  }
}

TEST_F(TrainerTest, ResumeRefusesWhatItCannotContinue) {
  common::ExperimentConfig config = Point2dConfig(dir_.string(), "r");
  config.run.env_steps = 310;  // ends 10 steps into an episode: the checkpoint stays at 300
  config.eval.every_env_steps = 100;
  // nothing to resume yet
  Status missing = MakeTrainer(config)->Run(/*resume=*/true);
  EXPECT_EQ(missing.code(), StatusCode::kNotFound) << missing.ToString();
  ASSERT_TRUE(MakeTrainer(config)->Run().ok());
  CheckpointExtras extras;
  {
    common::Rng rng(1);
    auto env = std::move(actor::MakeTask("point2d", 25)).value();
    auto learner = std::move(TdmLearner::Create(env->spec(), config, rng)).value();
    ASSERT_TRUE(ReadCheckpoint((dir_ / "r" / "checkpoint.pb").string(), learner.get(), &extras).ok());
  }
  EXPECT_EQ(extras.env_steps, 300);
  EXPECT_EQ(extras.open_episode_steps, 0);
  EXPECT_EQ(extras.replay_inserted, 300);

  // another config: refused, naming the line
  common::ExperimentConfig changed = config;
  changed.optim.policy_lr = 5e-4;
  Status differs = MakeTrainer(changed)->Run(/*resume=*/true);
  EXPECT_EQ(differs.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(differs.message().find("policy_lr: 0.0005"), std::string::npos) << differs.message();
  std::ifstream kept(dir_ / "r" / "config.pbtxt");
  const std::string kept_text((std::istreambuf_iterator<char>(kept)), std::istreambuf_iterator<char>());
  EXPECT_EQ(kept_text, common::ToText(config)) << "a refused resume must leave the run's config alone";

  // another model (the checkpoint written on a model whose fingerprint differs): refused,
  // naming both; the run folder is left as it was
  EXPECT_EQ(extras.model_fingerprint.rfind("mjb-fnv1a64:", 0), 0u) << extras.model_fingerprint;
  const std::filesystem::path checkpoint = dir_ / "r" / "checkpoint.pb";
  std::string original;
  {
    std::ifstream in(checkpoint, std::ios::binary);
    original.assign((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }
  proto::Checkpoint tampered;  // the message before its 8-byte checksum trailer; written back with a new one
  ASSERT_GT(original.size(), 8u);
  ASSERT_TRUE(tampered.ParseFromString(original.substr(0, original.size() - 8)));
  tampered.set_model_fingerprint("mjb-fnv1a64:0123456789abcdef");
  std::ofstream(checkpoint, std::ios::binary | std::ios::trunc) << learner::WithChecksum(tampered.SerializeAsString());
  Status other_model = MakeTrainer(config)->Run(/*resume=*/true);
  EXPECT_EQ(other_model.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(other_model.message().find("model_fingerprint: \"mjb-fnv1a64:0123456789abcdef\", expected \"" +
                                       extras.model_fingerprint),
            std::string::npos)
      << other_model.message();
  std::ofstream(checkpoint, std::ios::binary | std::ios::trunc) << original;

  // a snapshot under the old unnumbered name (runs written before snapshots were numbered)
  // still resumes; a snapshot that does not match the checkpoint is data loss
  std::filesystem::copy_file(dir_ / "r" / "replay.300.snapshot", dir_ / "old.snapshot");
  std::filesystem::rename(dir_ / "r" / "replay.300.snapshot", dir_ / "r" / "replay.snapshot");
  config.run.env_steps = 400;  // 300 + 100: four new episodes
  const Status legacy = MakeTrainer(config)->Run(/*resume=*/true);
  ASSERT_TRUE(legacy.ok()) << legacy.ToString();
  EXPECT_FALSE(std::filesystem::exists(dir_ / "r" / "replay.snapshot")) << "replaced by replay.400.snapshot";
  std::filesystem::copy_file(dir_ / "old.snapshot", dir_ / "r" / "replay.400.snapshot",
                             std::filesystem::copy_options::overwrite_existing);
  config.run.env_steps = 500;
  Status stale = MakeTrainer(config)->Run(/*resume=*/true);
  EXPECT_EQ(stale.code(), StatusCode::kDataLoss);
  EXPECT_NE(stale.message().find("holds 300 inserted transitions, expected 400"), std::string::npos) << stale.message();
}

// optim.input_normalization_episodes: that many uniform-action episodes come first (counted, in the
// replay), their observations and actions and as many task goals fix the networks' input
// normalisation, which travels in the checkpoint; a resumed run equals the straight one, and
// a checkpoint whose normalisation is missing or unusable is refused, naming the field.
TEST_F(TrainerTest, InputNormalizationComesFromRandomEpisodesAndTravelsInTheCheckpoint) {
  common::ExperimentConfig config = Point2dConfig(dir_.string(), "norm_straight");
  config.optim.input_normalization_episodes = 4;  // 4 x 25 steps
  config.run.env_steps = 300;
  config.eval.every_env_steps = 100;
  config.eval.episodes = 5;
  config.run.checkpoint_every_env_steps = 100;
  auto straight = MakeTrainer(config);
  ASSERT_TRUE(straight->Run().ok());
  const TdmLearner& learner = straight->learner();
  ASSERT_TRUE(learner.has_input_normalization());
  EXPECT_EQ(straight->rows().front().env_steps, 100) << "the first evaluation follows the random episodes";
  EXPECT_EQ(straight->rows().front().updates, 0) << "no update during them";
  const learner::InputNormalization& n = learner.input_normalization();
  EXPECT_LT(n.action_mean.cwiseAbs().maxCoeff(), 0.2f) << "uniform actions in [-1, 1]";
  EXPECT_NEAR(1.0f / n.action_scale[0], 1.0f / std::sqrt(3.0f), 0.1f) << "their deviation, 1/sqrt(3)";
  EXPECT_GT(n.goal_scale.minCoeff(), 0.0f);
  EXPECT_NE(learner.policy().params(), learner.trained_policy().params()) << "actors run the folded copy";

  config.run.name = "norm_legs";
  config.run.env_steps = 200;
  ASSERT_TRUE(MakeTrainer(config)->Run().ok());
  config.run.env_steps = 300;
  auto resumed = MakeTrainer(config);
  const Status status = resumed->Run(/*resume=*/true);
  ASSERT_TRUE(status.ok()) << status.ToString();
  EXPECT_EQ(resumed->learner().trained_policy().params(), learner.trained_policy().params());
  EXPECT_EQ(resumed->learner().policy().params(), learner.policy().params());
  EXPECT_EQ(resumed->learner().input_normalization().obs_scale, n.obs_scale);
  ASSERT_EQ(resumed->rows().size(), straight->rows().size());
  EXPECT_EQ(resumed->rows().back().final_distance_mean, straight->rows().back().final_distance_mean);

  // tdm-eval and the Python package load the run as trained: the folded networks, on raw inputs
  Result<TrainedRun> loaded = LoadTrainedRun((dir_ / "norm_straight").string());
  ASSERT_TRUE(loaded.ok()) << loaded.status().ToString();
  ASSERT_TRUE(loaded->learner->has_input_normalization());
  EXPECT_EQ(loaded->learner->policy().params(), learner.policy().params());
  EXPECT_EQ(loaded->learner->critic().params(), learner.critic().params());

  const std::string path = (dir_ / "norm_straight" / "checkpoint.pb").string();
  common::Rng rng(3);
  auto env = std::move(actor::MakeTask("point2d", 25)).value();
  // a learner that normalises refuses a checkpoint of raw-input networks, and changes nothing
  common::ExperimentConfig raw = Point2dConfig(dir_.string(), "raw");
  raw.run.env_steps = 50;
  ASSERT_TRUE(MakeTrainer(raw)->Run().ok());
  auto normalising = std::move(TdmLearner::Create(env->spec(), config, rng)).value();  // config: 4 episodes
  const Eigen::VectorXf before = normalising->trained_policy().params();
  CheckpointExtras extras;
  Status absent = ReadCheckpoint((dir_ / "raw" / "checkpoint.pb").string(), normalising.get(), &extras);
  EXPECT_EQ(absent.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(absent.message().find("input_normalization: absent, expected one"), std::string::npos) << absent.message();
  EXPECT_EQ(normalising->trained_policy().params(), before);
  EXPECT_FALSE(normalising->has_input_normalization());
  // and one of raw inputs refuses a normalised checkpoint, rather than switch it on unasked
  auto plain = std::move(TdmLearner::Create(env->spec(), raw, rng)).value();
  Status present = ReadCheckpoint(path, plain.get(), &extras);
  EXPECT_EQ(present.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(present.message().find("input_normalization: present, expected none"), std::string::npos)
      << present.message();
  EXPECT_FALSE(plain->has_input_normalization());

  // a well-formed checkpoint with a zero scale (written without the checksum trailer, as an
  // older tdm did) is refused by value
  std::ifstream in(path, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  proto::Checkpoint ckpt;
  ASSERT_TRUE(ckpt.ParseFromString(bytes.substr(0, bytes.size() - 8)));
  EXPECT_EQ(ckpt.format_version(), learner::kCheckpointFormatVersionNormalized) << "older readers refuse it";
  ckpt.mutable_input_normalization()->set_obs_scale(1, 0.0f);
  std::ofstream(dir_ / "zero.pb", std::ios::binary) << learner::WithChecksum(ckpt.SerializeAsString());
  auto fresh = std::move(TdmLearner::Create(env->spec(), config, rng)).value();
  Status zero = ReadCheckpoint((dir_ / "zero.pb").string(), fresh.get(), &extras);
  EXPECT_EQ(zero.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(zero.message().find("obs_scale[1]: 0 (expected in (0, 10000])"), std::string::npos) << zero.message();
  EXPECT_FALSE(fresh->has_input_normalization());
}

// A model-based run checkpoints its dynamics model and normalisation and resumes them.
TEST_F(TrainerTest, ModelBasedRunResumesItsDynamicsModel) {
  auto config = common::LoadConfigFile(
      std::string(TDM_SOURCE_DIR) + "/deploy/configs/point2d.pbtxt",
      {"run.output_dir=" + dir_.string(), "run.name=mbr", "algorithm=MODEL_BASED", "relabel.tau_max=0",
       "control.mode=MODEL_BASED", "eval_control.mode=MODEL_BASED", "updates_per_env_step=1", "run.env_steps=600",
       "eval.every_env_steps=300", "eval.episodes=2", "planner.threads=1", "planner.model_sequences=64"},
      actor::TaskNames());
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  auto first = MakeTrainer(*config);
  ASSERT_TRUE(first->Run().ok());
  const std::string path = (dir_ / "mbr" / "checkpoint.pb").string();
  {
    common::Rng rng(1);
    auto env = std::move(actor::MakeTask("point2d", 25)).value();
    auto learner = std::move(TdmLearner::Create(env->spec(), *config, rng)).value();
    auto dynamics = std::move(DynamicsLearner::Create(env->spec(), *config, rng)).value();
    CheckpointExtras extras;
    ASSERT_TRUE(ReadCheckpoint(path, learner.get(), &extras, dynamics.get()).ok());
    EXPECT_TRUE(dynamics->has_stats());
    EXPECT_EQ(dynamics->updates(), 100);  // one per env step after the 500 normalisation steps
    EXPECT_GT(dynamics->stats().delta_std.minCoeff(), 0.0f);
    // a TDM checkpoint holds no dynamics model
    common::ExperimentConfig tdm = Point2dConfig(dir_.string(), "tdm");
    tdm.run.env_steps = 50;
    ASSERT_TRUE(MakeTrainer(tdm)->Run().ok());
    auto tdm_learner = std::move(TdmLearner::Create(env->spec(), tdm, rng)).value();
    Status none = ReadCheckpoint((dir_ / "tdm" / "checkpoint.pb").string(), tdm_learner.get(), &extras, dynamics.get());
    EXPECT_EQ(none.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(none.message().find("dynamics: missing"), std::string::npos) << none.message();
  }
  config->run.env_steps = 700;
  auto resumed = MakeTrainer(*config);
  const Status status = resumed->Run(/*resume=*/true);
  ASSERT_TRUE(status.ok()) << status.ToString();
  // rows at 500 (after the normalisation episodes) and 600 kept, 700 new
  ASSERT_EQ(first->rows().size(), 2u);
  ASSERT_EQ(resumed->rows().size(), 3u);
  EXPECT_NEAR(resumed->rows()[1].final_distance_mean, first->rows()[1].final_distance_mean, 1e-6);
  EXPECT_EQ(resumed->rows().back().env_steps, 700);
  EXPECT_TRUE(std::isfinite(resumed->rows().back().final_distance_mean));

  // and the numbers are those of a run that never stopped: the planners' sampling streams
  // (exploration MPC, evaluation MPC) travel in the checkpoint
  config->run.name = "mbs";
  auto straight = MakeTrainer(*config);
  ASSERT_TRUE(straight->Run().ok());
  ASSERT_EQ(straight->rows().size(), resumed->rows().size());
  for (size_t i = 0; i < straight->rows().size(); ++i) {
    EXPECT_NEAR(resumed->rows()[i].final_distance_mean, straight->rows()[i].final_distance_mean, 1e-6) << "row " << i;
  }
  EXPECT_EQ(resumed->rows().back().final_distance_mean, straight->rows().back().final_distance_mean);
  EXPECT_EQ(resumed->dynamics()->network().params(), straight->dynamics()->network().params());
}

}  // namespace
}  // namespace tdm::apps
