#include "actor/hardware/robot_model.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include <fmt/format.h>

namespace tdm::actor::robot {

std::string ModeName(int mode) {
  switch (mode) {
    case kIdle: return "idle";
    case kTorqueControl: return "torque";
    case kHolding: return "holding";
    case kEstopped: return "estopped";
    case kFault: return "fault";
    default: return fmt::format("mode_{}", mode);
  }
}

Result<RobotModel> DescribeRobot(const mjModel& m, const std::string& task) {
  std::vector<std::string> problems;
  if (m.njnt < 1) problems.push_back("it has no joints");
  if (m.nu != m.njnt)
    problems.push_back(fmt::format("it has {} actuators for {} joints, expected one per joint", m.nu, m.njnt));
  if (m.nq != m.njnt || m.nv != m.njnt) {
    problems.push_back(fmt::format("nq {} / nv {} differ from its {} joints: only hinges and slides can be measured",
                                   m.nq, m.nv, m.njnt));
  }
  for (int j = 0; j < m.njnt; ++j) {
    if (m.jnt_type[j] != mjJNT_HINGE && m.jnt_type[j] != mjJNT_SLIDE) {
      problems.push_back(fmt::format("joint {} has type {}, expected a hinge or a slide", j, m.jnt_type[j]));
    }
  }
  for (int i = 0; i < m.nu && i < m.njnt; ++i) {
    if (m.actuator_trntype[i] != mjTRN_JOINT || m.actuator_trnid[2 * i] != i) {
      problems.push_back(
          fmt::format("actuator {} does not drive joint {} directly (a motor per joint, in order)", i, i));
    }
    if (!m.actuator_ctrllimited[i]) problems.push_back(fmt::format("actuator {} has no ctrlrange", i));
    if (m.actuator_gear[6 * i] == 0) problems.push_back(fmt::format("actuator {} has gear 0", i));
  }
  if (!problems.empty()) {
    std::string text;
    for (size_t i = 0; i < problems.size(); ++i) text += (i ? "; " : "") + problems[i];
    return InvalidArgumentError(fmt::format(
        "task {} cannot be driven through the hardware bridge (its whole state must be the robot's joints): {}", task,
        text));
  }
  RobotModel robot;
  const int n = m.njnt;
  robot.num_joints = n;
  robot.torque_low.resize(n);
  robot.torque_high.resize(n);
  robot.joint_low.resize(n);
  robot.joint_high.resize(n);
  robot.gear.resize(n);
  robot.home.resize(n);
  robot.inertia.resize(n);
  constexpr double kInf = std::numeric_limits<double>::infinity();
  for (int i = 0; i < n; ++i) {
    const double gear = m.actuator_gear[6 * i];
    const double a = m.actuator_ctrlrange[2 * i] * gear, b = m.actuator_ctrlrange[2 * i + 1] * gear;
    robot.gear[i] = gear;
    robot.torque_low[i] = std::min(a, b);
    robot.torque_high[i] = std::max(a, b);
    robot.joint_low[i] = m.jnt_limited[i] ? m.jnt_range[2 * i] : -kInf;
    robot.joint_high[i] = m.jnt_limited[i] ? m.jnt_range[2 * i + 1] : kInf;
    robot.qpos_adr.push_back(m.jnt_qposadr[i]);
    robot.dof_adr.push_back(m.jnt_dofadr[i]);
    robot.home[i] = m.qpos0[m.jnt_qposadr[i]];
    robot.inertia[i] = m.dof_M0[m.jnt_dofadr[i]];
  }
  const int tip = mj_name2id(&m, mjOBJ_BODY, "tips_arm");
  robot.end_effector_body = tip >= 0 ? tip : m.nbody - 1;
  return robot;
}

ClampResult ClampTorques(const RobotModel& robot, double scale, double margin, const Eigen::VectorXd& position,
                         Eigen::VectorXd* torque) {
  ClampResult result;
  for (int i = 0; i < robot.num_joints; ++i) {
    double& t = (*torque)[i];
    const double low = scale * robot.torque_low[i], high = scale * robot.torque_high[i];
    if (!std::isfinite(t)) {
      t = 0.0;
      ++result.torque_clamped;
    } else if (t < low || t > high) {
      t = std::min(high, std::max(low, t));
      ++result.torque_clamped;
    }
    const double q = position[i];
    if ((t > 0 && q >= robot.joint_high[i] - margin) || (t < 0 && q <= robot.joint_low[i] + margin)) {
      t = 0.0;
      ++result.limit_zeroed;
    }
  }
  return result;
}

int ApplySafetyEnvelope(const RobotModel& robot, double scale, double margin, const EnvelopeLimits& limits, double dt,
                        const Eigen::VectorXd& position, const Eigen::VectorXd& velocity, Eigen::VectorXd* torque) {
  constexpr double kSpeedSlack = 0.1;  // [rad/s] below this no joint is braked (contact jitter at a limit)
  int overridden = 0;
  for (int i = 0; i < robot.num_joints; ++i) {
    const double low = scale * robot.torque_low[i], high = scale * robot.torque_high[i];
    const double limit_torque = std::max(std::abs(low), std::abs(high));
    const double q = position[i], v = velocity[i];
    double& t = (*torque)[i];
    const double bound = v > 0 ? robot.joint_high[i] - margin : robot.joint_low[i] + margin;
    if (margin >= 0 && std::isfinite(bound) && std::abs(v) > kSpeedSlack && robot.inertia[i] > 0) {
      // where the joint can be after one more tick of the worst torque toward the limit: the
      // next command comes only then, so it must still be able to stop from there
      const double speed = std::abs(v);
      const double worst = 2.0 * limit_torque / robot.inertia[i];  // x2: the other joints push it too (coupling)
      const double next_speed = speed + worst * dt;
      const double next_distance = (v > 0 ? bound - q : q - bound) - speed * dt - 0.5 * worst * dt * dt;
      const double deceleration = limits.brake_fraction * limit_torque / robot.inertia[i];
      if (next_distance <= 0 || next_speed > std::sqrt(2.0 * deceleration * next_distance)) {
        t = std::min(high, std::max(low, v > 0 ? -limit_torque : limit_torque));
        ++overridden;
        continue;
      }
    }
    if (limits.max_velocity > 0 && std::abs(v) > limits.max_velocity && t * v > 0) {
      t = 0.0;
      ++overridden;
    }
  }
  return overridden;
}

}  // namespace tdm::actor::robot
