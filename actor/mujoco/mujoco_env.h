#pragma once
// MujocoEnv: an Env (actor/env.h) backed by MuJoCo 2.2.2, built from a MujocoTask (MJCF text
// or file, frame skip, horizon, goal space, and the task's observation/reset/goal callbacks).
// Actions are normalised: entry i in [-1, 1] maps linearly onto actuator i's ctrlrange, so
// -1 -> ctrlrange low and +1 -> ctrlrange high (rlkit NormalizedBoxEnv); every actuator must
// be ctrllimited.
//
// Ownership: a MujocoEnv owns its mjModel, its mjData and a scratch mjData (for goal
// sampling by forward kinematics), each through a unique_ptr with a MuJoCo deleter.
// Threading: not thread-safe, including the const methods (SampleGoal uses the scratch data);
// one rollout thread owns an env. The MuJoCo log handlers are process-wide (see
// InstallMujocoLogHandlers).
// Errors: loading never aborts; a bad model or task is an InvalidArgument carrying MuJoCo's
// error text. Simulator instability never passes silently: a step on which any of MuJoCo's
// warning counters changes (MuJoCo 2.2.2 then resets mjData in place) is returned with
// truncated = true and a "sim_*" reason, and the episode ends there.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include <mujoco/mujoco.h>
#include <Eigen/Core>

#include "actor/env.h"
#include "common/env_spec.h"
#include "common/rng.h"
#include "common/status.h"

namespace tdm::actor {

// unique_ptr deleters for MuJoCo's C handles.
struct MjModelDeleter {
  void operator()(mjModel* model) const { mj_deleteModel(model); }
};
struct MjDataDeleter {
  void operator()(mjData* data) const { mj_deleteData(data); }
};
using MjModelPtr = std::unique_ptr<mjModel, MjModelDeleter>;
using MjDataPtr = std::unique_ptr<mjData, MjDataDeleter>;

// Routes MuJoCo's process-wide log hooks to spdlog (logger "mujoco"): mju_user_warning logs at
// warn level; mju_user_error logs at critical level and then calls std::abort() (MuJoCo
// requires that handler not to return). Without these MuJoCo writes MUJOCO_LOG.TXT into the
// working directory and exits on errors. Mains call this once at start-up; it is idempotent.
// The loaders and MujocoEnv::Create install the same handlers for any hook that is still
// unset (nullptr), so a hook a caller set on purpose (a test fixture, say) is left alone.
// Not thread-safe with respect to concurrent MuJoCo calls (the hooks are plain globals).
void InstallMujocoLogHandlers();

// Compiles MJCF text. `label` names the model in error messages. InvalidArgument with
// MuJoCo's error buffer text if the XML does not parse or compile; a compiler warning on a
// model that does compile is logged at warn level. Never aborts.
Result<MjModelPtr> LoadMjcfString(const std::string& mjcf_xml, const std::string& label = "mjcf");

// Compiles the MJCF file at `path` (relative includes and assets resolve against its folder).
// InvalidArgument with MuJoCo's error text when it is missing or does not compile.
Result<MjModelPtr> LoadMjcfFile(const std::string& path);

// Callbacks a task provides for one compiled model (names already resolved to ids). All of
// them are called only from the env's owning thread.
struct MujocoTaskCallbacks {
  // Writes the observation of `data` into `observation` (already sized to
  // MujocoTask::observation_dim). Positions, velocities and kinematic quantities (xpos,
  // subtree_com, site_xpos) are current when it is called. Required.
  std::function<void(const mjModel& model, const mjData& data, Eigen::VectorXd* observation)> observe;
  // Sets the episode's initial state on `data`, which has just been through mj_resetData
  // (qpos = qpos0, qvel = 0). Draws only from `rng`. Required.
  std::function<void(const mjModel& model, common::Rng& rng, mjData* data)> reset;
  // Draws a rollout goal (goal-space vector of size goal.dim()). `scratch` is a spare mjData
  // for forward kinematics; its contents on entry are unspecified. Required.
  std::function<Eigen::VectorXd(const mjModel& model, mjData* scratch, common::Rng& rng)> sample_goal;
  // Whether the state after a step is a true terminal (the ant fell; the goal was reached),
  // given the observation and the episode's goal. Optional: without it no state is terminal.
  std::function<bool(const mjModel& model, const mjData& data, const Eigen::VectorXd& observation,
                     const Eigen::VectorXd& goal)>
      terminal;
  // Places visual goal markers (mocap bodies) for `goal`. Optional; no effect on dynamics.
  std::function<void(const mjModel& model, const Eigen::VectorXd& goal, mjData* data)> show_goal;
};

// A task definition: the model plus what turns it into a goal-conditioned Env.
struct MujocoTask {
  std::string name;                    // task name, copied to EnvSpec::name
  std::string mjcf_xml;                // MJCF text; exactly one of mjcf_xml and mjcf_path is non-empty
  std::string mjcf_path;               // or an MJCF file (users' own models)
  int frame_skip = 1;                  // physics steps (of option.timestep) per env step, >= 1
  int horizon = 0;                     // env steps per episode (time limit), >= 1
  int observation_dim = 0;             // size of the observation `observe` writes, >= 1
  common::GoalSpec goal;               // goal space over the observation
  common::StageGoalSpec stages;        // the pusher-like two-stage goal heuristic, if the task has one
  common::ShapedReward shaped_reward;  // a baseline env's shaped reward, if the task has one
  // |observation[d]| <= observation_bound[d] in any reachable state (EnvSpec::observation_bound);
  // empty, or one value per observation dim
  std::vector<double> observation_bound;
  // Resolves names against the compiled model and returns the callbacks, or InvalidArgument
  // when the model lacks what the task needs (say which body/joint, and the counts found).
  std::function<Result<MujocoTaskCallbacks>(const mjModel& model)> bind;
  // Optional: changes the compiled model before anything reads it (a task variant's contacts,
  // e.g. the pusher's palm). InvalidArgument when the model lacks what it changes.
  std::function<Status(mjModel* model)> edit_model;
};

// Compiles the task's model: its mjcf_xml if set, else the file at mjcf_path (errors as
// LoadMjcfString / LoadMjcfFile), then applies its edit_model.
Result<MjModelPtr> LoadTaskModel(const MujocoTask& task);

class MujocoEnv final : public Env {
 public:
  // Compiles the task's model, validates the task against it (frame_skip, horizon, goal spec
  // indices against observation_dim, every actuator ctrllimited with low < high, the bound
  // callbacks present, the observation size) and returns an env whose episode has not
  // started: call Reset before Step. InvalidArgument listing every problem found. The
  // returned env owns its mjModel and mjData.
  static Result<std::unique_ptr<MujocoEnv>> Create(MujocoTask task);

  MujocoEnv(const MujocoEnv&) = delete;
  MujocoEnv& operator=(const MujocoEnv&) = delete;
  MujocoEnv(MujocoEnv&&) = delete;
  MujocoEnv& operator=(MujocoEnv&&) = delete;
  ~MujocoEnv() override;

  // Env interface. control_dt_s = option.timestep * frame_skip.
  const common::EnvSpec& spec() const override { return spec_; }

  // mj_resetData, then the task's reset drawn from Rng(seed) (deterministic per seed), then
  // mj_forward. Keeps the current goal (and re-places its marker). Returns the first
  // observation. FailedPrecondition (naming the warning) if MuJoCo flags the reset state or
  // the observation is not finite; the episode has then not started.
  Result<Eigen::VectorXd> Reset(uint64_t seed) override;

  // One env step: validates `action` (size spec().action_dim, finite; otherwise
  // InvalidArgument naming the bad index and value, state unchanged), clips it to [-1, 1],
  // sets ctrl by the ctrlrange map, runs mj_step frame_skip times, then mj_kinematics and
  // mj_comPos so that positions in the observation are not one substep stale.
  // truncated = true ends the episode, with reason:
  //   "sim_bad_qpos" / "sim_bad_qvel" / "sim_bad_qacc" / "sim_bad_ctrl" /
  //   "sim_warning_<i>" (any other mjtWarning i) / "sim_reset": a MuJoCo warning counter
  //       changed during the step. MuJoCo reset the state, so the observation is that of the
  //       reset state and the transition is not a real one (do not learn from it).
  //   "sim_nonfinite": the observation has a NaN/Inf entry (reward is then 0).
  //   "time_limit": this step reached spec().horizon.
  // A sim reason takes precedence over "time_limit". terminated = true (and truncated false)
  // when the task's terminal callback says so after a real step, at any step.
  // reward = -FinalDistance(observation, goal()), or the task's shaped reward where it has one
  // (common::ShapedRewardOf; logging only, the learner computes its own).
  // FailedPrecondition if no episode is running (before the first Reset, or after a step
  // that returned truncated) with the state unchanged.
  Result<StepResult> Step(const Eigen::VectorXd& action) override;

  // A goal from the task's goal distribution. Uses the scratch mjData (hence not thread-safe
  // despite const); never touches the simulation state.
  Eigen::VectorXd SampleGoal(common::Rng& rng) const override;

  // The current episode's goal, used for the logged reward and the goal marker only.
  // Requires goal.size() == spec().goal_dim() and finite entries (TDM_CHECK: a programmer
  // error otherwise). Persists across Reset. Initially all zeros.
  void SetGoal(const Eigen::VectorXd& goal) override;
  const Eigen::VectorXd& goal() const { return goal_; }

  // The task metric: common::MetricDistance(spec().goal, GoalOf(observation), goal) (the
  // Euclidean distance over goal.metric_dims for most tasks). Requires matching sizes (TDM_CHECK).
  double FinalDistance(const Eigen::VectorXd& observation, const Eigen::VectorXd& goal) const;

  // The observation of the current data(). Requires data()'s kinematics to be current (after
  // Reset/Step, or after the caller's mj_forward on a state it wrote).
  Eigen::VectorXd Observe() const;

  // Env steps taken in the current episode (0 right after Reset).
  int64_t steps() const { return steps_; }
  // Whether an episode is running (Reset succeeded and no step has returned truncated yet).
  bool episode_running() const { return episode_running_; }

  // Normalised-action map: ctrl_i = ctrl_mid_i + ctrl_half_range_i * clip(a_i, -1, 1).
  const Eigen::VectorXd& ctrl_low() const { return ctrl_low_; }
  const Eigen::VectorXd& ctrl_high() const { return ctrl_high_; }

  // The simulation, for tests and rendering. Owned by the env; valid for its lifetime.
  // Writing to data() between steps is allowed (tests inject faults that way).
  const mjModel* model() const { return model_.get(); }
  mjData* data() { return data_.get(); }
  const mjData* data() const { return data_.get(); }

 private:
  MujocoEnv(MujocoTask task, MjModelPtr model, MujocoTaskCallbacks callbacks);

  // The truncation reason if a warning counter changed or time went backwards since
  // `before` (a snapshot of data_->warning[].number), else "".
  std::string WarningReason(const int (&before)[mjNWARNING], double time_before) const;

  MujocoTask task_;
  MujocoTaskCallbacks callbacks_;
  common::EnvSpec spec_;
  MjModelPtr model_;
  MjDataPtr data_;
  MjDataPtr scratch_;  // goal sampling (forward kinematics); never the episode state
  Eigen::VectorXd ctrl_low_, ctrl_high_, ctrl_mid_, ctrl_half_range_;
  Eigen::VectorXd goal_;
  int64_t steps_ = 0;
  bool episode_running_ = false;
};

}  // namespace tdm::actor
