// tdm-eval: evaluates a trained run with any action source, so eq. 9 (direct), eq. 8
// (goal_sampling) and eq. 7 (multi_step), with or without CEM, are compared on the same
// episodes (same seeds: same start states and goals).
//   tdm-eval --run runs/reacher7dof [--modes direct,goal_sampling,multi_step,multi_step+cem]
//            [--episodes 10] [--seed 1] [--set planner.FIELD=VALUE]... [--budget-ms 0] [--trace FILE]
// Baseline runs evaluate too: a model-free baseline's (DDPG, HER, DDPG-sparse) with
// --modes direct (its policy), a model-based run's with --modes model_based (MPC through the
// dynamics model in its checkpoint). The weights are the run's checkpoint.pb: the end of the
// run, or its last episode boundary when the budget ended inside an episode (tdm-train).
// --trace writes one CSV row per step and mode: the goal-space features reached, the goal,
// the task metric, for stage tasks the stage the heuristic was in (1 reach, 2 push), and the
// whole observation after the step (obs_0...; the pusher's joint angles are obs_0-2).
// --video FILE.mp4 writes every evaluated episode (each mode in turn), one frame per env step
// at the task's control rate, drawn by MuJoCo offscreen (actor/mujoco/renderer.h: EGL, no
// display needed) with the goal markers, and encoded by ffmpeg.
// The planner settings are the run config's (planner { ... }) unless --set planner.* overrides
// them, with the config's own names and range checks; so is the evaluation's tau schedule
// (eval_control.rollout_tau_max, eval.tau_one_step_lag). They change no network; nothing else
// of the run may be set.
// A mode name may carry "+cem". Prints one line per mode:
//   mode=goal_sampling episodes=10 final_distance mean=0.0512 std=0.0213 plan_ms mean=14.2 fallbacks=0 wall_s=1.2
//     late_distance mean=0.0930  (one line; the distance over each episode's second half, progress.h)
// Exit codes: 0 done, 1 runtime failure, 2 bad arguments or run folder.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "actor/mujoco/mujoco_env.h"
#include "actor/mujoco/renderer.h"
#include "actor/mujoco/tasks.h"
#include "actor/policy.h"
#include "actor/rollout.h"
#include "apps/trained_run.h"
#include "apps/video_writer.h"
#include "common/log.h"
#include "common/plan_mode.h"
#include "common/proto/cli.h"
#include "common/proto/config_io.h"
#include "learner/run/eval_controller.h"
#include "planner/planner.h"
#include "planner/planning_controller.h"

namespace {

int Usage(const std::string& error) {
  std::fprintf(stderr, "tdm-eval: %s (see tdm-eval --help)\n", error.c_str());
  return 2;
}

std::vector<std::string> Split(const std::string& s) {
  std::vector<std::string> parts;
  std::stringstream in(s);
  for (std::string part; std::getline(in, part, ',');) {
    if (!part.empty()) parts.push_back(part);
  }
  return parts;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> overrides;  // --set planner.*=..., and the evaluation's tau schedule
  auto parsed = tdm::common::ParseFlags(
      argc, argv, "tdm-eval", "Evaluates a trained run folder under plan modes (eq. 9, eq. 8, eq. 7, ...).",
      {{"--run", "the run folder (config.pbtxt + checkpoint.pb); required", ""},
       {"--modes", "comma-separated plan modes, each may carry +cem", "direct,goal_sampling,multi_step,multi_step+cem"},
       {"--episodes", "evaluation episodes per mode, >= 1", "10"},
       {"--seed", "the episodes' seed (same seed: same start states and goals)", "1"},
       {"--budget-ms", "planning deadline per step [ms], >= 0; 0 = none", "0"},
       {"--trace", "write one CSV row per step and mode to this file", ""},
       {"--video", "write a video of the evaluated episodes to this file (.mp4; needs ffmpeg)", ""},
       {"--video-size", "the video's frame, WIDTHxHEIGHT (even, at most 640x480)", "480x360"}},
      nullptr, "", &overrides);
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const std::map<std::string, std::string>& flags = std::get<std::map<std::string, std::string>>(parsed);
  const std::string run = flags.at("--run"), modes = flags.at("--modes"), trace_path = flags.at("--trace");
  const auto episodes_flag = tdm::common::FlagIntegerIn(flags, "--episodes", 1, 1000000);
  const auto seed_flag = tdm::common::FlagUnsigned(flags, "--seed");
  const auto budget_ms_flag = tdm::common::FlagNumberIn(flags, "--budget-ms", 0, 1e9);
  for (const tdm::Status& status : {episodes_flag.status(), seed_flag.status(), budget_ms_flag.status()}) {
    if (!status.ok()) return Usage(status.message());
  }
  if (run.empty()) return Usage("--run is required");
  int video_width = 0, video_height = 0;
  const std::string video_path = flags.at("--video");
  if (std::sscanf(flags.at("--video-size").c_str(), "%dx%d", &video_width, &video_height) != 2) {
    return Usage(fmt::format("--video-size {}: expected WIDTHxHEIGHT, e.g. 480x360", flags.at("--video-size")));
  }
  // what changes how the episodes are acted, and no network: the planner's settings and the
  // evaluation's tau schedule
  constexpr const char* kEvalFields[] = {"eval_control.rollout_tau_max=", "eval.tau_one_step_lag="};
  for (const std::string& o : overrides) {
    bool allowed = o.rfind("planner.", 0) == 0;
    for (const char* field : kEvalFields) allowed = allowed || o.rfind(field, 0) == 0;
    if (!allowed) {
      return Usage(
          fmt::format("--set {}: tdm-eval takes planner.*, eval_control.rollout_tau_max and eval.tau_one_step_lag "
                      "only (anything else would change the run it evaluates)",
                      o));
    }
  }
  const int episodes = static_cast<int>(*episodes_flag);
  const uint64_t seed = *seed_flag;
  const double budget_ms = *budget_ms_flag;
  auto log = tdm::common::Logger("eval");

  auto loaded = tdm::apps::LoadTrainedRun(run);
  if (!loaded.ok()) {
    log->error("{}", loaded.status().ToString());
    return 2;
  }
  tdm::apps::TrainedRun& trained = *loaded;
  tdm::common::ExperimentConfig& config = trained.config;
  // the planner settings are the run's unless --set overrides them (they change no network),
  // through the config's own parser and checks
  if (!overrides.empty()) {
    auto overridden = tdm::common::ParseConfigText(tdm::common::ToText(config), overrides, tdm::actor::TaskNames(),
                                                   run + "/config.pbtxt");
    if (!overridden.ok()) return Usage(overridden.status().message());
    config.planner = overridden->planner;
    config.eval_control.rollout_tau_max = overridden->eval_control.rollout_tau_max;
    config.eval.tau_one_step_lag = overridden->eval.tau_one_step_lag;
  }
  tdm::actor::Env& env = *trained.env;
  const tdm::common::EnvSpec& spec = env.spec();
  const tdm::learner::TdmLearner& learner = *trained.learner;
  // a model-based run's checkpoint also holds its dynamics model
  const tdm::common::Algorithm algorithm = config.algorithm;
  const std::unique_ptr<tdm::learner::DynamicsLearner>& dynamics = trained.dynamics;
  const int64_t version = learner.counters().updates;
  tdm::actor::Policy policy(spec, learner.policy());
  (void)policy.SetParams(learner.policy().params(), version);

  std::ofstream trace;
  if (!trace_path.empty()) {
    trace.open(trace_path);
    if (!trace) return Usage(("cannot write --trace " + trace_path).c_str());
    trace << "mode,episode,step,tau,stage";
    for (int i = 0; i < spec.goal_dim(); ++i) trace << ",reached_" << i;
    for (int i = 0; i < spec.goal_dim(); ++i) trace << ",goal_" << i;
    trace << ",distance";
    for (int i = 0; i < spec.observation_dim; ++i) trace << ",obs_" << i;
    trace << '\n';
  }
  // the video: frames of the env's MuJoCo state after every step
  std::unique_ptr<tdm::actor::OffscreenRenderer> renderer;
  std::unique_ptr<tdm::apps::VideoWriter> video;
  auto* mujoco = dynamic_cast<tdm::actor::MujocoEnv*>(&env);
  if (!video_path.empty()) {
    if (mujoco == nullptr) return Usage("--video needs a MuJoCo task");
    tdm::actor::RenderOptions options = tdm::actor::RenderOptionsForTask(spec.name, mujoco->model());
    options.width = video_width;
    options.height = video_height;
    auto created = tdm::actor::OffscreenRenderer::Create(mujoco->model(), options);
    if (!created.ok() && created.status().code() == tdm::StatusCode::kInvalidArgument) {
      return Usage("--video-size: " + created.status().message());
    }
    if (!created.ok()) {
      log->error("--video: {}", created.status().ToString());
      return 1;
    }
    renderer = std::move(created).value();
    const double fps = std::clamp(1.0 / std::max(1e-3, spec.control_dt_s), 5.0, 60.0);
    auto opened = tdm::apps::VideoWriter::Open(video_path, options.width, options.height, fps);
    if (!opened.ok()) {
      log->error("{}", opened.status().ToString());
      return 1;
    }
    video = std::move(opened).value();
  }
  tdm::Status video_status;
  for (const std::string& name : Split(modes)) {
    const bool cem = name.size() > 4 && name.substr(name.size() - 4) == "+cem";
    auto mode = tdm::planner::ParsePlanMode(cem ? name.substr(0, name.size() - 4) : name);
    if (!mode.ok()) return Usage(mode.status().message().c_str());
    // the baselines: the model-free ones act with their policy (direct), the model-based one
    // plans through its dynamics model; the TDM modes need a TDM critic
    const bool tdm_run = algorithm == tdm::common::Algorithm::kTdm;
    const bool allowed =
        tdm_run ? *mode != tdm::planner::PlanMode::kModelBased
                : (dynamics ? *mode == tdm::planner::PlanMode::kModelBased : *mode == tdm::planner::PlanMode::kDirect);
    // a NORM critic (Q = -|f|) predicts no state, so no mode may plan through it
    const bool norm = config.critic_structure == tdm::common::CriticStructure::kNorm;
    if (tdm_run && norm && !tdm::common::ActsWithoutPredictedState(*mode)) {
      return Usage(fmt::format("mode {} cannot evaluate this run: its critic_structure is NORM, which predicts no "
                               "state (expected direct or pusher_stages)",
                               name)
                       .c_str());
    }
    if (!allowed) {
      return Usage(fmt::format("mode {} cannot evaluate this {} run (expected {})", name,
                               tdm_run ? "TDM" : (dynamics ? "model-based" : "model-free baseline"),
                               tdm_run ? "a TDM mode" : (dynamics ? "model_based" : "direct"))
                       .c_str());
    }
    auto planner = tdm::planner::Planner::CreateForRun(spec, config, seed * 7919 + 13);  // unused by baselines' direct
    if (!planner.ok()) {
      log->error("{}", planner.status().ToString());
      return 2;
    }
    if (dynamics) {
      auto model = tdm::learner::PlannerDynamics(spec, *dynamics);
      if (!model.ok()) {
        log->error("{}", model.status().ToString());
        return 2;
      }
      (*planner)->SetDynamics(std::move(model).value());
    } else if (tdm_run) {
      if (const tdm::Status s = (*planner)->SetTdmNetworks(learner.policy(), learner.critic(), version); !s.ok()) {
        log->error("{}", s.ToString());
        return 1;
      }
    }
    tdm::planner::PlanningControllerOptions options;
    options.mode = *mode;
    options.use_cem = cem;
    options.budget_ms = budget_ms;  // candidates and segments: the planner's (planner.*)
    tdm::planner::PlanningController controller(planner->get(), options, &policy);
    // a model-free baseline's direct mode is its policy alone (the planner needs a TDM critic)
    tdm::common::Controller& acting =
        (!tdm_run && !dynamics) ? static_cast<tdm::common::Controller&>(policy) : controller;
    tdm::common::Rng rng(seed);  // the same episodes for every mode
    const auto start = std::chrono::steady_clock::now();
    tdm::actor::EvalObserver observer;
    if (trace.is_open() || video) {
      observer = [&](const tdm::actor::EvalStep& step) {
        if (video && video_status.ok()) {
          auto frame = renderer->Render(mujoco->data());
          video_status = frame.ok() ? video->Write(*frame) : frame.status();
        }
        if (!trace.is_open()) return;
        const Eigen::VectorXd reached = env.GoalOf(*step.next_observation);
        int stage = 0;  // of the state the action was chosen in
        if (spec.stages.enabled) stage = tdm::common::StageOneEnded(spec.stages, env.GoalOf(*step.observation)) ? 2 : 1;
        trace << name << ',' << step.episode << ',' << step.step << ',' << step.tau << ',' << stage;
        for (int i = 0; i < reached.size(); ++i) trace << ',' << reached[i];
        for (int i = 0; i < step.goal->size(); ++i) trace << ',' << (*step.goal)[i];
        trace << ',' << tdm::common::MetricDistance(spec.goal, reached, *step.goal);
        for (int i = 0; i < step.next_observation->size(); ++i) trace << ',' << (*step.next_observation)[i];
        trace << '\n';
      };
    }
    auto result = tdm::actor::Evaluate(env, acting, episodes, tdm::common::RolloutTauMax(config, config.eval_control),
                                       rng, observer, config.eval.tau_one_step_lag);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (!result.ok()) {
      log->error("{}", result.status().ToString());
      return 1;
    }
    if (!video_status.ok()) {
      log->error("--video {}: {}", video_path, video_status.ToString());
      return 1;
    }
    const double plans = static_cast<double>(std::max<int64_t>(1, controller.plans()));
    std::printf(
        "mode=%s episodes=%d final_distance mean=%.4f std=%.4f plan_ms mean=%.2f fallbacks=%lld wall_s=%.1f "
        "late_distance mean=%.4f%s%s\n",
        name.c_str(), episodes, result->mean, result->stddev, controller.total_plan_ms() / plans,
        static_cast<long long>(controller.fallbacks()), wall, result->late_distance_mean,
        controller.last_error().empty() ? "" : " last_error=", controller.last_error().c_str());
    std::fflush(stdout);
  }
  if (video) {
    const int64_t frames = video->frames();
    if (const tdm::Status closed = video->Close(); !closed.ok()) {
      log->error("--video {}: {}", video_path, closed.ToString());
      return 1;
    }
    std::printf("video=%s frames=%lld size=%dx%d\n", video_path.c_str(), static_cast<long long>(frames),
                renderer->width(), renderer->height());
  }
  return 0;
}
