#include "common/proto/config_io.h"
#include "common/proto/config_internal.h"

#include <gtest/gtest.h>

#include <google/protobuf/descriptor.h>
#include <google/protobuf/util/message_differencer.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <vector>

namespace tdm::common {
namespace {

const std::vector<std::string> kTasks = {"point2d", "reacher7dof"};

std::string DeployConfig(const std::string& name) { return std::string(TDM_SOURCE_DIR) + "/deploy/configs/" + name; }

// the required fields, so each test adds only what it is about
const char* const kMinimal = R"pb(
  task { name: "point2d" }
  seed: 7
  run { name: "test" env_steps: 100 }
)pb";

Result<ExperimentConfig> Parse(const std::string& text, const std::vector<std::string>& overrides = {}) {
  return ParseConfigText(text, overrides, kTasks, "test.pbtxt");
}

// the message, or a marker that makes a failed EXPECT readable
std::string ErrorOf(const Result<ExperimentConfig>& result) {
  return result.ok() ? std::string("<ok>") : result.status().message();
}

int CountLines(const std::string& s) {
  int lines = 1;
  for (char ch : s) lines += ch == '\n' ? 1 : 0;
  return lines;
}

TEST(ConfigIo, ExitCodeIsTwo) {
  EXPECT_EQ(kConfigErrorExitCode, 2);
  EXPECT_EQ(ExitCodeForConfigError(), 2);
}

TEST(ConfigIo, DeployPoint2dLoadsAndValidates) {
  Result<ExperimentConfig> config = LoadConfigFile(DeployConfig("point2d.pbtxt"), {}, kTasks);
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->task.name, "point2d");
  EXPECT_EQ(config->task.horizon, 25);
  EXPECT_EQ(config->run.threads, 1);
  EXPECT_EQ(config->eval.every_env_steps, 500);
  EXPECT_EQ(config->eval.episodes, 10);
  EXPECT_EQ(config->critic.hidden, (std::vector<int>{64, 64}));
  EXPECT_TRUE(Validate(*config, kTasks).ok());
}

TEST(ConfigIo, DeployReacherHasThePaperSettings) {
  Result<ExperimentConfig> config = LoadConfigFile(DeployConfig("reacher7dof.pbtxt"), {}, kTasks);
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  const ExperimentConfig& c = *config;
  EXPECT_EQ(c.task.name, "reacher7dof");
  EXPECT_EQ(c.task.horizon, 100);
  EXPECT_EQ(c.relabel.tau_max, 15);
  EXPECT_EQ(c.updates_per_env_step, 25);
  EXPECT_EQ(c.optim.reward_scale, 1.0);
  EXPECT_EQ(c.optim.batch_size, 64);
  EXPECT_EQ(c.replay.capacity, 200000);
  EXPECT_EQ(c.optim.critic_lr, 1e-3);
  EXPECT_EQ(c.optim.policy_lr, 1e-4);
  EXPECT_EQ(c.optim.loss, CriticLoss::kHuber);
  EXPECT_EQ(c.optim.target_update, TargetUpdate::kPolyak);
  EXPECT_EQ(c.optim.polyak, 0.999);
  EXPECT_EQ(c.critic.hidden, (std::vector<int>{300, 300}));
  EXPECT_EQ(c.policy.hidden, (std::vector<int>{300, 300}));
  EXPECT_EQ(c.policy.activation, Activation::kRelu);
  EXPECT_EQ(c.exploration.ou_theta, 0.1);
  EXPECT_EQ(c.exploration.ou_sigma, 0.1);
  EXPECT_EQ(c.eval.every_env_steps, 1000);
  EXPECT_EQ(c.run.env_steps, 10000);
  EXPECT_TRUE(Validate(c, kTasks).ok());
}

TEST(ConfigIo, MinimalConfigTakesTheDocumentedDefaults) {
  Result<ExperimentConfig> config = Parse(kMinimal);
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  ExperimentConfig expected;  // common/config.h defaults
  expected.seed = 7;
  expected.run.name = "test";
  expected.run.env_steps = 100;
  EXPECT_TRUE(SameConfig(*config, expected)) << ToText(*config);
}

TEST(ConfigIo, SeveralBadFieldsAreAllListedWithPathAndValue) {
  const std::string text = R"pb(
    task { name: "point2d" horizon: -1 palm_hits_arm: true ant_whole_body_com: true }
    seed: 7
    run { name: "test" env_steps: 100 }
    critic {
      hidden: [ 300, 0 ]
      hidden_bias_init: 2
    }
    replay { capacity: 10 }
    relabel { rollout_goal_fraction: 1.5 tau_max: -2 stored_goals: 65 }
    optim { batch_size: -3 critic_lr: 2 polyak: 1.0 discount: 0 huber_delta: 0 input_normalization_episodes: -1 }
    eval { every_env_steps: 1000 episodes: 0 }
  )pb";
  // task.name/run.name/threads also wrong, through the same parse
  Result<ExperimentConfig> config =
      Parse(text, {"task.name=pointt2d", "run.name=a/b", "run.threads=3", "exploration.ou_sigma=nan"});
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.status().code(), StatusCode::kInvalidArgument);
  const std::string& m = config.status().message();
  const std::vector<std::string> expected_lines = {
      "task.name: \"pointt2d\" (expected one of point2d, reacher7dof)",
      "task.horizon: -1 (expected >= 0",
      "task.palm_hits_arm: true (expected false for task \"pointt2d\" (a pusher2d task's palm only))",
      "task.ant_whole_body_com: true (expected false for task \"pointt2d\" (ant_pos only))",
      "critic.hidden[1]: 0 (expected a width in [1, 65536])",
      "critic.hidden_bias_init: 2 (expected in [-1, 1])",
      "relabel.rollout_goal_fraction: 1.5 (expected in [0, 1])",
      "relabel.tau_max: -2 (expected >= 0)",
      "relabel.stored_goals: 65 (expected in [1, 64])",
      "optim.batch_size: -3 (expected > 0)",
      "optim.critic_lr: 2 (expected in (0, 1])",
      "optim.discount: 0 (expected in (0, 1])",
      "optim.huber_delta: 0 (expected > 0",
      "optim.polyak: 1 (expected in [0, 1))",
      "optim.input_normalization_episodes: -1 (expected in [0, 1000]; 0 = none)",
      "exploration.ou_sigma: nan (expected >= 0",
      "eval.episodes: 0 (expected >= 1 when eval.every_env_steps = 1000 > 0)",
      "run.name: \"a/b\" (expected",
      "run.threads: 3 (expected 1 or 2)",
  };
  for (const std::string& line : expected_lines) EXPECT_NE(m.find(line), std::string::npos) << line << "\n" << m;
  // one header line, then one line per problem
  EXPECT_EQ(CountLines(m), 1 + static_cast<int>(expected_lines.size())) << m;
  EXPECT_NE(m.find("19 problems"), std::string::npos) << m;
}

// the lead acts only on the pusher's stage heuristic: on another task it is refused; on the
// pusher it is taken under any mode (a baseline overlay on pusher2d.pbtxt, which ships it)
TEST(ConfigIo, StageHandLeadIsThePushersOnly) {
  const std::string error = ErrorOf(Parse(kMinimal, {"planner.stage_hand_lead=0.25"}));
  EXPECT_NE(error.find("planner.stage_hand_lead: 0.25 (expected 0 for task \"point2d\" (the pusher2d tasks' stage "
                       "heuristic only))"),
            std::string::npos)
      << error;
  EXPECT_TRUE(Parse(kMinimal, {"planner.stage_hand_lead=0"}).ok());
  for (const char* mode : {"control.mode=DIRECT", "eval_control.mode=PUSHER_STAGES"}) {
    Result<ExperimentConfig> config =  // every task name taken: this list of known tasks has no pusher
        ParseConfigText(kMinimal, {"task.name=pusher2d", "planner.stage_hand_lead=0.25", mode}, {}, "test.pbtxt");
    ASSERT_TRUE(config.ok()) << mode << ": " << config.status().ToString();
    EXPECT_EQ(config->planner.stage_hand_lead, 0.25);
  }
}

// layer norm runs in common::Forward and the planner's fp32 passes; the BF16 kernels have none
TEST(ConfigIo, LayerNormRefusesTheBf16Planner) {
  for (const char* net : {"critic", "policy"}) {
    const std::string field = std::string(net) + ".layer_norm=true";
    EXPECT_TRUE(Parse(kMinimal, {field}).ok()) << field;
    const std::string error = ErrorOf(Parse(kMinimal, {field, "planner.precision=BF16"}));
    EXPECT_NE(error.find(std::string("planner.precision: BF16 (expected FP32 with ") + net +
                         ".layer_norm (the BF16 kernels have no layer norm))"),
              std::string::npos)
        << error;
  }
}

TEST(ConfigIo, CapacityBelowBatchSizeIsAnError) {
  Result<ExperimentConfig> config = Parse(kMinimal, {"replay.capacity=64", "optim.batch_size=128"});
  EXPECT_NE(ErrorOf(config).find("replay.capacity: 64 (expected >= optim.batch_size = 128)"), std::string::npos)
      << ErrorOf(config);
}

// updates start once the replay holds a batch, or optim.min_replay_size when set: never fewer
// than a batch, never more than the replay keeps
TEST(ConfigIo, MinReplaySizeLiesBetweenABatchAndTheCapacity) {
  for (const char* bad : {"optim.min_replay_size=100", "optim.min_replay_size=2000", "optim.min_replay_size=-5"}) {
    Result<ExperimentConfig> config = Parse(kMinimal, {"replay.capacity=1000", "optim.batch_size=128", bad});
    EXPECT_NE(ErrorOf(config).find("(expected 0 (= optim.batch_size) or in [optim.batch_size = 128, "
                                   "replay.capacity = 1000])"),
              std::string::npos)
        << bad << ": " << ErrorOf(config);
  }
  Result<ExperimentConfig> config = Parse(kMinimal, {"optim.batch_size=128", "optim.min_replay_size=600"});
  ASSERT_TRUE(config.ok()) << ErrorOf(config);
  EXPECT_EQ(MinReplayBeforeUpdates(*config), 600);
  config->optim.min_replay_size = 0;
  EXPECT_EQ(MinReplayBeforeUpdates(*config), 128);
}

TEST(ConfigIo, TauFromGoalOffsetIsAShare) {
  for (const char* bad : {"relabel.tau_from_goal_offset=1.5", "relabel.tau_from_goal_offset=-0.1"}) {
    EXPECT_NE(ErrorOf(Parse(kMinimal, {bad})).find("(expected in [0, 1])"), std::string::npos) << bad;
  }
  EXPECT_TRUE(Parse(kMinimal, {"relabel.tau_from_goal_offset=0.5"}).ok());
}

TEST(ConfigIo, UnknownFieldsAreAllNamedByPath) {
  const std::string text = std::string(kMinimal) + R"pb(
    optim { batchsize: 64 critic_lr: 1e-3 }
    critic { hiden: [ 1, 2 ] }
    foo: 1
    bar { baz: 2 }
  )pb";
  Result<ExperimentConfig> config = Parse(text);
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.status().code(), StatusCode::kInvalidArgument);
  const std::string& m = config.status().message();
  EXPECT_NE(m.find("optim.batchsize: unknown field (fields of OptimConfig: batch_size, critic_lr"), std::string::npos)
      << m;
  EXPECT_NE(
      m.find("critic.hiden: unknown field (fields of NetworkConfig: hidden, activation, hidden_bias_init, layer_norm)"),
      std::string::npos)
      << m;
  EXPECT_NE(m.find("foo: unknown field (fields of ExperimentConfig: task, algorithm"), std::string::npos) << m;
  EXPECT_NE(m.find("bar: unknown field"), std::string::npos) << m;
  // with the position in the file
  EXPECT_NE(m.find("test.pbtxt:6:"), std::string::npos) << m;
}

TEST(ConfigIo, UnknownFieldSuggestsWhereTheNameLives) {
  Result<ExperimentConfig> config = Parse(std::string(kMinimal) + "batch_size: 64\n");
  EXPECT_NE(ErrorOf(config).find("batch_size: unknown field"), std::string::npos) << ErrorOf(config);
  EXPECT_NE(ErrorOf(config).find("did you mean optim.batch_size?"), std::string::npos) << ErrorOf(config);
}

TEST(ConfigIo, UnknownFieldAndBadValuesAreReportedTogether) {
  Result<ExperimentConfig> config = Parse(std::string(kMinimal) + "optim { batch_size: 0 learning_rate: 1 }\n");
  const std::string m = ErrorOf(config);
  EXPECT_NE(m.find("optim.learning_rate: unknown field"), std::string::npos) << m;
  EXPECT_NE(m.find("optim.batch_size: 0 (expected > 0)"), std::string::npos) << m;
}

TEST(ConfigIo, MissingRequiredFieldsAreErrors) {
  Result<ExperimentConfig> config = Parse("optim { batch_size: 64 }\n");
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.status().code(), StatusCode::kInvalidArgument);
  const std::string& m = config.status().message();
  EXPECT_NE(m.find("task.name: missing (required; expected one of point2d, reacher7dof)"), std::string::npos) << m;
  EXPECT_NE(m.find("seed: missing (required"), std::string::npos) << m;
  EXPECT_NE(m.find("run.name: missing (required"), std::string::npos) << m;
  EXPECT_NE(m.find("run.env_steps: missing (required"), std::string::npos) << m;
}

TEST(ConfigIo, RequiredFieldsCanComeFromOverrides) {
  Result<ExperimentConfig> config =
      Parse("task { name: \"point2d\" }\n", {"seed=3", "run.name=cli", "run.env_steps=50"});
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->seed, 3u);
  EXPECT_EQ(config->run.name, "cli");
  EXPECT_EQ(config->run.env_steps, 50);
}

TEST(ConfigIo, SyntaxErrorsNameLineAndColumn) {
  Result<ExperimentConfig> config = Parse("task { name: \"point2d\" }\noptim {\n  batch_size: \"x\"\n}\n");
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(ErrorOf(config).find("test.pbtxt:3:"), std::string::npos) << ErrorOf(config);
}

TEST(ConfigIo, UnknownEnumValueInFileIsAnError) {
  Result<ExperimentConfig> config = Parse(std::string(kMinimal) + "optim { loss: L1 }\n");
  EXPECT_NE(ErrorOf(config).find("test.pbtxt:5:"), std::string::npos) << ErrorOf(config);
  EXPECT_NE(ErrorOf(config).find("optim.loss: unknown value \"L1\" (expected one of HUBER, MSE)"), std::string::npos)
      << ErrorOf(config);
}

TEST(ConfigIo, UnknownActivationNamesBothNetworkFields) {
  Result<ExperimentConfig> config = Parse(std::string(kMinimal) + "policy { activation: TANH }\n");
  EXPECT_NE(ErrorOf(config).find(
                "critic.activation or policy.activation: unknown value \"TANH\" (expected one of RELU, SOFTPLUS)"),
            std::string::npos)
      << ErrorOf(config);
}

TEST(ConfigIo, FieldWrittenTwiceIsAnError) {
  Result<ExperimentConfig> config = Parse(std::string(kMinimal) + "updates_per_env_step: 1\nupdates_per_env_step: 2\n");
  EXPECT_NE(ErrorOf(config).find("updates_per_env_step"), std::string::npos) << ErrorOf(config);
}

TEST(ConfigIo, EnumsAreWrittenByName) {
  Result<ExperimentConfig> config = Parse(std::string(kMinimal) + R"pb(
    critic_structure: SCALAR
    critic { activation: SOFTPLUS }
    relabel { strategy: BUFFER }
    optim { loss: MSE target_update: HARD }
  )pb");
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->critic_structure, CriticStructure::kScalar);
  EXPECT_EQ(config->critic.activation, Activation::kSoftplus);
  EXPECT_EQ(config->relabel.strategy, GoalStrategy::kBuffer);
  EXPECT_EQ(config->optim.loss, CriticLoss::kMse);
  EXPECT_EQ(config->optim.target_update, TargetUpdate::kHard);
}

TEST(ConfigIo, HiddenAbsentKeepsDefaultAndEmptyListIsLinear) {
  Result<ExperimentConfig> config =
      Parse(std::string(kMinimal) + "critic { activation: SOFTPLUS }\npolicy { hidden: [] }\n");
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->critic.hidden, (std::vector<int>{300, 300}));
  EXPECT_TRUE(config->policy.hidden.empty());
}

TEST(ConfigIo, OverridesSetScalarsEnumsStringsAndRepeatedFields) {
  Result<ExperimentConfig> config =
      Parse(std::string(kMinimal) + "critic { hidden: [300, 300, 300] }\n",
            {"optim.batch_size=64", "run.name=foo", "optim.loss=MSE", "critic.hidden=400,400", "policy.hidden=[10, 20]",
             "optim.critic_lr=3e-4", "seed=18446744073709551615", "optim.batch_size=32"});
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->optim.batch_size, 32);  // the later override wins
  EXPECT_EQ(config->run.name, "foo");
  EXPECT_EQ(config->optim.loss, CriticLoss::kMse);
  EXPECT_EQ(config->critic.hidden, (std::vector<int>{400, 400}));  // replaced, not appended
  EXPECT_EQ(config->policy.hidden, (std::vector<int>{10, 20}));
  EXPECT_EQ(config->optim.critic_lr, 3e-4);
  EXPECT_EQ(config->seed, std::numeric_limits<uint64_t>::max());
}

TEST(ConfigIo, EmptyListOverrideMakesALinearNetwork) {
  Result<ExperimentConfig> config = Parse(kMinimal, {"critic.hidden=", "policy.hidden=[]"});
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_TRUE(config->critic.hidden.empty());
  EXPECT_TRUE(config->policy.hidden.empty());
}

TEST(ConfigIo, BadOverridesAreAllListedClearly) {
  Result<ExperimentConfig> config =
      Parse(kMinimal, {"optim.batchsize=64", "optimx.batch_size=1", "optim.batch_size=abc", "optim.loss=L1",
                       "critic.hidden=300,x", "optim=3", "no_equals", "optim.batch_size.x=1", "seed=-1",
                       "optim.batch_size=99999999999"});
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.status().code(), StatusCode::kInvalidArgument);
  const std::string& m = config.status().message();
  const std::vector<std::string> expected = {
      "override \"optim.batchsize=64\": optim.batchsize: unknown field (fields of OptimConfig: batch_size,",
      "override \"optimx.batch_size=1\": optimx: unknown field (fields of ExperimentConfig: task,",
      "override \"optim.batch_size=abc\": optim.batch_size: \"abc\" is not valid (expected an integer in",
      "override \"optim.loss=L1\": optim.loss: \"L1\" is not valid (expected one of HUBER, MSE)",
      "override \"critic.hidden=300,x\": critic.hidden: element \"x\"",
      "override \"optim=3\": optim is a message (expected optim.<field>=value, <field> one of: batch_size,",
      "override \"no_equals\": missing '='",
      "override \"optim.batch_size.x=1\": optim.batch_size is a int32 field, not a message",
      "override \"seed=-1\": seed: \"-1\" is not valid (expected an integer in [0, 18446744073709551615])",
      "override \"optim.batch_size=99999999999\": optim.batch_size: \"99999999999\" is not valid",
  };
  for (const std::string& line : expected) EXPECT_NE(m.find(line), std::string::npos) << line << "\n" << m;
}

TEST(ConfigIo, ValidateAcceptsDefaultsAndChecksTaskMembership) {
  ExperimentConfig config;
  EXPECT_TRUE(Validate(config, kTasks).ok());
  EXPECT_TRUE(Validate(config, {}).ok());  // no registry: only non-empty is checked
  config.task.name = "cheetah";
  const Status status = Validate(config, kTasks);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("task.name: \"cheetah\" (expected one of point2d, reacher7dof)"), std::string::npos)
      << status.message();
  EXPECT_TRUE(Validate(config, {}).ok());
  config.task.name = "";
  EXPECT_FALSE(Validate(config, {}).ok());
}

TEST(ConfigIo, ValidateRejectsNonFiniteAndOutOfRangeNumbers) {
  ExperimentConfig config;
  config.optim.critic_lr = std::nan("");
  config.optim.adam_eps = 0.0;
  config.optim.reward_scale = std::numeric_limits<double>::infinity();
  config.optim.adam_beta2 = 1.0;
  config.run.progress_every_s = 0.0;
  config.run.name = "..";
  config.updates_per_env_step = 0;
  config.optim.hard_update_period = 0;
  const Status status = Validate(config, kTasks);
  ASSERT_FALSE(status.ok());
  const std::string& m = status.message();
  for (const char* line : {"optim.critic_lr: nan", "optim.adam_eps: 0", "optim.reward_scale: inf",
                           "optim.adam_beta2: 1 (expected in [0, 1))", "run.progress_every_s: 0", "run.name: \"..\"",
                           "updates_per_env_step: 0 (expected > 0)", "optim.hard_update_period: 0 (expected > 0)"}) {
    EXPECT_NE(m.find(line), std::string::npos) << line << "\n" << m;
  }
  EXPECT_NE(m.find("8 problems"), std::string::npos) << m;
}

// The rollout horizon is relabel.tau_max unless set, and never past what training sees.
TEST(ConfigIo, RolloutTauMaxDefaultsToTauMaxAndStaysWithinIt) {
  ExperimentConfig config;
  config.relabel.tau_max = 15;
  EXPECT_EQ(RolloutTauMax(config, config.control), 15);
  config.control.rollout_tau_max = 4;
  EXPECT_EQ(RolloutTauMax(config, config.control), 4);
  EXPECT_EQ(RolloutTauMax(config, config.eval_control), 15) << "evaluation has its own";
  EXPECT_TRUE(Validate(config, kTasks).ok());
  config.control.rollout_tau_max = 16;
  config.eval_control.rollout_tau_max = -2;
  const Status status = Validate(config, kTasks);
  ASSERT_FALSE(status.ok());
  for (const char* line : {"control.rollout_tau_max: 16 (expected in [-1, relabel.tau_max = 15]",
                           "eval_control.rollout_tau_max: -2 (expected in [-1, relabel.tau_max = 15]"}) {
    EXPECT_NE(status.message().find(line), std::string::npos) << line << "\n" << status.message();
  }
}

TEST(ConfigIo, ZeroHiddenLayersAndNoEvalAreValid) {
  ExperimentConfig config;
  config.critic.hidden.clear();
  config.eval.every_env_steps = 0;
  config.eval.episodes = 0;
  EXPECT_TRUE(Validate(config, kTasks).ok());
}

TEST(ConfigIo, MissingFileIsNotFound) {
  Result<ExperimentConfig> config = LoadConfigFile("/nonexistent/x.pbtxt", {}, kTasks);
  ASSERT_FALSE(config.ok());
  EXPECT_EQ(config.status().code(), StatusCode::kNotFound);
  EXPECT_NE(config.status().message().find("/nonexistent/x.pbtxt"), std::string::npos);
}

// Every config shipped in deploy/configs/ validates and round-trips through ToText.
TEST(ConfigIo, EveryDeployConfigValidatesAndRoundTrips) {
  const std::vector<std::string> tasks = {"point2d",          "reacher7dof", "pusher2d",   "pusher2d_shaped",
                                          "half_cheetah_vel", "ant_pos",     "ant_pos_vel"};
  int checked = 0;
  for (const auto& entry : std::filesystem::directory_iterator(std::filesystem::path(DeployConfig("")))) {
    if (entry.path().extension() != ".pbtxt") continue;
    Result<ExperimentConfig> config = LoadConfigFile(entry.path().string(), {}, tasks);
    ASSERT_TRUE(config.ok()) << entry.path() << ": " << config.status().ToString();
    const std::string text = ToText(*config);
    Result<ExperimentConfig> again = ParseConfigText(text, {}, tasks, "roundtrip.pbtxt");
    ASSERT_TRUE(again.ok()) << again.status().ToString() << "\n" << text;
    EXPECT_TRUE(SameConfig(*config, *again)) << entry.path();
    ++checked;
  }
  EXPECT_GE(checked, 3);
}

TEST(ConfigIo, BaselinesHaveNoHorizonAndNoPlanner) {
  ExperimentConfig config;
  config.algorithm = Algorithm::kHer;
  config.relabel.tau_max = 5;
  config.eval_control.mode = PlanMode::kGoalSampling;
  config.optim.sparse_reward_threshold = 0;
  const Status status = Validate(config, kTasks);
  ASSERT_FALSE(status.ok());
  for (const char* line : {"relabel.tau_max: 5 (expected 0 for a baseline",
                           "eval_control.mode: goal_sampling (expected DIRECT for a baseline",
                           "optim.sparse_reward_threshold: 0 (expected > 0, finite)"}) {
    EXPECT_NE(status.message().find(line), std::string::npos) << line << "\n" << status.message();
  }
  config.relabel.tau_max = 0;
  config.eval_control.mode = PlanMode::kDirect;
  config.optim.sparse_reward_threshold = 0.05;
  EXPECT_TRUE(Validate(config, kTasks).ok());
  Result<ExperimentConfig> parsed = Parse(std::string(kMinimal) + "algorithm: DDPG_SPARSE\nrelabel { tau_max: 0 }\n");
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_EQ(parsed->algorithm, Algorithm::kDdpgSparse);
}

// Q = -|f| predicts no goal-space state: nothing may plan through it, and only TDM has it.
TEST(ConfigIo, NormCriticRefusesEveryModeThatPlansThroughF) {
  Result<ExperimentConfig> parsed = Parse(std::string(kMinimal) + "critic_structure: NORM\n");
  ASSERT_TRUE(parsed.ok()) << ErrorOf(parsed);
  EXPECT_EQ(parsed->critic_structure, CriticStructure::kNorm);
  ExperimentConfig config = *parsed;
  config.control.mode = PlanMode::kGoalSampling;
  config.eval_control.mode = PlanMode::kMultiStep;
  config.control.use_planner_service = true;
  Status status = Validate(config, kTasks);
  ASSERT_FALSE(status.ok());
  for (const char* line : {"control.mode: goal_sampling (expected direct or pusher_stages with critic_structure NORM",
                           "eval_control.mode: multi_step (expected direct or pusher_stages with critic_structure NORM",
                           "control.use_planner_service: true (expected false with critic_structure NORM"}) {
    EXPECT_NE(status.message().find(line), std::string::npos) << line << "\n" << status.message();
  }
  config.control = ControlConfig{};
  config.eval_control = ControlConfig{};
  EXPECT_TRUE(Validate(config, kTasks).ok());
  config.algorithm = Algorithm::kDdpg;
  config.relabel.tau_max = 0;
  status = Validate(config, kTasks);
  ASSERT_FALSE(status.ok());
  EXPECT_NE(status.message().find("critic_structure: NORM (expected VECTORIZED or SCALAR for DDPG"), std::string::npos)
      << status.message();
}

TEST(ConfigIo, RobotBlockIsValidated) {
  ExperimentConfig config;
  config.robot.channel_prefix = "ARM 0";
  config.robot.torque_scale = 0;
  config.robot.sim_rate_hz = 5000;
  config.robot.status_timeout_ms = -1;
  const Status status = Validate(config, kTasks);
  ASSERT_FALSE(status.ok());
  for (const char* line :
       {"robot.channel_prefix: \"ARM 0\" (expected at most 64 characters from [A-Za-z0-9_])",
        "robot.torque_scale: 0 (expected in (0, 1])", "robot.sim_rate_hz: 5000 (expected in [0, 2000]",
        "robot.status_timeout_ms: -1 (expected > 0 ms"}) {
    EXPECT_NE(status.message().find(line), std::string::npos) << line << "\n" << status.message();
  }
}

TEST(ConfigIo, ToTextSpellsOutEveryFieldAndRoundTripsEdgeValues) {
  ExperimentConfig config;
  config.task.name = "reacher7dof";
  config.critic.hidden.clear();  // linear
  config.policy.hidden = {7};
  config.policy.activation = Activation::kSoftplus;
  config.critic_structure = CriticStructure::kScalar;
  config.relabel.strategy = GoalStrategy::kRollout;
  config.relabel.rollout_goal_fraction = 0.1 + 0.2;  // not exactly 0.3
  config.optim.critic_lr = 1.0 / 3.0;
  config.optim.adam_eps = 1e-300;
  config.optim.loss = CriticLoss::kMse;
  config.optim.target_update = TargetUpdate::kHard;
  config.seed = std::numeric_limits<uint64_t>::max();
  config.run.name = "edge-case_1.0";
  config.run.output_dir = "/tmp/some dir/with \"quotes\"";
  const std::string text = ToText(config);
  for (const char* field : {"task {",
                            "name:",
                            "horizon:",
                            "algorithm: TDM",
                            "critic_structure: SCALAR",
                            "critic {",
                            "hidden: []",
                            "activation: RELU",
                            "policy {",
                            "hidden: [7]",
                            "activation: SOFTPLUS",
                            "capacity:",
                            "strategy: ROLLOUT",
                            "rollout_goal_fraction:",
                            "tau_max:",
                            "batch_size:",
                            "critic_lr:",
                            "policy_lr:",
                            "adam_beta1:",
                            "adam_beta2:",
                            "adam_eps:",
                            "reward_scale:",
                            "discount:",
                            "loss: MSE",
                            "huber_delta:",
                            "target_update: HARD",
                            "polyak:",
                            "hard_update_period:",
                            "policy_pre_activation_weight:",
                            "updates_per_env_step:",
                            "ou_theta:",
                            "ou_sigma:",
                            "every_env_steps:",
                            "episodes:",
                            "seed: 18446744073709551615",
                            "output_dir:",
                            "env_steps:",
                            "checkpoint_every_env_steps:",
                            "progress_every_s:",
                            "threads:"}) {
    EXPECT_NE(text.find(field), std::string::npos) << field << "\n" << text;
  }
  Result<ExperimentConfig> again = Parse(text);
  ASSERT_TRUE(again.ok()) << again.status().ToString() << "\n" << text;
  EXPECT_TRUE(SameConfig(config, *again)) << text;
  EXPECT_TRUE(again->critic.hidden.empty());
}

// Every field of the schema reaches the struct and back: a field missing from a Serialize
// list would keep its default here, or abort in ToProto.
TEST(ConfigIo, EveryProtoFieldChangesTheStructAndPrintsBack) {
  namespace pb = ::google::protobuf;
  const ExperimentConfig defaults;
  const proto::ExperimentConfig base = config_internal::ToProto(defaults);
  int leaves = 0;
  std::function<void(const pb::Descriptor*, std::vector<const pb::FieldDescriptor*>)> walk =
      [&](const pb::Descriptor* d, std::vector<const pb::FieldDescriptor*> trail) {
        for (int i = 0; i < d->field_count(); ++i) {
          const pb::FieldDescriptor* f = d->field(i);
          std::vector<const pb::FieldDescriptor*> here = trail;
          here.push_back(f);
          if (f->cpp_type() == pb::FieldDescriptor::CPPTYPE_MESSAGE) {
            walk(f->message_type(), here);
            continue;
          }
          proto::ExperimentConfig changed = base;
          pb::Message* m = &changed;
          std::string path;
          for (size_t k = 0; k + 1 < here.size(); ++k) {
            m = m->GetReflection()->MutableMessage(m, here[k]);
            path += here[k]->name() + ".";
          }
          path += f->name();
          const pb::Reflection* r = m->GetReflection();
          config_internal::PresentSet present;
          switch (f->cpp_type()) {
            case pb::FieldDescriptor::CPPTYPE_INT32:
              if (f->is_repeated()) {
                r->AddInt32(m, f, 17);
                present.insert(path);
              } else {
                r->SetInt32(m, f, r->GetInt32(*m, f) + 1);
              }
              break;
            case pb::FieldDescriptor::CPPTYPE_INT64: r->SetInt64(m, f, r->GetInt64(*m, f) + 1); break;
            case pb::FieldDescriptor::CPPTYPE_UINT64: r->SetUInt64(m, f, r->GetUInt64(*m, f) + 1); break;
            case pb::FieldDescriptor::CPPTYPE_DOUBLE: r->SetDouble(m, f, r->GetDouble(*m, f) + 0.5); break;
            case pb::FieldDescriptor::CPPTYPE_BOOL: r->SetBool(m, f, !r->GetBool(*m, f)); break;
            case pb::FieldDescriptor::CPPTYPE_STRING: r->SetString(m, f, r->GetString(*m, f) + "x"); break;
            case pb::FieldDescriptor::CPPTYPE_ENUM: {
              const pb::EnumDescriptor* e = f->enum_type();
              const int now = r->GetEnum(*m, f)->index();
              r->SetEnum(m, f, e->value((now + 1) % e->value_count()));
              break;
            }
            default: FAIL() << path << ": a field type this test does not change";
          }
          const ExperimentConfig back = config_internal::FromProto(changed, present);
          EXPECT_FALSE(SameConfig(defaults, back)) << path << " did not reach the struct";
          const proto::ExperimentConfig again = config_internal::ToProto(back);
          EXPECT_TRUE(pb::util::MessageDifferencer::Equals(again, changed)) << path << " did not print back";
          ++leaves;
        }
      };
  walk(proto::ExperimentConfig::descriptor(), {});
  EXPECT_GE(leaves, 85);  // the schema's leaf fields when this test was written
}

// A task file and an algorithm overlay: scalars replaced, lists replaced whole, required fields
// from any file.
TEST(ConfigIo, OverlaysMergeLikeOverrides) {
  const std::string dir = ::testing::TempDir() + "/overlay_test";
  std::filesystem::create_directories(dir);
  auto write = [&](const std::string& name, const std::string& text) {
    std::ofstream(dir + "/" + name) << text;
    return dir + "/" + name;
  };
  const std::string base = write("base.pbtxt", std::string(kMinimal) + R"pb(
    critic {
      hidden: [ 400, 300 ]
      activation: SOFTPLUS
    }
    optim { batch_size: 32 critic_lr: 0.01 }
  )pb");
  const std::string overlay = write("overlay.pbtxt", R"pb(
    algorithm: HER
    critic { hidden: [] }
    optim { batch_size: 128 }
    relabel { tau_max: 0 }
  )pb");
  Result<ExperimentConfig> config = LoadConfigFiles({base, overlay}, {"optim.critic_lr=0.5"}, kTasks);
  ASSERT_TRUE(config.ok()) << config.status().ToString();
  EXPECT_EQ(config->algorithm, Algorithm::kHer);
  EXPECT_TRUE(config->critic.hidden.empty());                   // replaced whole, even by []
  EXPECT_EQ(config->critic.activation, Activation::kSoftplus);  // the base's, not written again
  EXPECT_EQ(config->optim.batch_size, 128);
  EXPECT_EQ(config->optim.critic_lr, 0.5);  // --set comes last
  EXPECT_EQ(config->task.name, "point2d");  // required, from the first file

  // an overlay that leaves a list out keeps the base's list
  const std::string no_list = write("no_list.pbtxt", "algorithm: DDPG\nrelabel { tau_max: 0 }\n");
  Result<ExperimentConfig> kept = LoadConfigFiles({base, no_list}, {}, kTasks);
  ASSERT_TRUE(kept.ok()) << kept.status().ToString();
  EXPECT_EQ(kept->critic.hidden, (std::vector<int>{400, 300}));

  // the order matters: the last file wins
  Result<ExperimentConfig> reversed = LoadConfigFiles({overlay, base}, {}, kTasks);
  ASSERT_TRUE(reversed.ok()) << reversed.status().ToString();
  EXPECT_EQ(reversed->optim.batch_size, 32);
  EXPECT_EQ(reversed->critic.hidden, (std::vector<int>{400, 300}));
}

TEST(ConfigIo, OverlayProblemsNameTheirFile) {
  const std::string dir = ::testing::TempDir() + "/overlay_problems";
  std::filesystem::create_directories(dir);
  const std::string base = dir + "/base.pbtxt";
  const std::string overlay = dir + "/bad.pbtxt";
  std::ofstream(base) << kMinimal;
  std::ofstream(overlay) << "optim { batchsize: 3 }\nalgorithm: DDPG\n";
  Result<ExperimentConfig> config = LoadConfigFiles({base, overlay}, {}, kTasks);
  ASSERT_FALSE(config.ok());
  const std::string error = ErrorOf(config);
  EXPECT_NE(error.find(overlay + ":1:"), std::string::npos) << error;
  EXPECT_NE(error.find("optim.batchsize: unknown field"), std::string::npos) << error;
  // DDPG with TDM's tau_max: the merged config is checked as one
  EXPECT_NE(error.find("relabel.tau_max: 15 (expected 0 for a baseline"), std::string::npos) << error;
  EXPECT_EQ(LoadConfigFiles({base, dir + "/missing.pbtxt"}, {}, kTasks).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(LoadConfigFiles({}, {}, kTasks).status().code(), StatusCode::kInvalidArgument);
}

// Every task with every algorithm overlay in deploy/configs/algorithms/ makes a valid config of
// that algorithm (tdm_robust: TDM with twin critics; tdm_layernorm: TDM with a layer-normalised
// critic), and round-trips.
TEST(ConfigIo, EveryTaskTakesEveryAlgorithmOverlay) {
  const std::vector<std::string> tasks = {"point2d",          "reacher7dof", "pusher2d",   "pusher2d_shaped",
                                          "half_cheetah_vel", "ant_pos",     "ant_pos_vel"};
  const std::map<std::string, Algorithm> overlays = {
      {"ddpg", Algorithm::kDdpg},      {"ddpg_sparse", Algorithm::kDdpgSparse},
      {"her", Algorithm::kHer},        {"model_based", Algorithm::kModelBased},
      {"tdm_robust", Algorithm::kTdm}, {"tdm_layernorm", Algorithm::kTdm}};
  int found = 0;
  for (const auto& entry : std::filesystem::directory_iterator(DeployConfig("algorithms"))) {
    found += overlays.count(entry.path().stem().string()) > 0 ? 1 : 0;
    EXPECT_EQ(overlays.count(entry.path().stem().string()), 1u) << entry.path() << " is not checked here";
  }
  EXPECT_EQ(found, 6);
  for (const std::string& task : tasks) {
    for (const auto& [name, algorithm] : overlays) {
      Result<ExperimentConfig> config =
          LoadConfigFiles({DeployConfig(task + ".pbtxt"), DeployConfig("algorithms/" + name + ".pbtxt")}, {}, tasks);
      ASSERT_TRUE(config.ok()) << task << " + " << name << ": " << config.status().ToString();
      EXPECT_EQ(config->algorithm, algorithm);
      if (name == "tdm_robust") {
        EXPECT_TRUE(config->optim.twin_critics) << task << " + " << name;
        EXPECT_FALSE(config->critic.layer_norm) << task << " + " << name;
      } else if (name == "tdm_layernorm") {
        EXPECT_TRUE(config->critic.layer_norm) << task << " + " << name;
        EXPECT_FALSE(config->optim.twin_critics) << task << " + " << name;
      }
      if (algorithm == Algorithm::kHer || algorithm == Algorithm::kDdpgSparse) {
        // the authors' sparse baselines copied their targets every 1000 env steps
        // (docs/reference.md §1.4); appendix A's polyak 0.95 lets HER's critic diverge
        EXPECT_EQ(config->optim.target_update, TargetUpdate::kHard) << task << " + " << name;
        EXPECT_EQ(config->optim.hard_update_period, 1000 * config->updates_per_env_step) << task << " + " << name;
      } else if (algorithm == Algorithm::kDdpg) {
        EXPECT_EQ(config->optim.target_update, TargetUpdate::kPolyak) << task << " + " << name;
        EXPECT_EQ(config->optim.polyak, 0.999) << task << " + " << name;
      }
      if (algorithm == Algorithm::kTdm) {
        EXPECT_GT(config->relabel.tau_max, 0) << task << " + " << name << " keeps the task's horizon";
      } else {
        EXPECT_EQ(config->relabel.tau_max, 0);
      }
      Result<ExperimentConfig> again = ParseConfigText(ToText(*config), {}, tasks, "roundtrip.pbtxt");
      ASSERT_TRUE(again.ok()) << again.status().ToString();
      EXPECT_TRUE(SameConfig(*config, *again)) << task << " + " << name;
    }
  }
}

TEST(ConfigIo, AlgorithmNamesAreTheFileSpelling) {
  EXPECT_EQ(AlgorithmName(Algorithm::kTdm), "TDM");
  EXPECT_EQ(AlgorithmName(Algorithm::kDdpgSparse), "DDPG_SPARSE");
  EXPECT_EQ(AlgorithmName(Algorithm::kModelBased), "MODEL_BASED");
}

}  // namespace
}  // namespace tdm::common
