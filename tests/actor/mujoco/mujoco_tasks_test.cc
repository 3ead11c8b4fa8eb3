// The task registry and the built-in tasks (point2d, reacher7dof, pusher2d): specs, models, reset
// and goal distributions, forward kinematics, and point2d's difficulty. The cheetah and the ants
// are in locomotion_tasks_test.cc.
#include "actor/mujoco/tasks.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "mujoco_test_util.h"

namespace tdm::actor {
namespace {

namespace fs = std::filesystem;

// ------------------------------------------------------------------ registry

TEST_F(MujocoTasksTest, TaskNames_ListsBuiltInTasks) {
  EXPECT_EQ(TaskNames(), (std::vector<std::string>{"point2d", "reacher7dof", "pusher2d", "pusher2d_shaped",
                                                   "half_cheetah_vel", "ant_pos", "ant_pos_vel"}));
}

TEST_F(MujocoTasksTest, MakeTask_UnknownName_ListsKnownNames) {
  Result<std::unique_ptr<MujocoEnv>> env = MakeTask("ant_maze", 0);
  ASSERT_FALSE(env.ok());
  EXPECT_EQ(env.status().code(), StatusCode::kInvalidArgument);
  const std::string& message = env.status().message();
  EXPECT_NE(message.find("'ant_maze'"), std::string::npos) << message;
  EXPECT_NE(message.find("point2d, reacher7dof, pusher2d, pusher2d_shaped, half_cheetah_vel, ant_pos, ant_pos_vel"),
            std::string::npos)
      << message;
}

TEST_F(MujocoTasksTest, MakeTask_HorizonOverride) {
  auto env = Make("point2d", 7);
  ASSERT_NE(env, nullptr);
  EXPECT_EQ(env->spec().horizon, 7);
  Result<std::unique_ptr<MujocoEnv>> negative = MakeTask("point2d", -3);
  ASSERT_FALSE(negative.ok());
  EXPECT_EQ(negative.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(negative.status().message().find("horizon_override is -3"), std::string::npos);
}

TEST_F(MujocoTasksTest, EmbeddedModels_HoldBothModelFiles) {
  std::vector<std::string> names;
  for (const EmbeddedModel& model : EmbeddedModels()) names.emplace_back(model.name);
  EXPECT_EQ(names, (std::vector<std::string>{"point2d", "reacher7dof", "pusher2d", "half_cheetah", "ant"}));
  Result<std::string> reacher = EmbeddedMjcf("reacher7dof");
  ASSERT_TRUE(reacher.ok());
  EXPECT_NE(reacher->find("<mujoco model=\"reacher7dof\">"), std::string::npos);
  Result<std::string> missing = EmbeddedMjcf("humanoid");
  ASSERT_FALSE(missing.ok());
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
  EXPECT_NE(missing.status().message().find("point2d, reacher7dof"), std::string::npos);
}

TEST_F(MujocoTasksTest, TaskDefinition_OnUsersModelFile_MatchesEmbedded) {
  const fs::path dir = MakeTempDir("mujoco_tasks_file");
  const fs::path file = dir / "my_reacher.xml";
  std::ofstream(file) << EmbeddedMjcf("reacher7dof").value();
  Result<MujocoTask> task = TaskDefinition("reacher7dof");
  ASSERT_TRUE(task.ok());
  task->mjcf_xml.clear();
  task->mjcf_path = file.string();
  Result<std::unique_ptr<MujocoEnv>> from_file = MujocoEnv::Create(std::move(task).value());
  ASSERT_TRUE(from_file.ok()) << from_file.status().ToString();
  auto embedded = Make("reacher7dof");
  ASSERT_NE(embedded, nullptr);
  EXPECT_EQ((*from_file)->Reset(9).value(), embedded->Reset(9).value());
  fs::remove_all(dir);
}

// The spec's model fingerprint follows what MuJoCo compiled: the same for the same model (and
// for a copy whose XML differs only in a comment), different for another model or a changed
// physical value.
TEST_F(MujocoTasksTest, ModelFingerprint_FollowsTheCompiledModel) {
  auto a = Make("half_cheetah_vel"), b = Make("half_cheetah_vel"), ant = Make("ant_pos");
  ASSERT_TRUE(a && b && ant);
  EXPECT_EQ(a->spec().model_fingerprint.rfind("mjb-fnv1a64:", 0), 0u) << a->spec().model_fingerprint;
  EXPECT_EQ(a->spec().model_fingerprint, b->spec().model_fingerprint);
  EXPECT_NE(a->spec().model_fingerprint, ant->spec().model_fingerprint);
  auto variant = [](const std::string& from, const std::string& to) {
    Result<MujocoTask> task = TaskDefinition("half_cheetah_vel");
    EXPECT_TRUE(task.ok());
    const size_t at = task->mjcf_xml.find(from);
    EXPECT_NE(at, std::string::npos) << from;
    task->mjcf_xml.replace(at, from.size(), to);
    Result<std::unique_ptr<MujocoEnv>> env = MujocoEnv::Create(std::move(task).value());
    EXPECT_TRUE(env.ok()) << env.status().ToString();
    return env.ok() ? (*env)->spec().model_fingerprint : std::string();
  };
  EXPECT_EQ(variant("<worldbody>", "<!-- a comment --><worldbody>"), a->spec().model_fingerprint);
  EXPECT_NE(variant("friction=\"0.4 0.1 0.1\"", "friction=\"0.5 0.1 0.1\""), a->spec().model_fingerprint);
}

TEST_F(MujocoTasksTest, TaskDefinition_OnWrongModel_ListsWhatIsMissing) {
  Result<MujocoTask> task = TaskDefinition("reacher7dof");
  ASSERT_TRUE(task.ok());
  task->mjcf_xml = EmbeddedMjcf("point2d").value();
  Result<std::unique_ptr<MujocoEnv>> env = MujocoEnv::Create(std::move(task).value());
  ASSERT_FALSE(env.ok());
  const std::string& message = env.status().message();
  EXPECT_EQ(env.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(message.find("2 actuators, expected 7"), std::string::npos) << message;
  EXPECT_NE(message.find("no body 'tips_arm'"), std::string::npos) << message;
}

// ------------------------------------------------------------------ point2d

TEST_F(MujocoTasksTest, Point2d_Spec) {
  auto env = Make("point2d");
  ASSERT_NE(env, nullptr);
  const common::EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.name, "point2d");
  EXPECT_EQ(spec.observation_dim, 4);
  EXPECT_EQ(spec.action_dim, 2);
  EXPECT_EQ(spec.horizon, 25);
  EXPECT_DOUBLE_EQ(spec.control_dt_s, 0.05);
  EXPECT_EQ(spec.goal.indices, (std::vector<int>{0, 1}));
  EXPECT_EQ(spec.goal.weights, (std::vector<double>{1.0, 1.0}));
  EXPECT_EQ(spec.goal.metric_dims, (std::vector<int>{0, 1}));
  EXPECT_TRUE(spec.goal.free_dims.empty());
  // model: no gravity, no contacts, 1 kg, ctrl +-1
  const mjModel* m = env->model();
  EXPECT_EQ(m->nq, 2);
  EXPECT_EQ(m->nv, 2);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.01);
  EXPECT_EQ(m->opt.gravity[2], 0.0);
  EXPECT_TRUE(m->opt.disableflags & mjDSBL_CONTACT);
  for (int j = 0; j < 2; ++j) {
    EXPECT_TRUE(m->jnt_limited[j]);
    EXPECT_EQ(m->jnt_range[2 * j], -1.0);
    EXPECT_EQ(m->jnt_range[2 * j + 1], 1.0);
  }
  EXPECT_EQ(env->ctrl_low(), Eigen::Vector2d(-1, -1));
  EXPECT_EQ(env->ctrl_high(), Eigen::Vector2d(1, 1));
}

TEST_F(MujocoTasksTest, Point2d_ResetInBoxAtRestAndDeterministic) {
  auto env = Make("point2d");
  ASSERT_NE(env, nullptr);
  for (uint64_t seed = 0; seed < 50; ++seed) {
    Eigen::VectorXd obs = env->Reset(seed).value();
    EXPECT_LE(obs.head(2).cwiseAbs().maxCoeff(), kPoint2dResetHalfWidth);
    EXPECT_EQ(obs[2], 0.0);
    EXPECT_EQ(obs[3], 0.0);
    EXPECT_EQ(env->Reset(seed).value(), obs);
  }
  EXPECT_NE(env->Reset(1).value(), env->Reset(2).value());
}

TEST_F(MujocoTasksTest, Point2d_GoalsInBoxAndMarkerFollows) {
  auto env = Make("point2d");
  ASSERT_NE(env, nullptr);
  common::Rng rng(4);
  for (int i = 0; i < 100; ++i) {
    Eigen::VectorXd goal = env->SampleGoal(rng);
    ASSERT_EQ(goal.size(), 2);
    EXPECT_LE(goal.cwiseAbs().maxCoeff(), kPoint2dGoalHalfWidth);
  }
  const Eigen::Vector2d goal(0.3, -0.4);
  env->SetGoal(goal);
  ASSERT_TRUE(env->Reset(0).ok());
  const int marker = mj_name2id(env->model(), mjOBJ_BODY, "goal");
  ASSERT_GE(marker, 0);
  EXPECT_DOUBLE_EQ(env->data()->xpos[3 * marker + 0], 0.3);
  EXPECT_DOUBLE_EQ(env->data()->xpos[3 * marker + 1], -0.4);
}

// Fixed seed; tolerance stated. Measured: mean 0.91 (seed 123, 200 episodes); the two uniform
// boxes alone give ~0.83 (1.6 x the mean distance of two points in a unit square), the random
// walk adds the rest.
// The learner refuses data outside EnvSpec::observation_bound, so no real rollout may come near
// it: bang-bang actions held for random stretches (the hardest the motors can drive the model)
// stay within half of every bound on every task.
TEST_F(MujocoTasksTest, EveryTask_ObservationBoundsHoldWithRoomUnderBangBangActions) {
  for (const std::string& name : TaskNames()) {
    auto env = Make(name);
    ASSERT_NE(env, nullptr);
    const common::EnvSpec& spec = env->spec();
    ASSERT_EQ(static_cast<int>(spec.observation_bound.size()), spec.observation_dim) << name;
    common::Rng rng(7);
    double worst = 0.0;
    int worst_dim = -1;
    auto check = [&](const Eigen::VectorXd& obs) {
      for (int d = 0; d < spec.observation_dim; ++d) {
        const double ratio = std::abs(obs[d]) / spec.observation_bound[d];
        if (ratio > worst) worst = ratio, worst_dim = d;
      }
    };
    for (int e = 0; e < 10; ++e) {
      env->SetGoal(env->SampleGoal(rng));
      check(env->Reset(rng.NextSeed()).value());
      Eigen::VectorXd action(spec.action_dim);
      for (int t = 0; t < spec.horizon; ++t) {
        if (t % 10 == 0) {
          for (int i = 0; i < spec.action_dim; ++i) action[i] = rng.Uniform(0, 1) < 0.5 ? -1.0 : 1.0;
        }
        auto outcome = env->Step(action);
        ASSERT_TRUE(outcome.ok()) << name << ": " << outcome.status().ToString();
        check(outcome->observation);
        if (outcome->terminated || outcome->truncated) break;
      }
    }
    RecordProperty(name + "_worst_bound_ratio", std::to_string(worst));
    EXPECT_LT(worst, 0.5) << name << ": observation dim " << worst_dim << " reached " << worst << " of its bound";
  }
}

TEST_F(MujocoTasksTest, Point2d_RandomPolicyFinalDistanceNearOne) {
  auto env = Make("point2d");
  ASSERT_NE(env, nullptr);
  common::Rng rng(123);
  constexpr int kEpisodes = 200;
  double sum = 0.0;
  for (int e = 0; e < kEpisodes; ++e) {
    env->SetGoal(env->SampleGoal(rng));
    Eigen::VectorXd obs = env->Reset(rng.NextSeed()).value();
    for (int t = 0; t < env->spec().horizon; ++t) {
      Eigen::Vector2d action(rng.Uniform(-1, 1), rng.Uniform(-1, 1));
      obs = env->Step(action).value().observation;
    }
    sum += env->FinalDistance(obs, env->goal());
  }
  const double mean = sum / kEpisodes;
  RecordProperty("random_policy_mean_final_distance", std::to_string(mean));
  EXPECT_GT(mean, 0.8);
  EXPECT_LT(mean, 1.05);
}

// The task is solvable within its horizon: a saturated PD controller gets every episode under
// 0.05 m (measured: worst 0.0015 m over 200 episodes; reached within 17 steps).
TEST_F(MujocoTasksTest, Point2d_PdControllerReachesGoalWithinHorizon) {
  auto env = Make("point2d");
  ASSERT_NE(env, nullptr);
  constexpr double kP = 20.0, kD = 3.0;  // per m and per m/s of error, in normalised action
  common::Rng rng(7);
  double worst = 0.0;
  for (int e = 0; e < 200; ++e) {
    env->SetGoal(env->SampleGoal(rng));
    Eigen::VectorXd obs = env->Reset(rng.NextSeed()).value();
    Result<StepResult> step = StepResult{};
    for (int t = 0; t < env->spec().horizon; ++t) {
      Eigen::Vector2d action;
      for (int k = 0; k < 2; ++k) action[k] = std::clamp(kP * (env->goal()[k] - obs[k]) - kD * obs[2 + k], -1.0, 1.0);
      step = env->Step(action);
      ASSERT_TRUE(step.ok());
      obs = step->observation;
    }
    EXPECT_EQ(step->truncation_reason, "time_limit");
    worst = std::max(worst, env->FinalDistance(obs, env->goal()));
  }
  EXPECT_LT(worst, 0.05);
}

// ------------------------------------------------------------------ reacher7dof

TEST_F(MujocoTasksTest, Reacher7Dof_Spec) {
  auto env = Make("reacher7dof");
  ASSERT_NE(env, nullptr);
  const common::EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.name, "reacher7dof");
  EXPECT_EQ(spec.observation_dim, 17);
  EXPECT_EQ(spec.action_dim, 7);
  EXPECT_EQ(spec.horizon, 100);
  EXPECT_DOUBLE_EQ(spec.control_dt_s, 0.05);
  EXPECT_EQ(spec.goal.indices, Range(0, 17));
  EXPECT_EQ(spec.goal.weights, std::vector<double>(17, 1.0));
  EXPECT_EQ(spec.goal.metric_dims, (std::vector<int>{14, 15, 16}));
  EXPECT_EQ(spec.goal.free_dims, Range(0, 14));
}

// the MJCF carries the numbers of docs/reference.md §5.4
TEST_F(MujocoTasksTest, Reacher7Dof_ModelMatchesReferenceArm) {
  auto env = Make("reacher7dof");
  ASSERT_NE(env, nullptr);
  const mjModel* m = env->model();
  EXPECT_EQ(m->nq, 7);
  EXPECT_EQ(m->nv, 7);
  EXPECT_EQ(m->nu, 7);
  EXPECT_DOUBLE_EQ(m->opt.timestep, 0.01);
  EXPECT_EQ(m->opt.integrator, mjINT_EULER);
  EXPECT_EQ(m->opt.gravity[0], 0.0);
  EXPECT_EQ(m->opt.gravity[1], 0.0);
  EXPECT_EQ(m->opt.gravity[2], 0.0);
  const double low[7] = {-2.2854, -0.5236, -1.5, -2.3213, -1.5, -1.094, -1.5};
  const double high[7] = {1.714602, 1.3963, 1.7, 0.0, 1.5, 0.0, 1.5};
  const double damping[7] = {1, 1, 0.1, 0.1, 0.1, 0.1, 0.1};
  const int axis[7] = {2, 1, 0, 1, 0, 1, 0};  // z, y, x, y, x, y, x
  for (int j = 0; j < 7; ++j) {
    EXPECT_EQ(m->jnt_type[j], mjJNT_HINGE) << j;
    EXPECT_TRUE(m->jnt_limited[j]) << j;
    EXPECT_DOUBLE_EQ(m->jnt_range[2 * j], low[j]) << j;
    EXPECT_DOUBLE_EQ(m->jnt_range[2 * j + 1], high[j]) << j;
    EXPECT_DOUBLE_EQ(m->dof_damping[j], damping[j]) << j;
    EXPECT_DOUBLE_EQ(m->dof_armature[j], 0.04) << j;
    EXPECT_EQ(m->jnt_axis[3 * j + axis[j]], 1.0) << j;
    EXPECT_DOUBLE_EQ(m->actuator_gear[6 * j], 1.0) << j;
    EXPECT_EQ(m->actuator_trnid[2 * j], j) << j;
    // the goal box lies inside the joint range
    EXPECT_GE(kReacher7DofGoalJointLow[j], low[j]) << j;
    EXPECT_LE(kReacher7DofGoalJointHigh[j], high[j]) << j;
  }
  EXPECT_EQ(env->ctrl_low(), Eigen::VectorXd::Constant(7, -2.0));
  EXPECT_EQ(env->ctrl_high(), Eigen::VectorXd::Constant(7, 2.0));
  for (int g = 0; g < m->ngeom; ++g) {
    EXPECT_EQ(m->geom_contype[g], 0) << g;
    EXPECT_EQ(m->geom_conaffinity[g], 0) << g;
  }
  // upper arm: shoulder lift 3.14 kg, upper arm (+ roll link) 1.72 kg (density 300)
  EXPECT_NEAR(m->body_mass[mj_name2id(m, mjOBJ_BODY, "shoulder_lift_link")], 3.14, 0.01);
  EXPECT_NEAR(m->body_mass[mj_name2id(m, mjOBJ_BODY, "upper_arm_roll_link")], 0.086 + 1.63, 0.01);
  // base at (0, -0.6, 0); at qpos0 the arm points along +x, reaching 0.1 + 0.4 + 0.321 + 0.1 m
  Eigen::VectorXd obs = env->Reset(0).value();
  EXPECT_NEAR(obs[14], 0.921, 1e-12);
  EXPECT_NEAR(obs[15], -0.6, 1e-12);
  EXPECT_NEAR(obs[16], 0.0, 1e-12);
}

TEST_F(MujocoTasksTest, Reacher7Dof_ResetAtQpos0WithSmallVelocityAndDeterministic) {
  auto env = Make("reacher7dof");
  ASSERT_NE(env, nullptr);
  for (uint64_t seed = 0; seed < 20; ++seed) {
    Eigen::VectorXd obs = env->Reset(seed).value();
    EXPECT_EQ(obs.head(7), Eigen::VectorXd::Zero(7));
    EXPECT_LE(obs.segment(7, 6).cwiseAbs().maxCoeff(), kReacher7DofResetQvelHalfWidth);
    EXPECT_GT(obs.segment(7, 6).cwiseAbs().maxCoeff(), 0.0);
    EXPECT_EQ(obs[13], 0.0);  // the last joint starts at rest
    EXPECT_EQ(env->Reset(seed).value(), obs);
  }
  EXPECT_NE(env->Reset(1).value(), env->Reset(2).value());
}

TEST_F(MujocoTasksTest, Reacher7Dof_GoalsInLimitsAndConsistentWithForwardKinematics) {
  auto env = Make("reacher7dof");
  ASSERT_NE(env, nullptr);
  common::Rng rng(11);
  Eigen::VectorXd previous;
  for (int i = 0; i < 50; ++i) {
    const Eigen::VectorXd goal = env->SampleGoal(rng);
    ASSERT_EQ(goal.size(), 17);
    for (int j = 0; j < 7; ++j) {
      EXPECT_GE(goal[j], kReacher7DofGoalJointLow[j]) << j;
      EXPECT_LE(goal[j], kReacher7DofGoalJointHigh[j]) << j;
    }
    EXPECT_EQ(goal.segment(7, 7), Eigen::VectorXd::Zero(7));
    // put the arm at the goal's joints: the observed end effector is the goal's xyz
    mjData* d = env->data();
    for (int j = 0; j < 7; ++j) {
      d->qpos[j] = goal[j];
      d->qvel[j] = 0.0;
    }
    mj_forward(env->model(), d);
    const Eigen::VectorXd obs = env->Observe();
    EXPECT_LT((obs.tail(3) - goal.tail(3)).norm(), 1e-12);
    EXPECT_LT(env->FinalDistance(obs, goal), 1e-12);
    if (i > 0) {
      EXPECT_NE(goal, previous);
    }
    previous = goal;
  }
}

TEST_F(MujocoTasksTest, Reacher7Dof_SampleGoalLeavesEpisodeStateAlone) {
  auto env = Make("reacher7dof");
  ASSERT_NE(env, nullptr);
  const Eigen::VectorXd obs = env->Reset(3).value();
  common::Rng rng(1);
  env->SampleGoal(rng);
  EXPECT_EQ(env->Observe(), obs);
}

// after Step, positions are current (mj_kinematics on the final qpos), not one substep stale
TEST_F(MujocoTasksTest, Reacher7Dof_ObservationKinematicsAreCurrent) {
  auto env = Make("reacher7dof");
  ASSERT_NE(env, nullptr);
  ASSERT_TRUE(env->Reset(0).ok());
  Result<StepResult> step = StepResult{};
  for (int t = 0; t < 3; ++t) step = env->Step(Eigen::VectorXd::Constant(7, 1.0));
  ASSERT_TRUE(step.ok());
  MjDataPtr fresh(mj_makeData(env->model()));
  for (int i = 0; i < env->model()->nq; ++i) fresh->qpos[i] = env->data()->qpos[i];
  mj_kinematics(env->model(), fresh.get());
  const int tip = mj_name2id(env->model(), mjOBJ_BODY, "tips_arm");
  for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(step->observation[14 + k], fresh->xpos[3 * tip + k]);
  // the arm moved, so a stale value would differ
  EXPECT_GT(step->observation.segment(7, 7).norm(), 0.1);
}

TEST_F(MujocoTasksTest, Reacher7Dof_RandomEpisodesRunCleanToTheTimeLimit) {
  auto env = Make("reacher7dof");
  ASSERT_NE(env, nullptr);
  common::Rng rng(5);
  double sum = 0.0;
  constexpr int kEpisodes = 5;
  for (int e = 0; e < kEpisodes; ++e) {
    env->SetGoal(env->SampleGoal(rng));
    ASSERT_TRUE(env->Reset(rng.NextSeed()).ok());
    Result<StepResult> step = StepResult{};
    for (int t = 0; t < env->spec().horizon; ++t) {
      Eigen::VectorXd action(7);
      for (int i = 0; i < 7; ++i) action[i] = rng.Uniform(-1, 1);
      step = env->Step(action);
      ASSERT_TRUE(step.ok());
      ASSERT_EQ(step->truncated, t + 1 == env->spec().horizon) << step->truncation_reason;
    }
    EXPECT_EQ(step->truncation_reason, "time_limit");
    EXPECT_DOUBLE_EQ(step->reward, -env->FinalDistance(step->observation, env->goal()));
    sum += env->FinalDistance(step->observation, env->goal());
  }
  RecordProperty("random_policy_mean_final_distance", std::to_string(sum / kEpisodes));
  const int marker = mj_name2id(env->model(), mjOBJ_BODY, "goal");
  ASSERT_GE(marker, 0);
  for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ(env->data()->xpos[3 * marker + k], env->goal()[14 + k]);
}

// ------------------------------------------------------------------ pusher2d

TEST_F(MujocoTasksTest, Pusher2d_Spec) {
  auto env = Make("pusher2d");
  ASSERT_NE(env, nullptr);
  const common::EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.observation_dim, 10);
  EXPECT_EQ(spec.action_dim, 3);
  EXPECT_EQ(spec.horizon, 100);
  EXPECT_DOUBLE_EQ(spec.control_dt_s, 0.05);
  EXPECT_EQ(spec.goal.indices, (std::vector<int>{6, 7, 8, 9}));  // hand xy, puck xy
  EXPECT_EQ(spec.goal.metric_dims, (std::vector<int>{2, 3}));    // the puck
  EXPECT_EQ(spec.goal.free_dims, (std::vector<int>{0, 1}));      // the hand
  EXPECT_TRUE(spec.stages.enabled);
  EXPECT_EQ(spec.stages.hand_dims, (std::vector<int>{0, 1}));
  EXPECT_EQ(spec.stages.object_dims, (std::vector<int>{2, 3}));
  EXPECT_DOUBLE_EQ(spec.stages.threshold, 0.1);  // the authors' 0.1: the hand site is a seated puck's centre
  // torques [-3, 3]: action 1 is 3 N m
  for (int i = 0; i < 3; ++i) {
    EXPECT_DOUBLE_EQ(env->model()->actuator_ctrlrange[2 * i], -3.0);
    EXPECT_DOUBLE_EQ(env->model()->actuator_ctrlrange[2 * i + 1], 3.0);
  }
}

TEST_F(MujocoTasksTest, Pusher2d_ResetDistributionAndGoalProjection) {
  auto env = Make("pusher2d");
  ASSERT_NE(env, nullptr);
  const int hand = mj_name2id(env->model(), mjOBJ_SITE, "hand");
  const int puck = mj_name2id(env->model(), mjOBJ_BODY, "puck");
  double min_x = 9, max_x = -9;
  for (uint64_t seed = 0; seed < 50; ++seed) {
    Result<Eigen::VectorXd> obs = env->Reset(seed);
    ASSERT_TRUE(obs.ok());
    for (int j = 0; j < 3; ++j) EXPECT_LE(std::abs((*obs)[j]), 0.1 + 1e-12) << "arm at qpos0 + U(+-0.1)";
    for (int j = 3; j < 6; ++j) EXPECT_EQ((*obs)[j], 0.0) << "at rest";
    EXPECT_GE((*obs)[8], 0.3);
    EXPECT_LE((*obs)[8], 0.8);
    EXPECT_GE((*obs)[9], -0.8);
    EXPECT_LE((*obs)[9], -0.3);
    min_x = std::min(min_x, (*obs)[8]);
    max_x = std::max(max_x, (*obs)[8]);
    // G(s) = (hand site xy, puck xy), current kinematics
    const Eigen::VectorXd g = env->GoalOf(*obs);
    ASSERT_EQ(g.size(), 4);
    EXPECT_DOUBLE_EQ(g[0], env->data()->site_xpos[3 * hand]);
    EXPECT_DOUBLE_EQ(g[1], env->data()->site_xpos[3 * hand + 1]);
    EXPECT_DOUBLE_EQ(g[2], env->data()->xpos[3 * puck]);
    EXPECT_DOUBLE_EQ(g[3], env->data()->xpos[3 * puck + 1]);
  }
  EXPECT_LT(min_x, 0.4);  // the puck really is spread over its box
  EXPECT_GT(max_x, 0.7);
  Result<Eigen::VectorXd> a = env->Reset(7), b = env->Reset(7);
  EXPECT_EQ(*a, *b) << "deterministic per seed";
  // the arm rests bent (docs/reference.md §5.5): at qpos = 0 the gripper base is near (0.683, -0.117)
  // and the mouth faces -y, over the puck's reset box (x 0.3..0.8, y -0.8..-0.3)
  mjData* d = env->data();
  for (int j = 0; j < 3; ++j) d->qpos[j] = 0;
  mj_forward(env->model(), d);
  const int gripper = mj_name2id(env->model(), mjOBJ_BODY, "distal_4");
  EXPECT_NEAR(d->xpos[3 * gripper], 0.683, 0.01);
  EXPECT_NEAR(d->xpos[3 * gripper + 1], -0.117, 0.01);
  EXPECT_NEAR(d->xmat[9 * gripper], 0.0, 0.01) << "the mouth (gripper x axis) points along -y";
  EXPECT_NEAR(d->xmat[9 * gripper + 3], -1.0, 0.01);
  EXPECT_NEAR(d->site_xpos[3 * hand], 0.683, 0.01) << "the hand site is 0.15 m into the mouth";
  EXPECT_NEAR(d->site_xpos[3 * hand + 1], -0.267, 0.01);
}

TEST_F(MujocoTasksTest, Pusher2d_GoalsInTheirBoxMetricIsThePuck) {
  auto env = Make("pusher2d");
  ASSERT_NE(env, nullptr);
  common::Rng rng(3);
  for (int i = 0; i < 100; ++i) {
    const Eigen::VectorXd goal = env->SampleGoal(rng);
    ASSERT_EQ(goal.size(), 4);
    for (int k = 0; k < 2; ++k) {
      EXPECT_GE(goal[2 * k], -1.0);
      EXPECT_LE(goal[2 * k], 0.0);
      EXPECT_GE(goal[2 * k + 1], -1.0);
      EXPECT_LE(goal[2 * k + 1], 1.0);
    }
  }
  // the metric ignores the hand: only the puck's distance counts
  Eigen::VectorXd achieved(4), goal(4);
  achieved << 0.5, 0.5, -0.2, 0.1;
  goal << -0.9, 0.9, -0.5, 0.5;
  EXPECT_DOUBLE_EQ(common::MetricDistance(env->spec().goal, achieved, goal), 0.5);
}

// The paper's baseline pusher env (docs/reference.md §5.5, last point): pusher2d's model and reset, the
// puck's goal alone from the bottom half (mean initial distance 0.76), the shaped reward.
TEST_F(MujocoTasksTest, Pusher2dShaped_GoalsResetAndShapedReward) {
  auto env = Make("pusher2d_shaped");
  auto tdm_env = Make("pusher2d");
  ASSERT_NE(env, nullptr);
  ASSERT_NE(tdm_env, nullptr);
  const common::EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.observation_dim, 10);
  EXPECT_EQ(spec.horizon, 100);
  EXPECT_EQ(spec.goal.indices, (std::vector<int>{8, 9}));  // the puck's xy
  EXPECT_EQ(spec.goal.metric_dims, (std::vector<int>{0, 1}));
  EXPECT_TRUE(spec.goal.free_dims.empty());
  EXPECT_FALSE(spec.stages.enabled);
  ASSERT_TRUE(spec.shaped_reward.enabled);
  EXPECT_EQ(spec.shaped_reward.hand_indices, (std::vector<int>{6, 7}));  // the hand site's xy
  EXPECT_EQ(spec.shaped_reward.object_dims, (std::vector<int>{0, 1}));
  common::Rng rng(11);
  double distance = 0, tdm_distance = 0;
  constexpr int kEpisodes = 4000;
  for (int i = 0; i < kEpisodes; ++i) {
    Result<Eigen::VectorXd> obs = env->Reset(i);
    Result<Eigen::VectorXd> tdm_obs = tdm_env->Reset(i);
    ASSERT_TRUE(obs.ok() && tdm_obs.ok());
    EXPECT_EQ(*obs, *tdm_obs) << "the same model and reset as pusher2d";
    const Eigen::VectorXd goal = env->SampleGoal(rng);
    ASSERT_EQ(goal.size(), 2);
    EXPECT_GE(goal[0], -1.0);
    EXPECT_LE(goal[0], 1.0);
    EXPECT_GE(goal[1], -1.0);
    EXPECT_LE(goal[1], 0.0);
    distance += common::MetricDistance(spec.goal, env->GoalOf(*obs), goal);
    const Eigen::VectorXd tdm_goal = tdm_env->SampleGoal(rng);
    tdm_distance += common::MetricDistance(tdm_env->spec().goal, tdm_env->GoalOf(*tdm_obs), tdm_goal);
  }
  // docs/reference.md §5.5: 0.76 here, 1.31 on pusher2d; the standard error of each mean is ~0.005
  EXPECT_NEAR(distance / kEpisodes, 0.76, 0.03);
  EXPECT_NEAR(tdm_distance / kEpisodes, 1.31, 0.03);
  // the reward: -|hand - puck|, plus 2 - |puck - goal| once the hand is within 0.1
  Eigen::VectorXd obs = Eigen::VectorXd::Zero(10), goal(2);
  obs.segment(6, 2) << 0.5, -0.5;  // hand
  obs.segment(8, 2) << 0.5, -0.8;  // puck, 0.3 from the hand
  goal << 0.5, -0.4;
  EXPECT_NEAR(common::ShapedRewardOf(spec, obs, goal), -0.3, 1e-12);
  obs.segment(6, 2) << 0.5, -0.75;  // hand 0.05 from the puck: the bonus, puck 0.4 from its goal
  EXPECT_NEAR(common::ShapedRewardOf(spec, obs, goal), -0.05 + 2.0 - 0.4, 1e-12);
}

TEST_F(MujocoTasksTest, Pusher2d_TheArmPushesThePuck) {
  // sweep the base joint clockwise with full torque: the bent arm's gripper swings down
  // through the puck's box and moves it; random flailing stays clean
  auto env = Make("pusher2d");
  ASSERT_NE(env, nullptr);
  Result<Eigen::VectorXd> obs = env->Reset(1);
  ASSERT_TRUE(obs.ok());
  const Eigen::Vector2d puck0 = obs->tail(2);
  Result<StepResult> step = StepResult{};
  double moved = 0;
  for (int t = 0; t < env->spec().horizon; ++t) {
    step = env->Step(Eigen::Vector3d(-1.0, 0.0, 0.0));
    ASSERT_TRUE(step.ok());
    moved = std::max(moved, (step->observation.tail(2) - puck0).norm());
  }
  EXPECT_GT(moved, 0.05) << "the sweep never touched the puck";
  EXPECT_EQ(step->truncation_reason, "time_limit");
  common::Rng rng(2);
  for (int e = 0; e < 3; ++e) {
    ASSERT_TRUE(env->Reset(rng.NextSeed()).ok());
    for (int t = 0; t < env->spec().horizon; ++t) {
      step = env->Step(Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1)));
      ASSERT_TRUE(step.ok());
      ASSERT_EQ(step->truncated, t + 1 == env->spec().horizon) << step->truncation_reason;
      ASSERT_TRUE(step->observation.allFinite());
    }
  }
}

// The stage heuristic's first stage can end: a puck seated in the U gripper's mouth, against
// its base, has its centre at the hand site (within the 0.1 m threshold) and nothing
// interpenetrates; the 0.32 m mouth leaves 6 cm of play either side of the 0.2 m puck; a puck
// outside a finger is far from the hand; the static palm stops the puck.
TEST_F(MujocoTasksTest, Pusher2d_APuckInTheMouthIsAtTheHand) {
  auto env = Make("pusher2d");
  ASSERT_NE(env, nullptr);
  ASSERT_TRUE(env->Reset(0).ok());
  const mjModel* m = env->model();
  mjData* d = env->data();
  const int gripper = mj_name2id(m, mjOBJ_BODY, "distal_4");
  const int px = m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "puck_x")];
  const int py = m->jnt_qposadr[mj_name2id(m, mjOBJ_JOINT, "puck_y")];
  auto penetration = [&] {
    double worst = 0;
    for (int c = 0; c < d->ncon; ++c) worst = std::min(worst, d->contact[c].dist);
    return worst;
  };
  // the gripper frame's x axis points out of the mouth, its y axis across it
  auto place = [&](double along, double across) {
    for (int k = 0; k < 2; ++k) {
      d->qpos[k == 0 ? px : py] =
          d->xpos[3 * gripper + k] + along * d->xmat[9 * gripper + 3 * k] + across * d->xmat[9 * gripper + 3 * k + 1];
    }
    mj_forward(m, d);
    const Eigen::VectorXd g = env->GoalOf(env->Observe());
    return (g.head(2) - g.tail(2)).norm();
  };
  // seated: against the last link's end cap (r 0.06 at the gripper's origin) the puck's
  // centre is 0.16 m in, 1 cm from the hand site
  for (double across : {-0.05, 0.0, 0.05}) {
    EXPECT_LT(place(0.165, across), across == 0.0 ? 0.02 : env->spec().stages.threshold) << "across " << across;
    EXPECT_GT(penetration(), -0.003) << "across " << across;
  }
  place(0.15, 0.0);
  EXPECT_LT(penetration(), -0.005) << "1.5 cm deeper meets the arm";
  EXPECT_GT(place(0.1, 0.15 + 0.2), env->spec().stages.threshold) << "outside a finger";
  // the palm at the origin (r 0.12) meets the puck (r 0.1): a puck placed over it is pushed out
  const int palm = mj_name2id(m, mjOBJ_GEOM, "palm"), puck = mj_name2id(m, mjOBJ_GEOM, "puck");
  d->qpos[px] = -0.15;
  d->qpos[py] = 0.05;
  mj_forward(m, d);
  bool palm_puck = false;
  for (int c = 0; c < d->ncon; ++c) {
    const mjContact& con = d->contact[c];
    const bool pair = (con.geom1 == palm && con.geom2 == puck) || (con.geom1 == puck && con.geom2 == palm);
    if (pair)
      palm_puck = con.dist < -0.05;
    else
      EXPECT_FALSE(con.geom1 == palm || con.geom2 == palm) << "the palm touches only the puck";
  }
  EXPECT_TRUE(palm_puck) << "the palm collides with the puck";
}

}  // namespace
}  // namespace tdm::actor
