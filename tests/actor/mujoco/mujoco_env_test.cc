// MujocoEnv mechanics on tiny inline MJCF: loading errors, action validation and scaling,
// horizon, instability detection, logging hooks.
#include "actor/mujoco/mujoco_env.h"

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <utility>

#include <gtest/gtest.h>

namespace tdm::actor {
namespace {

namespace fs = std::filesystem;
constexpr double kNan = std::numeric_limits<double>::quiet_NaN();

// one damped, limited slider driven by an asymmetric motor; one userdata slot the observation
// exposes (tests write NaN there to fake a non-finite observation)
constexpr const char* kSliderXml = R"(
<mujoco model="slider">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.01" gravity="0 0 0"/>
  <size nuserdata="1"/>
  <worldbody>
    <body name="block">
      <joint name="slide" type="slide" axis="1 0 0" range="-1 1" damping="1"/>
      <geom type="box" size="0.05 0.05 0.05" mass="1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
  <actuator>
    <motor joint="slide" gear="2" ctrlrange="-3 1"/>
  </actuator>
</mujoco>)";

// obs = (qpos, qvel, userdata[0]); goal = qpos; reset qpos U(-0.5, 0.5); goal U(-0.5, 0.5)
MujocoTask SliderTask(int horizon = 10) {
  MujocoTask task;
  task.name = "slider";
  task.mjcf_xml = kSliderXml;
  task.frame_skip = 2;
  task.horizon = horizon;
  task.observation_dim = 3;
  task.goal.indices = {0};
  task.goal.weights = {1.0};
  task.goal.metric_dims = {0};
  task.bind = [](const mjModel&) -> Result<MujocoTaskCallbacks> {
    MujocoTaskCallbacks callbacks;
    callbacks.observe = [](const mjModel&, const mjData& d, Eigen::VectorXd* observation) {
      (*observation)[0] = d.qpos[0];
      (*observation)[1] = d.qvel[0];
      (*observation)[2] = d.userdata[0];
    };
    callbacks.reset = [](const mjModel&, common::Rng& rng, mjData* d) { d->qpos[0] = rng.Uniform(-0.5, 0.5); };
    callbacks.sample_goal = [](const mjModel&, mjData*, common::Rng& rng) {
      return Eigen::VectorXd::Constant(1, rng.Uniform(-0.5, 0.5));
    };
    return callbacks;
  };
  return task;
}

// MuJoCo fixture: any MuJoCo warning a test does not expect fails it.
class MujocoEnvTest : public ::testing::Test {
 protected:
  void SetUp() override {
    saved_warning_ = mju_user_warning;
    mju_user_warning = &FailOnWarning;
  }
  void TearDown() override { mju_user_warning = saved_warning_; }

  // for tests that provoke a warning on purpose: the production handlers (spdlog)
  static void ExpectWarnings() { InstallMujocoLogHandlers(); }

  static std::unique_ptr<MujocoEnv> MakeSlider(int horizon = 10) {
    Result<std::unique_ptr<MujocoEnv>> env = MujocoEnv::Create(SliderTask(horizon));
    EXPECT_TRUE(env.ok()) << env.status().ToString();
    return env.ok() ? std::move(env).value() : nullptr;
  }

 private:
  static void FailOnWarning(const char* message) { ADD_FAILURE() << "unexpected MuJoCo warning: " << message; }
  void (*saved_warning_)(const char*) = nullptr;
};

// a fresh empty directory under the test temp dir
fs::path MakeTempDir(const std::string& stem) {
  std::string pattern = (fs::path(::testing::TempDir()) / (stem + "_XXXXXX")).string();
  char* made = mkdtemp(pattern.data());
  EXPECT_NE(made, nullptr);
  return fs::path(pattern);
}

TEST_F(MujocoEnvTest, LoadMjcfString_BrokenXml_ReturnsMujocoMessage) {
  Result<MjModelPtr> model = LoadMjcfString("<mujoco><worldbody><body></mujoco>", "broken");
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(model.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(model.status().message().find("LoadMjcf(broken)"), std::string::npos) << model.status().message();
  // MuJoCo's own parser text comes through, on one line
  EXPECT_NE(model.status().message().find("XML parse error"), std::string::npos) << model.status().message();
  EXPECT_NE(model.status().message().find("XML_ERROR_MISMATCHED_ELEMENT"), std::string::npos);
  EXPECT_EQ(model.status().message().find('\n'), std::string::npos);
}

TEST_F(MujocoEnvTest, LoadMjcfString_RangeWithoutAutolimits_ReturnsCompilerMessage) {
  Result<MjModelPtr> model = LoadMjcfString(R"(
    <mujoco><worldbody><body><joint type="hinge" range="0 1"/><geom size="0.1"/></body></worldbody></mujoco>)");
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(model.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(model.status().message().find("limited"), std::string::npos) << model.status().message();
}

TEST_F(MujocoEnvTest, LoadMjcfString_Empty_InvalidArgument) {
  Result<MjModelPtr> model = LoadMjcfString("");
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(model.status().code(), StatusCode::kInvalidArgument);
}

TEST_F(MujocoEnvTest, LoadMjcfFile_MissingFile_InvalidArgumentNamingPath) {
  Result<MjModelPtr> model = LoadMjcfFile("/nonexistent/dir/model.xml");
  ASSERT_FALSE(model.ok());
  EXPECT_EQ(model.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(model.status().message().find("/nonexistent/dir/model.xml"), std::string::npos);
}

TEST_F(MujocoEnvTest, Create_FromFilePath_Works) {
  const fs::path dir = MakeTempDir("mujoco_env_file");
  const fs::path file = dir / "slider.xml";
  std::ofstream(file) << kSliderXml;
  MujocoTask task = SliderTask();
  task.mjcf_xml.clear();
  task.mjcf_path = file.string();
  Result<std::unique_ptr<MujocoEnv>> env = MujocoEnv::Create(std::move(task));
  ASSERT_TRUE(env.ok()) << env.status().ToString();
  EXPECT_EQ((*env)->spec().action_dim, 1);
  fs::remove_all(dir);
}

TEST_F(MujocoEnvTest, Create_BrokenXml_CarriesMujocoMessage) {
  MujocoTask task = SliderTask();
  task.mjcf_xml = "<mujoco><worldbody>";
  Result<std::unique_ptr<MujocoEnv>> env = MujocoEnv::Create(std::move(task));
  ASSERT_FALSE(env.ok());
  EXPECT_EQ(env.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(env.status().message().find("MujocoEnv::Create(task=slider)"), std::string::npos);
  EXPECT_NE(env.status().message().find("XML parse error"), std::string::npos) << env.status().message();
}

TEST_F(MujocoEnvTest, Create_BadTaskFields_ListsEveryProblem) {
  MujocoTask task = SliderTask();
  task.frame_skip = 0;
  task.horizon = -1;
  task.goal.indices = {5};
  task.goal.metric_dims = {3};
  Result<std::unique_ptr<MujocoEnv>> env = MujocoEnv::Create(std::move(task));
  ASSERT_FALSE(env.ok());
  const std::string& message = env.status().message();
  EXPECT_EQ(env.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(message.find("frame_skip is 0"), std::string::npos) << message;
  EXPECT_NE(message.find("horizon is -1"), std::string::npos) << message;
  EXPECT_NE(message.find("goal.indices[0] is 5, expected in [0, 3)"), std::string::npos) << message;
  EXPECT_NE(message.find("goal.metric_dims[0] is 3"), std::string::npos) << message;
}

TEST_F(MujocoEnvTest, Create_SplitMetricWithoutTwoParts_InvalidArgument) {
  MujocoTask task = SliderTask();
  task.goal.metric = common::MetricKind::kSplitWeighted;
  task.goal.metric_split = static_cast<int>(task.goal.metric_dims.size());  // nothing in the second part
  Result<std::unique_ptr<MujocoEnv>> env = MujocoEnv::Create(std::move(task));
  ASSERT_FALSE(env.ok());
  EXPECT_EQ(env.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(env.status().message().find("goal.metric_split is 1, expected in [1, 1)"), std::string::npos)
      << env.status().message();
}

TEST_F(MujocoEnvTest, Create_UnlimitedActuator_InvalidArgument) {
  MujocoTask task = SliderTask();
  task.mjcf_xml = R"(
    <mujoco><compiler autolimits="true"/><worldbody><body><joint name="j" type="slide"/>
      <geom size="0.1" mass="1"/></body></worldbody>
      <actuator><motor name="m" joint="j"/></actuator></mujoco>)";
  Result<std::unique_ptr<MujocoEnv>> env = MujocoEnv::Create(std::move(task));
  ASSERT_FALSE(env.ok());
  EXPECT_NE(env.status().message().find("actuator 0 (m) is not ctrllimited"), std::string::npos)
      << env.status().message();
}

TEST_F(MujocoEnvTest, Create_BindError_IsReturned) {
  MujocoTask task = SliderTask();
  task.bind = [](const mjModel&) -> Result<MujocoTaskCallbacks> {
    return InvalidArgumentError("the model has no body 'hand'");
  };
  Result<std::unique_ptr<MujocoEnv>> env = MujocoEnv::Create(std::move(task));
  ASSERT_FALSE(env.ok());
  EXPECT_NE(env.status().message().find("no body 'hand'"), std::string::npos);
}

TEST_F(MujocoEnvTest, Spec_FromTaskAndModel) {
  auto env = MakeSlider(7);
  ASSERT_NE(env, nullptr);
  EXPECT_EQ(env->spec().name, "slider");
  EXPECT_EQ(env->spec().observation_dim, 3);
  EXPECT_EQ(env->spec().action_dim, 1);
  EXPECT_EQ(env->spec().horizon, 7);
  EXPECT_DOUBLE_EQ(env->spec().control_dt_s, 0.02);
  EXPECT_EQ(env->spec().goal_dim(), 1);
  EXPECT_EQ(env->goal(), Eigen::VectorXd::Zero(1));
}

TEST_F(MujocoEnvTest, Step_BeforeReset_FailedPrecondition) {
  auto env = MakeSlider();
  ASSERT_NE(env, nullptr);
  Result<StepResult> step = env->Step(Eigen::VectorXd::Zero(1));
  ASSERT_FALSE(step.ok());
  EXPECT_EQ(step.status().code(), StatusCode::kFailedPrecondition);
}

TEST_F(MujocoEnvTest, Step_NormalisedActionMapsOntoCtrlrange) {
  auto env = MakeSlider();
  ASSERT_NE(env, nullptr);
  ASSERT_TRUE(env->Reset(1).ok());
  // ctrlrange [-3, 1]: -1 -> -3, 0 -> -1, +1 -> 1, out of range clipped
  const std::pair<double, double> cases[] = {{1.0, 1.0}, {-1.0, -3.0}, {0.0, -1.0},
                                             {0.5, 0.0}, {7.0, 1.0},   {-9.0, -3.0}};
  for (const auto& [action, ctrl] : cases) {
    Result<StepResult> step = env->Step(Eigen::VectorXd::Constant(1, action));
    ASSERT_TRUE(step.ok()) << step.status().ToString();
    EXPECT_DOUBLE_EQ(env->data()->ctrl[0], ctrl) << "action " << action;
  }
  EXPECT_EQ(env->ctrl_low()[0], -3.0);
  EXPECT_EQ(env->ctrl_high()[0], 1.0);
}

TEST_F(MujocoEnvTest, Step_BadAction_InvalidArgumentAndStateUnchanged) {
  auto env = MakeSlider();
  ASSERT_NE(env, nullptr);
  ASSERT_TRUE(env->Reset(3).ok());
  ASSERT_TRUE(env->Step(Eigen::VectorXd::Constant(1, 0.3)).ok());
  const double qpos = env->data()->qpos[0], qvel = env->data()->qvel[0], time = env->data()->time;
  const double ctrl = env->data()->ctrl[0];

  Result<StepResult> wrong_size = env->Step(Eigen::VectorXd::Zero(2));
  ASSERT_FALSE(wrong_size.ok());
  EXPECT_EQ(wrong_size.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(wrong_size.status().message().find("action has size 2, expected 1"), std::string::npos)
      << wrong_size.status().message();

  Result<StepResult> nan = env->Step(Eigen::VectorXd::Constant(1, kNan));
  ASSERT_FALSE(nan.ok());
  EXPECT_EQ(nan.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(nan.status().message().find("action[0] is nan"), std::string::npos) << nan.status().message();

  Result<StepResult> inf = env->Step(Eigen::VectorXd::Constant(1, std::numeric_limits<double>::infinity()));
  ASSERT_FALSE(inf.ok());
  EXPECT_NE(inf.status().message().find("action[0] is inf"), std::string::npos) << inf.status().message();

  EXPECT_EQ(env->data()->qpos[0], qpos);
  EXPECT_EQ(env->data()->qvel[0], qvel);
  EXPECT_EQ(env->data()->time, time);
  EXPECT_EQ(env->data()->ctrl[0], ctrl);
  EXPECT_EQ(env->steps(), 1);
  // and the episode goes on
  EXPECT_TRUE(env->Step(Eigen::VectorXd::Zero(1)).ok());
}

TEST_F(MujocoEnvTest, Step_TimeLimitExactlyAtHorizon) {
  constexpr int kHorizon = 4;
  auto env = MakeSlider(kHorizon);
  ASSERT_NE(env, nullptr);
  ASSERT_TRUE(env->Reset(0).ok());
  for (int t = 1; t <= kHorizon; ++t) {
    Result<StepResult> step = env->Step(Eigen::VectorXd::Zero(1));
    ASSERT_TRUE(step.ok()) << step.status().ToString();
    EXPECT_EQ(env->steps(), t);
    EXPECT_FALSE(step->terminated);
    EXPECT_EQ(step->truncated, t == kHorizon) << "step " << t;
    EXPECT_EQ(step->truncation_reason, t == kHorizon ? "time_limit" : "") << "step " << t;
  }
  EXPECT_FALSE(env->episode_running());
  Result<StepResult> past = env->Step(Eigen::VectorXd::Zero(1));
  ASSERT_FALSE(past.ok());
  EXPECT_EQ(past.status().code(), StatusCode::kFailedPrecondition);
  // a new episode starts from zero
  ASSERT_TRUE(env->Reset(0).ok());
  EXPECT_EQ(env->steps(), 0);
  EXPECT_TRUE(env->Step(Eigen::VectorXd::Zero(1)).ok());
}

TEST_F(MujocoEnvTest, Step_SimulatesFrameSkipSubsteps) {
  auto env = MakeSlider();
  ASSERT_NE(env, nullptr);
  ASSERT_TRUE(env->Reset(0).ok());
  ASSERT_TRUE(env->Step(Eigen::VectorXd::Zero(1)).ok());
  ASSERT_TRUE(env->Step(Eigen::VectorXd::Zero(1)).ok());
  EXPECT_NEAR(env->data()->time, 2 * env->spec().control_dt_s, 1e-12);
}

TEST_F(MujocoEnvTest, Reset_SameSeedSameState) {
  auto env = MakeSlider();
  ASSERT_NE(env, nullptr);
  Result<Eigen::VectorXd> first = env->Reset(42);
  ASSERT_TRUE(first.ok());
  ASSERT_TRUE(env->Step(Eigen::VectorXd::Constant(1, 1.0)).ok());
  Result<Eigen::VectorXd> again = env->Reset(42);
  Result<Eigen::VectorXd> other = env->Reset(43);
  ASSERT_TRUE(again.ok() && other.ok());
  EXPECT_EQ(*first, *again);
  EXPECT_NE((*first)[0], (*other)[0]);
}

TEST_F(MujocoEnvTest, Reward_IsNegativeMetricDistanceToGoal) {
  auto env = MakeSlider();
  ASSERT_NE(env, nullptr);
  env->SetGoal(Eigen::VectorXd::Constant(1, 0.25));
  ASSERT_TRUE(env->Reset(5).ok());
  Result<StepResult> step = env->Step(Eigen::VectorXd::Zero(1));
  ASSERT_TRUE(step.ok());
  EXPECT_DOUBLE_EQ(step->reward, -std::abs(step->observation[0] - 0.25));
  EXPECT_DOUBLE_EQ(env->FinalDistance(step->observation, env->goal()), std::abs(step->observation[0] - 0.25));
}

TEST_F(MujocoEnvTest, Step_NanQvel_TruncatesWithBadQvel) {
  ExpectWarnings();
  auto env = MakeSlider();
  ASSERT_NE(env, nullptr);
  ASSERT_TRUE(env->Reset(0).ok());
  ASSERT_TRUE(env->Step(Eigen::VectorXd::Zero(1)).ok());
  env->data()->qvel[0] = kNan;
  Result<StepResult> step = env->Step(Eigen::VectorXd::Zero(1));
  ASSERT_TRUE(step.ok()) << step.status().ToString();
  EXPECT_TRUE(step->truncated);
  EXPECT_FALSE(step->terminated);
  EXPECT_EQ(step->truncation_reason, "sim_bad_qvel");
  EXPECT_TRUE(step->observation.allFinite());  // MuJoCo reset the state
  EXPECT_FALSE(env->episode_running());
  EXPECT_EQ(env->Step(Eigen::VectorXd::Zero(1)).status().code(), StatusCode::kFailedPrecondition);

  // the next episode detects a repeat (Reset clears MuJoCo's counters)
  ASSERT_TRUE(env->Reset(0).ok());
  Result<StepResult> clean = env->Step(Eigen::VectorXd::Zero(1));
  ASSERT_TRUE(clean.ok());
  EXPECT_FALSE(clean->truncated);
  env->data()->qvel[0] = kNan;
  Result<StepResult> again = env->Step(Eigen::VectorXd::Zero(1));
  ASSERT_TRUE(again.ok());
  EXPECT_EQ(again->truncation_reason, "sim_bad_qvel");
}

TEST_F(MujocoEnvTest, Step_HugeQvel_TruncatesWithMujocoInstabilityReason) {
  ExpectWarnings();
  auto env = MakeSlider();
  ASSERT_NE(env, nullptr);
  // beyond mjMAXVAL: MuJoCo's qvel check fires
  ASSERT_TRUE(env->Reset(0).ok());
  env->data()->qvel[0] = 1e11;
  Result<StepResult> step = env->Step(Eigen::VectorXd::Zero(1));
  ASSERT_TRUE(step.ok());
  EXPECT_TRUE(step->truncated);
  EXPECT_EQ(step->truncation_reason, "sim_bad_qvel");
  // finite but huge: the joint limit blows qacc up within the frame skip
  ASSERT_TRUE(env->Reset(0).ok());
  env->data()->qvel[0] = 1e9;
  step = env->Step(Eigen::VectorXd::Zero(1));
  ASSERT_TRUE(step.ok());
  EXPECT_TRUE(step->truncated);
  EXPECT_TRUE(step->truncation_reason == "sim_bad_qacc" || step->truncation_reason == "sim_bad_qvel")
      << step->truncation_reason;
}

TEST_F(MujocoEnvTest, Step_WarningWhoseCounterWasAlreadySet_StillDetected) {
  // MuJoCo's in-step reset zeroes every counter and then sets the one that fired to 1, so a
  // counter already at 1 looks unchanged; time running backwards still gives it away
  ExpectWarnings();
  auto env = MakeSlider();
  ASSERT_NE(env, nullptr);
  ASSERT_TRUE(env->Reset(0).ok());
  ASSERT_TRUE(env->Step(Eigen::VectorXd::Zero(1)).ok());
  env->data()->warning[mjWARN_BADQVEL].number = 1;
  env->data()->qvel[0] = kNan;
  Result<StepResult> step = env->Step(Eigen::VectorXd::Zero(1));
  ASSERT_TRUE(step.ok());
  EXPECT_TRUE(step->truncated);
  EXPECT_EQ(step->truncation_reason, "sim_bad_qvel");
}

TEST_F(MujocoEnvTest, Step_NonfiniteObservation_TruncatesWithSimNonfinite) {
  auto env = MakeSlider();
  ASSERT_NE(env, nullptr);
  ASSERT_TRUE(env->Reset(0).ok());
  env->data()->userdata[0] = kNan;  // observed as obs[2]; MuJoCo itself does not check userdata
  Result<StepResult> step = env->Step(Eigen::VectorXd::Zero(1));
  ASSERT_TRUE(step.ok());
  EXPECT_TRUE(step->truncated);
  EXPECT_EQ(step->truncation_reason, "sim_nonfinite");
  EXPECT_EQ(step->reward, 0.0);
}

TEST_F(MujocoEnvTest, Reset_NonfiniteStart_FailedPrecondition) {
  MujocoTask task = SliderTask();
  task.bind = [bind = task.bind](const mjModel& m) -> Result<MujocoTaskCallbacks> {
    Result<MujocoTaskCallbacks> callbacks = bind(m);
    if (callbacks.ok()) callbacks->reset = [](const mjModel&, common::Rng&, mjData* d) { d->qvel[0] = kNan; };
    return callbacks;
  };
  Result<std::unique_ptr<MujocoEnv>> env = MujocoEnv::Create(std::move(task));
  ASSERT_TRUE(env.ok()) << env.status().ToString();
  Result<Eigen::VectorXd> reset = (*env)->Reset(0);
  ASSERT_FALSE(reset.ok());
  EXPECT_EQ(reset.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(reset.status().message().find("qvel[0] is nan"), std::string::npos) << reset.status().message();
  EXPECT_FALSE((*env)->episode_running());
}

TEST_F(MujocoEnvTest, LogHandlers_NoMujocoLogFileInWorkingDirectory) {
  ExpectWarnings();
  const fs::path previous = fs::current_path();
  const fs::path dir = MakeTempDir("mujoco_env_log");
  fs::current_path(dir);
  {
    auto env = MakeSlider();
    ASSERT_NE(env, nullptr);
    ASSERT_TRUE(env->Reset(0).ok());
    env->data()->qvel[0] = kNan;  // makes MuJoCo warn
    Result<StepResult> step = env->Step(Eigen::VectorXd::Zero(1));
    ASSERT_TRUE(step.ok());
    EXPECT_EQ(step->truncation_reason, "sim_bad_qvel");
    EXPECT_FALSE(LoadMjcfString("<mujoco><bad").ok());
  }
  EXPECT_FALSE(fs::exists(dir / "MUJOCO_LOG.TXT"));
  EXPECT_TRUE(fs::is_empty(dir));
  fs::current_path(previous);
  fs::remove_all(dir);
}

TEST_F(MujocoEnvTest, InstallMissingHandlers_KeepsCallersHook) {
  // the fixture's hook is set: creating an env must not replace it
  void (*before)(const char*) = mju_user_warning;
  auto env = MakeSlider();
  ASSERT_NE(env, nullptr);
  EXPECT_EQ(mju_user_warning, before);
}

}  // namespace
}  // namespace tdm::actor
