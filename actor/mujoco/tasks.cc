#include "actor/mujoco/tasks.h"

#include <array>
#include <cmath>
#include <utility>

#include <fmt/format.h>

namespace tdm::actor {
namespace {

constexpr int kPoint2dHorizon = 25;
constexpr int kReacher7DofHorizon = 100;
constexpr int kPusher2dHorizon = 100;
constexpr int kHalfCheetahHorizon = 99;
constexpr int kAntPosHorizon = 50;      // docs/reference.md §1.5: 50
constexpr int kAntPosVelHorizon = 100;  // docs/reference.md §1.5: 100 in the code behind Fig. 2 (rlkit 99)
constexpr int kFrameSkip = 5;           // every task: 0.01 s physics steps, 0.05 s env steps
// Observation bounds (EnvSpec::observation_bound): what no rollout of <= 100 steps of 0.05 s
// can pass, with room to spare, so only impossible data is refused. Lengths [m], angles [rad],
// velocities [m/s, rad/s]. Unlimited hinges and free bodies get the wide ones: 5 s at
// 200 rad/s is 1000 rad.
constexpr double kBoundWide = 1e3;
constexpr double kBoundVelocity = 1e3;

std::string Join(const std::vector<std::string>& items) {
  std::string out;
  for (size_t i = 0; i < items.size(); ++i) out += (i ? ", " : "") + items[i];
  return out;
}

// the mocap id of body `name`, or -1 when the model has no such mocap body
int MocapId(const mjModel& m, const char* name) {
  const int body = mj_name2id(&m, mjOBJ_BODY, name);
  return body >= 0 ? m.body_mocapid[body] : -1;
}

common::GoalSpec MakeGoalSpec(std::vector<int> indices, std::vector<int> metric_dims, std::vector<int> free_dims) {
  common::GoalSpec goal;
  goal.weights.assign(indices.size(), 1.0);
  goal.indices = std::move(indices);
  goal.metric_dims = std::move(metric_dims);
  goal.free_dims = std::move(free_dims);
  return goal;
}

// ---------------------------------------------------------------- point2d

Result<MujocoTaskCallbacks> BindPoint2d(const mjModel& m) {
  // the model must have slide joints x and y and two actuators
  std::vector<std::string> problems;
  const int joint_x = mj_name2id(&m, mjOBJ_JOINT, "x");
  const int joint_y = mj_name2id(&m, mjOBJ_JOINT, "y");
  for (const auto& [name, id] : {std::pair<const char*, int>{"x", joint_x}, {"y", joint_y}}) {
    if (id < 0) {
      problems.push_back(fmt::format("the model has no joint '{}'", name));
    } else if (m.jnt_type[id] != mjJNT_SLIDE) {
      problems.push_back(fmt::format("joint '{}' has type {}, expected slide ({})", name, m.jnt_type[id], mjJNT_SLIDE));
    }
  }
  if (m.nu != 2) problems.push_back(fmt::format("the model has {} actuators, expected 2", m.nu));
  if (!problems.empty()) return InvalidArgumentError("point2d: " + Join(problems));

  const int qx = m.jnt_qposadr[joint_x], qy = m.jnt_qposadr[joint_y];
  const int vx = m.jnt_dofadr[joint_x], vy = m.jnt_dofadr[joint_y];
  const int goal_mocap = MocapId(m, "goal");

  MujocoTaskCallbacks callbacks;
  // obs = (x, y, vx, vy)
  callbacks.observe = [qx, qy, vx, vy](const mjModel&, const mjData& d, Eigen::VectorXd* observation) {
    (*observation)[0] = d.qpos[qx];
    (*observation)[1] = d.qpos[qy];
    (*observation)[2] = d.qvel[vx];
    (*observation)[3] = d.qvel[vy];
  };
  // position U([-0.8, 0.8]^2), velocity 0 (from mj_resetData)
  callbacks.reset = [qx, qy](const mjModel&, common::Rng& rng, mjData* d) {
    d->qpos[qx] = rng.Uniform(-kPoint2dResetHalfWidth, kPoint2dResetHalfWidth);
    d->qpos[qy] = rng.Uniform(-kPoint2dResetHalfWidth, kPoint2dResetHalfWidth);
  };
  // goal (x, y) ~ U([-0.8, 0.8]^2)
  callbacks.sample_goal = [](const mjModel&, mjData*, common::Rng& rng) {
    Eigen::VectorXd goal(2);
    goal[0] = rng.Uniform(-kPoint2dGoalHalfWidth, kPoint2dGoalHalfWidth);
    goal[1] = rng.Uniform(-kPoint2dGoalHalfWidth, kPoint2dGoalHalfWidth);
    return goal;
  };
  if (goal_mocap >= 0) {
    callbacks.show_goal = [goal_mocap](const mjModel&, const Eigen::VectorXd& goal, mjData* d) {
      d->mocap_pos[3 * goal_mocap + 0] = goal[0];
      d->mocap_pos[3 * goal_mocap + 1] = goal[1];
      d->mocap_pos[3 * goal_mocap + 2] = 0.0;
    };
  }
  return callbacks;
}

MujocoTask Point2dTask(std::string mjcf) {
  MujocoTask task;
  task.name = "point2d";
  task.mjcf_xml = std::move(mjcf);
  task.frame_skip = kFrameSkip;
  task.horizon = kPoint2dHorizon;
  task.observation_dim = 4;
  task.observation_bound = {10, 10, 100, 100};  // xy in its arena, xy velocity
  task.goal = MakeGoalSpec({0, 1}, {0, 1}, {});
  task.bind = &BindPoint2d;
  return task;
}

// ---------------------------------------------------------------- reacher7dof

constexpr int kReacherObservationDim = 2 * kReacher7DofJoints + 3;  // 17
constexpr int kReacherXyz = 2 * kReacher7DofJoints;                 // obs/goal index of x

Result<MujocoTaskCallbacks> BindReacher7Dof(const mjModel& m) {
  // the model must start with 7 hinges driven by 7 motors and have an end-effector body
  std::vector<std::string> problems;
  if (m.nu != kReacher7DofJoints) {
    problems.push_back(fmt::format("the model has {} actuators, expected {}", m.nu, kReacher7DofJoints));
  }
  if (m.njnt < kReacher7DofJoints) {
    problems.push_back(fmt::format("the model has {} joints, expected at least {}", m.njnt, kReacher7DofJoints));
  } else {
    for (int j = 0; j < kReacher7DofJoints; ++j) {
      if (m.jnt_type[j] != mjJNT_HINGE) {
        problems.push_back(fmt::format("joint {} has type {}, expected hinge ({})", j, m.jnt_type[j], mjJNT_HINGE));
      }
    }
  }
  const int tip = mj_name2id(&m, mjOBJ_BODY, "tips_arm");
  if (tip < 0) problems.push_back("the model has no body 'tips_arm'");
  if (!problems.empty()) return InvalidArgumentError("reacher7dof: " + Join(problems));

  std::array<int, kReacher7DofJoints> qadr{}, vadr{};
  for (int j = 0; j < kReacher7DofJoints; ++j) {
    qadr[j] = m.jnt_qposadr[j];
    vadr[j] = m.jnt_dofadr[j];
  }
  const int goal_mocap = MocapId(m, "goal");

  MujocoTaskCallbacks callbacks;
  // obs = qpos[0:7], qvel[0:7], xpos of tips_arm (its frame origin, see tasks.h)
  callbacks.observe = [qadr, vadr, tip](const mjModel&, const mjData& d, Eigen::VectorXd* observation) {
    for (int j = 0; j < kReacher7DofJoints; ++j) {
      (*observation)[j] = d.qpos[qadr[j]];
      (*observation)[kReacher7DofJoints + j] = d.qvel[vadr[j]];
    }
    for (int k = 0; k < 3; ++k) (*observation)[kReacherXyz + k] = d.xpos[3 * tip + k];
  };
  // qpos = qpos0 (mj_resetData), qvel U(+-0.005) on joints 0..5, the last joint at rest
  callbacks.reset = [vadr](const mjModel&, common::Rng& rng, mjData* d) {
    for (int j = 0; j + 1 < kReacher7DofJoints; ++j) {
      d->qvel[vadr[j]] = rng.Uniform(-kReacher7DofResetQvelHalfWidth, kReacher7DofResetQvelHalfWidth);
    }
  };
  // goal joints uniform in the rounded limits, velocities 0, xyz by forward kinematics
  callbacks.sample_goal = [qadr, tip](const mjModel& model, mjData* scratch, common::Rng& rng) {
    Eigen::VectorXd goal = Eigen::VectorXd::Zero(kReacherObservationDim);
    mju_copy(scratch->qpos, model.qpos0, model.nq);
    for (int j = 0; j < kReacher7DofJoints; ++j) {
      goal[j] = rng.Uniform(kReacher7DofGoalJointLow[j], kReacher7DofGoalJointHigh[j]);
      scratch->qpos[qadr[j]] = goal[j];
    }
    mj_kinematics(&model, scratch);
    for (int k = 0; k < 3; ++k) goal[kReacherXyz + k] = scratch->xpos[3 * tip + k];
    return goal;
  };
  if (goal_mocap >= 0) {
    callbacks.show_goal = [goal_mocap](const mjModel&, const Eigen::VectorXd& goal, mjData* d) {
      for (int k = 0; k < 3; ++k) d->mocap_pos[3 * goal_mocap + k] = goal[kReacherXyz + k];
    };
  }
  return callbacks;
}

MujocoTask Reacher7DofTask(std::string mjcf) {
  MujocoTask task;
  task.name = "reacher7dof";
  task.mjcf_xml = std::move(mjcf);
  task.frame_skip = kFrameSkip;
  task.horizon = kReacher7DofHorizon;
  task.observation_dim = kReacherObservationDim;
  // joint angles (limited hinges), joint velocities, the end effector's xyz
  task.observation_bound.assign(kReacher7DofJoints, 10.0);
  task.observation_bound.resize(kReacherXyz, kBoundVelocity);
  task.observation_bound.resize(kReacherObservationDim, 10.0);
  std::vector<int> all(kReacherObservationDim), free(kReacherXyz);
  for (int i = 0; i < kReacherObservationDim; ++i) all[i] = i;
  for (int i = 0; i < kReacherXyz; ++i) free[i] = i;
  task.goal = MakeGoalSpec(all, {kReacherXyz, kReacherXyz + 1, kReacherXyz + 2}, free);
  // the planner's box for the free dims (docs/reference.md §1.7, Reacher7DofGoalStateEverything):
  // joint angles in the goal joint limits, velocities U(-1, 1) [rad/s]
  for (int j = 0; j < kReacher7DofJoints; ++j) {
    task.goal.free_low.push_back(kReacher7DofGoalJointLow[j]);
    task.goal.free_high.push_back(kReacher7DofGoalJointHigh[j]);
  }
  for (int j = 0; j < kReacher7DofJoints; ++j) {
    task.goal.free_low.push_back(-kReacher7DofPlannerVelocityHalfWidth);
    task.goal.free_high.push_back(kReacher7DofPlannerVelocityHalfWidth);
  }
  task.bind = &BindReacher7Dof;
  return task;
}

// ---------------------------------------------------------------- pusher2d

constexpr int kPusherJoints = 3;
constexpr int kPusherObservationDim = 10;  // qpos[0:3], qvel[0:3], hand xy, puck xy
constexpr int kPusherHand = 6;             // obs index of the hand x
constexpr int kPusherPuck = 8;             // obs index of the puck x

// Both pusher tasks: `shaped` = pusher2d_shaped (goal = the puck's xy alone, from its own box).
Result<MujocoTaskCallbacks> BindPusher(const mjModel& m, bool shaped) {
  std::vector<std::string> problems;
  if (m.nu != kPusherJoints) problems.push_back(fmt::format("the model has {} actuators, expected 3", m.nu));
  const char* arm[kPusherJoints] = {"proximal_j_1", "distal_j_1", "distal_j_2"};
  std::array<int, kPusherJoints> qadr{}, vadr{};
  for (int j = 0; j < kPusherJoints; ++j) {
    const int id = mj_name2id(&m, mjOBJ_JOINT, arm[j]);
    if (id < 0 || m.jnt_type[id] != mjJNT_HINGE) {
      problems.push_back(fmt::format("the model has no hinge joint '{}'", arm[j]));
      continue;
    }
    qadr[j] = m.jnt_qposadr[id];
    vadr[j] = m.jnt_dofadr[id];
  }
  const int puck_x = mj_name2id(&m, mjOBJ_JOINT, "puck_x"), puck_y = mj_name2id(&m, mjOBJ_JOINT, "puck_y");
  for (const auto& [name, id] : {std::pair<const char*, int>{"puck_x", puck_x}, {"puck_y", puck_y}}) {
    if (id < 0 || m.jnt_type[id] != mjJNT_SLIDE)
      problems.push_back(fmt::format("the model has no slide joint '{}'", name));
  }
  const int hand = mj_name2id(&m, mjOBJ_SITE, "hand");
  const int puck = mj_name2id(&m, mjOBJ_BODY, "puck");
  if (hand < 0) problems.push_back("the model has no site 'hand' (in the gripper's mouth)");
  if (puck < 0) problems.push_back("the model has no body 'puck'");
  if (!problems.empty()) return InvalidArgumentError((shaped ? "pusher2d_shaped: " : "pusher2d: ") + Join(problems));
  const int px = m.jnt_qposadr[puck_x], py = m.jnt_qposadr[puck_y];
  const int goal_mocap = MocapId(m, "goal"), hand_goal_mocap = MocapId(m, "hand_goal");

  MujocoTaskCallbacks callbacks;
  // obs = arm qpos, arm qvel, hand xy (the site in the gripper's mouth), puck xy (its frame)
  callbacks.observe = [qadr, vadr, hand, puck](const mjModel&, const mjData& d, Eigen::VectorXd* observation) {
    for (int j = 0; j < kPusherJoints; ++j) {
      (*observation)[j] = d.qpos[qadr[j]];
      (*observation)[kPusherJoints + j] = d.qvel[vadr[j]];
    }
    for (int k = 0; k < 2; ++k) {
      (*observation)[kPusherHand + k] = d.site_xpos[3 * hand + k];
      (*observation)[kPusherPuck + k] = d.xpos[3 * puck + k];
    }
  };
  // arm qpos0 + U(+-0.1), puck x U(0.3, 0.8), y U(-0.8, -0.3), at rest
  callbacks.reset = [qadr, px, py](const mjModel&, common::Rng& rng, mjData* d) {
    for (int j = 0; j < kPusherJoints; ++j)
      d->qpos[qadr[j]] += rng.Uniform(-kPusher2dResetJointNoise, kPusher2dResetJointNoise);
    d->qpos[px] = rng.Uniform(kPusher2dPuckResetXLow, kPusher2dPuckResetXHigh);
    d->qpos[py] = rng.Uniform(kPusher2dPuckResetYLow, kPusher2dPuckResetYHigh);
  };
  if (shaped) {
    // the puck's goal, U([-1, 1] x [-1, 0])
    callbacks.sample_goal = [](const mjModel&, mjData*, common::Rng& rng) {
      Eigen::VectorXd goal(2);
      goal[0] = rng.Uniform(kPusher2dShapedGoalXLow, kPusher2dShapedGoalXHigh);
      goal[1] = rng.Uniform(kPusher2dShapedGoalYLow, kPusher2dShapedGoalYHigh);
      return goal;
    };
    if (goal_mocap >= 0) {
      callbacks.show_goal = [goal_mocap, hand_goal_mocap](const mjModel&, const Eigen::VectorXd& goal, mjData* d) {
        for (int k = 0; k < 2; ++k) d->mocap_pos[3 * goal_mocap + k] = goal[k];
        // no hand goal on this task: its marker goes out of view, under the table
        if (hand_goal_mocap >= 0) d->mocap_pos[3 * hand_goal_mocap + 2] = -10.0;
      };
    }
    return callbacks;
  }
  // hand goal and puck goal, each U([-1, 0] x [-1, 1])
  callbacks.sample_goal = [](const mjModel&, mjData*, common::Rng& rng) {
    Eigen::VectorXd goal(4);
    for (int i = 0; i < 2; ++i) {
      goal[2 * i] = rng.Uniform(kPusher2dGoalXLow, kPusher2dGoalXHigh);
      goal[2 * i + 1] = rng.Uniform(kPusher2dGoalYLow, kPusher2dGoalYHigh);
    }
    return goal;
  };
  if (goal_mocap >= 0 && hand_goal_mocap >= 0) {
    callbacks.show_goal = [goal_mocap, hand_goal_mocap](const mjModel&, const Eigen::VectorXd& goal, mjData* d) {
      for (int k = 0; k < 2; ++k) {
        d->mocap_pos[3 * hand_goal_mocap + k] = goal[k];
        d->mocap_pos[3 * goal_mocap + k] = goal[2 + k];
      }
    };
  }
  return callbacks;
}

// What the two pusher tasks share: the model, the observation, its bounds, the horizon.
MujocoTask PusherTask(const char* name, std::string mjcf) {
  MujocoTask task;
  task.name = name;
  task.mjcf_xml = std::move(mjcf);
  task.frame_skip = kFrameSkip;
  task.horizon = kPusher2dHorizon;
  task.observation_dim = kPusherObservationDim;
  // hinge angles (unlimited), their velocities, hand and puck xy on the table
  task.observation_bound = {kBoundWide, kBoundWide, kBoundWide, kBoundVelocity, kBoundVelocity, kBoundVelocity, 10,
                            10,         10,         10};
  return task;
}

MujocoTask Pusher2dTask(std::string mjcf) {
  MujocoTask task = PusherTask("pusher2d", std::move(mjcf));
  // goal = hand xy + puck xy (obs 6..9); the metric is the puck's distance (goal dims 2, 3);
  // the hand goal is what a planner may choose (the arm's full reach, 1.2 m)
  task.goal = MakeGoalSpec({kPusherHand, kPusherHand + 1, kPusherPuck, kPusherPuck + 1}, {2, 3}, {0, 1});
  task.goal.free_low = {-kPusher2dReach, -kPusher2dReach};
  task.goal.free_high = {kPusher2dReach, kPusher2dReach};
  task.stages.enabled = true;
  task.stages.hand_dims = {0, 1};
  task.stages.object_dims = {2, 3};
  task.stages.threshold = kPusher2dStageThreshold;
  task.bind = [](const mjModel& m) { return BindPusher(m, false); };
  return task;
}

MujocoTask Pusher2dShapedTask(std::string mjcf) {
  MujocoTask task = PusherTask("pusher2d_shaped", std::move(mjcf));
  // goal = the puck's xy (obs 8, 9), also the metric; the hand has no goal, only the reward's
  // approach term
  task.goal = MakeGoalSpec({kPusherPuck, kPusherPuck + 1}, {0, 1}, {});
  task.shaped_reward.enabled = true;
  task.shaped_reward.hand_indices = {kPusherHand, kPusherHand + 1};
  task.shaped_reward.object_dims = {0, 1};
  task.shaped_reward.threshold = kPusher2dShapedThreshold;
  task.shaped_reward.bonus = kPusher2dShapedBonus;
  task.bind = [](const mjModel& m) { return BindPusher(m, true); };
  return task;
}

// ---------------------------------------------------------------- half_cheetah_vel

constexpr int kCheetahQ = 9;                               // rootx, rootz, rooty, 6 leg hinges
constexpr int kCheetahObservationDim = 2 * kCheetahQ - 1;  // qpos[1:9] + qvel[0:9] = 17
constexpr int kCheetahVelocity = kCheetahQ - 1;            // obs index of qvel[0], the root x velocity

Result<MujocoTaskCallbacks> BindHalfCheetah(const mjModel& m) {
  std::vector<std::string> problems;
  if (m.nq != kCheetahQ || m.nv != kCheetahQ) {
    problems.push_back(fmt::format("the model has nq {} / nv {}, expected {} each", m.nq, m.nv, kCheetahQ));
  }
  if (m.nu != 6) problems.push_back(fmt::format("the model has {} actuators, expected 6", m.nu));
  const int rootx = mj_name2id(&m, mjOBJ_JOINT, "rootx");
  if (rootx != 0 || m.jnt_type[0] != mjJNT_SLIDE) problems.push_back("the first joint must be the slide 'rootx'");
  if (!problems.empty()) return InvalidArgumentError("half_cheetah_vel: " + Join(problems));
  MujocoTaskCallbacks callbacks;
  // obs = qpos[1:9] (everything but the root x position), qvel[0:9]
  callbacks.observe = [](const mjModel&, const mjData& d, Eigen::VectorXd* observation) {
    for (int i = 1; i < kCheetahQ; ++i) (*observation)[i - 1] = d.qpos[i];
    for (int i = 0; i < kCheetahQ; ++i) (*observation)[kCheetahQ - 1 + i] = d.qvel[i];
  };
  // qpos0 + U(+-0.1) per coordinate, qvel 0.1 N(0, 1) (gym's HalfCheetah reset)
  callbacks.reset = [](const mjModel&, common::Rng& rng, mjData* d) {
    for (int i = 0; i < kCheetahQ; ++i)
      d->qpos[i] += rng.Uniform(-kHalfCheetahResetQposNoise, kHalfCheetahResetQposNoise);
    for (int i = 0; i < kCheetahQ; ++i) d->qvel[i] = kHalfCheetahResetQvelStd * rng.Normal();
  };
  // target velocity U(-6, 6) m/s, forward or backward
  callbacks.sample_goal = [](const mjModel&, mjData*, common::Rng& rng) {
    return Eigen::VectorXd::Constant(1, rng.Uniform(-kHalfCheetahMaxSpeed, kHalfCheetahMaxSpeed));
  };
  return callbacks;
}

MujocoTask HalfCheetahVelTask(std::string mjcf) {
  MujocoTask task;
  task.name = "half_cheetah_vel";
  task.mjcf_xml = std::move(mjcf);
  task.frame_skip = kFrameSkip;
  task.horizon = kHalfCheetahHorizon;
  task.observation_dim = kCheetahObservationDim;
  // root z, root pitch (it can flip), leg hinges, then every velocity
  task.observation_bound.assign(kCheetahVelocity, kBoundWide);
  task.observation_bound.resize(kCheetahObservationDim, kBoundVelocity);
  task.goal = MakeGoalSpec({kCheetahVelocity}, {0}, {});  // goal = the root x velocity; metric |v - v*|
  task.bind = &BindHalfCheetah;
  return task;
}

// ---------------------------------------------------------------- ant_pos, ant_pos_vel

constexpr int kAntQ = 15, kAntV = 14;         // free joint (7 / 6) + 8 hinges
constexpr int kAntCom = (kAntQ - 2) + kAntV;  // obs index of the torso COM x (27)
constexpr int kAntVel = kAntCom + 3;          // obs index of the torso velocity x (pos_vel: 30)

// `with_velocity`: ant_pos_vel's 3 extra dims, the torso's velocity times the env step
// (metres per env step, the scale of rlkit's per-step displacement).
// `goal` is the task's goal spec (ant_pos_vel's terminal is its weighted metric).
// `whole_body_com` (ant_pos): the COM slots hold the whole ant's centre of mass (the torso's
// subtree, which holds every leg), as the authors' gym env's get_body_com read it; else the
// torso body's own.
Result<MujocoTaskCallbacks> BindAnt(const mjModel& m, bool with_velocity, const char* task,
                                    const common::GoalSpec& goal, bool whole_body_com = false) {
  std::vector<std::string> problems;
  if (m.nq != kAntQ || m.nv != kAntV) {
    problems.push_back(fmt::format("the model has nq {} / nv {}, expected {} / {}", m.nq, m.nv, kAntQ, kAntV));
  }
  if (m.nu != 8) problems.push_back(fmt::format("the model has {} actuators, expected 8", m.nu));
  if (m.njnt < 1 || m.jnt_type[0] != mjJNT_FREE) problems.push_back("the first joint must be the torso's free joint");
  const int torso = mj_name2id(&m, mjOBJ_BODY, "torso");
  if (torso < 0) problems.push_back("the model has no body 'torso'");
  if (!problems.empty()) return InvalidArgumentError(std::string(task) + ": " + Join(problems));
  const double step_dt = m.opt.timestep * kFrameSkip;
  MujocoTaskCallbacks callbacks;
  // obs = qpos[2:15] (z, quaternion, 8 joints), qvel (14), torso (or whole-ant) COM xyz [, torso
  // velocity x dt]
  callbacks.observe = [torso, with_velocity, step_dt, whole_body_com](const mjModel&, const mjData& d,
                                                                      Eigen::VectorXd* observation) {
    for (int i = 2; i < kAntQ; ++i) (*observation)[i - 2] = d.qpos[i];
    for (int i = 0; i < kAntV; ++i) (*observation)[kAntQ - 2 + i] = d.qvel[i];
    const mjtNum* com = whole_body_com ? d.subtree_com + 3 * torso : d.xipos + 3 * torso;
    for (int k = 0; k < 3; ++k) (*observation)[kAntCom + k] = com[k];
    if (with_velocity) {
      for (int k = 0; k < 3; ++k) (*observation)[kAntVel + k] = d.qvel[k] * step_dt;
    }
  };
  // qpos0 + U(+-0.1) per coordinate (the quaternion too; MuJoCo normalises it), qvel 0.1 N(0, 1)
  callbacks.reset = [](const mjModel&, common::Rng& rng, mjData* d) {
    for (int i = 0; i < kAntQ; ++i) d->qpos[i] += rng.Uniform(-kAntResetQposNoise, kAntResetQposNoise);
    for (int i = 0; i < kAntV; ++i) d->qvel[i] = kAntResetQvelStd * rng.Normal();
  };
  if (!with_velocity) {
    callbacks.sample_goal = [](const mjModel&, mjData*, common::Rng& rng) {
      Eigen::VectorXd goal(2);
      for (int k = 0; k < 2; ++k) goal[k] = rng.Uniform(-kAntPosGoalHalfWidth, kAntPosGoalHalfWidth);
      return goal;
    };
    // fallen (or flipped up): the torso's height leaves [0.2, 1.0] m
    callbacks.terminal = [](const mjModel&, const mjData& d, const Eigen::VectorXd&, const Eigen::VectorXd&) {
      const double z = d.qpos[2];
      return !(z >= kAntHealthyZLow && z <= kAntHealthyZHigh);
    };
  } else {
    callbacks.sample_goal = [](const mjModel&, mjData*, common::Rng& rng) {
      Eigen::VectorXd goal(4);
      for (int k = 0; k < 2; ++k) goal[k] = rng.Uniform(-kAntPosVelGoalHalfWidth, kAntPosVelGoalHalfWidth);
      for (int k = 2; k < 4; ++k) goal[k] = rng.Uniform(-kAntPosVelGoalVelHalfWidth, kAntPosVelGoalVelHalfWidth);
      return goal;
    };
    // the goal is reached: the env's weighted error (twice the plotted metric) falls under 0.005
    callbacks.terminal = [goal](const mjModel&, const mjData&, const Eigen::VectorXd& obs, const Eigen::VectorXd& g) {
      return common::SplitWeightedError(goal, common::GoalOfObservation(goal, obs), g) < kAntPosVelReached;
    };
  }
  return callbacks;
}

MujocoTask AntPosTask(std::string mjcf) {
  MujocoTask task;
  task.name = "ant_pos";
  task.mjcf_xml = std::move(mjcf);
  task.frame_skip = kFrameSkip;
  task.horizon = kAntPosHorizon;
  task.observation_dim = kAntCom + 3;                               // 30
  task.observation_bound.assign(task.observation_dim, kBoundWide);  // poses, velocities, COM xyz
  task.goal = MakeGoalSpec({kAntCom, kAntCom + 1}, {0, 1}, {});     // torso xy; metric: xy distance
  task.bind = [goal = task.goal](const mjModel& m) { return BindAnt(m, false, "ant_pos", goal); };
  return task;
}

MujocoTask AntPosVelTask(std::string mjcf) {
  MujocoTask task;
  task.name = "ant_pos_vel";
  task.mjcf_xml = std::move(mjcf);
  task.frame_skip = kFrameSkip;
  task.horizon = kAntPosVelHorizon;
  task.observation_dim = kAntVel + 3;                               // 33
  task.observation_bound.assign(task.observation_dim, kBoundWide);  // as ant_pos, and the torso velocity x dt
  // torso xy + xy velocity (x dt); weights 0.1 / 0.9 in the TDM reward; the metric is the
  // paper's plotted "Final Weighted Error" (common::MetricKind::kSplitWeighted: position and
  // x velocity | y velocity, as rlkit split the 4-d error)
  task.goal = MakeGoalSpec({kAntCom, kAntCom + 1, kAntVel, kAntVel + 1}, {0, 1, 2, 3}, {});
  task.goal.weights = {kAntPosVelWeightPos, kAntPosVelWeightPos, kAntPosVelWeightVel, kAntPosVelWeightVel};
  task.goal.metric = common::MetricKind::kSplitWeighted;
  task.goal.metric_split = 3;
  task.bind = [goal = task.goal](const mjModel& m) { return BindAnt(m, true, "ant_pos_vel", goal); };
  return task;
}

// ---------------------------------------------------------------- registry

struct TaskEntry {
  const char* name;   // task name
  const char* model;  // embedded model name (models/<model>.xml)
  MujocoTask (*make)(std::string mjcf);
};
constexpr TaskEntry kTasks[] = {
    {"point2d", "point2d", &Point2dTask},
    {"reacher7dof", "reacher7dof", &Reacher7DofTask},
    {"pusher2d", "pusher2d", &Pusher2dTask},
    {"pusher2d_shaped", "pusher2d", &Pusher2dShapedTask},
    {"half_cheetah_vel", "half_cheetah", &HalfCheetahVelTask},
    {"ant_pos", "ant", &AntPosTask},
    {"ant_pos_vel", "ant", &AntPosVelTask},
};

}  // namespace

Result<std::string> EmbeddedMjcf(const std::string& name) {
  std::vector<std::string> names;
  for (const EmbeddedModel& model : EmbeddedModels()) {
    if (name == model.name) return std::string(model.mjcf);
    names.emplace_back(model.name);
  }
  return NotFoundError(fmt::format("EmbeddedMjcf: no embedded model '{}'; embedded models: {}", name, Join(names)));
}

std::vector<std::string> TaskNames() {
  std::vector<std::string> names;
  for (const TaskEntry& entry : kTasks) names.emplace_back(entry.name);
  return names;
}

Result<MujocoTask> TaskDefinition(const std::string& name) {
  for (const TaskEntry& entry : kTasks) {
    if (name != entry.name) continue;
    TDM_ASSIGN_OR_RETURN(std::string mjcf, EmbeddedMjcf(entry.model));
    return entry.make(std::move(mjcf));
  }
  return InvalidArgumentError(fmt::format("unknown task '{}'; known tasks: {}", name, Join(TaskNames())));
}

Status MakePalmHitArm(mjModel* model) {
  constexpr int kPalmArmBit = 4;  // bits 1 (everything) and 2 (the puck's) are taken
  auto geom = [model](const char* name) -> Result<int> {
    const int id = mj_name2id(model, mjOBJ_GEOM, name);
    if (id < 0) return InvalidArgumentError(fmt::format("task.palm_hits_arm: the model has no geom '{}'", name));
    return id;
  };
  TDM_ASSIGN_OR_RETURN(const int palm, geom("palm"));
  model->geom_conaffinity[palm] |= kPalmArmBit;
  for (const char* name : {"distal_1", "distal_2", "gripper_base", "finger_right", "finger_left"}) {
    TDM_ASSIGN_OR_RETURN(const int id, geom(name));
    model->geom_contype[id] |= kPalmArmBit;
  }
  return OkStatus();
}

namespace {

// Task `name` with its horizon replaced when `horizon` > 0, `edit` applied to its model and, for
// an ant task, `ant_whole_body_com` bound in, compiled; `horizon_name` is what a negative horizon
// is called in the error.
Result<std::unique_ptr<MujocoEnv>> CompileTask(const std::string& name, int horizon, const char* horizon_name,
                                               std::function<Status(mjModel*)> edit, bool ant_whole_body_com) {
  if (horizon < 0) {
    return InvalidArgumentError(
        fmt::format("MakeTask({}): {} is {}, expected 0 (default) or > 0", name, horizon_name, horizon));
  }
  Result<MujocoTask> task = TaskDefinition(name);
  if (!task.ok()) return InvalidArgumentError(fmt::format("MakeTask: {}", task.status().message()));
  if (horizon > 0) task->horizon = horizon;
  task->edit_model = std::move(edit);
  if (ant_whole_body_com) {
    if (name != "ant_pos") {
      return InvalidArgumentError(
          fmt::format("MakeTask({}): task.ant_whole_body_com is true, expected false (ant_pos only)", name));
    }
    task->bind = [goal = task->goal](const mjModel& m) { return BindAnt(m, false, "ant_pos", goal, true); };
  }
  return MujocoEnv::Create(std::move(task).value());
}

}  // namespace

Result<std::unique_ptr<MujocoEnv>> MakeTask(const common::TaskConfig& config) {
  return CompileTask(config.name, config.horizon, "task.horizon",
                     config.palm_hits_arm ? std::function<Status(mjModel*)>(MakePalmHitArm) : nullptr,
                     config.ant_whole_body_com);
}

Result<std::unique_ptr<MujocoEnv>> MakeTask(const std::string& name, int horizon_override) {
  return CompileTask(name, horizon_override, "horizon_override", nullptr, false);
}

}  // namespace tdm::actor
