#pragma once
// HardwareBridgeEnv: the Env (actor/env.h) of a real robot, driven over the robot protocol
// (<prefix>ROBOT_COMMAND out; <prefix>ROBOT_STATUS and <prefix>ROBOT_ESTOP in; lcmtypes/).
// The learner, the planner and the launch scripts cannot tell it from the MuJoCo env of the
// same task: it has the task's spec, goal sampler and observation, computed from the robot's
// measured joints through the task's MJCF used as the kinematic model.
//
// Step: normalised action -> torque by the model's torque limits (x torque_scale), zeroed
// where it pushes into a joint limit within joint_limit_margin, then the safety envelope (a
// joint braked before it can reach a limit, an optional speed cap: robot_model.h
// ApplySafetyEnvelope); never NaN; sent with the seq
// of the status it answers; then waits up to status_timeout for the status that applied it.
// Statuses in between that carry an older command are missed control ticks (counted). The
// episode ends as truncated, the failed step not stored (rollout.h), with reason:
//   "status_timeout"   no answering status in time (the robot or its link is down)
//   "estop"            e-stop engaged (our channel, or the robot's status says so): no torque
//                      is sent until it is released and a reset has run
//   "robot_fault"      the status reports a fault
//   "command_expired"  the robot held instead of applying the command (it came too late)
//   "robot_restarted"  the driver's status seqs started over
//   "stale_weights"    the acting weights are more than max_weights_lag versions behind the
//                      learner's newest, or the learner has been silent max_weights_age_s: the
//                      bridge refuses to act on them and sends nothing
//   "time_limit"       the horizon (not a fault)
// Reset: the configured procedure: PD (reset_kp, reset_kd) to the model's qpos0 until within
// reset_position/velocity_tolerance, in at most reset_timeout_s of robot time. The seed is
// not used (a real arm's start is what the procedure leaves). Unavailable when the robot does
// not answer, the e-stop is engaged or the reset does not settle; the actor waits and retries.
// Statuses are validated (codec, then joint positions within the model's limits +- 0.5 rad,
// speeds under max_joint_velocity, seqs increasing); rejects are counted by reason.
//
// Threading: one rollout thread owns the env and pumps `robot_bus` inside Reset/Step (the bus
// is the env's alone: the robot's own LCM instance, or a memq bus it shares with an
// in-process RobotSim). Not thread-safe.

#include <cstdint>
#include <deque>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "actor/env.h"
#include "actor/hardware/estop_latch.h"
#include "actor/hardware/robot_model.h"
#include "actor/mujoco/mujoco_env.h"
#include "common/bus.h"
#include "common/config.h"
#include "common/drop_counters.h"
#include "lcmtypes/codec.h"

namespace tdm::actor {

struct BridgeCounters {
  int64_t commands_sent = 0;
  int64_t statuses = 0;      // accepted statuses
  int64_t missed_ticks = 0;  // statuses that did not carry our newest command
  int64_t status_timeouts = 0;
  int64_t estop_truncations = 0;
  int64_t fault_truncations = 0;
  int64_t expired_truncations = 0;
  int64_t stale_weight_refusals = 0;
  int64_t torque_clips = 0;        // steps with a torque clamped to its limit
  int64_t joint_limit_clips = 0;   // steps with a torque zeroed at a joint limit
  int64_t envelope_overrides = 0;  // steps the safety envelope braked or zeroed a joint (robot_model.h)
  int64_t resets = 0;
  int64_t reset_failures = 0;
  int64_t robot_restarts = 0;
  int64_t end_effector_mismatches = 0;  // status xyz over 5 cm from the model's kinematics
};

class HardwareBridgeEnv final : public Env {
 public:
  // The task config.task (with its horizon override) is the robot description. InvalidArgument
  // if it is not an arm (robot_model.h) or the robot block is out of range. `sender` names the
  // bridge on the wire ("bridge-<actor id>").
  static Result<std::unique_ptr<HardwareBridgeEnv>> Create(const common::ExperimentConfig& config,
                                                           const std::string& run_id, const std::string& sender,
                                                           common::Bus* robot_bus);

  const common::EnvSpec& spec() const override { return spec_; }
  Result<Eigen::VectorXd> Reset(uint64_t seed) override;
  Result<StepResult> Step(const Eigen::VectorXd& action) override;
  Eigen::VectorXd SampleGoal(common::Rng& rng) const override { return kinematics_->SampleGoal(rng); }
  void SetGoal(const Eigen::VectorXd& goal) override { kinematics_->SetGoal(goal); }
  void SetWeightsInfo(const WeightsInfo& info) override { weights_ = info; }
  // Counts from now on into `drops` (null: its own); its subscriptions move there too.
  void UseDropCounters(common::DropCounters* drops) override;
  std::vector<std::pair<std::string, double>> Counters() const override;

  const BridgeCounters& counters() const { return counters_; }
  const common::DropCounters& drops() const { return *drops_; }
  const robot::RobotModel& robot() const { return robot_; }
  // Our e-stop channel's latch (estop_latch.h), or the robot's status says e-stopped, or no
  // status has said otherwise yet (a bridge starts, and after a status timeout goes on, as if
  // the robot were stopped until a status says it is not).
  bool estop_engaged() const { return latch_->engaged() || robot_estopped_ || !robot_heard_; }
  // The torques of the newest command sent [N m].
  const Eigen::VectorXd& last_torque() const { return last_torque_; }

 private:
  HardwareBridgeEnv(const common::RobotConfig& config, common::Bus* bus) : config_(config), bus_(bus) {}
  // Subscribes to the robot's statuses and e-stop, counting refused messages into drops_; the
  // new subscriptions replace the old ones only once all are in place, so no e-stop is missed.
  Status Subscribe();
  void OnStatus(lcmt_robot_status status);
  void OnEstop(const lcmt_robot_estop& estop, bool fresh, const std::string& stale_why);
  // The oldest unread status, pumping the bus until `deadline_us` (steady clock).
  bool NextStatus(int64_t deadline_us, lcmt_robot_status* status);
  // Sends `torque` (already clamped) answering status `answered`; then waits for the status
  // that applied it. "" on success (into *status), else the truncation reason.
  std::string Command(const Eigen::VectorXd& torque, int64_t policy_version, lcmt_robot_status* status);
  Eigen::VectorXd Observe(const lcmt_robot_status& status);
  std::string Channel(const char* name) const { return config_.channel_prefix + name; }

  common::RobotConfig config_;
  common::Bus* bus_;
  wire::Identity identity_;
  std::unique_ptr<MujocoEnv> kinematics_;  // the task's model: spec, goals, observations by FK
  robot::RobotModel robot_;
  common::EnvSpec spec_;
  common::DropCounters own_drops_;
  common::DropCounters* drops_ = &own_drops_;
  BridgeCounters counters_;
  WeightsInfo weights_;

  std::deque<lcmt_robot_status> pending_;  // accepted, unread statuses
  lcmt_robot_status last_;                 // the newest status read
  bool have_last_ = false;
  int64_t last_read_us_ = 0;  // steady clock when last_ was read
  int64_t last_seq_ = -1, last_utime_ = 0;
  bool have_seq_ = false;   // a status was accepted: seq jumps are bounded from it
  bool restarted_ = false;  // a driver restart seen since the last step
  std::unique_ptr<EstopLatch> latch_;
  bool robot_estopped_ = false;  // the newest status says mode estopped
  bool robot_heard_ = false;     // a status came since the start or the last status timeout
  int64_t next_command_seq_ = 0;
  Eigen::VectorXd last_torque_;
  bool episode_running_ = false;
  int64_t steps_ = 0;
  // last, so they end first: no handler runs on a half-destroyed object
  std::vector<common::Subscription> subscriptions_;
};

}  // namespace tdm::actor
