#include "actor/hardware/robot_sim.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "common/log.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/typed_subscribe.h"

namespace tdm::actor {
namespace {

constexpr size_t kPublishedKept = 256;
constexpr size_t kLatenciesKept = 100000;

int64_t SecondsToMicros(double s) { return static_cast<int64_t>(std::llround(s * 1e6)); }

}  // namespace

RobotSimOptions RobotSimOptionsFromConfig(const common::RobotConfig& robot, const std::string& run_id) {
  RobotSimOptions options;
  options.run_id = run_id;
  options.channel_prefix = robot.channel_prefix;
  options.rate_hz = robot.sim_rate_hz;
  options.command_expiry_s = robot.command_expiry_ms / 1000.0;
  options.expiry_action = robot.expiry_action;
  options.heartbeat_s = robot.sim_heartbeat_ms / 1000.0;
  return options;
}

Result<std::unique_ptr<RobotSim>> RobotSim::Create(MujocoTask task, const RobotSimOptions& options, common::Bus* bus) {
  if (bus == nullptr) return InvalidArgumentError("RobotSim::Create: bus is required");
  if (!(options.rate_hz >= 0 && options.rate_hz <= 2000)) {
    return InvalidArgumentError(
        fmt::format("RobotSim: rate_hz is {}, expected in [0, 2000] (0 = lock-step)", options.rate_hz));
  }
  if (!(options.command_expiry_s > 0) || !(options.heartbeat_s > 0) || !(options.hold_kp >= 0) ||
      !(options.hold_kd >= 0)) {
    return InvalidArgumentError(
        fmt::format("RobotSim: command_expiry_s {}, heartbeat_s {} expected > 0; hold_kp {}, hold_kd {} expected >= 0",
                    options.command_expiry_s, options.heartbeat_s, options.hold_kp, options.hold_kd));
  }
  std::unique_ptr<RobotSim> sim(new RobotSim(options, bus));
  if (!sim->options_.clock) sim->options_.clock = [] { return wire::WallClockMicros(); };
  TDM_ASSIGN_OR_RETURN(sim->model_, LoadTaskModel(task));
  const mjModel& m = *sim->model_;
  TDM_ASSIGN_OR_RETURN(sim->robot_, robot::DescribeRobot(m, task.name));
  sim->data_.reset(mj_makeData(&m));
  mj_resetData(&m, sim->data_.get());
  mj_forward(&m, sim->data_.get());
  if (options.rate_hz > 0) {
    sim->substeps_ = std::max(1, static_cast<int>(std::lround(1.0 / (options.rate_hz * m.opt.timestep))));
  } else {
    sim->substeps_ = std::max(1, task.frame_skip);
  }
  sim->period_s_ = sim->substeps_ * m.opt.timestep;
  sim->identity_ = wire::Identity{options.run_id, options.sender};
  sim->first_seq_ = sim->seq_ = std::max<int64_t>(0, sim->options_.clock());
  sim->command_torque_ = Eigen::VectorXd::Zero(sim->robot_.num_joints);
  sim->hold_position_ = sim->Position();

  RobotSim* self = sim.get();
  const std::string run_id = options.run_id;
  const int joints = sim->robot_.num_joints;
  TDM_RETURN_IF_ERROR(common::Keep(wire::Subscribe<lcmt_robot_command>(
                                       bus, sim->Channel(wire::kRobotCommandChannel), &sim->drops_,
                                       [run_id, joints](const uint8_t* d, size_t n, std::string* why) {
                                         return wire::DecodeRobotCommand(d, n, run_id, joints, why);
                                       },
                                       [self](lcmt_robot_command command) { self->OnCommand(command); }),
                                   &sim->subscriptions_));
  TDM_RETURN_IF_ERROR(common::Keep(
      wire::SubscribeAuthentic<lcmt_robot_estop>(
          bus, sim->Channel(wire::kRobotEstopChannel), &sim->drops_,
          [run_id](const uint8_t* d, size_t n, std::string* why) { return wire::DecodeRobotEstop(d, n, run_id, why); },
          [self](lcmt_robot_estop estop, bool fresh, const std::string& stale_why) {
            self->OnEstop(estop, fresh, stale_why);
          }),
      &sim->subscriptions_));
  sim->latch_ = std::make_unique<EstopLatch>(sim->options_.clock(), options.start_engaged);
  common::Logger(options.sender)
      ->info("{} up: {} joints of {}, {} at {:.1f} ms per tick, command expiry {:.0f} ms ({}), first status seq {}",
             options.sender, sim->robot_.num_joints, task.name,
             options.rate_hz > 0 ? fmt::format("real time {:.0f} Hz", options.rate_hz) : std::string("lock-step"),
             sim->period_s_ * 1e3, options.command_expiry_s * 1e3,
             options.expiry_action == common::ExpiryAction::kHold ? "hold" : "zero torque", sim->first_seq_);
  if (sim->estopped()) {
    common::Logger(options.sender)
        ->warn("{}: e-stopped until released (tdm-estop release --robot-prefix '{}' --run-id {} --robot-key FILE)",
               options.sender, options.channel_prefix, options.run_id);
  }
  return sim;
}

Eigen::VectorXd RobotSim::Position() const {
  Eigen::VectorXd q(robot_.num_joints);
  for (int i = 0; i < robot_.num_joints; ++i) q[i] = data_->qpos[robot_.qpos_adr[i]];
  return q;
}

Eigen::VectorXd RobotSim::Velocity() const {
  Eigen::VectorXd v(robot_.num_joints);
  for (int i = 0; i < robot_.num_joints; ++i) v[i] = data_->qvel[robot_.dof_adr[i]];
  return v;
}

void RobotSim::Start() { Publish(options_.clock()); }

void RobotSim::Tick() {
  const int64_t now = options_.clock();
  if (!lock_step()) {
    StepAndPublish(now);
  } else if (now - std::max(last_publish_us_, last_command_us_) >= SecondsToMicros(options_.heartbeat_s)) {
    // heartbeat: the state as it is (lock-step time only moves with commands)
    if (have_command_ && !estopped() && now - command_utime_ > SecondsToMicros(options_.command_expiry_s)) {
      mode_ = robot::kHolding;
      pending_flags_ |= robot::kCommandExpired;
    }
    Publish(now);
  }
}

void RobotSim::OnCommand(const lcmt_robot_command& command) {
  const std::string channel = Channel(wire::kRobotCommandChannel);
  const int64_t now = options_.clock();
  last_command_us_ = now;
  auto refuse = [&](const char* why, const std::string& detail, int32_t flag) {
    ++counters_.commands_refused;
    drops_.Count(channel, why, detail);
    pending_flags_ |= flag;
  };
  // start-up guard: it must answer a status of this driver
  if (command.status_seq < first_seq_) {
    refuse("stale_controller",
           fmt::format("command seq {} from {} answers status seq {}, expected >= {} (this driver's first status): "
                       "a controller from before this driver started",
                       command.seq, command.sender, command.status_seq, first_seq_),
           robot::kStaleController);
    return;
  }
  if (estopped()) {
    refuse("estopped", fmt::format("command seq {} from {} while the e-stop is engaged", command.seq, command.sender),
           robot::kEstop);
    if (lock_step()) StepAndPublish(now);  // the bridge waits for an answer: e-stopped
    return;
  }
  if (!controller_.empty() && command.sender != controller_ &&
      now - controller_heard_us_ < SecondsToMicros(options_.controller_switch_s)) {
    refuse("other_controller",
           fmt::format("command from {} while {} commands (heard {:.0f} ms ago, expected {:.0f} ms of silence)",
                       command.sender, controller_, (now - controller_heard_us_) / 1e3,
                       options_.controller_switch_s * 1e3),
           0);
    return;
  }
  // a command stamped in the future, or a seq far past the controller's last one, comes from no
  // controller running now: followed, it would lock the real one out (out_of_order) for good
  if (command.utime > now + robot::kMaxFutureUs) {
    refuse(
        "future_command",
        fmt::format("command seq {} from {} stamped {:.1f} s ahead of this driver's clock, expected at most {:.0f} s",
                    command.seq, command.sender, (command.utime - now) / 1e6, robot::kMaxFutureUs / 1e6),
        0);
    return;
  }
  if (command.sender == controller_ && command.seq > command_seq_) {
    // a bridge seeds its seqs with its clock: a restart jumps by the time it was away
    const int64_t allowed = robot::MaxSeqStep(command_utime_, command.utime);
    if (command.seq - command_seq_ > allowed) {
      refuse("seq_jump",
             fmt::format("command seq {} from {} after {}, expected a step of at most {}", command.seq, command.sender,
                         command_seq_, allowed),
             0);
      return;
    }
  }
  if (command.sender == controller_ && command.seq <= command_seq_) {
    refuse("out_of_order",
           fmt::format("command seq {} from {}, expected > {}", command.seq, command.sender, command_seq_), 0);
    return;
  }
  controller_ = command.sender;
  controller_heard_us_ = now;
  command_seq_ = command.seq;
  for (const auto& [seq, at] : published_) {
    if (seq == command.status_seq) {
      latencies_us_.push_back(static_cast<double>(now - at));
      if (latencies_us_.size() > kLatenciesKept) latencies_us_.pop_front();
    }
  }
  have_command_ = true;
  command_utime_ = command.utime;
  for (int i = 0; i < robot_.num_joints; ++i) command_torque_[i] = command.joint_torque[i];
  if (lock_step()) StepAndPublish(now);  // one tick per command
}

void RobotSim::OnEstop(const lcmt_robot_estop& estop, bool fresh, const std::string& stale_why) {
  auto log = common::Logger(options_.sender);
  std::string why;
  switch (latch_->Apply(estop, fresh, stale_why, options_.clock(), &why)) {
    case EstopLatch::Outcome::kEngaged:
      ++counters_.estops;
      log->warn("{}: e-stop engaged by {}: {}{}", options_.sender, estop.sender, estop.reason,
                fresh ? "" : " (a late or repeated engage: obeyed)");
      break;
    case EstopLatch::Outcome::kAlreadyEngaged: break;
    case EstopLatch::Outcome::kReleased:
      // released: the old command is gone; a controller must command afresh
      mode_ = robot::kIdle;
      have_command_ = false;
      was_live_ = false;
      hold_position_ = Position();
      log->info("{}: e-stop released by {}", options_.sender, estop.sender);
      break;
    case EstopLatch::Outcome::kAlreadyReleased: break;
    case EstopLatch::Outcome::kRefused: drops_.Count(Channel(wire::kRobotEstopChannel), "release_refused", why); break;
  }
  Publish(options_.clock());
}

void RobotSim::StepAndPublish(int64_t now) {
  const mjModel& m = *model_;
  Eigen::VectorXd torque = Eigen::VectorXd::Zero(robot_.num_joints);
  const Eigen::VectorXd q = Position();
  const bool live = have_command_ && !estopped() && now - command_utime_ <= SecondsToMicros(options_.command_expiry_s);
  if (estopped()) {
    mode_ = robot::kEstopped;
    pending_flags_ |= robot::kEstop;
  } else if (live) {
    torque = command_torque_;
    mode_ = robot::kTorqueControl;
    applied_seq_ = command_seq_;
    ++counters_.commands_applied;
  } else {
    if (was_live_) hold_position_ = q;  // the command just expired: hold here
    if (options_.expiry_action == common::ExpiryAction::kHold) {
      torque = robot_.inertia.cwiseProduct(options_.hold_kp * (hold_position_ - q) - options_.hold_kd * Velocity());
    }
    mode_ = have_command_ ? robot::kHolding : robot::kIdle;
    if (have_command_) {
      pending_flags_ |= robot::kCommandExpired;
      ++counters_.commands_expired;
    }
  }
  was_live_ = live;
  const robot::ClampResult clamp = robot::ClampTorques(robot_, 1.0, options_.joint_limit_margin, q, &torque);
  pending_flags_ |= clamp.flags();
  if (clamp.torque_clamped > 0) ++counters_.torque_clamps;
  if (clamp.limit_zeroed > 0) ++counters_.joint_limit_clamps;
  for (int i = 0; i < robot_.num_joints; ++i) data_->ctrl[i] = torque[i] / robot_.gear[i];

  int warnings_before = 0;
  for (int w = 0; w < mjNWARNING; ++w) warnings_before += data_->warning[w].number;
  for (int s = 0; s < substeps_; ++s) mj_step(&m, data_.get());
  mj_kinematics(&m, data_.get());
  mj_comPos(&m, data_.get());
  int warnings_after = 0;
  for (int w = 0; w < mjNWARNING; ++w) warnings_after += data_->warning[w].number;
  if (warnings_after != warnings_before) {
    // MuJoCo reset the state in place: report a fault for this tick
    ++counters_.sim_faults;
    mode_ = robot::kFault;
    have_command_ = false;
    hold_position_ = Position();
  }
  ++counters_.ticks;
  Publish(now);
}

void RobotSim::Publish(int64_t now) {
  lcmt_robot_status status;
  wire::StampHeader(identity_, &status);
  status.utime = now;
  status.seq = seq_++;
  status.command_seq = applied_seq_;
  status.mode = estopped() ? static_cast<int8_t>(robot::kEstopped) : mode_;
  status.fault_flags = pending_flags_ | (estopped() ? robot::kEstop : 0);
  pending_flags_ = 0;
  const int n = robot_.num_joints;
  status.num_joints = n;
  status.joint_position.resize(n);
  status.joint_velocity.resize(n);
  status.measured_torque.resize(n);
  for (int i = 0; i < n; ++i) {
    status.joint_position[i] = data_->qpos[robot_.qpos_adr[i]];
    status.joint_velocity[i] = data_->qvel[robot_.dof_adr[i]];
    status.measured_torque[i] = data_->qfrc_actuator[robot_.dof_adr[i]];  // what the motors exerted
  }
  for (int k = 0; k < 3; ++k) status.end_effector_xyz[k] = data_->xpos[3 * robot_.end_effector_body + k];
  const Status sent = bus_->Publish(Channel(wire::kRobotStatusChannel), wire::Encode(status));
  if (!sent.ok()) drops_.Count(Channel(wire::kRobotStatusChannel), "publish_failed", sent.message());
  ++counters_.statuses;
  last_publish_us_ = now;
  published_.emplace_back(status.seq, now);
  if (published_.size() > kPublishedKept) published_.pop_front();
}

}  // namespace tdm::actor
