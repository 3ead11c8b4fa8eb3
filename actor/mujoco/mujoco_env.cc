#include "actor/mujoco/mujoco_env.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <utility>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "common/check.h"
#include "common/log.h"

namespace tdm::actor {
namespace {

constexpr int kErrorBufferSize = 1024;
constexpr const char* kVfsFileName = "model.xml";

// mju_user_warning: MuJoCo's warnings (instability, full contact buffer) to spdlog.
// Called from C: must not throw.
void LogMujocoWarning(const char* message) noexcept {
  try {
    common::Logger("mujoco")->warn("{}", message ? message : "(null)");
  } catch (...) {
    std::fprintf(stderr, "mujoco warning: %s\n", message ? message : "(null)");
  }
}

// mju_user_error: MuJoCo requires this not to return; log and abort.
[[noreturn]] void LogMujocoErrorAndAbort(const char* message) noexcept {
  try {
    auto logger = common::Logger("mujoco");
    logger->critical("MuJoCo error: {}", message ? message : "(null)");
    logger->flush();
  } catch (...) {
    std::fprintf(stderr, "MuJoCo error: %s\n", message ? message : "(null)");
  }
  std::abort();
}

// installs the handlers only where the hook is still MuJoCo's default (nullptr)
void InstallMissingMujocoLogHandlers() {
  if (mju_user_warning == nullptr) mju_user_warning = &LogMujocoWarning;
  if (mju_user_error == nullptr) mju_user_error = &LogMujocoErrorAndAbort;
}

// MuJoCo's error buffer on one line (its parser errors span two), without trailing space
std::string ErrorText(const char* buffer) {
  std::string text(buffer);
  while (!text.empty() && (text.back() == '\n' || text.back() == ' ')) text.pop_back();
  for (char& c : text) {
    if (c == '\n') c = ' ';
  }
  return text;
}

// FNV-1a 64 over the compiled model as MuJoCo saves it (MJB): every array the physics reads,
// and nothing of the XML's layout or comments.
std::string ModelFingerprint(const mjModel& model) {
  const int size = mj_sizeModel(&model);
  std::vector<unsigned char> bytes(static_cast<size_t>(size));
  mj_saveModel(&model, nullptr, bytes.data(), size);
  uint64_t hash = 14695981039346656037ull;
  for (unsigned char byte : bytes) hash = (hash ^ byte) * 1099511628211ull;
  return fmt::format("mjb-fnv1a64:{:016x}", hash);
}

Result<MjModelPtr> FinishLoad(mjModel* model, const char* error, const std::string& label) {
  if (model == nullptr) {
    const std::string text = ErrorText(error);
    return InvalidArgumentError(fmt::format("LoadMjcf({}): MuJoCo could not compile the model: {}", label,
                                            text.empty() ? "(no message)" : text));
  }
  // a model that compiles may still carry a compiler warning in the buffer
  if (error[0] != '\0') {
    common::Logger("mujoco")->warn("LoadMjcf({}): compiler warning: {}", label, ErrorText(error));
  }
  return MjModelPtr(model);
}

// owns an mjVFS (2 MB of names, so heap-allocated) and the file buffers inside it
struct VfsDeleter {
  void operator()(mjVFS* vfs) const {
    mj_deleteVFS(vfs);
    delete vfs;
  }
};

// the truncation reason named by one mjtWarning
std::string WarningName(int warning) {
  switch (warning) {
    case mjWARN_BADQPOS: return "sim_bad_qpos";
    case mjWARN_BADQVEL: return "sim_bad_qvel";
    case mjWARN_BADQACC: return "sim_bad_qacc";
    case mjWARN_BADCTRL: return "sim_bad_ctrl";
    default: return fmt::format("sim_warning_{}", warning);
  }
}

bool AllFinite(const Eigen::VectorXd& v) { return v.allFinite(); }

std::string JoinProblems(const std::vector<std::string>& problems) {
  std::string out;
  for (size_t i = 0; i < problems.size(); ++i) {
    if (i > 0) out += "; ";
    out += problems[i];
  }
  return out;
}

// every problem of the task that can be seen without compiling the model
std::vector<std::string> ValidateTask(const MujocoTask& task) {
  std::vector<std::string> problems;
  if (task.mjcf_xml.empty() == task.mjcf_path.empty()) {
    problems.push_back(task.mjcf_xml.empty() ? "neither mjcf_xml nor mjcf_path is set"
                                             : "both mjcf_xml and mjcf_path are set, expected exactly one");
  }
  if (task.frame_skip < 1) problems.push_back(fmt::format("frame_skip is {}, expected >= 1", task.frame_skip));
  if (task.horizon < 1) problems.push_back(fmt::format("horizon is {}, expected >= 1", task.horizon));
  if (task.observation_dim < 1) {
    problems.push_back(fmt::format("observation_dim is {}, expected >= 1", task.observation_dim));
  }
  if (!task.observation_bound.empty() &&
      task.observation_bound.size() != static_cast<size_t>(std::max(0, task.observation_dim))) {
    problems.push_back(fmt::format("observation_bound has size {}, expected 0 or {} (observation_dim)",
                                   task.observation_bound.size(), task.observation_dim));
  }
  for (size_t i = 0; i < task.observation_bound.size(); ++i) {
    if (!(task.observation_bound[i] > 0) || !std::isfinite(task.observation_bound[i])) {
      problems.push_back(
          fmt::format("observation_bound[{}] is {}, expected finite and > 0", i, task.observation_bound[i]));
    }
  }
  if (!task.bind) problems.push_back("bind is not set");
  const common::GoalSpec& goal = task.goal;
  if (goal.indices.empty()) problems.push_back("goal.indices is empty");
  for (size_t i = 0; i < goal.indices.size(); ++i) {
    if (goal.indices[i] < 0 || goal.indices[i] >= task.observation_dim) {
      problems.push_back(
          fmt::format("goal.indices[{}] is {}, expected in [0, {})", i, goal.indices[i], task.observation_dim));
    }
  }
  if (goal.weights.size() != goal.indices.size()) {
    problems.push_back(
        fmt::format("goal.weights has size {}, expected {} (goal.indices)", goal.weights.size(), goal.indices.size()));
  }
  for (size_t i = 0; i < goal.weights.size(); ++i) {
    if (!std::isfinite(goal.weights[i]) || goal.weights[i] < 0) {
      problems.push_back(fmt::format("goal.weights[{}] is {}, expected finite and >= 0", i, goal.weights[i]));
    }
  }
  if (goal.metric_dims.empty()) problems.push_back("goal.metric_dims is empty");
  if (goal.free_low.size() != goal.free_dims.size() || goal.free_high.size() != goal.free_dims.size()) {
    problems.push_back(fmt::format("goal.free_low/free_high have sizes {}/{}, expected {} (goal.free_dims)",
                                   goal.free_low.size(), goal.free_high.size(), goal.free_dims.size()));
  } else {
    for (size_t i = 0; i < goal.free_dims.size(); ++i) {
      if (!(std::isfinite(goal.free_low[i]) && std::isfinite(goal.free_high[i]) &&
            goal.free_low[i] <= goal.free_high[i])) {
        problems.push_back(fmt::format("goal.free_low/free_high[{}] is [{}, {}], expected finite with low <= high", i,
                                       goal.free_low[i], goal.free_high[i]));
      }
    }
  }
  if (task.stages.enabled) {
    if (task.stages.hand_dims.empty() || task.stages.hand_dims.size() != task.stages.object_dims.size()) {
      problems.push_back(fmt::format("stages.hand_dims/object_dims have sizes {}/{}, expected equal and > 0",
                                     task.stages.hand_dims.size(), task.stages.object_dims.size()));
    }
    for (int d : task.stages.hand_dims) {
      if (d < 0 || d >= goal.dim())
        problems.push_back(fmt::format("stages.hand_dims has {}, expected in [0, {})", d, goal.dim()));
    }
    for (int d : task.stages.object_dims) {
      if (d < 0 || d >= goal.dim())
        problems.push_back(fmt::format("stages.object_dims has {}, expected in [0, {})", d, goal.dim()));
    }
  }
  for (std::string& problem : common::ShapedRewardProblems(task.shaped_reward, goal, task.observation_dim))
    problems.push_back(std::move(problem));
  auto check_goal_dims = [&](const char* field, const std::vector<int>& dims) {
    for (size_t i = 0; i < dims.size(); ++i) {
      if (dims[i] < 0 || dims[i] >= goal.dim()) {
        problems.push_back(fmt::format("goal.{}[{}] is {}, expected in [0, {})", field, i, dims[i], goal.dim()));
      }
    }
  };
  check_goal_dims("metric_dims", goal.metric_dims);
  if (goal.metric == common::MetricKind::kSplitWeighted &&
      (goal.metric_split <= 0 || goal.metric_split >= static_cast<int>(goal.metric_dims.size()))) {
    problems.push_back(fmt::format("goal.metric_split is {}, expected in [1, {}) for a split-weighted metric",
                                   goal.metric_split, goal.metric_dims.size()));
  }
  check_goal_dims("free_dims", goal.free_dims);
  return problems;
}

}  // namespace

void InstallMujocoLogHandlers() {
  mju_user_warning = &LogMujocoWarning;
  mju_user_error = &LogMujocoErrorAndAbort;
}

Result<MjModelPtr> LoadMjcfString(const std::string& mjcf_xml, const std::string& label) {
  InstallMissingMujocoLogHandlers();
  if (mjcf_xml.empty()) return InvalidArgumentError(fmt::format("LoadMjcf({}): the MJCF text is empty", label));

  // put the text into a virtual file system as one file
  std::unique_ptr<mjVFS, VfsDeleter> vfs(new mjVFS);
  mj_defaultVFS(vfs.get());
  const int size = static_cast<int>(mjcf_xml.size());
  if (mj_makeEmptyFileVFS(vfs.get(), kVfsFileName, size) != 0) {
    return InternalError(fmt::format("LoadMjcf({}): could not allocate a {}-byte MuJoCo VFS file", label, size));
  }
  const int index = mj_findFileVFS(vfs.get(), kVfsFileName);
  TDM_CHECK(index >= 0, "VFS file {} missing right after creation", kVfsFileName);
  std::memcpy(vfs->filedata[index], mjcf_xml.data(), mjcf_xml.size());

  // compile
  char error[kErrorBufferSize] = "";
  mjModel* model = mj_loadXML(kVfsFileName, vfs.get(), error, kErrorBufferSize);
  return FinishLoad(model, error, label);
}

Result<MjModelPtr> LoadMjcfFile(const std::string& path) {
  InstallMissingMujocoLogHandlers();
  if (path.empty()) return InvalidArgumentError("LoadMjcf(): the MJCF path is empty");
  char error[kErrorBufferSize] = "";
  mjModel* model = mj_loadXML(path.c_str(), nullptr, error, kErrorBufferSize);
  return FinishLoad(model, error, path);
}

Result<MjModelPtr> LoadTaskModel(const MujocoTask& task) {
  TDM_ASSIGN_OR_RETURN(MjModelPtr model,
                       task.mjcf_xml.empty() ? LoadMjcfFile(task.mjcf_path) : LoadMjcfString(task.mjcf_xml, task.name));
  if (task.edit_model) TDM_RETURN_IF_ERROR(task.edit_model(model.get()));
  return model;
}

Result<std::unique_ptr<MujocoEnv>> MujocoEnv::Create(MujocoTask task) {
  InstallMissingMujocoLogHandlers();
  const std::string where = fmt::format("MujocoEnv::Create(task={})", task.name);

  // task fields
  std::vector<std::string> problems = ValidateTask(task);
  if (!problems.empty()) return InvalidArgumentError(fmt::format("{}: {}", where, JoinProblems(problems)));

  // compile the model
  Result<MjModelPtr> loaded = LoadTaskModel(task);
  if (!loaded.ok()) return InvalidArgumentError(fmt::format("{}: {}", where, loaded.status().message()));
  MjModelPtr model = std::move(loaded).value();

  // actuators: the normalised-action map needs a finite ctrlrange on every one
  if (model->nu < 1) problems.push_back("the model has no actuators");
  for (int i = 0; i < model->nu; ++i) {
    const char* name = mj_id2name(model.get(), mjOBJ_ACTUATOR, i);
    const double lo = model->actuator_ctrlrange[2 * i], hi = model->actuator_ctrlrange[2 * i + 1];
    if (!model->actuator_ctrllimited[i]) {
      problems.push_back(
          fmt::format("actuator {} ({}) is not ctrllimited, expected a ctrlrange", i, name ? name : "unnamed"));
    } else if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi)) {
      problems.push_back(fmt::format("actuator {} ({}) has ctrlrange [{}, {}], expected finite low < high", i,
                                     name ? name : "unnamed", lo, hi));
    }
  }
  if (!problems.empty()) return InvalidArgumentError(fmt::format("{}: {}", where, JoinProblems(problems)));

  // resolve the task against the model
  Result<MujocoTaskCallbacks> bound = task.bind(*model);
  if (!bound.ok()) return InvalidArgumentError(fmt::format("{}: {}", where, bound.status().message()));
  MujocoTaskCallbacks callbacks = std::move(bound).value();
  if (!callbacks.observe) problems.push_back("bind returned no observe callback");
  if (!callbacks.reset) problems.push_back("bind returned no reset callback");
  if (!callbacks.sample_goal) problems.push_back("bind returned no sample_goal callback");
  if (!problems.empty()) return InvalidArgumentError(fmt::format("{}: {}", where, JoinProblems(problems)));

  std::unique_ptr<MujocoEnv> env(new MujocoEnv(std::move(task), std::move(model), std::move(callbacks)));

  // the callbacks must produce the declared sizes (checked once on qpos0 and a sample goal)
  mj_forward(env->model_.get(), env->data_.get());
  Eigen::VectorXd observation = Eigen::VectorXd::Zero(env->spec_.observation_dim);
  env->callbacks_.observe(*env->model_, *env->data_, &observation);
  if (observation.size() != env->spec_.observation_dim) {
    problems.push_back(fmt::format("observe resized the observation to {}, expected {}", observation.size(),
                                   env->spec_.observation_dim));
  }
  common::Rng rng(0);
  const Eigen::VectorXd goal = env->callbacks_.sample_goal(*env->model_, env->scratch_.get(), rng);
  if (goal.size() != env->spec_.goal_dim()) {
    problems.push_back(fmt::format("sample_goal returned size {}, expected {}", goal.size(), env->spec_.goal_dim()));
  } else if (!AllFinite(goal)) {
    problems.push_back("sample_goal returned a non-finite goal");
  }
  if (!problems.empty()) return InvalidArgumentError(fmt::format("{}: {}", where, JoinProblems(problems)));
  return env;
}

MujocoEnv::MujocoEnv(MujocoTask task, MjModelPtr model, MujocoTaskCallbacks callbacks)
    : task_(std::move(task)), callbacks_(std::move(callbacks)), model_(std::move(model)) {
  data_.reset(mj_makeData(model_.get()));
  scratch_.reset(mj_makeData(model_.get()));
  TDM_CHECK(data_ && scratch_, "mj_makeData failed for task {}", task_.name);

  spec_.name = task_.name;
  spec_.model_fingerprint = ModelFingerprint(*model_);
  spec_.observation_dim = task_.observation_dim;
  spec_.action_dim = model_->nu;
  spec_.horizon = task_.horizon;
  spec_.control_dt_s = model_->opt.timestep * task_.frame_skip;
  spec_.goal = task_.goal;
  spec_.stages = task_.stages;
  spec_.shaped_reward = task_.shaped_reward;
  spec_.observation_bound = task_.observation_bound;

  // normalised action -> ctrl
  ctrl_low_.resize(model_->nu);
  ctrl_high_.resize(model_->nu);
  for (int i = 0; i < model_->nu; ++i) {
    ctrl_low_[i] = model_->actuator_ctrlrange[2 * i];
    ctrl_high_[i] = model_->actuator_ctrlrange[2 * i + 1];
  }
  ctrl_mid_ = 0.5 * (ctrl_low_ + ctrl_high_);
  ctrl_half_range_ = 0.5 * (ctrl_high_ - ctrl_low_);

  goal_ = Eigen::VectorXd::Zero(spec_.goal_dim());
}

MujocoEnv::~MujocoEnv() = default;

Result<Eigen::VectorXd> MujocoEnv::Reset(uint64_t seed) {
  mjModel* m = model_.get();
  mjData* d = data_.get();
  episode_running_ = false;
  steps_ = 0;

  // initial state from the task's reset distribution
  mj_resetData(m, d);
  common::Rng rng(seed);
  callbacks_.reset(*m, rng, d);
  if (callbacks_.show_goal) callbacks_.show_goal(*m, goal_, d);
  mj_forward(m, d);

  // the reset state must be one MuJoCo accepts (mj_forward does not check qpos/qvel itself)
  for (int i = 0; i < m->nq; ++i) {
    if (mju_isBad(d->qpos[i])) {
      return FailedPreconditionError(fmt::format("MujocoEnv::Reset(task={}, seed={}): qpos[{}] is {}, expected finite",
                                                 spec_.name, seed, i, d->qpos[i]));
    }
  }
  for (int i = 0; i < m->nv; ++i) {
    if (mju_isBad(d->qvel[i])) {
      return FailedPreconditionError(fmt::format("MujocoEnv::Reset(task={}, seed={}): qvel[{}] is {}, expected finite",
                                                 spec_.name, seed, i, d->qvel[i]));
    }
  }
  for (int i = 0; i < mjNWARNING; ++i) {
    if (d->warning[i].number > 0) {
      return FailedPreconditionError(
          fmt::format("MujocoEnv::Reset(task={}, seed={}): MuJoCo warning {} ({}) after reset", spec_.name, seed,
                      WarningName(i), mju_warningText(i, d->warning[i].lastinfo)));
    }
  }
  Eigen::VectorXd observation = Observe();
  if (!AllFinite(observation)) {
    return FailedPreconditionError(
        fmt::format("MujocoEnv::Reset(task={}, seed={}): the first observation is not finite", spec_.name, seed));
  }
  episode_running_ = true;
  return observation;
}

Result<StepResult> MujocoEnv::Step(const Eigen::VectorXd& action) {
  mjModel* m = model_.get();
  mjData* d = data_.get();

  // preconditions and input: reject before touching the state
  if (!episode_running_) {
    return FailedPreconditionError(
        fmt::format("MujocoEnv::Step(task={}): no episode is running (steps={}); call Reset first (after construction "
                    "or after a step that returned truncated)",
                    spec_.name, steps_));
  }
  TDM_RETURN_IF_ERROR(ValidateAction(spec_, action, fmt::format("MujocoEnv::Step(task={})", spec_.name)));

  // normalised action -> ctrl
  for (int i = 0; i < m->nu; ++i) d->ctrl[i] = ctrl_mid_[i] + ctrl_half_range_[i] * std::clamp(action[i], -1.0, 1.0);

  // simulate, watching MuJoCo's warning counters (a changed counter means it reset mjData)
  int before[mjNWARNING];
  for (int i = 0; i < mjNWARNING; ++i) before[i] = d->warning[i].number;
  std::string reason;
  for (int k = 0; k < task_.frame_skip && reason.empty(); ++k) {
    const double time_before = d->time;
    mj_step(m, d);
    reason = WarningReason(before, time_before);
  }

  // positions after mj_step are one substep stale: refresh kinematics and COMs
  mj_kinematics(m, d);
  mj_comPos(m, d);
  ++steps_;

  StepResult result;
  result.observation = Observe();
  const bool finite = AllFinite(result.observation);
  if (reason.empty() && !finite) reason = "sim_nonfinite";
  if (reason.empty() && callbacks_.terminal && callbacks_.terminal(*m, *d, result.observation, goal_)) {
    result.terminated = true;
    episode_running_ = false;
  }
  if (reason.empty() && !result.terminated && steps_ >= spec_.horizon) reason = "time_limit";
  // the task's own reward: its shaped reward where it has one, else minus the metric
  result.reward = !finite                       ? 0.0
                  : spec_.shaped_reward.enabled ? common::ShapedRewardOf(spec_, result.observation, goal_)
                                                : -FinalDistance(result.observation, goal_);
  if (!reason.empty()) {
    result.truncated = true;
    result.truncation_reason = reason;
    episode_running_ = false;
    if (reason != "time_limit") {
      common::Logger("mujoco")->debug("MujocoEnv::Step(task={}): truncated at step {}: {}", spec_.name, steps_, reason);
    }
  }
  return result;
}

std::string MujocoEnv::WarningReason(const int (&before)[mjNWARNING], double time_before) const {
  const mjData* d = data_.get();
  bool changed = !(d->time > time_before);  // only mj_resetData moves time backwards
  for (int i = 0; i < mjNWARNING; ++i) changed = changed || d->warning[i].number != before[i];
  if (!changed) return "";
  // a counter that rose names the warning; after an in-step reset all counters restart from
  // zero, so a counter that equals its old value may still be the one that fired
  for (int i = 0; i < mjNWARNING; ++i) {
    if (d->warning[i].number > before[i]) return WarningName(i);
  }
  for (int i = 0; i < mjNWARNING; ++i) {
    if (d->warning[i].number > 0) return WarningName(i);
  }
  return "sim_reset";
}

Eigen::VectorXd MujocoEnv::SampleGoal(common::Rng& rng) const {
  Eigen::VectorXd goal = callbacks_.sample_goal(*model_, scratch_.get(), rng);
  TDM_CHECK(goal.size() == spec_.goal_dim(), "task {}: sample_goal returned size {}, expected {}", spec_.name,
            goal.size(), spec_.goal_dim());
  return goal;
}

void MujocoEnv::SetGoal(const Eigen::VectorXd& goal) {
  TDM_CHECK(goal.size() == spec_.goal_dim(), "MujocoEnv::SetGoal(task={}): goal has size {}, expected {}", spec_.name,
            goal.size(), spec_.goal_dim());
  TDM_CHECK(AllFinite(goal), "MujocoEnv::SetGoal(task={}): goal is not finite", spec_.name);
  goal_ = goal;
  // markers: mocap positions take effect through kinematics (harmless to the dynamics)
  if (callbacks_.show_goal) {
    callbacks_.show_goal(*model_, goal_, data_.get());
    mj_kinematics(model_.get(), data_.get());
    mj_comPos(model_.get(), data_.get());
  }
}

double MujocoEnv::FinalDistance(const Eigen::VectorXd& observation, const Eigen::VectorXd& goal) const {
  TDM_CHECK(observation.size() == spec_.observation_dim, "FinalDistance(task={}): observation size {}, expected {}",
            spec_.name, observation.size(), spec_.observation_dim);
  TDM_CHECK(goal.size() == spec_.goal_dim(), "FinalDistance(task={}): goal size {}, expected {}", spec_.name,
            goal.size(), spec_.goal_dim());
  return common::MetricDistance(spec_.goal, GoalOf(observation), goal);
}

Eigen::VectorXd MujocoEnv::Observe() const {
  Eigen::VectorXd observation = Eigen::VectorXd::Zero(spec_.observation_dim);
  callbacks_.observe(*model_, *data_, &observation);
  TDM_CHECK(observation.size() == spec_.observation_dim, "task {}: observe resized the observation to {}, expected {}",
            spec_.name, observation.size(), spec_.observation_dim);
  return observation;
}

}  // namespace tdm::actor
