#pragma once
// The bridge tests' fixture: the hardware bridge against the MuJoCo stand-in driver, both
// real, over one LCM memq:// bus in lock-step (the bridge pumps the bus; the sim answers each
// command at once). The arm is reacher7dof's 7-DoF MJCF.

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

namespace tdm::actor {

inline constexpr const char* kRun = "test-run";

class Bridge : public ::testing::Test {
 protected:
  void SetUp() override {
    config_.task.name = "reacher7dof";
    config_.task.horizon = 30;
    config_.robot.use_bridge = true;
    config_.robot.status_timeout_ms = 60;
    auto bus = wire::LcmBus::Create("memq://", &bus_drops_);
    ASSERT_TRUE(bus.ok()) << bus.status().ToString();
    bus_ = std::move(bus).value();
    auto env = HardwareBridgeEnv::Create(config_, kRun, "bridge-0", bus_.get());
    ASSERT_TRUE(env.ok()) << env.status().ToString();
    env_ = std::move(env).value();
    env_->SetWeightsInfo(WeightsInfo{3, 3, 0.1});
    StartSim();  // after the bridge subscribed: memq delivers only to existing subscribers
  }

  // Released at start unless `engaged_at_start` (the tdm-robot-sim default; its own tests).
  void StartSim(RobotSimOptions options = {}, bool engaged_at_start = false) {
    options.run_id = kRun;
    options.start_engaged = engaged_at_start;
    if (!options.clock) options.clock = [this] { return wire::WallClockMicros() + clock_offset_us_; };
    auto sim = RobotSim::Create(std::move(TaskDefinition("reacher7dof")).value(), options, bus_.get());
    ASSERT_TRUE(sim.ok()) << sim.status().ToString();
    sim_ = std::move(sim).value();
    sim_->Start();
  }

  Eigen::VectorXd SimPosition() const {
    Eigen::VectorXd q(7);
    for (int i = 0; i < 7; ++i) q[i] = sim_->data()->qpos[i];
    return q;
  }

  // a status as a driver would send it, for injection
  lcmt_robot_status MakeStatus(int64_t seq) const {
    lcmt_robot_status s;
    wire::StampHeader(wire::Identity{kRun, "intruder"}, &s);
    s.seq = seq;
    s.command_seq = -1;
    s.mode = 0;
    s.fault_flags = 0;
    s.num_joints = 7;
    s.joint_position.assign(7, 0.0);
    s.joint_velocity.assign(7, 0.0);
    s.measured_torque.assign(7, 0.0);
    s.end_effector_xyz[0] = s.end_effector_xyz[1] = s.end_effector_xyz[2] = 0.0;
    return s;
  }
  lcmt_robot_command MakeCommand(int64_t seq, int64_t status_seq, double torque,
                                 const std::string& sender = "raw-controller") const {
    lcmt_robot_command c;
    wire::StampHeader(wire::Identity{kRun, sender}, &c);
    c.seq = seq;
    c.status_seq = status_seq;
    c.policy_version = 1;
    c.num_joints = 7;
    c.joint_torque.assign(7, torque);
    return c;
  }
  void Publish(const char* channel, const std::vector<uint8_t>& bytes) {
    ASSERT_TRUE(bus_->Publish(channel, bytes).ok());
  }
  void Pump() {
    for (int i = 0; i < 10; ++i) ASSERT_TRUE(bus_->HandleFor(std::chrono::milliseconds(1)).ok());
  }
  void Estop(bool engaged) {
    lcmt_robot_estop e;
    wire::StampHeader(wire::Identity{kRun, "operator"}, &e);
    e.engaged = engaged;
    e.reason = "test";
    Publish(wire::kRobotEstopChannel, wire::Encode(e));
    Pump();
  }

  common::ExperimentConfig config_;
  common::DropCounters bus_drops_;
  std::unique_ptr<wire::LcmBus> bus_;
  std::unique_ptr<RobotSim> sim_;
  std::unique_ptr<HardwareBridgeEnv> env_;
  int64_t clock_offset_us_ = 0;
  std::vector<common::Subscription> subs_;  // the test's subscriptions, kept to its end
};

}  // namespace tdm::actor
