#include "actor/hardware/hardware_bridge_env.h"

#include <algorithm>
#include <chrono>
#include <cmath>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "actor/mujoco/tasks.h"
#include "common/log.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/typed_subscribe.h"

namespace tdm::actor {
namespace {

constexpr double kStatusJointSlack = 0.5;      // [rad or m] beyond the model's joint limits
constexpr double kStatusMaxReach = 10.0;       // [m] end-effector distance from the origin
constexpr double kEndEffectorMismatch = 0.05;  // [m] status xyz vs the model's kinematics

int64_t SteadyMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

Result<std::unique_ptr<HardwareBridgeEnv>> HardwareBridgeEnv::Create(const common::ExperimentConfig& config,
                                                                     const std::string& run_id,
                                                                     const std::string& sender,
                                                                     common::Bus* robot_bus) {
  if (robot_bus == nullptr) return InvalidArgumentError("HardwareBridgeEnv::Create: robot_bus is required");
  TDM_ASSIGN_OR_RETURN(std::unique_ptr<MujocoEnv> kinematics, MakeTask(config.task));
  std::unique_ptr<HardwareBridgeEnv> env(new HardwareBridgeEnv(config.robot, robot_bus));
  TDM_ASSIGN_OR_RETURN(env->robot_, robot::DescribeRobot(*kinematics->model(), config.task.name));
  env->kinematics_ = std::move(kinematics);
  env->spec_ = env->kinematics_->spec();
  if (config.robot.sim_rate_hz > 0) env->spec_.control_dt_s = 1.0 / config.robot.sim_rate_hz;
  env->identity_ = wire::Identity{run_id, sender};
  env->next_command_seq_ = wire::WallClockMicros();  // increasing across bridge restarts
  env->last_torque_ = Eigen::VectorXd::Zero(env->robot_.num_joints);

  // the bridge's own latch starts released: the robot's status is what says stopped at start
  env->latch_ = std::make_unique<EstopLatch>(wire::WallClockMicros(), /*engaged=*/false);
  TDM_RETURN_IF_ERROR(env->Subscribe());
  common::Logger(sender)->info(
      "{}: task {} through the robot on {}ROBOT_*: {} joints, torque limits x{}, status "
      "timeout {:.0f} ms",
      sender, config.task.name, config.robot.channel_prefix, env->robot_.num_joints, config.robot.torque_scale,
      config.robot.status_timeout_ms);
  return env;
}

Status HardwareBridgeEnv::Subscribe() {
  HardwareBridgeEnv* self = this;
  const std::string run_id = identity_.run_id;
  const int joints = robot_.num_joints;
  std::vector<common::Subscription> subscriptions;
  TDM_RETURN_IF_ERROR(common::Keep(wire::Subscribe<lcmt_robot_status>(
                                       bus_, Channel(wire::kRobotStatusChannel), drops_,
                                       [run_id, joints](const uint8_t* d, size_t n, std::string* why) {
                                         return wire::DecodeRobotStatus(d, n, run_id, joints, why);
                                       },
                                       [self](lcmt_robot_status status) { self->OnStatus(std::move(status)); }),
                                   &subscriptions));
  TDM_RETURN_IF_ERROR(common::Keep(
      wire::SubscribeAuthentic<lcmt_robot_estop>(
          bus_, Channel(wire::kRobotEstopChannel), drops_,
          [run_id](const uint8_t* d, size_t n, std::string* why) { return wire::DecodeRobotEstop(d, n, run_id, why); },
          [self](lcmt_robot_estop estop, bool fresh, const std::string& stale_why) {
            self->OnEstop(estop, fresh, stale_why);
          }),
      &subscriptions));
  subscriptions_.swap(subscriptions);  // the old ones end here, after the new ones began
  return OkStatus();
}

void HardwareBridgeEnv::UseDropCounters(common::DropCounters* drops) {
  drops_ = drops ? drops : &own_drops_;
  const Status subscribed = Subscribe();
  // the old subscriptions stay (counting into the old counters) if new ones cannot be made
  if (!subscribed.ok()) drops_->Count(Channel(wire::kRobotStatusChannel), "subscribe_failed", subscribed.message());
}

void HardwareBridgeEnv::OnStatus(lcmt_robot_status status) {
  const std::string channel = Channel(wire::kRobotStatusChannel);
  // physically possible?
  for (int i = 0; i < robot_.num_joints; ++i) {
    const double q = status.joint_position[i], v = status.joint_velocity[i];
    if (q < robot_.joint_low[i] - kStatusJointSlack || q > robot_.joint_high[i] + kStatusJointSlack) {
      drops_->Count(channel, "out_of_range",
                    fmt::format("lcmt_robot_status(sender={}): joint_position[{}] is {}, expected in [{}, {}] (the "
                                "model's limits +- {})",
                                status.sender, i, q, robot_.joint_low[i] - kStatusJointSlack,
                                robot_.joint_high[i] + kStatusJointSlack, kStatusJointSlack));
      return;
    }
    if (std::abs(v) > config_.max_joint_velocity) {
      drops_->Count(channel, "out_of_range",
                    fmt::format("lcmt_robot_status(sender={}): joint_velocity[{}] is {}, expected |v| <= {} "
                                "(robot.max_joint_velocity)",
                                status.sender, i, v, config_.max_joint_velocity));
      return;
    }
  }
  const double reach = std::sqrt(status.end_effector_xyz[0] * status.end_effector_xyz[0] +
                                 status.end_effector_xyz[1] * status.end_effector_xyz[1] +
                                 status.end_effector_xyz[2] * status.end_effector_xyz[2]);
  if (reach > kStatusMaxReach) {
    drops_->Count(channel, "out_of_range",
                  fmt::format("lcmt_robot_status(sender={}): end_effector_xyz is {} m from the origin, expected <= {}",
                              status.sender, reach, kStatusMaxReach));
    return;
  }
  const int64_t now_us = wire::WallClockMicros();
  if (status.utime > now_us + robot::kMaxFutureUs) {
    drops_->Count(channel, "future_status",
                  fmt::format("lcmt_robot_status(sender={}): utime {} is {:.1f} s ahead of this node's clock, "
                              "expected at most {:.0f} s",
                              status.sender, status.utime, (status.utime - now_us) / 1e6, robot::kMaxFutureUs / 1e6));
    return;
  }
  if (have_seq_) {
    const int64_t allowed = robot::MaxSeqStep(last_utime_, status.utime);
    if (status.seq > last_seq_ && status.seq - last_seq_ > allowed) {
      drops_->Count(channel, "seq_jump",
                    fmt::format("lcmt_robot_status(sender={}): seq {} after {}, expected a step of at most {}",
                                status.sender, status.seq, last_seq_, allowed));
      return;
    }
  }
  if (status.seq <= last_seq_) {
    if (status.utime <= last_utime_) {
      drops_->Count(channel, "stale_status",
                    fmt::format("lcmt_robot_status(sender={}): seq {} at utime {}, expected seq > {}", status.sender,
                                status.seq, status.utime, last_seq_));
      return;
    }
    // seqs started over with a newer clock: a restarted driver
    ++counters_.robot_restarts;
    restarted_ = true;
    common::Logger(identity_.sender)
        ->warn("{}: robot driver {} restarted (status seq {} after {})", identity_.sender, status.sender, status.seq,
               last_seq_);
  }
  last_seq_ = status.seq;
  last_utime_ = status.utime;
  have_seq_ = true;
  robot_estopped_ = status.mode == robot::kEstopped;
  robot_heard_ = true;
  ++counters_.statuses;
  pending_.push_back(std::move(status));
  while (pending_.size() > 1024) pending_.pop_front();  // a bridge that stopped reading
}

void HardwareBridgeEnv::OnEstop(const lcmt_robot_estop& estop, bool fresh, const std::string& stale_why) {
  auto log = common::Logger(identity_.sender);
  std::string why;
  switch (latch_->Apply(estop, fresh, stale_why, wire::WallClockMicros(), &why)) {
    case EstopLatch::Outcome::kEngaged:  // Step truncates from now on; Reset waits for the release
      log->warn("{}: e-stop engaged by {}: {}{}", identity_.sender, estop.sender, estop.reason,
                fresh ? "" : " (a late or repeated engage: obeyed)");
      break;
    case EstopLatch::Outcome::kReleased:
      log->info("{}: e-stop released by {}; the next episode resets first", identity_.sender, estop.sender);
      break;
    case EstopLatch::Outcome::kRefused: drops_->Count(Channel(wire::kRobotEstopChannel), "release_refused", why); break;
    case EstopLatch::Outcome::kAlreadyEngaged:
    case EstopLatch::Outcome::kAlreadyReleased: break;
  }
}

bool HardwareBridgeEnv::NextStatus(int64_t deadline_us, lcmt_robot_status* status) {
  for (;;) {
    if (!pending_.empty()) {
      *status = std::move(pending_.front());
      pending_.pop_front();
      last_ = *status;
      have_last_ = true;
      last_read_us_ = SteadyMicros();
      return true;
    }
    const int64_t left_us = deadline_us - SteadyMicros();
    if (left_us <= 0) return false;
    auto handled = bus_->HandleFor(std::chrono::milliseconds(std::max<int64_t>(1, (left_us + 999) / 1000)));
    if (!handled.ok()) drops_->Count(Channel(wire::kRobotStatusChannel), "bus_error", handled.status().message());
  }
}

std::string HardwareBridgeEnv::Command(const Eigen::VectorXd& torque, int64_t policy_version,
                                       lcmt_robot_status* status) {
  if (!torque.allFinite()) return "nonfinite_torque";  // ClampTorques already zeroes these; never send one
  lcmt_robot_command command;
  wire::StampHeader(identity_, &command);
  command.seq = next_command_seq_++;
  command.status_seq = have_last_ ? last_.seq : -1;
  command.policy_version = policy_version;
  command.num_joints = robot_.num_joints;
  command.joint_torque.assign(torque.data(), torque.data() + torque.size());
  const Status sent = bus_->Publish(Channel(wire::kRobotCommandChannel), wire::Encode(command));
  if (!sent.ok()) drops_->Count(Channel(wire::kRobotCommandChannel), "publish_failed", sent.message());
  ++counters_.commands_sent;
  last_torque_ = torque;
  restarted_ = false;

  const int64_t deadline = SteadyMicros() + static_cast<int64_t>(config_.status_timeout_ms * 1000.0);
  for (;;) {
    if (!NextStatus(deadline, status)) {
      ++counters_.status_timeouts;
      have_last_ = false;    // the robot is gone: its last state is no longer news
      robot_heard_ = false;  // and stopped, as far as we know, until a status says otherwise
      return "status_timeout";
    }
    if (restarted_) return "robot_restarted";
    if (status->mode == robot::kEstopped || latch_->engaged()) {
      ++counters_.estop_truncations;
      return "estop";
    }
    if (status->mode == robot::kFault) {
      ++counters_.fault_truncations;
      return "robot_fault";
    }
    if (status->command_seq == command.seq) return "";
    if (status->mode == robot::kHolding) {
      ++counters_.expired_truncations;
      return "command_expired";
    }
    ++counters_.missed_ticks;  // a tick went by with an older command: ours came late
  }
}

Eigen::VectorXd HardwareBridgeEnv::Observe(const lcmt_robot_status& status) {
  mjData* d = kinematics_->data();
  const mjModel* m = kinematics_->model();
  for (int i = 0; i < robot_.num_joints; ++i) {
    d->qpos[robot_.qpos_adr[i]] = status.joint_position[i];
    d->qvel[robot_.dof_adr[i]] = status.joint_velocity[i];
  }
  mj_kinematics(m, d);
  mj_comPos(m, d);
  double mismatch = 0;
  for (int k = 0; k < 3; ++k) {
    const double e = d->xpos[3 * robot_.end_effector_body + k] - status.end_effector_xyz[k];
    mismatch += e * e;
  }
  if (std::sqrt(mismatch) > kEndEffectorMismatch) ++counters_.end_effector_mismatches;
  return kinematics_->Observe();
}

Result<Eigen::VectorXd> HardwareBridgeEnv::Reset(uint64_t seed) {
  (void)seed;  // the robot starts where the reset procedure leaves it
  episode_running_ = false;
  const int64_t timeout_us = static_cast<int64_t>(config_.status_timeout_ms * 1000.0);
  // read the robot channels before deciding: the e-stop channel is heard only here and in Step,
  // so a reset that refused without reading would never hear the release. While stopped, wait
  // up to the status timeout for a release (or a status saying released) before refusing.
  (void)bus_->HandleFor(std::chrono::milliseconds(0));
  for (const int64_t until = SteadyMicros() + timeout_us; estop_engaged() && SteadyMicros() < until;) {
    (void)bus_->HandleFor(std::chrono::milliseconds(5));
  }
  if (latch_->engaged() || robot_estopped_) {
    return UnavailableError(fmt::format("{}: e-stop engaged ({}); release it to continue", identity_.sender,
                                        latch_->engaged() ? latch_->reason() : "the robot reports mode estopped"));
  }
  // the newest state: the newest queued status, else the last one read if it is recent (a
  // lock-step robot only moves on command), else wait for one
  lcmt_robot_status status;
  while (pending_.size() > 1) pending_.pop_front();
  const bool recent = pending_.empty() && have_last_ && SteadyMicros() - last_read_us_ <= timeout_us;
  if (recent) {
    status = last_;
  } else if ((!robot_heard_ && pending_.empty()) || !NextStatus(SteadyMicros() + timeout_us, &status)) {
    ++counters_.status_timeouts;
    ++counters_.reset_failures;
    return UnavailableError(fmt::format("{}: no {} within {:.0f} ms; is the robot driver (tdm-robot-sim) running?",
                                        identity_.sender, Channel(wire::kRobotStatusChannel),
                                        config_.status_timeout_ms));
  }
  const int max_ticks = std::max(1, static_cast<int>(std::ceil(config_.reset_timeout_s / spec_.control_dt_s)));
  const int n = robot_.num_joints;
  double worst_position = 0, worst_velocity = 0;
  for (int tick = 0;; ++tick) {
    worst_position = worst_velocity = 0;
    Eigen::VectorXd torque(n);
    Eigen::VectorXd q(n);
    for (int i = 0; i < n; ++i) {
      q[i] = status.joint_position[i];
      const double e = robot_.home[i] - q[i], v = status.joint_velocity[i];
      worst_position = std::max(worst_position, std::abs(e));
      worst_velocity = std::max(worst_velocity, std::abs(v));
      // gains per unit of inertia: every joint settles alike, whatever its size
      torque[i] = robot_.inertia[i] * (config_.reset_kp * e - config_.reset_kd * v);
    }
    if (worst_position <= config_.reset_position_tolerance && worst_velocity <= config_.reset_velocity_tolerance) break;
    if (tick >= max_ticks) {
      ++counters_.reset_failures;
      return UnavailableError(fmt::format(
          "{}: the reset did not settle in {} s: joints off qpos0 by up to {:.4f} rad (tolerance {}), speeds up "
          "to {:.4f} rad/s (tolerance {})",
          identity_.sender, config_.reset_timeout_s, worst_position, config_.reset_position_tolerance, worst_velocity,
          config_.reset_velocity_tolerance));
    }
    (void)robot::ClampTorques(robot_, config_.torque_scale, 0.0, q, &torque);
    const std::string failed = Command(torque, -1, &status);
    if (!failed.empty()) {
      ++counters_.reset_failures;
      return UnavailableError(fmt::format("{}: the reset procedure stopped: {}", identity_.sender, failed));
    }
  }
  ++counters_.resets;
  steps_ = 0;
  episode_running_ = true;
  return Observe(status);
}

Result<StepResult> HardwareBridgeEnv::Step(const Eigen::VectorXd& action) {
  TDM_RETURN_IF_ERROR(
      ValidateAction(spec_, action, fmt::format("{}: HardwareBridgeEnv::Step(task={})", identity_.sender, spec_.name)));
  if (!episode_running_) return FailedPreconditionError(fmt::format("{}: Step before Reset", identity_.sender));
  StepResult result;
  auto end = [&](const char* reason) {
    episode_running_ = false;
    result.truncated = true;
    result.truncation_reason = reason;
    result.observation = have_last_ ? Observe(last_) : Eigen::VectorXd::Zero(spec_.observation_dim);
    return result;
  };
  if (estop_engaged()) {
    ++counters_.estop_truncations;
    return end("estop");
  }
  if (weights_.acting_version < weights_.latest_version - config_.max_weights_lag ||
      weights_.seconds_since_learner > config_.max_weights_age_s) {
    ++counters_.stale_weight_refusals;
    if (counters_.stale_weight_refusals == 1 || counters_.stale_weight_refusals % 100 == 0) {
      common::Logger(identity_.sender)
          ->warn(
              "{}: refusing to act on weights v{} (learner newest v{}, max lag {}; learner silent {:.1f} s, max "
              "{} s) [{} refusals]",
              identity_.sender, weights_.acting_version, weights_.latest_version, config_.max_weights_lag,
              weights_.seconds_since_learner, config_.max_weights_age_s, counters_.stale_weight_refusals);
    }
    return end("stale_weights");
  }
  // normalised action -> torque, then the limits
  Eigen::VectorXd torque(robot_.num_joints), q(robot_.num_joints);
  for (int i = 0; i < robot_.num_joints; ++i) {
    const double a = std::min(1.0, std::max(-1.0, action[i]));
    const double low = config_.torque_scale * robot_.torque_low[i], high = config_.torque_scale * robot_.torque_high[i];
    torque[i] = 0.5 * (low + high) + 0.5 * (high - low) * a;
    q[i] = last_.joint_position[i];
  }
  const robot::ClampResult clamp =
      robot::ClampTorques(robot_, config_.torque_scale, config_.joint_limit_margin, q, &torque);
  if (clamp.torque_clamped > 0) ++counters_.torque_clips;
  if (clamp.limit_zeroed > 0) ++counters_.joint_limit_clips;
  // the safety envelope: no policy output drives a joint into its limit or past the speed cap
  Eigen::VectorXd v(robot_.num_joints);
  for (int i = 0; i < robot_.num_joints; ++i) v[i] = last_.joint_velocity[i];
  if (robot::ApplySafetyEnvelope(robot_, config_.torque_scale, config_.joint_limit_margin,
                                 robot::EnvelopeLimits{config_.envelope_brake_fraction, config_.envelope_max_velocity},
                                 spec_.control_dt_s, q, v, &torque) > 0) {
    ++counters_.envelope_overrides;
  }

  lcmt_robot_status status;
  const std::string failed = Command(torque, weights_.acting_version, &status);
  if (!failed.empty()) return end(failed.c_str());
  result.observation = Observe(status);
  ++steps_;
  result.reward = -kinematics_->FinalDistance(result.observation, kinematics_->goal());
  if (steps_ >= spec_.horizon) {
    result.truncated = true;
    result.truncation_reason = "time_limit";
    episode_running_ = false;
  }
  return result;
}

std::vector<std::pair<std::string, double>> HardwareBridgeEnv::Counters() const {
  const BridgeCounters& c = counters_;
  return {{"robot_commands", static_cast<double>(c.commands_sent)},
          {"robot_statuses", static_cast<double>(c.statuses)},
          {"robot_missed_ticks", static_cast<double>(c.missed_ticks)},
          {"robot_status_timeouts", static_cast<double>(c.status_timeouts)},
          {"robot_estop_truncations", static_cast<double>(c.estop_truncations)},
          {"robot_envelope_overrides", static_cast<double>(c.envelope_overrides)},
          {"robot_fault_truncations", static_cast<double>(c.fault_truncations)},
          {"robot_expired_truncations", static_cast<double>(c.expired_truncations)},
          {"robot_stale_weight_refusals", static_cast<double>(c.stale_weight_refusals)},
          {"robot_torque_clips", static_cast<double>(c.torque_clips)},
          {"robot_joint_limit_clips", static_cast<double>(c.joint_limit_clips)},
          {"robot_resets", static_cast<double>(c.resets)},
          {"robot_reset_failures", static_cast<double>(c.reset_failures)},
          {"robot_restarts", static_cast<double>(c.robot_restarts)},
          {"robot_ee_mismatches", static_cast<double>(c.end_effector_mismatches)}};
}

}  // namespace tdm::actor
