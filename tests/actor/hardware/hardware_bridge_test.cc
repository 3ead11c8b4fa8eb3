// The hardware bridge against the MuJoCo stand-in driver, both real, over one LCM memq://
// bus in lock-step (the bridge pumps the bus; the sim answers each command at once). The
// arm is reacher7dof's 7-DoF MJCF.
// The e-stop's own tests are in bridge_estop_test.cc.

#include <cmath>
#include <limits>
#include <memory>
#include <thread>

#include <gtest/gtest.h>

#include "actor/hardware/hardware_bridge_env.h"
#include "actor/hardware/robot_sim.h"
#include "actor/mujoco/tasks.h"
#include "common/rng.h"
#include "lcmtypes/auth_bus.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/lcm_bus.h"

#include "bridge_test_util.h"

namespace tdm::actor {
namespace {

TEST(RobotModel, ArmTasksOnly) {
  auto reacher = MakeTask("reacher7dof");
  ASSERT_TRUE(reacher.ok());
  auto robot = robot::DescribeRobot(*(*reacher)->model(), "reacher7dof");
  ASSERT_TRUE(robot.ok()) << robot.status().ToString();
  EXPECT_EQ(robot->num_joints, 7);
  EXPECT_DOUBLE_EQ(robot->torque_low[0], -2.0);
  EXPECT_DOUBLE_EQ(robot->torque_high[6], 2.0);
  EXPECT_DOUBLE_EQ(robot->joint_high[3], 0.0);  // elbow_flex range [-2.3213, 0]

  auto pusher = MakeTask("pusher2d");
  ASSERT_TRUE(pusher.ok());
  auto refused = robot::DescribeRobot(*(*pusher)->model(), "pusher2d");
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(refused.status().message().find("task pusher2d cannot be driven through the hardware bridge"),
            std::string::npos)
      << refused.status().message();
  EXPECT_NE(refused.status().message().find("3 actuators for 5 joints"), std::string::npos)
      << refused.status().message();
}

TEST(RobotModel, ClampTorquesBothLimits) {
  auto reacher = MakeTask("reacher7dof");
  auto robot = std::move(robot::DescribeRobot(*(*reacher)->model(), "reacher7dof")).value();
  Eigen::VectorXd q = Eigen::VectorXd::Zero(7);
  q[3] = -0.01;  // elbow_flex 0.01 rad from its upper limit 0
  Eigen::VectorXd tau(7);
  tau << 5, -5, 1, 1, -1, std::nan(""), 0.5;
  const robot::ClampResult r = robot::ClampTorques(robot, 1.0, 0.05, q, &tau);
  EXPECT_DOUBLE_EQ(tau[0], 2.0);
  EXPECT_DOUBLE_EQ(tau[1], -2.0);
  EXPECT_DOUBLE_EQ(tau[3], 0.0);  // pushing into the limit within the margin
  EXPECT_DOUBLE_EQ(tau[5], 0.0);  // NaN never passes
  EXPECT_DOUBLE_EQ(tau[6], 0.5);  // wrist_roll [-1.5, 1.5] at 0: free
  EXPECT_EQ(r.torque_clamped, 3);
  EXPECT_EQ(r.flags(), robot::kTorqueLimit | robot::kJointLimit);
}

TEST_F(Bridge, SpecIsTheMujocoTasks) {
  auto mujoco = MakeTask("reacher7dof", 30);
  ASSERT_TRUE(mujoco.ok());
  EXPECT_EQ(env_->spec().observation_dim, (*mujoco)->spec().observation_dim);
  EXPECT_EQ(env_->spec().action_dim, 7);
  EXPECT_EQ(env_->spec().goal_dim(), 17);
  EXPECT_EQ(env_->spec().horizon, 30);
  EXPECT_DOUBLE_EQ(env_->spec().control_dt_s, (*mujoco)->spec().control_dt_s);
}

TEST_F(Bridge, ResetDrivesToTheHomePostureThenStepsMatchMujoco) {
  // with the joint-limit clamps off on both sides (reacher7dof's home has the elbow and the
  // wrist on their upper limits), and so the envelope's braking, the robot gets exactly what
  // MujocoEnv applies
  config_.robot.joint_limit_margin = -1.0;
  env_ = std::move(HardwareBridgeEnv::Create(config_, kRun, "bridge-0", bus_.get())).value();
  env_->SetWeightsInfo(WeightsInfo{3, 3, 0.1});
  RobotSimOptions no_limit_clamp;
  no_limit_clamp.joint_limit_margin = -1.0;
  sim_.reset();
  StartSim(no_limit_clamp);
  // start the arm away from home, moving
  for (int i = 0; i < 7; ++i) sim_->data()->qpos[i] = (i % 2 ? -0.3 : 0.2);
  sim_->data()->qvel[0] = 1.0;
  mj_forward(sim_->model(), sim_->data());
  sim_->PublishStatus();
  auto first = env_->Reset(0);
  ASSERT_TRUE(first.ok()) << first.status().ToString();
  EXPECT_LT(SimPosition().cwiseAbs().maxCoeff(), config_.robot.reset_position_tolerance + 1e-9);
  EXPECT_EQ(env_->counters().resets, 1);
  EXPECT_GT(env_->counters().commands_sent, 5);

  // the same state in a MujocoEnv, then the same actions: the same observations
  auto mujoco = std::move(MakeTask("reacher7dof", 30)).value();
  ASSERT_TRUE(mujoco->Reset(0).ok());
  mju_copy(mujoco->data()->qpos, sim_->data()->qpos, 7);
  mju_copy(mujoco->data()->qvel, sim_->data()->qvel, 7);
  mju_copy(mujoco->data()->qacc_warmstart, sim_->data()->qacc_warmstart, 7);
  mj_forward(mujoco->model(), mujoco->data());
  EXPECT_LT((mujoco->Observe() - *first).cwiseAbs().maxCoeff(), 1e-12);
  common::Rng rng(7);
  const Eigen::VectorXd goal = env_->SampleGoal(rng);
  env_->SetGoal(goal);
  mujoco->SetGoal(goal);
  for (int t = 0; t < 30; ++t) {
    Eigen::VectorXd action(7);
    for (int i = 0; i < 7; ++i) action[i] = rng.Uniform(-1.2, 1.2);
    auto a = env_->Step(action);
    auto b = mujoco->Step(action);
    ASSERT_TRUE(a.ok()) << a.status().ToString();
    ASSERT_TRUE(b.ok());
    ASSERT_LT((a->observation - b->observation).cwiseAbs().maxCoeff(), 1e-6)
        << "step " << t << "\nbridge " << a->observation.transpose() << "\nmujoco " << b->observation.transpose();
    EXPECT_NEAR(a->reward, b->reward, 1e-6);
    EXPECT_EQ(a->truncated, b->truncated) << "step " << t;
    if (a->truncated) {
      EXPECT_EQ(a->truncation_reason, "time_limit");
    }
  }
  EXPECT_EQ(env_->counters().missed_ticks, 0);
  EXPECT_EQ(sim_->counters().commands_refused, 0);
  // measured torques are the commanded ones (gear 1, no clamping): last command's torques
  for (int i = 0; i < 7; ++i) EXPECT_NEAR(sim_->data()->qfrc_actuator[i], env_->last_torque()[i], 1e-12);
}

TEST_F(Bridge, RobotGoneTimesOutThenRecovers) {
  ASSERT_TRUE(env_->Reset(0).ok());
  ASSERT_TRUE(env_->Step(Eigen::VectorXd::Zero(7)).ok());
  sim_.reset();  // the driver dies
  auto step = env_->Step(Eigen::VectorXd::Constant(7, 0.3));
  ASSERT_TRUE(step.ok()) << step.status().ToString();
  EXPECT_TRUE(step->truncated);
  EXPECT_EQ(step->truncation_reason, "status_timeout");
  EXPECT_EQ(env_->counters().status_timeouts, 1);
  auto reset = env_->Reset(1);
  ASSERT_FALSE(reset.ok());
  EXPECT_EQ(reset.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(reset.status().message().find("no ROBOT_STATUS within 60 ms"), std::string::npos)
      << reset.status().message();

  StartSim();  // it comes back (new status seqs from its own start time)
  auto again = env_->Reset(2);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  auto next = env_->Step(Eigen::VectorXd::Constant(7, 0.3));
  ASSERT_TRUE(next.ok());
  EXPECT_FALSE(next->truncated);
  EXPECT_EQ(sim_->counters().commands_refused, 0);
}

TEST_F(Bridge, CommandOlderThanTheExpiryIsHeld) {
  ASSERT_TRUE(env_->Reset(0).ok());
  for (int t = 0; t < 5; ++t) ASSERT_TRUE(env_->Step(Eigen::VectorXd::Constant(7, 0.8)).ok());
  const Eigen::VectorXd before = SimPosition();
  clock_offset_us_ = 80'000;  // every command now arrives 80 ms old (expiry 50 ms)
  auto step = env_->Step(Eigen::VectorXd::Constant(7, 0.8));
  ASSERT_TRUE(step.ok());
  EXPECT_TRUE(step->truncated);
  EXPECT_EQ(step->truncation_reason, "command_expired");
  EXPECT_EQ(sim_->mode(), robot::kHolding);
  EXPECT_EQ(sim_->counters().commands_expired, 1);
  EXPECT_EQ(env_->counters().expired_truncations, 1);
  // holding: the measured torque brakes the motion instead of following the command (+1.6)
  for (int i = 0; i < 7; ++i) EXPECT_LT(sim_->data()->qfrc_actuator[i], 1.5) << i;
  (void)before;
}

TEST_F(Bridge, ZeroTorqueExpiry) {
  RobotSimOptions options;
  options.expiry_action = common::ExpiryAction::kZeroTorque;
  sim_.reset();
  StartSim(options);
  ASSERT_TRUE(env_->Reset(0).ok());
  clock_offset_us_ = 80'000;
  auto step = env_->Step(Eigen::VectorXd::Constant(7, 0.8));
  ASSERT_TRUE(step.ok());
  EXPECT_EQ(step->truncation_reason, "command_expired");
  for (int i = 0; i < 7; ++i) EXPECT_EQ(sim_->data()->qfrc_actuator[i], 0.0) << i;
}

TEST_F(Bridge, EstopStopsTorquesUntilReleasedAndReset) {
  ASSERT_TRUE(env_->Reset(0).ok());
  ASSERT_TRUE(env_->Step(Eigen::VectorXd::Constant(7, 0.5)).ok());
  Estop(true);
  const int64_t sent = env_->counters().commands_sent;
  auto step = env_->Step(Eigen::VectorXd::Constant(7, 0.5));
  ASSERT_TRUE(step.ok());
  EXPECT_TRUE(step->truncated);
  EXPECT_EQ(step->truncation_reason, "estop");
  EXPECT_EQ(env_->counters().commands_sent, sent);  // nothing sent
  EXPECT_EQ(sim_->mode(), robot::kEstopped);
  auto reset = env_->Reset(1);
  ASSERT_FALSE(reset.ok());
  EXPECT_EQ(reset.status().code(), StatusCode::kUnavailable);
  EXPECT_EQ(env_->counters().commands_sent, sent);
  // a command from elsewhere during the e-stop is refused by the robot too
  Publish(wire::kRobotCommandChannel, wire::Encode(MakeCommand(wire::WallClockMicros(), sim_->last_seq(), 1.0)));
  Pump();
  EXPECT_EQ(sim_->drops().Get(wire::kRobotCommandChannel, "estopped"), 1);
  for (int i = 0; i < 7; ++i) EXPECT_EQ(sim_->data()->qfrc_actuator[i], 0.0);

  Estop(false);
  auto again = env_->Reset(2);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
  auto next = env_->Step(Eigen::VectorXd::Constant(7, 0.5));
  ASSERT_TRUE(next.ok());
  EXPECT_FALSE(next->truncated) << next->truncation_reason;
  EXPECT_EQ(sim_->counters().estops, 1);
}

TEST_F(Bridge, GarbageAndOutOfRangeStatusesAreRejectedAndCounted) {
  ASSERT_TRUE(env_->Reset(0).ok());
  const int64_t accepted = env_->counters().statuses;
  const int64_t seq = sim_->last_seq() + 1000;
  Publish(wire::kRobotStatusChannel, {1, 2, 3, 4, 5});
  lcmt_robot_status far = MakeStatus(seq);
  far.joint_position[2] = 12.0;
  Publish(wire::kRobotStatusChannel, wire::Encode(far));
  lcmt_robot_status fast = MakeStatus(seq + 1);
  fast.joint_velocity[4] = 400.0;
  Publish(wire::kRobotStatusChannel, wire::Encode(fast));
  lcmt_robot_status nan = MakeStatus(seq + 2);
  nan.joint_position[0] = std::nan("");
  Publish(wire::kRobotStatusChannel, wire::Encode(nan));
  lcmt_robot_status other_run = MakeStatus(seq + 3);
  other_run.run_id = "another-run";
  Publish(wire::kRobotStatusChannel, wire::Encode(other_run));
  Pump();
  const char* ch = wire::kRobotStatusChannel;
  EXPECT_EQ(env_->drops().Get(ch, "decode_failed"), 1);
  EXPECT_EQ(env_->drops().Get(ch, "out_of_range"), 2);
  EXPECT_EQ(env_->drops().Get(ch, "non_finite"), 1);
  EXPECT_EQ(env_->drops().Total(), 5);
  EXPECT_EQ(env_->counters().statuses, accepted);
  // the bridge still drives the robot
  auto step = env_->Step(Eigen::VectorXd::Constant(7, 0.2));
  ASSERT_TRUE(step.ok());
  EXPECT_FALSE(step->truncated) << step->truncation_reason;
}

// A key holder's status with a seq or a time no real status reaches used to latch the bridge:
// every real status after it was "stale" and the bridge stalled. Both are refused, counted, and
// the bridge goes on with the driver's statuses.
TEST_F(Bridge, StatusesFromTheFutureOrFarAheadInSeqDoNotLatch) {
  ASSERT_TRUE(env_->Reset(0).ok());
  const int64_t accepted = env_->counters().statuses;
  const int64_t latest = std::numeric_limits<int64_t>::max();
  lcmt_robot_status jump = MakeStatus(latest - 1'000'000);
  Publish(wire::kRobotStatusChannel, wire::Encode(jump));
  lcmt_robot_status future = MakeStatus(sim_->last_seq() + 1);
  future.utime = latest - 1;
  Publish(wire::kRobotStatusChannel, wire::Encode(future));
  Pump();
  const char* ch = wire::kRobotStatusChannel;
  EXPECT_EQ(env_->drops().Get(ch, "seq_jump"), 1) << env_->drops().Summary();
  EXPECT_EQ(env_->drops().Get(ch, "future_status"), 1) << env_->drops().Summary();
  EXPECT_EQ(env_->counters().statuses, accepted);
  for (int t = 0; t < 5; ++t) {
    auto step = env_->Step(Eigen::VectorXd::Constant(7, 0.2));
    ASSERT_TRUE(step.ok());
    EXPECT_FALSE(step->truncated) << step->truncation_reason;
  }
  EXPECT_EQ(env_->drops().Get(ch, "stale_status"), 0) << env_->drops().Summary();
}

// Hostile weights: a policy that asks for full torque, one way then the other, on every joint.
// The envelope keeps every joint from reaching its limit fast: the speed toward a limit, within
// 0.05 of it, stays under 0.5 rad/s. Without the envelope (the MuJoCo task stepped with the same
// actions) joints hit their limits at several rad/s.
TEST_F(Bridge, HostileActionsCannotDriveAJointIntoItsLimit) {
  const robot::RobotModel& arm = env_->robot();
  // the worst speed toward a limit within `near` of it, over the joints `q`, `v` describe
  auto impact = [&](const double* q, const double* v, double near) {
    double worst = 0;
    for (int i = 0; i < arm.num_joints; ++i) {
      const double qi = q[arm.qpos_adr[i]], vi = v[arm.dof_adr[i]];
      if (vi > 0 && std::isfinite(arm.joint_high[i]) && qi >= arm.joint_high[i] - near) worst = std::max(worst, vi);
      if (vi < 0 && std::isfinite(arm.joint_low[i]) && qi <= arm.joint_low[i] + near) worst = std::max(worst, -vi);
    }
    return worst;
  };
  double with_envelope = 0, without = 0;
  auto mujoco = std::move(MakeTask("reacher7dof", config_.task.horizon)).value();
  for (int episode = 0; episode < 4; ++episode) {
    const double sign = episode % 2 == 0 ? 1.0 : -1.0;
    ASSERT_TRUE(env_->Reset(episode).ok());
    ASSERT_TRUE(mujoco->Reset(episode).ok());
    for (int t = 0; t < config_.task.horizon; ++t) {
      const Eigen::VectorXd action = Eigen::VectorXd::Constant(7, (t / 10) % 2 == 0 ? sign : -sign);
      auto step = env_->Step(action);
      ASSERT_TRUE(step.ok()) << step.status().ToString();
      with_envelope = std::max(with_envelope, impact(sim_->data()->qpos, sim_->data()->qvel, 0.05));
      ASSERT_TRUE(mujoco->Step(action).ok());
      without = std::max(without, impact(mujoco->data()->qpos, mujoco->data()->qvel, 0.05));
      if (step->truncated) break;
    }
  }
  EXPECT_LT(with_envelope, 0.5) << "through the bridge";
  EXPECT_GT(without, 1.0) << "the same actions on the bare task (the test's own check that they are hostile)";
  EXPECT_GT(env_->counters().envelope_overrides, 0);
}

TEST(RobotModel, EnvelopeBrakesBeforeALimitAndCapsSpeed) {
  robot::RobotModel arm;
  arm.num_joints = 2;
  arm.torque_low = Eigen::Vector2d(-2, -2);
  arm.torque_high = Eigen::Vector2d(2, 2);
  arm.joint_low = Eigen::Vector2d(-1, -std::numeric_limits<double>::infinity());
  arm.joint_high = Eigen::Vector2d(1, std::numeric_limits<double>::infinity());
  arm.inertia = Eigen::Vector2d(1, 1);
  const robot::EnvelopeLimits limits{0.5, 3.0};
  // joint 0: 0.5 from the limit (0.45 past the margin), at 2 rad/s: it can stop only from
  // sqrt(2 * 1 * 0.45) = 0.95 rad/s, so it is braked at full torque; joint 1 (no limits) at
  // 4 rad/s, above the cap: its speeding-up torque is zeroed
  Eigen::VectorXd torque = Eigen::Vector2d(2, 1.5);
  EXPECT_EQ(
      robot::ApplySafetyEnvelope(arm, 1.0, 0.05, limits, 0.0, Eigen::Vector2d(0.5, 0), Eigen::Vector2d(2, 4), &torque),
      2);
  EXPECT_EQ(torque[0], -2.0);
  EXPECT_EQ(torque[1], 0.0);
  // slow enough, or moving away: left as asked
  torque = Eigen::Vector2d(2, -1.5);
  EXPECT_EQ(robot::ApplySafetyEnvelope(arm, 1.0, 0.05, limits, 0.0, Eigen::Vector2d(0.5, 0), Eigen::Vector2d(0.5, 4),
                                       &torque),
            0);
  EXPECT_EQ(torque, Eigen::Vector2d(2, -1.5));
  // one control tick of look-ahead: at 0.9 rad/s it can stop now, but not after 0.2 s more of
  // twice the full torque toward the limit (1.7 rad/s, 0.19 rad left)
  torque = Eigen::Vector2d(2, 0);
  EXPECT_EQ(robot::ApplySafetyEnvelope(arm, 1.0, 0.05, limits, 0.2, Eigen::Vector2d(0.5, 0), Eigen::Vector2d(0.9, 0),
                                       &torque),
            1);
  EXPECT_EQ(torque[0], -2.0);
}

TEST_F(Bridge, TorquesBeyondLimitsAreClippedOnBothSides) {
  config_.robot.torque_scale = 0.5;
  auto scaled = HardwareBridgeEnv::Create(config_, kRun, "bridge-1", bus_.get());
  ASSERT_TRUE(scaled.ok());
  env_.reset();
  HardwareBridgeEnv& env = **scaled;
  env.SetWeightsInfo(WeightsInfo{1, 1, 0});
  ASSERT_TRUE(env.Reset(0).ok());
  // bridge side: +-1 maps to half the model's limits, beyond is clipped
  auto step = env.Step(Eigen::VectorXd::Constant(7, 3.0));
  ASSERT_TRUE(step.ok());
  EXPECT_NEAR(env.last_torque()[0], 1.0, 1e-12);
  // elbow_flex at home (0) sits on its upper limit: a push further is zeroed
  EXPECT_EQ(env.last_torque()[3], 0.0);
  EXPECT_GE(env.counters().joint_limit_clips, 1);

  // robot side: a raw command of 100 N m is clamped to the model's 2 N m
  const int64_t refused_before = sim_->counters().commands_refused;
  Publish(wire::kRobotCommandChannel,
          wire::Encode(MakeCommand(wire::WallClockMicros() + 1'000'000, sim_->last_seq(), 100.0)));
  Pump();
  EXPECT_EQ(sim_->counters().commands_refused, refused_before + 1);  // another controller is latched
  sim_.reset();
  StartSim();
  Publish(wire::kRobotCommandChannel, wire::Encode(MakeCommand(wire::WallClockMicros(), sim_->last_seq(), 100.0)));
  Pump();
  EXPECT_EQ(sim_->counters().commands_applied, 1);
  EXPECT_EQ(sim_->counters().torque_clamps, 1);
  EXPECT_NEAR(sim_->data()->qfrc_actuator[0], 2.0, 1e-12);
}

TEST_F(Bridge, StartupGuardRefusesAControllerFromBeforeTheDriver) {
  Publish(wire::kRobotCommandChannel, wire::Encode(MakeCommand(wire::WallClockMicros(), sim_->first_seq() - 5, 1.0)));
  Publish(wire::kRobotCommandChannel, wire::Encode(MakeCommand(wire::WallClockMicros() + 1, -1, 1.0)));
  Pump();
  EXPECT_EQ(sim_->drops().Get(wire::kRobotCommandChannel, "stale_controller"), 2);
  EXPECT_EQ(sim_->counters().commands_applied, 0);
  for (int i = 0; i < 7; ++i) EXPECT_EQ(sim_->data()->qfrc_actuator[i], 0.0);
  // the bridge, which answers this driver's statuses, is accepted
  ASSERT_TRUE(env_->Reset(0).ok());
  auto step = env_->Step(Eigen::VectorXd::Constant(7, 0.5));
  ASSERT_TRUE(step.ok());
  EXPECT_FALSE(step->truncated) << step->truncation_reason;
  EXPECT_EQ(sim_->counters().commands_applied, 1);
}

// A key holder's command as the bridge with a seq near INT64_MAX used to be applied and then
// lock the real bridge out as out_of_order for good; one stamped in the future likewise. Both are
// refused before any torque is applied, and the bridge keeps driving.
TEST_F(Bridge, ACommandFarAheadInSeqOrTimeIsRefusedAndTheBridgeKeepsControl) {
  ASSERT_TRUE(env_->Reset(0).ok());
  ASSERT_TRUE(env_->Step(Eigen::VectorXd::Constant(7, 0.1)).ok());
  const int64_t applied = sim_->counters().commands_applied;
  const int64_t latest = std::numeric_limits<int64_t>::max();
  Publish(wire::kRobotCommandChannel, wire::Encode(MakeCommand(latest - 1'000'000, sim_->last_seq(), 3.0, "bridge-0")));
  lcmt_robot_command future = MakeCommand(wire::WallClockMicros() + 1'000'000'000, sim_->last_seq(), 3.0, "bridge-0");
  future.utime = latest - 1;
  Publish(wire::kRobotCommandChannel, wire::Encode(future));
  Pump();
  EXPECT_EQ(sim_->drops().Get(wire::kRobotCommandChannel, "seq_jump"), 1) << sim_->drops().Summary();
  EXPECT_EQ(sim_->drops().Get(wire::kRobotCommandChannel, "future_command"), 1) << sim_->drops().Summary();
  EXPECT_EQ(sim_->counters().commands_applied, applied);
  for (int t = 0; t < 5; ++t) {
    auto step = env_->Step(Eigen::VectorXd::Constant(7, 0.1));
    ASSERT_TRUE(step.ok());
    EXPECT_FALSE(step->truncated) << step->truncation_reason;
  }
  EXPECT_EQ(sim_->counters().commands_applied, applied + 5);
  EXPECT_EQ(sim_->drops().Get(wire::kRobotCommandChannel, "out_of_order"), 0) << sim_->drops().Summary();
}

TEST_F(Bridge, RefusesToActOnStaleWeights) {
  ASSERT_TRUE(env_->Reset(0).ok());
  const int64_t sent = env_->counters().commands_sent;
  env_->SetWeightsInfo(WeightsInfo{3, 3 + config_.robot.max_weights_lag + 1, 0.1});
  auto lagging = env_->Step(Eigen::VectorXd::Zero(7));
  ASSERT_TRUE(lagging.ok());
  EXPECT_EQ(lagging->truncation_reason, "stale_weights");
  ASSERT_TRUE(env_->Reset(0).ok());
  env_->SetWeightsInfo(WeightsInfo{3, 3, config_.robot.max_weights_age_s + 1});
  auto silent = env_->Step(Eigen::VectorXd::Zero(7));
  ASSERT_TRUE(silent.ok());
  EXPECT_EQ(silent->truncation_reason, "stale_weights");
  EXPECT_EQ(env_->counters().stale_weight_refusals, 2);
  EXPECT_EQ(env_->counters().commands_sent, sent);  // the second reset needed no command: at home
  env_->SetWeightsInfo(WeightsInfo{3, 3, 0.1});
  ASSERT_TRUE(env_->Reset(0).ok());
  auto fresh = env_->Step(Eigen::VectorXd::Zero(7));
  ASSERT_TRUE(fresh.ok());
  EXPECT_FALSE(fresh->truncated);
}

TEST_F(Bridge, BadActionsNeverReachTheRobot) {
  ASSERT_TRUE(env_->Reset(0).ok());
  const int64_t sent = env_->counters().commands_sent;
  Eigen::VectorXd action = Eigen::VectorXd::Zero(7);
  action[2] = std::nan("");
  auto nan = env_->Step(action);
  ASSERT_FALSE(nan.ok());
  EXPECT_NE(nan.status().message().find("action[2] is nan, expected a finite value"), std::string::npos);
  auto wrong = env_->Step(Eigen::VectorXd::Zero(6));
  ASSERT_FALSE(wrong.ok());
  EXPECT_EQ(env_->counters().commands_sent, sent);
}

}  // namespace
}  // namespace tdm::actor
