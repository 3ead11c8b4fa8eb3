// The locomotion tasks (half_cheetah_vel, ant_pos, ant_pos_vel): specs, models, resets, goals,
// rewards, metrics and terminals.
#include <cmath>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "actor/mujoco/tasks.h"
#include "mujoco_test_util.h"

namespace tdm::actor {
namespace {

// half_cheetah_vel: dims, goal = the root x velocity, reset noise, goals, 14 kg, and the
// task reward -|v - v*| (TDM relabels; the logged reward and the metric agree).
TEST_F(MujocoTasksTest, HalfCheetahVel_SpecModelResetGoalsAndReward) {
  auto env = Make("half_cheetah_vel");
  ASSERT_NE(env, nullptr);
  const common::EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.observation_dim, 17);
  EXPECT_EQ(spec.action_dim, 6);
  EXPECT_EQ(spec.horizon, 99);
  EXPECT_DOUBLE_EQ(spec.control_dt_s, 0.05);
  EXPECT_EQ(spec.goal.indices, (std::vector<int>{8}));
  EXPECT_EQ(spec.goal.metric_dims, (std::vector<int>{0}));
  EXPECT_TRUE(spec.goal.free_dims.empty());
  const mjModel* m = env->model();
  double mass = 0;
  for (int b = 0; b < m->nbody; ++b) mass += m->body_mass[b];
  EXPECT_NEAR(mass, 14.0, 1e-9);
  const double gears[6] = {120, 90, 60, 120, 60, 30};
  for (int i = 0; i < 6; ++i) EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], gears[i]) << i;

  double vmin = 9, vmax = -9;
  for (uint64_t seed = 0; seed < 40; ++seed) {
    Result<Eigen::VectorXd> obs = env->Reset(seed);
    ASSERT_TRUE(obs.ok());
    // obs = qpos[1:9], qvel[0:9]; the goal projection is qvel[0]
    for (int i = 1; i < 9; ++i) EXPECT_DOUBLE_EQ((*obs)[i - 1], env->data()->qpos[i]);
    for (int i = 0; i < 9; ++i) EXPECT_DOUBLE_EQ((*obs)[8 + i], env->data()->qvel[i]);
    EXPECT_DOUBLE_EQ(env->GoalOf(*obs)[0], env->data()->qvel[0]);
    for (int i = 0; i < 9; ++i) EXPECT_LE(std::abs(env->data()->qpos[i] - m->qpos0[i]), 0.1 + 1e-12) << i;
    for (int i = 0; i < 9; ++i) EXPECT_LT(std::abs(env->data()->qvel[i]), 0.6) << "0.1 N(0, 1): 6 sigma";
    vmin = std::min(vmin, (*obs)[8]);
    vmax = std::max(vmax, (*obs)[8]);
  }
  EXPECT_LT(vmin, -0.05);  // velocity noise really is there
  EXPECT_GT(vmax, 0.05);
  common::Rng rng(4);
  double gmin = 9, gmax = -9;
  for (int i = 0; i < 500; ++i) {
    const double g = env->SampleGoal(rng)[0];
    EXPECT_GE(g, -6.0);
    EXPECT_LE(g, 6.0);
    gmin = std::min(gmin, g);
    gmax = std::max(gmax, g);
  }
  EXPECT_LT(gmin, -5.5);
  EXPECT_GT(gmax, 5.5);

  // full forward-stance torques for a second: it moves and stays finite; reward = -|v - v*|
  ASSERT_TRUE(env->Reset(1).ok());
  env->SetGoal(Eigen::VectorXd::Constant(1, 3.0));
  Result<StepResult> step = StepResult{};
  for (int t = 0; t < 20; ++t) {
    Eigen::VectorXd action(6);
    for (int i = 0; i < 6; ++i) action[i] = (t / 3) % 2 ? 1.0 : -1.0;
    step = env->Step(action);
    ASSERT_TRUE(step.ok());
    ASSERT_FALSE(step->truncated) << step->truncation_reason;
    ASSERT_TRUE(step->observation.allFinite());
    EXPECT_NEAR(step->reward, -std::abs(step->observation[8] - 3.0), 1e-12);
  }
  EXPECT_GT(std::abs(env->data()->qpos[0]), 0.01) << "the cheetah moved";
}

// ant_pos: dims, goal = the torso COM xy, reset noise, goals, gear 30, and the fall terminal.
TEST_F(MujocoTasksTest, AntPos_SpecResetGoalsAndFallTerminal) {
  auto env = Make("ant_pos");
  ASSERT_NE(env, nullptr);
  const common::EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.observation_dim, 30);
  EXPECT_EQ(spec.action_dim, 8);
  EXPECT_EQ(spec.horizon, 50);
  EXPECT_EQ(spec.goal.indices, (std::vector<int>{27, 28}));
  EXPECT_EQ(spec.goal.metric_dims, (std::vector<int>{0, 1}));
  const mjModel* m = env->model();
  EXPECT_EQ(m->opt.integrator, mjINT_RK4);
  for (int i = 0; i < 8; ++i) EXPECT_DOUBLE_EQ(m->actuator_gear[6 * i], 30.0);
  const int torso = mj_name2id(m, mjOBJ_BODY, "torso");
  for (uint64_t seed = 0; seed < 20; ++seed) {
    Result<Eigen::VectorXd> obs = env->Reset(seed);
    ASSERT_TRUE(obs.ok());
    EXPECT_DOUBLE_EQ((*obs)[0], env->data()->qpos[2]);   // torso z first
    EXPECT_DOUBLE_EQ((*obs)[13], env->data()->qvel[0]);  // then the 14 velocities
    const Eigen::VectorXd g = env->GoalOf(*obs);
    EXPECT_DOUBLE_EQ(g[0], env->data()->xipos[3 * torso]);
    EXPECT_DOUBLE_EQ(g[1], env->data()->xipos[3 * torso + 1]);
    EXPECT_LE(std::abs(env->data()->qpos[0]), 0.1 + 1e-12);
    EXPECT_NEAR(env->data()->qpos[2], 0.75, 0.1 + 1e-12);
  }
  common::Rng rng(2);
  double extreme = 0;
  for (int i = 0; i < 300; ++i) {
    const Eigen::VectorXd goal = env->SampleGoal(rng);
    EXPECT_LE(goal.cwiseAbs().maxCoeff(), 6.0);
    extreme = std::max(extreme, goal.cwiseAbs().maxCoeff());
  }
  EXPECT_GT(extreme, 5.5);
  // standing still is not terminal; a torso out of [0.2, 1.0] m is (here thrown up to 1.5 m)
  ASSERT_TRUE(env->Reset(3).ok());
  Result<StepResult> step = env->Step(Eigen::VectorXd::Zero(8));
  ASSERT_TRUE(step.ok());
  EXPECT_FALSE(step->terminated);
  env->data()->qpos[2] = 1.5;
  env->data()->qvel[2] = 0;
  step = env->Step(Eigen::VectorXd::Zero(8));
  ASSERT_TRUE(step.ok());
  EXPECT_TRUE(step->terminated) << "a fall ends the episode as a true terminal";
  EXPECT_FALSE(step->truncated);
}

// ant_pos_vel: 33-d obs with the torso velocity x dt, weighted goal, the paper's plotted
// metric, and the reached-goal terminal.
TEST_F(MujocoTasksTest, AntPosVel_WeightedGoalMetricAndReachedTerminal) {
  auto env = Make("ant_pos_vel");
  ASSERT_NE(env, nullptr);
  const common::EnvSpec& spec = env->spec();
  EXPECT_EQ(spec.observation_dim, 33);
  EXPECT_EQ(spec.horizon, 100);
  EXPECT_EQ(spec.goal.indices, (std::vector<int>{27, 28, 30, 31}));
  EXPECT_EQ(spec.goal.weights, (std::vector<double>{0.1, 0.1, 0.9, 0.9}));
  Result<Eigen::VectorXd> obs = env->Reset(1);
  ASSERT_TRUE(obs.ok());
  for (int k = 0; k < 3; ++k) EXPECT_DOUBLE_EQ((*obs)[30 + k], env->data()->qvel[k] * 0.05);
  // the metric is half of 0.1 ||(ex, ey, evx)|| + 0.9 |evy| (rlkit's split; Fig. 2e halves it)
  const Eigen::VectorXd zero = Eigen::VectorXd::Zero(33);
  EXPECT_NEAR(env->FinalDistance(zero, (Eigen::VectorXd(4) << 1.0, 0, 0, 0).finished()), 0.5 * 0.1, 1e-12);
  EXPECT_NEAR(env->FinalDistance(zero, (Eigen::VectorXd(4) << 0.3, 0.4, 0, 0).finished()), 0.5 * 0.1 * 0.5, 1e-12);
  // x velocity counts with the position, y velocity alone
  EXPECT_NEAR(env->FinalDistance(zero, (Eigen::VectorXd(4) << 0, 0, 0.1, 0).finished()), 0.5 * 0.1 * 0.1, 1e-12);
  EXPECT_NEAR(env->FinalDistance(zero, (Eigen::VectorXd(4) << 0, 0, 0, 0.1).finished()), 0.5 * 0.9 * 0.1, 1e-12);
  EXPECT_NEAR(env->FinalDistance(zero, (Eigen::VectorXd(4) << 0.3, 0.4, 0, -0.1).finished()),
              0.5 * (0.1 * 0.5 + 0.9 * 0.1), 1e-12);
  common::Rng rng(6);
  for (int i = 0; i < 200; ++i) {
    const Eigen::VectorXd g = env->SampleGoal(rng);
    EXPECT_LE(std::max(std::abs(g[0]), std::abs(g[1])), 1.0);
    EXPECT_LE(std::max(std::abs(g[2]), std::abs(g[3])), 0.05);
  }
  // a goal far away: not terminal; the state's own goal after a still step: reached
  env->SetGoal((Eigen::VectorXd(4) << 1.0, 1.0, 0.05, 0.05).finished());
  Result<StepResult> step = env->Step(Eigen::VectorXd::Zero(8));
  ASSERT_TRUE(step.ok());
  EXPECT_FALSE(step->terminated);
  // 7 cm off: the metric is about 0.0035, the env's error 0.007, so not reached
  env->SetGoal(env->GoalOf(step->observation) + (Eigen::VectorXd(4) << 0.07, 0, 0, 0).finished());
  step = env->Step(Eigen::VectorXd::Zero(8));
  ASSERT_TRUE(step.ok());
  EXPECT_LT(env->FinalDistance(step->observation, env->goal()), 0.005);
  EXPECT_FALSE(step->terminated);
  env->SetGoal(env->GoalOf(step->observation));
  step = env->Step(Eigen::VectorXd::Zero(8));
  ASSERT_TRUE(step.ok());
  // the env's error (twice the metric) under 0.005 ends the episode
  EXPECT_EQ(step->terminated, 2 * env->FinalDistance(step->observation, env->goal()) < 0.005);
}

}  // namespace
}  // namespace tdm::actor
