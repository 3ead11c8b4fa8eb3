#pragma once
// The MuJoCo task registry: named task definitions over the MJCF models compiled into
// tdm_actor_mujoco (actor/mujoco/models/*.xml, embedded at build time so binaries run from any
// working directory).
//
// Tasks (units SI; angles in rad):
//   point2d      A 1 kg point mass on a 2 m x 2 m plane (slide joints x, y in [-1, 1] m,
//                damping 2 N s/m, gear 8 N, no gravity, no contacts), dt 0.05 s (0.01 x 5).
//                obs 4 = (x, y, vx, vy). goal = (x, y) (obs 0, 1; weights 1; metric on both;
//                no free dims). Reset: (x, y) ~ U([-0.8, 0.8]^2), velocity 0. Goals
//                U([-0.8, 0.8]^2). Horizon 25. For fast learning tests.
//   reacher7dof  TDM's 7-DoF reacher on our own PR2-like arm MJCF (docs/reference.md §5.4, §5.8):
//                dt 0.05 s (0.01 x 5, Euler), gravity off, torques ctrlrange [-2, 2] N m.
//                obs 17 = qpos[0:7], qvel[0:7], end-effector xyz = the frame origin (xpos) of
//                body `tips_arm` (rlkit's released convention; in our MJCF tips_arm's only geom
//                is centred on that origin, so it equals the body's subtree COM as well).
//                goal = full 17-d state (weights 1); metric on xyz (goal dims 14, 15, 16);
//                free dims 0..13 (planner box: joints in the goal limits, velocities U(+-1)). Reset: qpos = qpos0 (0),
//                qvel U(+-0.005) for joints 0..5 and 0 for the last joint. Goals: joints
//                U(kReacher7DofGoalJointLow/High), velocities 0, xyz by forward kinematics. Horizon 100. The logged
//                reward uses the post-step observation (rlkit measured it before the step's simulation; TDM relabels,
//                so only logs see the difference).
//   pusher2d     TDM's 3-link planar pusher on our own MJCF (docs/reference.md §5.5, §1.8): dt 0.05 s
//                (0.01 x 5, Euler), gravity off, torques [-3, 3] N m, a nearly massless puck
//                on damped slides, a static palm at the base; the arm rests bent with the U
//                gripper's mouth facing the puck's reset box. obs 10 = arm qpos[0:3], qvel[0:3],
//                hand xy (site `hand`, 0.15 m into the mouth), puck xy. goal = hand xy + puck xy
//                (obs 6..9, weights 1);
//                metric = the puck's distance to its goal (goal dims 2, 3); free dims = the hand
//                (planner box +-1.2 m, the arm's reach); the two-stage goal heuristic of the
//                appendix (stages: hand to the puck until within 0.1 m, then the puck to its
//                goal). Reset: arm qpos0 + U(+-0.1), puck x U(0.3, 0.8), y U(-0.8, -0.3), at
//                rest. Goals: hand and puck each U([-1, 0] x [-1, 1]). Horizon 100.
//   pusher2d_shaped  the env the paper's DDPG and model-based pusher curves were run on
//                (docs/reference.md §5.5, last point), on pusher2d's model, observation and reset: goal =
//                the puck's xy alone (obs 8, 9), U([-1, 1] x [-1, 0]) (mean initial distance
//                0.76, against pusher2d's 1.31); no stage heuristic; the dense reward shaped as
//                -|hand - puck| + (|hand - puck| <= 0.1 ? 2 - |puck - goal| : 0)
//                (common::ShapedReward). Metric: the puck's distance, as pusher2d's. The learner
//                scores a transition by its next state s'; railrl's env scored the state before
//                the step, one step earlier (the usual off-by-one between conventions).
//   half_cheetah_vel  TDM's target-velocity cheetah on our own planar MJCF (docs/reference.md §5.2,
//                §5.8): dt 0.05 s (0.01 x 5, Euler), gravity, 14 kg, 6 motors (gears 120 90 60
//                120 60 30, ctrl +-1). obs 17 = qpos[1:9] (root z, pitch, 6 leg angles) + qvel[0:9].
//                goal = the root x velocity (obs 8); metric |v_x - v*|. Reset: qpos0 + U(+-0.1),
//                qvel 0.1 N(0, 1). Goals U(-6, 6) m/s. Horizon 99. No termination.
//   ant_pos      TDM's ant on our own MJCF (docs/reference.md §5.3, §5.8): RK4 0.01 s x 5, gravity, gear
//                30. obs 30 = qpos[2:15], qvel (14), torso COM xyz. goal = torso xy (obs 27, 28),
//                U([-6, 6]^2); metric: xy distance. Terminal when the torso's height leaves
//                [0.2, 1.0] m (a fall). Reset: qpos0 + U(+-0.1), qvel 0.1 N(0, 1). Horizon 50.
//   ant_pos_vel  the same ant, obs 33 = ant_pos's + torso velocity x 0.05 s (m per env step; rlkit
//                used the displacement over the step). goal = torso xy + xy velocity (obs 27, 28,
//                30, 31), positions U([-1, 1]^2), velocities U(+-0.05); weights 0.1 0.1 0.9 0.9, in
//                the reward and in the metric (weighted L2). Terminal when the weighted error is
//                under 0.005. Horizon 100.
// Everything here is pure or returns new objects; thread-safe.

#include <memory>
#include <string>
#include <vector>

#include "actor/mujoco/mujoco_env.h"
#include "common/config.h"
#include "common/status.h"

namespace tdm::actor {

// point2d's reset and goal boxes: positions U([-h, h]^2) with h = these half widths [m].
inline constexpr double kPoint2dResetHalfWidth = 0.8;
inline constexpr double kPoint2dGoalHalfWidth = 0.8;

// reacher7dof's goal joint ranges [rad] (rlkit's rounded joint limits; all inside the MJCF
// joint ranges), joints in order shoulder_pan, shoulder_lift, upper_arm_roll, elbow_flex,
// forearm_roll, wrist_flex, wrist_roll.
inline constexpr int kReacher7DofJoints = 7;
inline constexpr double kReacher7DofGoalJointLow[kReacher7DofJoints] = {-2.28, -0.52, -1.4, -2.32, -1.5, -1.094, -1.5};
inline constexpr double kReacher7DofGoalJointHigh[kReacher7DofJoints] = {1.71, 1.39, 1.7, 0.0, 1.5, 0.0, 1.5};
// The planner samples reacher7dof's free velocity goal dims from U(-h, h) [rad/s] (docs/reference.md §1.7).
inline constexpr double kReacher7DofPlannerVelocityHalfWidth = 1.0;
// reacher7dof's reset velocity noise: qvel_i ~ U(-h, h) for joints 0..5 [rad/s].
inline constexpr double kReacher7DofResetQvelHalfWidth = 0.005;

// pusher2d's distributions [m, rad] (docs/reference.md §5.5) and planner constants.
inline constexpr double kPusher2dResetJointNoise = 0.1;
inline constexpr double kPusher2dPuckResetXLow = 0.3, kPusher2dPuckResetXHigh = 0.8;
inline constexpr double kPusher2dPuckResetYLow = -0.8, kPusher2dPuckResetYHigh = -0.3;
inline constexpr double kPusher2dGoalXLow = -1.0, kPusher2dGoalXHigh = 0.0;
inline constexpr double kPusher2dGoalYLow = -1.0, kPusher2dGoalYHigh = 1.0;
inline constexpr double kPusher2dReach = 1.2;
// [m] hand-puck distance that ends stage 1 (the authors' 0.1): the hand site is where a seated
// puck's centre is, so within 0.1 the puck is in the mouth.
inline constexpr double kPusher2dStageThreshold = 0.1;
// pusher2d_shaped: the puck's goals and the shaped reward's bonus, paid within the threshold
inline constexpr double kPusher2dShapedGoalXLow = -1.0, kPusher2dShapedGoalXHigh = 1.0;
inline constexpr double kPusher2dShapedGoalYLow = -1.0, kPusher2dShapedGoalYHigh = 0.0;
inline constexpr double kPusher2dShapedThreshold = 0.1;
inline constexpr double kPusher2dShapedBonus = 2.0;

// half_cheetah_vel's distributions (docs/reference.md §5.2): reset noise and the target speed range.
inline constexpr double kHalfCheetahResetQposNoise = 0.1;  // [m, rad] U(+-0.1) per coordinate
inline constexpr double kHalfCheetahResetQvelStd = 0.1;    // [m/s, rad/s] 0.1 N(0, 1)
inline constexpr double kHalfCheetahMaxSpeed = 6.0;        // [m/s] targets U(-6, 6)

// the ant tasks' distributions and thresholds (docs/reference.md §5.3)
inline constexpr double kAntResetQposNoise = 0.1;                       // U(+-0.1) per qpos coordinate
inline constexpr double kAntResetQvelStd = 0.1;                         // 0.1 N(0, 1)
inline constexpr double kAntHealthyZLow = 0.2, kAntHealthyZHigh = 1.0;  // [m] ant_pos: outside = fallen (terminal)
inline constexpr double kAntPosGoalHalfWidth = 6.0;                     // [m] ant_pos goals U([-6, 6]^2)
inline constexpr double kAntPosVelGoalHalfWidth = 1.0;                  // [m] ant_pos_vel position goals U([-1, 1]^2)
inline constexpr double kAntPosVelGoalVelHalfWidth = 0.05;  // [m per env step] velocity goals U(+-0.05) (= +-1 m/s)
inline constexpr double kAntPosVelWeightPos = 0.1, kAntPosVelWeightVel = 0.9;  // goal weights
inline constexpr double kAntPosVelReached = 0.005;  // weighted error that ends an episode (terminal)

// One MJCF model compiled into the library. Both strings are static (live forever).
struct EmbeddedModel {
  const char* name;  // file stem, e.g. "reacher7dof"
  const char* mjcf;  // the file's full text
};

// The embedded models, in the order listed in actor/mujoco/CMakeLists.txt.
std::vector<EmbeddedModel> EmbeddedModels();

// The MJCF text of embedded model `name`. NotFound listing the embedded names otherwise.
Result<std::string> EmbeddedMjcf(const std::string& name);

// Names accepted by TaskDefinition/MakeTask: {"point2d", "reacher7dof", "pusher2d", "half_cheetah_vel",
// "ant_pos", "ant_pos_vel"}.
std::vector<std::string> TaskNames();

// The definition of task `name` with its default horizon, over its embedded MJCF. Callers may
// edit it before MujocoEnv::Create, e.g. set mjcf_path (and clear mjcf_xml) to run the task on
// their own model file; bind then checks the model has what the task reads (reacher7dof: nu 7,
// the first 7 joints hinges, a body `tips_arm`; point2d: slide joints `x` and `y`, nu 2).
// InvalidArgument listing the known names for an unknown name.
Result<MujocoTask> TaskDefinition(const std::string& name);

// TaskDefinition(name) with the horizon replaced by `horizon_override` when it is > 0 (0 keeps
// the default), compiled into an env. InvalidArgument for an unknown name (listing the known
// names) or a negative override. The returned env owns its MuJoCo model and data.
Result<std::unique_ptr<MujocoEnv>> MakeTask(const std::string& name, int horizon_override = 0);

// The run config's task: MakeTask(task.name, task.horizon), with the pusher's palm made to hit
// the arm when task.palm_hits_arm (InvalidArgument for a task without that palm), and ant_pos's
// COM observation (its goal position) on the whole ant when task.ant_whole_body_com
// (InvalidArgument for any other task).
Result<std::unique_ptr<MujocoEnv>> MakeTask(const common::TaskConfig& task);

// Makes a pusher2d task's palm collide with the distal links and the gripper as well as the
// puck, as in the authors' model: a contact bit of their own (4), which the first link, held
// by the palm, does not carry. InvalidArgument naming a geom the model lacks.
Status MakePalmHitArm(mjModel* model);

}  // namespace tdm::actor
