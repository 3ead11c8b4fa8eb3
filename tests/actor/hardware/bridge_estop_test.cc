// The e-stop through the hardware bridge and the MuJoCo stand-in driver (one memq:// bus in
// lock-step): a driver comes up stopped, a reset after an engage hears the release, signed
// engages always stop, and the real-time sim ticks, expires and stops.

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

// A driver that starts (or restarts) is e-stopped until an operator releases it, and a
// release stamped before it started (one meant for the driver it replaced) does not count.
TEST_F(Bridge, ADriverComesUpStoppedUntilAReleaseSentAfterItStarted) {
  const int64_t before = wire::WallClockMicros() - 1'000'000;
  sim_.reset();
  StartSim({}, /*engaged_at_start=*/true);
  EXPECT_EQ(sim_->mode(), robot::kEstopped);
  auto reset = env_->Reset(0);
  ASSERT_FALSE(reset.ok());
  EXPECT_EQ(reset.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(reset.status().message().find("e-stop engaged"), std::string::npos) << reset.status().ToString();
  EXPECT_EQ(env_->counters().commands_sent, 0);
  lcmt_robot_estop old_release;
  wire::StampHeader(wire::Identity{kRun, "operator"}, &old_release);
  old_release.utime = before;
  old_release.engaged = false;
  Publish(wire::kRobotEstopChannel, wire::Encode(old_release));
  Pump();
  EXPECT_EQ(sim_->mode(), robot::kEstopped);
  EXPECT_EQ(sim_->drops().Get(wire::kRobotEstopChannel, "release_refused"), 1) << sim_->drops().Summary();
  Estop(false);
  EXPECT_NE(sim_->mode(), robot::kEstopped);
  auto again = env_->Reset(1);
  ASSERT_TRUE(again.ok()) << again.status().ToString();
}

// The bridge reads its robot channels in Reset before refusing: a release sent while the actor
// waits is heard by the bridge's own next Reset, with nobody else pumping its bus.
TEST_F(Bridge, AResetAfterAnEngageHearsTheReleaseItself) {
  ASSERT_TRUE(env_->Reset(0).ok());
  Estop(true);
  ASSERT_FALSE(env_->Reset(1).ok());
  lcmt_robot_estop release;
  wire::StampHeader(wire::Identity{kRun, "operator"}, &release);
  release.engaged = false;
  Publish(wire::kRobotEstopChannel, wire::Encode(release));  // not pumped here
  auto reset = env_->Reset(2);
  ASSERT_TRUE(reset.ok()) << reset.status().ToString();
  EXPECT_FALSE(env_->estop_engaged());
}

// Over signed buses, as an operator's tdm-estop and a replaying outsider would send: an engage
// is obeyed however late or out of order it comes; a replayed release is refused.
TEST(BridgeSigned, EngagesAlwaysStopAndOnlyFreshReleasesRelease) {
  common::DropCounters lcm_drops, sim_drops, bridge_drops, op_drops;
  auto lcm = std::move(wire::LcmBus::Create("memq://", &lcm_drops)).value();
  wire::AuthOptions keys;
  keys.robot_key = wire::RandomKey();
  wire::AuthBus sim_bus(lcm.get(), keys, "robot-sim", &sim_drops);
  wire::AuthBus bridge_bus(lcm.get(), keys, "bridge-0", &bridge_drops);
  common::ExperimentConfig config;
  config.task.name = "reacher7dof";
  config.task.horizon = 30;
  config.robot.use_bridge = true;
  config.robot.status_timeout_ms = 60;
  auto env = std::move(HardwareBridgeEnv::Create(config, kRun, "bridge-0", &bridge_bus)).value();
  env->SetWeightsInfo(WeightsInfo{3, 3, 0.1});
  RobotSimOptions options;
  options.run_id = kRun;
  auto sim = std::move(RobotSim::Create(std::move(TaskDefinition("reacher7dof")).value(), options, &sim_bus)).value();
  sim->Start();
  auto pump = [&] {
    for (int i = 0; i < 10; ++i) ASSERT_TRUE(lcm->HandleFor(std::chrono::milliseconds(1)).ok());
  };
  // two operator hosts; "older" started first (a host whose clock is behind looks the same)
  auto older = std::make_unique<wire::AuthBus>(lcm.get(), keys, "tdm-estop", &op_drops);
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  wire::AuthBus newer(lcm.get(), keys, "tdm-estop", &op_drops);
  auto estop = [](bool engaged) {
    lcmt_robot_estop e;
    wire::StampHeader(wire::Identity{kRun, "tdm-estop"}, &e);
    e.engaged = engaged;
    e.reason = engaged ? "stop" : "go";
    return wire::Encode(e);
  };
  auto release = newer.Seal(wire::kRobotEstopChannel, estop(false));
  ASSERT_TRUE(release.ok());
  ASSERT_TRUE(lcm->Publish(wire::kRobotEstopChannel, *release).ok());
  pump();
  ASSERT_NE(sim->mode(), robot::kEstopped) << sim->drops().Summary();
  ASSERT_TRUE(env->Reset(0).ok());
  // the engage from the host that started earlier: its incarnation is older than the release's
  ASSERT_TRUE(older->Publish(wire::kRobotEstopChannel, estop(true)).ok());
  pump();
  EXPECT_EQ(sim->mode(), robot::kEstopped) << "an out-of-order engage must stop the robot";
  EXPECT_TRUE(env->estop_engaged());
  // the old release replayed by an outsider: refused by both ends
  ASSERT_TRUE(lcm->Publish(wire::kRobotEstopChannel, *release).ok());
  pump();
  EXPECT_EQ(sim->mode(), robot::kEstopped);
  EXPECT_TRUE(env->estop_engaged());
  EXPECT_EQ(sim->drops().Get(wire::kRobotEstopChannel, "release_refused"), 1) << sim->drops().Summary();
  // a fresh release from the operator releases; a replay of the engage stops again
  auto engage = newer.Seal(wire::kRobotEstopChannel, estop(true));
  ASSERT_TRUE(engage.ok());
  ASSERT_TRUE(lcm->Publish(wire::kRobotEstopChannel, *engage).ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_TRUE(newer.Publish(wire::kRobotEstopChannel, estop(false)).ok());
  pump();
  EXPECT_NE(sim->mode(), robot::kEstopped) << sim->drops().Summary();
  ASSERT_TRUE(env->Reset(1).ok());
  ASSERT_TRUE(lcm->Publish(wire::kRobotEstopChannel, *engage).ok());  // replayed
  pump();
  EXPECT_EQ(sim->mode(), robot::kEstopped);
  EXPECT_TRUE(env->estop_engaged());
  EXPECT_EQ(sim->counters().estops, 2);  // from released to engaged twice (the middle one found it engaged)
}

// The driver's real-time clock, stepped by hand: a tick applies the newest live command; one
// older than the expiry is held; the e-stop zeroes torque. Statuses are read off the bus.
TEST(RobotSimRealTime, TicksApplyExpireAndStop) {
  std::vector<common::Subscription> subs_;  // kept to the test's end
  common::DropCounters drops;
  auto bus = std::move(wire::LcmBus::Create("memq://", &drops)).value();
  std::vector<lcmt_robot_status> statuses;
  ASSERT_TRUE(common::Keep(bus->Subscribe(wire::kRobotStatusChannel,
                                          [&](std::string_view, const uint8_t* d, size_t n) {
                                            auto s = wire::DecodeRobotStatus(d, n, kRun, 7, nullptr);
                                            ASSERT_TRUE(s.ok()) << s.status().ToString();
                                            statuses.push_back(*s);
                                          }),
                           &subs_)
                  .ok());
  int64_t now = 1'000'000'000;
  RobotSimOptions options;
  options.run_id = kRun;
  options.rate_hz = 100;
  options.start_engaged = false;
  options.clock = [&now] { return now; };
  auto sim = std::move(RobotSim::Create(std::move(TaskDefinition("reacher7dof")).value(), options, bus.get())).value();
  EXPECT_DOUBLE_EQ(sim->period_s(), 0.01);  // one 0.01 s physics step per tick
  auto pump = [&] {
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(bus->HandleFor(std::chrono::milliseconds(1)).ok());
  };
  sim->Start();
  pump();
  ASSERT_EQ(statuses.size(), 1u);
  EXPECT_EQ(statuses[0].mode, robot::kIdle);
  EXPECT_EQ(statuses[0].command_seq, -1);

  lcmt_robot_command command;
  wire::StampHeader(wire::Identity{kRun, "bridge-0"}, &command);
  command.utime = now;
  command.seq = 10;
  command.status_seq = statuses[0].seq;
  command.policy_version = 1;
  command.num_joints = 7;
  command.joint_torque.assign(7, 0.5);
  ASSERT_TRUE(bus->Publish(wire::kRobotCommandChannel, wire::Encode(command)).ok());
  pump();
  EXPECT_EQ(statuses.size(), 1u);  // real time: nothing happens before the tick
  now += 10'000;
  sim->Tick();
  pump();
  ASSERT_EQ(statuses.size(), 2u);
  EXPECT_EQ(statuses[1].mode, robot::kTorqueControl);
  EXPECT_EQ(statuses[1].command_seq, 10);
  EXPECT_EQ(statuses[1].seq, statuses[0].seq + 1);
  for (int i = 0; i < 7; ++i) EXPECT_DOUBLE_EQ(statuses[1].measured_torque[i], i == 3 || i == 5 ? 0.0 : 0.5) << i;
  EXPECT_EQ(statuses[1].fault_flags, robot::kJointLimit);  // elbow and wrist start on their upper limits

  now += 60'000;  // the command is now 70 ms old (expiry 50 ms)
  sim->Tick();
  pump();
  ASSERT_EQ(statuses.size(), 3u);
  EXPECT_EQ(statuses[2].mode, robot::kHolding);
  EXPECT_TRUE(statuses[2].fault_flags & robot::kCommandExpired);
  EXPECT_EQ(statuses[2].command_seq, 10);  // still the last one applied
  EXPECT_EQ(sim->counters().commands_expired, 1);

  lcmt_robot_estop estop;
  wire::StampHeader(wire::Identity{kRun, "operator"}, &estop);
  estop.engaged = true;
  estop.reason = "test";
  ASSERT_TRUE(bus->Publish(wire::kRobotEstopChannel, wire::Encode(estop)).ok());
  pump();
  now += 10'000;
  sim->Tick();
  pump();
  ASSERT_GE(statuses.size(), 4u);
  EXPECT_EQ(statuses.back().mode, robot::kEstopped);
  EXPECT_TRUE(statuses.back().fault_flags & robot::kEstop);
  for (int i = 0; i < 7; ++i) EXPECT_EQ(statuses.back().measured_torque[i], 0.0);
}

}  // namespace
}  // namespace tdm::actor
