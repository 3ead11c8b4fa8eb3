#pragma once
// The robot protocol's constants and the arm description both ends share: the hardware bridge
// (HardwareBridgeEnv) and the stand-in driver (RobotSim) read the same task MJCF as the robot
// description, so their limits agree by construction.
//
// A task can be driven through the bridge when its whole state is the robot's joints: every
// joint a hinge or a slide, one motor per joint in joint order (actuator i drives joint i),
// nq == nv == nu. reacher7dof (the 7-DoF arm) and point2d (2 slides) are; pusher2d (a puck the
// robot cannot measure) is not.
// Everything here is pure; thread-safe.

#include <cstdint>
#include <string>
#include <vector>

#include <mujoco/mujoco.h>
#include <Eigen/Core>

#include "common/status.h"

namespace tdm::actor::robot {

// lcmt_robot_status.mode
enum Mode : int8_t { kIdle = 0, kTorqueControl = 1, kHolding = 2, kEstopped = 3, kFault = 4 };
// lcmt_robot_status.fault_flags bits
enum FaultFlag : int32_t {
  kJointLimit = 1 << 0,       // a torque pushing into a joint limit was zeroed
  kTorqueLimit = 1 << 1,      // a torque beyond its limit was clamped
  kCommandExpired = 1 << 2,   // the newest command is older than the expiry: not applied
  kEstop = 1 << 3,            // e-stop engaged
  kStaleController = 1 << 4,  // a command answered a status this driver never sent
};
// "idle", "torque", "holding", "estopped", "fault", or "mode_<n>".
std::string ModeName(int mode);

struct RobotModel {
  int num_joints = 0;
  Eigen::VectorXd torque_low, torque_high;  // [N m] (or N for slides) = ctrlrange x gear
  Eigen::VectorXd joint_low, joint_high;    // [rad or m]; -inf/+inf for unlimited joints
  Eigen::VectorXd gear;                     // torque = gear x ctrl
  Eigen::VectorXd home;                     // qpos0: the reset posture
  Eigen::VectorXd inertia;                  // [kg m^2 or kg] joint i's inertia at qpos0 (dof_M0)
  std::vector<int> qpos_adr, dof_adr;       // joint i's qpos / qvel index
  int end_effector_body = 0;                // body `tips_arm` if present, else the last body
};

// The robot description of `model`, or InvalidArgument naming every reason the task `task`
// cannot be driven through the bridge (with the counts found).
Result<RobotModel> DescribeRobot(const mjModel& model, const std::string& task);

struct ClampResult {
  int torque_clamped = 0;  // joints whose torque was clamped to its limit
  int limit_zeroed = 0;    // joints whose torque, pushing into a joint limit, was zeroed
  int32_t flags() const { return (torque_clamped > 0 ? kTorqueLimit : 0) | (limit_zeroed > 0 ? kJointLimit : 0); }
};

// Clamps `torque` in place to scale x [torque_low, torque_high], then zeroes each torque that
// pushes joint i further into a limit it is within `margin` of (q from `position`). A
// non-finite torque becomes 0 and counts as clamped.
ClampResult ClampTorques(const RobotModel& robot, double scale, double margin, const Eigen::VectorXd& position,
                         Eigen::VectorXd* torque);

// The bridge's safety envelope, applied after ClampTorques to every command, whatever the policy
// asked for. For joint i at position q, speed v, with torque limit L = scale x max(|low|, |high|):
//   - heading for a limit (v toward it, |v| > 0.1) so fast that after one more control tick `dt`
//     of twice its full torque toward the limit (the next command comes only then; the factor 2
//     covers the push of the other joints' torques through the coupling) it could no longer
//     stop before (limit - margin) decelerating at a = brake_fraction x L / inertia (its joint
//     inertia at qpos0), the torque becomes full braking: -sign(v) x L (clamped to the range);
//   - faster than max_velocity (> 0), a torque that speeds it up further is zeroed.
// A negative margin turns the braking off, as it turns ClampTorques' limit zeroing off (for a
// test that compares the bridge with the bare MuJoCo task). Returns how many joints were
// overridden. Positions and speeds must be finite.
struct EnvelopeLimits {
  double brake_fraction = 0.5;
  double max_velocity = 0;  // 0: no cap
};
int ApplySafetyEnvelope(const RobotModel& robot, double scale, double margin, const EnvelopeLimits& limits, double dt,
                        const Eigen::VectorXd& position, const Eigen::VectorXd& velocity, Eigen::VectorXd* torque);

// The stamps a robot message must keep to be followed: statuses at the bridge, commands at the
// driver. One stamped further ahead of the receiver's clock than kMaxFutureUs is from no node
// running now (the AuthBus's clock-skew bound). Seqs move by one per message and are seeded from
// the sender's clock, so a restart jumps by the time it was away: a step beyond
// MaxSeqStep(last utime, utime) could latch the receiver on a seq no real message reaches.
inline constexpr int64_t kMaxFutureUs = 10'000'000;
inline constexpr int64_t kMaxSeqJump = int64_t{1} << 20;
inline int64_t MaxSeqStep(int64_t last_utime_us, int64_t utime_us) {
  return kMaxSeqJump + (utime_us > last_utime_us ? utime_us - last_utime_us : 0);
}

}  // namespace tdm::actor::robot
