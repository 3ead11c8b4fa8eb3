// _tdm: the C++ half of the Python package `tdm` (python/tdm/__init__.py wraps it).
//  - Bus: tdm's LCM bus with message authentication (LcmBus + AuthBus), with lcm-python's
//    method names (publish, subscribe, handle, handle_timeout) so scripts carry over.
//  - load_run(dir): a trained run folder; act() is the policy's action and f() the TDM's
//    predicted goal-space state f(s, a, g, tau), both batched over numpy rows.
//  - make_env(name): a task (the same MuJoCo models the actors step); Run.make_env() the one a
//    run trained on, with its config's task switches.
// Every error is a Python exception (ValueError for bad input, RuntimeError otherwise) with
// tdm's own message; nothing here aborts the interpreter.

#include <pybind11/functional.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <chrono>
#include <cstring>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <regex>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "actor/mujoco/mujoco_env.h"
#include "actor/mujoco/renderer.h"
#include "actor/mujoco/tasks.h"
#include "apps/trained_run.h"
#include "common/drop_counters.h"
#include "common/mlp.h"
#include "common/proto/config_io.h"
#include "common/rng.h"
#include "lcmtypes/auth_bus.h"
#include "lcmtypes/lcm_bus.h"

namespace py = pybind11;

namespace tdm::python {
namespace {

using RowMajor = Eigen::Matrix<float, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using Array = py::array_t<float, py::array::c_style | py::array::forcecast>;

[[noreturn]] void Throw(const Status& status) {
  if (status.code() == StatusCode::kInvalidArgument || status.code() == StatusCode::kNotFound) {
    throw py::value_error(status.ToString());
  }
  throw std::runtime_error(status.ToString());
}
template <typename T>
T Take(Result<T> result) {
  if (!result.ok()) Throw(result.status());
  return std::move(result).value();
}

// rows x cols float matrix from a 1-d (one row) or 2-d array; `what` names it in errors
Eigen::MatrixXf Columns(const Array& a, int cols, const char* what) {
  if (a.ndim() != 1 && a.ndim() != 2) {
    throw py::value_error(std::string(what) + ": expected a 1-d or 2-d array, got " + std::to_string(a.ndim()) + "-d");
  }
  const ssize_t rows = a.ndim() == 1 ? 1 : a.shape(0);
  const ssize_t width = a.ndim() == 1 ? a.shape(0) : a.shape(1);
  if (width != cols) {
    throw py::value_error(std::string(what) + ": rows of " + std::to_string(width) + " values, expected " +
                          std::to_string(cols));
  }
  Eigen::Map<const RowMajor> map(a.data(), rows, width);
  Eigen::MatrixXf out = map.transpose();  // one column per sample, as the networks take them
  if (!out.allFinite()) throw py::value_error(std::string(what) + ": a value is not finite");
  return out;
}

Array ToArray(const Eigen::MatrixXf& columns, bool one_row) {
  const RowMajor rows = columns.transpose();
  if (one_row) {
    Array out(rows.cols());
    std::copy(rows.data(), rows.data() + rows.size(), out.mutable_data());
    return out;
  }
  Array out({rows.rows(), rows.cols()});
  std::copy(rows.data(), rows.data() + rows.size(), out.mutable_data());
  return out;
}

py::dict SpecDict(const common::EnvSpec& spec) {
  py::dict d;
  d["name"] = spec.name;
  d["observation_dim"] = spec.observation_dim;
  d["action_dim"] = spec.action_dim;
  d["goal_dim"] = spec.goal_dim();
  d["horizon"] = spec.horizon;
  d["control_dt_s"] = spec.control_dt_s;
  d["goal_indices"] = spec.goal.indices;
  d["goal_weights"] = spec.goal.weights;
  d["observation_bound"] = spec.observation_bound;
  d["metric_dims"] = spec.goal.metric_dims;
  d["model_fingerprint"] = spec.model_fingerprint;
  if (spec.shaped_reward.enabled) {  // the task's own reward is shaped (pusher2d_shaped); absent otherwise
    py::dict shaped;
    shaped["hand_indices"] = spec.shaped_reward.hand_indices;
    shaped["object_dims"] = spec.shaped_reward.object_dims;
    shaped["threshold"] = spec.shaped_reward.threshold;
    shaped["bonus"] = spec.shaped_reward.bonus;
    d["shaped_reward"] = shaped;
  }
  return d;
}

// ---------------------------------------------------------------- Bus

// The Bus's subscriptions, shared with the Subscription objects handed out, so either may go first.
struct Registry {
  struct Entry {
    std::regex regex;
    std::function<void(const std::string&, py::bytes)> handler;
  };
  std::mutex mutex;
  std::map<int64_t, Entry> entries;
  int64_t next_id = 1;
};

class PySubscription {
 public:
  PySubscription(std::string channel, std::shared_ptr<Registry> registry)
      : channel_(std::move(channel)), registry_(std::move(registry)) {
    std::lock_guard<std::mutex> lock(registry_->mutex);
    id_ = registry_->next_id++;
  }
  int64_t id() const { return id_; }
  const std::string& channel() const { return channel_; }
  // no more calls to its handler; a second call does nothing
  void Unsubscribe() {
    std::lock_guard<std::mutex> lock(registry_->mutex);
    registry_->entries.erase(id_);
  }

 private:
  std::string channel_;
  std::shared_ptr<Registry> registry_;
  int64_t id_ = 0;
};

class PyBus {
 public:
  PyBus(const std::string& url, const std::optional<std::string>& key, const std::optional<std::string>& robot_key,
        bool insecure, const std::string& sender) {
    lcm_ = Take(wire::LcmBus::Create(url, &drops_));
    wire::AuthOptions options;
    options.insecure = insecure;
    if (key) {  // the run key (signs as the learner) or a role's key file (signs as that role)
      const wire::NodeKey node_key = Take(wire::ReadNodeKeyFile(*key));
      options.run_key = node_key.run_key;
      options.role_key = node_key.role_key;
      if (node_key.role_key) options.role = node_key.role_key->role;
    }
    if (robot_key) options.robot_key = Take(wire::ReadKeyFile(*robot_key));
    if (insecure && (key || robot_key))
      throw py::value_error("Bus: insecure=True with a key (expected one or the other)");
    if (!insecure && !key && !robot_key) {
      throw py::value_error(
          "Bus: no key (expected key=PATH to the run's run.key, or insecure=True for a run "
          "started with --insecure)");
    }
    auth_ = std::make_unique<wire::AuthBus>(lcm_.get(), options, sender, &drops_);
  }

  void Publish(const std::string& channel, const py::bytes& data) {
    const std::string s = data;
    const Status sent = auth_->Publish(channel, std::vector<uint8_t>(s.begin(), s.end()));
    if (!sent.ok()) Throw(sent);
  }
  // handler(channel: str, data: bytes), called from handle()/handle_timeout() only, for every
  // channel the regex `channel` matches whole, as lcm-python's (a plain name matches itself;
  // "TDM_STATS_.*" every node's stats). Returns a Subscription with unsubscribe(). Every
  // message is checked once, whatever number of subscriptions match it.
  std::shared_ptr<PySubscription> Subscribe(const std::string& channel,
                                            std::function<void(const std::string&, py::bytes)> handler) {
    std::regex regex;
    try {
      regex = std::regex(channel, std::regex::extended);
    } catch (const std::regex_error& e) {
      throw py::value_error("Bus.subscribe: '" + channel + "' is not a regex (" + e.what() + ")");
    }
    if (!listening_.active()) {
      // one raw subscription to every channel: each message is verified once (a second check of
      // the same bytes would be a replay) and handed to every subscription it matches
      listening_ = Take(lcm_->SubscribeRegex(
          ".*", [this](std::string_view ch, const uint8_t* d, size_t n) { Dispatch(std::string(ch), d, n); }));
    }
    auto subscription = std::make_shared<PySubscription>(channel, registry_);
    std::lock_guard<std::mutex> lock(registry_->mutex);
    registry_->entries[subscription->id()] = Registry::Entry{std::move(regex), std::move(handler)};
    return subscription;
  }
  // lcm-python: > 0 when messages were handled, 0 on timeout
  int HandleTimeout(int timeout_ms) {
    Result<int> handled = 0;
    {
      py::gil_scoped_release release;
      handled = auth_->HandleFor(std::chrono::milliseconds(std::max(0, timeout_ms)));
    }
    if (!handled.ok()) Throw(handled.status());
    return *handled;
  }
  void Handle() {
    while (HandleTimeout(100) == 0) {
      if (PyErr_CheckSignals() != 0) throw py::error_already_set();
    }
  }
  std::string url() const { return lcm_->url(); }
  std::map<std::string, int64_t> Drops() const {
    std::map<std::string, int64_t> out;
    for (const auto& entry : drops_.Snapshot()) out[entry.channel + "/" + entry.reason] = entry.count;
    return out;
  }

 private:
  common::DropCounters drops_;  // outlives both buses (declared first)
  std::unique_ptr<wire::LcmBus> lcm_;
  std::unique_ptr<wire::AuthBus> auth_;
  std::shared_ptr<Registry> registry_ = std::make_shared<Registry>();
  common::Subscription listening_;  // the one raw subscription to every channel (ends first)

  // on HandleFor's thread, the GIL released
  void Dispatch(const std::string& channel, const uint8_t* data, size_t size) {
    std::vector<std::function<void(const std::string&, py::bytes)>> matching;
    {
      std::lock_guard<std::mutex> lock(registry_->mutex);
      for (const auto& [id, entry] : registry_->entries) {
        if (std::regex_match(channel, entry.regex)) matching.push_back(entry.handler);
      }
    }
    if (matching.empty()) return;  // a channel nobody asked for: not even checked
    size_t body = size;
    if (!auth_->insecure()) {
      const std::optional<size_t> verified = auth_->VerifiedBody(channel, data, size);
      if (!verified) return;  // counted in drops()
      body = *verified;
    }
    py::gil_scoped_acquire gil;
    for (const auto& handler : matching) handler(channel, py::bytes(reinterpret_cast<const char*>(data), body));
  }
};

// ---------------------------------------------------------------- Run

class PyEnv;

class PyRun {
 public:
  explicit PyRun(const std::string& dir) : dir_(dir) {
    run_ = Take(apps::LoadTrainedRun(dir));  // as tdm-eval loads it
    const int g = spec().goal_dim();
    inverse_scale_.resize(g);
    for (int j = 0; j < g; ++j) {
      const double s = run_.config.optim.reward_scale * spec().goal.weights[j];
      inverse_scale_[j] = s > 0 ? static_cast<float>(1.0 / s) : 0.0f;
    }
  }

  // a = pi(s, g, tau): rows of observations and goals, tau one int or one per row
  Array Act(const Array& obs, const Array& goal, const py::object& tau) {
    const bool one = obs.ndim() == 1;
    const Eigen::MatrixXf s = Columns(obs, spec().observation_dim, "obs");
    const Eigen::MatrixXf g = Columns(goal, spec().goal_dim(), "goal");
    const int n = static_cast<int>(s.cols());
    if (g.cols() != n)
      throw py::value_error("goal: " + std::to_string(g.cols()) + " rows, expected " + std::to_string(n));
    Eigen::MatrixXf in(spec().observation_dim + spec().goal_dim() + 1, n);
    in.topRows(spec().observation_dim) = s;
    in.middleRows(spec().observation_dim, spec().goal_dim()) = g;
    in.bottomRows(1) = Taus(tau, n);
    common::Forward(run_.learner->policy(), in, &policy_ws_);
    return ToArray(policy_ws_.output(), one);
  }

  // f(s, a, g, tau): the goal-space state the TDM predicts tau steps on (vectorized critics; a
  // NORM critic's f is no state)
  Array F(const Array& obs, const Array& action, const Array& goal, const py::object& tau) {
    if (run_.config.algorithm != common::Algorithm::kTdm ||
        run_.config.critic_structure != common::CriticStructure::kVectorized) {
      throw py::value_error("f: this run's critic predicts no state (algorithm " +
                            common::AlgorithmName(run_.config.algorithm) + ", critic_structure " +
                            common::CriticStructureName(run_.config.critic_structure) +
                            "; expected TDM with VECTORIZED)");
    }
    const bool one = obs.ndim() == 1;
    const Eigen::MatrixXf s = Columns(obs, spec().observation_dim, "obs");
    const Eigen::MatrixXf a = Columns(action, spec().action_dim, "action");
    const Eigen::MatrixXf g = Columns(goal, spec().goal_dim(), "goal");
    const int n = static_cast<int>(s.cols());
    if (a.cols() != n || g.cols() != n) throw py::value_error("obs, action and goal must have the same number of rows");
    const int o = spec().observation_dim, ad = spec().action_dim, gd = spec().goal_dim();
    Eigen::MatrixXf in(o + ad + gd + 1, n);
    in.topRows(o) = s;
    in.middleRows(o, ad) = a;
    in.middleRows(o + ad, gd) = g;
    in.bottomRows(1) = Taus(tau, n);
    common::Forward(run_.learner->critic(), in, &critic_ws_);
    // as the planner reads it (planner/tdm_evaluator.cc): p = g + (f - g) / (scale w)
    const Eigen::MatrixXf p = g + ((critic_ws_.output() - g).array().colwise() * inverse_scale_.array()).matrix();
    return ToArray(p, one);
  }

  py::dict spec_dict() const { return SpecDict(spec()); }
  std::string algorithm() const { return common::AlgorithmName(run_.config.algorithm); }
  int tau_max() const { return common::RolloutTauMax(run_.config, run_.config.eval_control); }
  int64_t updates() const { return run_.learner->counters().updates; }
  int64_t env_steps() const { return run_.extras.env_steps; }
  std::string config_text() const { return common::ToText(run_.config); }
  // the task this run trained on, with its config's task switches (horizon, palm, ant COM)
  PyEnv MakeEnv() const;

 private:
  // the loaded run's, read where they are kept
  const common::EnvSpec& spec() const { return run_.env->spec(); }

  Eigen::RowVectorXf Taus(const py::object& tau, int n) const {
    Eigen::RowVectorXf t(n);
    if (py::isinstance<py::int_>(tau) || py::isinstance<py::float_>(tau)) {
      t.setConstant(tau.cast<float>());
    } else {
      const Array a = tau.cast<Array>();
      if (a.ndim() != 1 || a.shape(0) != n)
        throw py::value_error("tau: one value, or one per row (" + std::to_string(n) + ")");
      for (int i = 0; i < n; ++i) t[i] = a.data()[i];
    }
    if (!t.allFinite() || (t.array() < 0).any()) throw py::value_error("tau: expected finite values >= 0");
    return t;
  }

  std::string dir_;
  apps::TrainedRun run_;
  Eigen::VectorXf inverse_scale_;
  common::MlpWorkspace policy_ws_, critic_ws_;
};

// ---------------------------------------------------------------- Env

class PyEnv {
 public:
  PyEnv(const std::string& name, int horizon, bool palm_hits_arm, bool ant_whole_body_com)
      : PyEnv(TaskOf(name, horizon, palm_hits_arm, ant_whole_body_com)) {}
  explicit PyEnv(const common::TaskConfig& task) {
    actor::InstallMujocoLogHandlers();
    env_ = Take(actor::MakeTask(task));
  }
  Array Reset(uint64_t seed) {
    const Eigen::VectorXd obs = Take(env_->Reset(seed));
    return ToArray(obs.cast<float>(), true);
  }
  py::tuple Step(const Array& action) {
    const Eigen::MatrixXf a = Columns(action, env_->spec().action_dim, "action");
    if (a.cols() != 1) throw py::value_error("action: one action, expected a 1-d array");
    const actor::StepResult r = Take(env_->Step(a.col(0).cast<double>()));
    py::dict info;
    info["truncation_reason"] = r.truncation_reason;
    return py::make_tuple(ToArray(r.observation.cast<float>(), true), r.reward, r.terminated, r.truncated, info);
  }
  Array SampleGoal(uint64_t seed) const {
    common::Rng rng(seed);
    return ToArray(env_->SampleGoal(rng).cast<float>(), true);
  }
  void SetGoal(const Array& goal) {
    const Eigen::MatrixXf g = Columns(goal, env_->spec().goal_dim(), "goal");
    env_->SetGoal(g.col(0).cast<double>());
  }
  Array goal() const { return ToArray(env_->goal().cast<float>(), true); }
  double FinalDistance(const Array& obs, const Array& goal) const {
    const Eigen::MatrixXf s = Columns(obs, env_->spec().observation_dim, "obs");
    const Eigen::MatrixXf g = Columns(goal, env_->spec().goal_dim(), "goal");
    return env_->FinalDistance(s.col(0).cast<double>(), g.col(0).cast<double>());
  }
  py::dict spec() const { return SpecDict(env_->spec()); }
  // The current state drawn by MuJoCo offscreen (EGL): height x width x 3 uint8, top row first.
  py::array_t<uint8_t> Render(int width, int height) {
    if (!renderer_ || renderer_->width() != width || renderer_->height() != height) {
      renderer_.reset();
      actor::RenderOptions options = actor::RenderOptionsForTask(env_->spec().name, env_->model());
      options.width = width;
      options.height = height;
      renderer_ = Take(actor::OffscreenRenderer::Create(env_->model(), options));
    }
    const std::vector<uint8_t> frame = Take(renderer_->Render(env_->data()));
    py::array_t<uint8_t> out({height, width, 3});
    std::memcpy(out.mutable_data(), frame.data(), frame.size());
    return out;
  }

 private:
  static common::TaskConfig TaskOf(const std::string& name, int horizon, bool palm_hits_arm, bool ant_whole_body_com) {
    common::TaskConfig task;
    task.name = name;
    task.horizon = horizon;
    task.palm_hits_arm = palm_hits_arm;
    task.ant_whole_body_com = ant_whole_body_com;
    return task;
  }

  std::unique_ptr<actor::MujocoEnv> env_;
  std::unique_ptr<actor::OffscreenRenderer> renderer_;  // made at the first render
};

PyEnv PyRun::MakeEnv() const { return PyEnv(run_.config.task); }

}  // namespace
}  // namespace tdm::python

PYBIND11_MODULE(_tdm, m) {
  using namespace tdm::python;
  m.doc() = "tdm's C++ core: the signed LCM bus, trained runs and tasks";
  m.attr("__version__") = TDM_VERSION;
  py::class_<PySubscription, std::shared_ptr<PySubscription>>(m, "Subscription",
                                                              "what Bus.subscribe returns; unsubscribe() ends it")
      .def("unsubscribe", &PySubscription::Unsubscribe)
      .def_property_readonly("channel", &PySubscription::channel);
  py::class_<PyBus>(m, "Bus", "tdm's LCM bus; every message signed and checked with the run's key")
      .def(py::init<const std::string&, const std::optional<std::string>&, const std::optional<std::string>&, bool,
                    const std::string&>(),
           py::arg("url") = "", py::arg("key") = py::none(), py::arg("robot_key") = py::none(),
           py::arg("insecure") = false, py::arg("sender") = "python")
      .def("publish", &PyBus::Publish, py::arg("channel"), py::arg("data"))
      .def("subscribe", &PyBus::Subscribe, py::arg("channel"), py::arg("handler"),
           "handler(channel, data) for every channel the regex matches whole; returns a Subscription")
      .def("handle_timeout", &PyBus::HandleTimeout, py::arg("timeout_ms"))
      .def("handle", &PyBus::Handle)
      .def_property_readonly("url", &PyBus::url)
      .def("drops", &PyBus::Drops, "messages refused so far, by 'CHANNEL/reason'");
  py::class_<PyRun>(m, "Run", "a trained run folder (config.pbtxt + checkpoint.pb)")
      .def(py::init<const std::string&>(), py::arg("dir"))
      .def("act", &PyRun::Act, py::arg("obs"), py::arg("goal"), py::arg("tau"))
      .def("f", &PyRun::F, py::arg("obs"), py::arg("action"), py::arg("goal"), py::arg("tau"))
      .def_property_readonly("spec", &PyRun::spec_dict)
      .def_property_readonly("algorithm", &PyRun::algorithm)
      .def_property_readonly("tau_max", &PyRun::tau_max)
      .def_property_readonly("updates", &PyRun::updates)
      .def_property_readonly("env_steps", &PyRun::env_steps)
      .def_property_readonly("config_text", &PyRun::config_text)
      .def("make_env", &PyRun::MakeEnv, "the task this run trained on, with its config's task switches");
  py::class_<PyEnv>(m, "Env", "a tdm task on MuJoCo")
      .def(py::init<const std::string&, int, bool, bool>(), py::arg("name"), py::arg("horizon") = 0,
           py::arg("palm_hits_arm") = false, py::arg("ant_whole_body_com") = false,
           "a task by name; the switches are the config's task fields (a run's own: Run.make_env())")
      .def("reset", &PyEnv::Reset, py::arg("seed"))
      .def("step", &PyEnv::Step, py::arg("action"))
      .def("sample_goal", &PyEnv::SampleGoal, py::arg("seed"))
      .def("set_goal", &PyEnv::SetGoal, py::arg("goal"))
      .def_property_readonly("goal", &PyEnv::goal)
      .def("final_distance", &PyEnv::FinalDistance, py::arg("obs"), py::arg("goal"))
      .def_property_readonly("spec", &PyEnv::spec)
      .def("render", &PyEnv::Render, py::arg("width") = 480, py::arg("height") = 360,
           "the current state drawn offscreen (MuJoCo on EGL): height x width x 3 uint8");
  m.def("task_names", [] { return tdm::actor::TaskNames(); });
}
