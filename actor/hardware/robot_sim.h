#pragma once
// RobotSim: a stand-in robot driver backed by MuJoCo that speaks the robot protocol
// (lcmt_robot_command in, lcmt_robot_status out, lcmt_robot_estop), so the hardware bridge is
// tested end to end without hardware. The arm is the task's MJCF (the reacher's 7-DoF arm).
//
// Clocks: a command's age is now - command.utime (the bridge's wall clock; across hosts the
// clocks must be synchronised, as for any command expiry).
//  - Lock-step (rate_hz 0): each accepted command is one control tick (the task's frame skip
//    of physics), answered at once by a status; while no command comes, a status is repeated
//    every heartbeat_s without stepping, so a bridge can start. For fast training.
//  - Real time (rate_hz > 0): the owner calls Tick at the rate; each tick steps the physics
//    for one period with the newest command and publishes a status.
// Either way a command older than command_expiry_s is not applied: the arm holds the position
// where the last command expired (HOLD) or gets no torque (ZERO_TORQUE); the status says
// mode 2 (holding) with the command-expired flag.
// Guards: status seqs start at the wall-clock microsecond the sim was created, and a command
// answering a status seq below that (a controller left over from before this driver started)
// is refused with the stale-controller flag; the first controller to command latches, and
// another sender is refused until it has been silent for 1 s; command seqs must increase.
// Torques are clamped to the model's limits and zeroed when pushing into a joint limit
// (flags say so). E-stop engaged: no torque until released; commands are refused meanwhile.
// The e-stop follows EstopLatch: engages always win, and the sim starts engaged.
// Every refused or malformed message is counted in drops() by (channel, reason).
//
// Passive: bus handlers plus Tick(); the owner pumps the bus on the same thread. Not
// thread-safe otherwise.

#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <string>

#include "actor/hardware/estop_latch.h"
#include "actor/hardware/robot_model.h"
#include "actor/mujoco/mujoco_env.h"
#include "common/bus.h"
#include "common/config.h"
#include "common/drop_counters.h"
#include "common/status.h"
#include "lcmtypes/codec.h"

namespace tdm::actor {

struct RobotSimOptions {
  std::string run_id = "run";
  std::string sender = "robot-sim";
  std::string channel_prefix;  // <prefix>ROBOT_COMMAND, ...
  double rate_hz = 0.0;        // 0 = lock-step
  double command_expiry_s = 0.05;
  common::ExpiryAction expiry_action = common::ExpiryAction::kHold;
  double heartbeat_s = 0.1;               // lock-step idle status period
  double hold_kp = 25.0, hold_kd = 10.0;  // [1/s^2], [1/s] HOLD gains per unit of joint inertia
  double controller_switch_s = 1.0;       // silence before another sender may command
  double joint_limit_margin = 0.0;        // [rad] torque into a limit is zeroed this close (< 0: off)
  // Comes up e-stopped (estop_latch.h): a driver that starts or restarts waits for an
  // authenticated release. false only for a simulated arm owned by the run itself (tdm-run).
  bool start_engaged = true;
  std::function<int64_t()> clock;  // wall clock [us]; default wire::WallClockMicros
};

// Options from a run config's robot block.
RobotSimOptions RobotSimOptionsFromConfig(const common::RobotConfig& robot, const std::string& run_id);

struct RobotSimCounters {
  int64_t ticks = 0;     // control ticks stepped
  int64_t statuses = 0;  // statuses published (ticks + heartbeats)
  int64_t commands_applied = 0;
  int64_t commands_expired = 0;    // ticks without a live command after one had come
  int64_t commands_refused = 0;    // stale controller, another controller, out of order, e-stop
  int64_t torque_clamps = 0;       // ticks whose torques were clamped
  int64_t joint_limit_clamps = 0;  // ticks with a torque zeroed at a joint limit
  int64_t estops = 0;
  int64_t sim_faults = 0;  // MuJoCo flagged a step (the state was reset)
};

class RobotSim {
 public:
  // The arm of `task` (its MJCF, its frame skip). Subscribes on `bus` (must outlive the sim).
  // InvalidArgument if the task is not an arm (DescribeRobot) or the options are out of range.
  static Result<std::unique_ptr<RobotSim>> Create(MujocoTask task, const RobotSimOptions& options, common::Bus* bus);

  // Publishes the first status (the arm at qpos0, idle).
  void Start();
  // Publishes a status of the current state now, without stepping (after a test or an
  // operator moved the arm).
  void PublishStatus() { Publish(options_.clock()); }
  // Real time: one control tick now. Lock-step: a heartbeat status when one is due.
  void Tick();

  // Control period [s]: frame_skip x timestep in lock-step, else the physics steps nearest 1/rate.
  double period_s() const { return period_s_; }
  bool lock_step() const { return options_.rate_hz <= 0.0; }
  const RobotSimCounters& counters() const { return counters_; }
  const common::DropCounters& drops() const { return drops_; }
  // Where the transport's own drops (the AuthBus's) go, so the stats show them too.
  common::DropCounters* mutable_drops() { return &drops_; }
  const robot::RobotModel& robot() const { return robot_; }
  int64_t first_seq() const { return first_seq_; }
  int64_t last_seq() const { return seq_ - 1; }
  int8_t mode() const { return estopped() ? static_cast<int8_t>(robot::kEstopped) : mode_; }
  // Microseconds from publishing a status to receiving the command answering it (the bridge's
  // reaction time over the wire), for each command applied; the newest 100000.
  const std::deque<double>& command_latencies_us() const { return latencies_us_; }
  // The simulation (tests set states through it).
  mjData* data() { return data_.get(); }
  const mjModel* model() const { return model_.get(); }

 private:
  RobotSim(const RobotSimOptions& options, common::Bus* bus) : options_(options), bus_(bus) {}
  void OnCommand(const lcmt_robot_command& command);
  void OnEstop(const lcmt_robot_estop& estop, bool fresh, const std::string& stale_why);
  // Steps one tick with the live command (or the expiry action) and publishes a status.
  void StepAndPublish(int64_t now);
  void Publish(int64_t now);
  Eigen::VectorXd Position() const;
  Eigen::VectorXd Velocity() const;
  std::string Channel(const char* name) const { return options_.channel_prefix + name; }

  RobotSimOptions options_;
  common::Bus* bus_;
  wire::Identity identity_;
  MjModelPtr model_;
  MjDataPtr data_;
  robot::RobotModel robot_;
  int substeps_ = 1;
  double period_s_ = 0.0;
  common::DropCounters drops_;
  RobotSimCounters counters_;

  int64_t first_seq_ = 0, seq_ = 0;
  int8_t mode_ = robot::kIdle;
  int32_t pending_flags_ = 0;          // reported with the next status
  std::unique_ptr<EstopLatch> latch_;  // made in Create (it needs the clock)
  bool estopped() const { return latch_->engaged(); }
  bool have_command_ = false;  // a live-or-expired command exists
  bool was_live_ = false;      // the last tick applied a command
  Eigen::VectorXd command_torque_;
  int64_t command_utime_ = 0, command_seq_ = -1, applied_seq_ = -1;
  std::string controller_;  // the latched sender
  int64_t controller_heard_us_ = 0;
  Eigen::VectorXd hold_position_;
  int64_t last_publish_us_ = 0, last_command_us_ = 0;
  std::deque<std::pair<int64_t, int64_t>> published_;  // (seq, publish time) of recent statuses
  std::deque<double> latencies_us_;
  // last, so they end first: no handler runs on a half-destroyed object
  std::vector<common::Subscription> subscriptions_;
};

}  // namespace tdm::actor
