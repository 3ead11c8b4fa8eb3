// Actor stepping speed on reacher7dof: env steps/s of the rollout loop (RolloutWorker::Step
// with the reacher policy and OU noise) beside a raw loop of MujocoEnv::Step with a fixed
// action, and raw mj_step/s on the same model, in one process and one command.
//
//   tdm_actor_bench [--config deploy/configs/reacher7dof.pbtxt] [--seconds 2] [--repeats 5]
//                   [--action 0.1] [--only rollout]     (--only: one loop, for perf record)
// Prints one line per loop (median, min, max over repeats) and the ratio rollout / raw.
//
// Loops (each repeat runs them back to back, so all see the same machine load):
//   mj_step     mj_step on a fresh mjData of the env's own model; the env step is
//               frame_skip (5) of them. The physics floor.
//   env_raw     MujocoEnv::Step(fixed action), Reset on each time limit (horizon 100); a
//               Reset draws its start state as in a rollout. The baseline the issue names.
//               MuJoCo's cost depends on the motion (a fixed 0.1 drives the arm into its
//               joint limits, 0 leaves it still), so the ratio depends on the constant.
//   env_replay  MujocoEnv::Step replaying the actions the rollout loop itself took (50
//               episodes recorded first), Reset on each time limit: the same physics work
//               as the rollout without the policy, noise and bookkeeping.
//   rollout     RolloutWorker::Step(policy): Policy::Act (one sample through 35 -> 300 ->
//               300 -> 7, ReLU, tanh, weights rlkit-initialised from the config seed), OU
//               noise from the config, MujocoEnv::Step, the episode's copies of
//               observations and actions, and at each episode end Reset + SampleGoal +
//               Episode assembly (what an actor hands to the publisher).
//   policy_act  Policy::Act alone on a fixed (s, g, tau), for attribution.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "actor/mujoco/mujoco_env.h"
#include "actor/mujoco/tasks.h"
#include "actor/policy.h"
#include "actor/rollout.h"
#include "bench_flags.h"
#include "common/mlp.h"
#include "common/proto/config_io.h"
#include "common/rng.h"

namespace {

using Clock = std::chrono::steady_clock;
namespace common = tdm::common;
namespace actor = tdm::actor;

struct Stats {
  double median = 0, min = 0, max = 0;
};

Stats Summarise(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return Stats{v[v.size() / 2], v.front(), v.back()};
}

// rate of `f` (units of work per call) over `seconds`
template <typename F>
double Rate(F&& f, double seconds) {
  const auto start = Clock::now();
  int64_t n = 0;
  double elapsed = 0;
  while (elapsed < seconds) {
    for (int i = 0; i < 50; ++i, ++n) f();
    elapsed = std::chrono::duration<double>(Clock::now() - start).count();
  }
  return static_cast<double>(n) / elapsed;
}

std::unique_ptr<actor::MujocoEnv> MakeEnv(const common::ExperimentConfig& config) {
  auto env = actor::MakeTask(config.task);
  if (!env.ok()) {
    std::fprintf(stderr, "%s\n", env.status().ToString().c_str());
    std::exit(2);
  }
  return std::move(env).value();
}

void Check(const tdm::Status& status, const char* where) {
  if (!status.ok()) {
    std::fprintf(stderr, "%s: %s\n", where, status.ToString().c_str());
    std::exit(1);
  }
}

}  // namespace

int main(int argc, char** argv) {
  auto parsed = tdm::bench::BenchFlags::Parse(
      argc, argv, "tdm_actor_bench", "Actor-side loops per second: mj_step, the env, replayed actions, rollouts.",
      {{"--config", "the experiment config whose task and policy are measured",
        std::string(TDM_SOURCE_DIR) + "/deploy/configs/reacher7dof.pbtxt"},
       {"--seconds", "timed burst per repeat [s]", "2"},
       {"--repeats", "repeats (the median is kept)", "5"},
       {"--action", "the fixed normalised action of the raw loops", "0.1"},
       {"--only", "profiling: run just this loop (mj_step, env_raw, env_replay, rollout, policy_act)", ""}});
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const tdm::bench::BenchFlags& flags = std::get<tdm::bench::BenchFlags>(parsed);
  const std::string config_path = flags.Text("--config");
  const double seconds = flags.Number("--seconds", 1e-3, 3600);
  const int repeats = static_cast<int>(flags.Int("--repeats", 1, 10000));
  const double fixed_action = flags.Number("--action", -1, 1);
  const std::string only = flags.Text("--only");
  actor::InstallMujocoLogHandlers();
  auto loaded = common::LoadConfigFile(config_path, {}, actor::TaskNames());
  if (!loaded.ok()) {
    std::fprintf(stderr, "%s\n", loaded.status().ToString().c_str());
    return 2;
  }
  const common::ExperimentConfig config = *loaded;

  // raw: env steps with a fixed action
  auto raw_env = MakeEnv(config);
  const common::EnvSpec spec = raw_env->spec();
  const Eigen::VectorXd action = Eigen::VectorXd::Constant(spec.action_dim, fixed_action);
  uint64_t seed = 1;
  Check(raw_env->Reset(seed++).status(), "Reset");
  auto raw_step = [&] {
    auto step = raw_env->Step(action);
    Check(step.status(), "MujocoEnv::Step");
    if (step->truncated) Check(raw_env->Reset(seed++).status(), "Reset");
  };

  // raw mj_step on the same model
  actor::MjDataPtr data(mj_makeData(raw_env->model()));
  mj_forward(raw_env->model(), data.get());
  // the ctrl the raw loop's fixed action maps to (MujocoEnv's ctrlrange map)
  for (int i = 0; i < raw_env->model()->nu; ++i) {
    data->ctrl[i] = 0.5 * (raw_env->ctrl_low()[i] + raw_env->ctrl_high()[i]) +
                    0.5 * (raw_env->ctrl_high()[i] - raw_env->ctrl_low()[i]) * fixed_action;
  }
  int64_t mj_steps = 0;
  auto mj = [&] {
    mj_step(raw_env->model(), data.get());
    if (++mj_steps % 500 == 0) {  // one episode's worth, then start over (ctrl kept)
      std::vector<double> ctrl(data->ctrl, data->ctrl + raw_env->model()->nu);
      mj_resetData(raw_env->model(), data.get());
      std::copy(ctrl.begin(), ctrl.end(), data->ctrl);
    }
  };

  // the rollout loop: policy + OU noise + env
  auto rollout_env = MakeEnv(config);
  common::Mlp net(common::MlpShape{spec.observation_dim + spec.goal_dim() + 1, config.policy.hidden, spec.action_dim,
                                   config.policy.activation, common::OutputActivation::kTanh});
  common::Rng init(config.seed);
  net.InitRlkit(init);
  actor::Policy policy(spec, net);
  actor::RolloutWorker worker(rollout_env.get(), config.exploration, config.relabel.tau_max, /*seed=*/7);
  int64_t episodes = 0;
  auto rollout = [&] {
    auto outcome = worker.Step(policy);
    Check(outcome.status(), "RolloutWorker::Step");
    if (outcome->episode.has_value()) ++episodes;
  };

  // the rollout's own actions, recorded over 50 episodes, for a raw loop with the same physics
  std::vector<Eigen::VectorXd> recorded;
  while (episodes < 50) {
    auto outcome = worker.Step(policy);
    Check(outcome.status(), "RolloutWorker::Step");
    if (!outcome->episode.has_value()) continue;
    ++episodes;
    for (Eigen::Index t = 0; t < outcome->episode->actions.cols(); ++t)
      recorded.push_back(outcome->episode->actions.col(t));
  }
  episodes = 0;
  auto replay_env = MakeEnv(config);
  Check(replay_env->Reset(seed++).status(), "Reset");
  size_t replay_at = 0;
  auto replay_step = [&] {
    auto step = replay_env->Step(recorded[replay_at]);
    Check(step.status(), "MujocoEnv::Step");
    replay_at = (replay_at + 1) % recorded.size();
    if (step->truncated) Check(replay_env->Reset(seed++).status(), "Reset");
  };

  // one-sample inference alone
  const Eigen::VectorXd s = Eigen::VectorXd::Constant(spec.observation_dim, 0.1);
  const Eigen::VectorXd g = Eigen::VectorXd::Constant(spec.goal_dim(), -0.2);
  double sink = 0;
  auto act = [&] { sink += policy.Act(s, g, 7)[0]; };

  const int frame_skip = static_cast<int>(spec.control_dt_s / raw_env->model()->opt.timestep + 0.5);
  std::printf(
      "# tdm_actor_bench: %s (frame_skip %d, horizon %d), policy %d -> %d x %d -> %d (%lld params), "
      "OU theta %.2f sigma %.2f, %.1f s x %d repeats, fixed action %.2f\n",
      spec.name.c_str(), frame_skip, spec.horizon, net.shape().input_dim, static_cast<int>(config.policy.hidden.size()),
      config.policy.hidden.empty() ? 0 : config.policy.hidden[0], spec.action_dim,
      static_cast<long long>(net.num_params()), config.exploration.ou_theta, config.exploration.ou_sigma, seconds,
      repeats, fixed_action);

  if (!only.empty()) {
    // for perf: one loop for seconds x repeats
    double rate = 0;
    if (only == "mj_step")
      rate = Rate(mj, seconds * repeats);
    else if (only == "env_raw")
      rate = Rate(raw_step, seconds * repeats);
    else if (only == "env_replay")
      rate = Rate(replay_step, seconds * repeats);
    else if (only == "rollout")
      rate = Rate(rollout, seconds * repeats);
    else if (only == "policy_act")
      rate = Rate(act, seconds * repeats);
    else {
      std::fprintf(stderr, "unknown loop %s\n", only.c_str());
      return 2;
    }
    std::printf("%s %.0f /s\n", only.c_str(), rate);
    return sink == 12345.678 ? 1 : 0;
  }

  std::vector<double> mj_rates, raw_rates, replay_rates, rollout_rates, act_rates, ratios, replay_ratios;
  for (int r = 0; r < repeats; ++r) {
    mj_rates.push_back(Rate(mj, seconds));
    raw_rates.push_back(Rate(raw_step, seconds));
    replay_rates.push_back(Rate(replay_step, seconds));
    rollout_rates.push_back(Rate(rollout, seconds));
    act_rates.push_back(Rate(act, seconds / 2));
    ratios.push_back(rollout_rates.back() / raw_rates.back());
    replay_ratios.push_back(rollout_rates.back() / replay_rates.back());
  }
  const Stats mjs = Summarise(mj_rates), raw = Summarise(raw_rates), replay = Summarise(replay_rates),
              roll = Summarise(rollout_rates), acts = Summarise(act_rates), ratio = Summarise(ratios),
              replay_ratio = Summarise(replay_ratios);
  std::printf("mj_step     median=%.0f min=%.0f max=%.0f mj_steps/s (= %.0f env steps/s at frame_skip %d)\n",
              mjs.median, mjs.min, mjs.max, mjs.median / frame_skip, frame_skip);
  std::printf("env_raw     median=%.0f min=%.0f max=%.0f env_steps/s (%.2f us/step)\n", raw.median, raw.min, raw.max,
              1e6 / raw.median);
  std::printf("env_replay  median=%.0f min=%.0f max=%.0f env_steps/s (%.2f us/step; %zu recorded rollout actions)\n",
              replay.median, replay.min, replay.max, 1e6 / replay.median, recorded.size());
  std::printf("rollout     median=%.0f min=%.0f max=%.0f env_steps/s (%.2f us/step; %lld episodes)\n", roll.median,
              roll.min, roll.max, 1e6 / roll.median, static_cast<long long>(episodes));
  std::printf("policy_act  median=%.0f min=%.0f max=%.0f acts/s (%.2f us/act)\n", acts.median, acts.min, acts.max,
              1e6 / acts.median);
  std::printf("ratio rollout/env_raw median=%.3f min=%.3f max=%.3f (per-repeat pairs)\n", ratio.median, ratio.min,
              ratio.max);
  std::printf("ratio rollout/env_replay median=%.3f min=%.3f max=%.3f (per-repeat pairs)\n", replay_ratio.median,
              replay_ratio.min, replay_ratio.max);
  if (sink == 12345.678) std::printf(" ");  // keeps act() from being optimised away
  return 0;
}
