#include "apps/trainer.h"

#include <chrono>
#include <filesystem>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "actor/uniform_controller.h"
#include "common/log.h"
#include "common/proto/config_io.h"

namespace tdm::apps {
namespace {

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

Trainer::Trainer(const common::ExperimentConfig& config, std::unique_ptr<actor::Env> env)
    : config_(config), env_(std::move(env)) {}

Result<std::unique_ptr<Trainer>> Trainer::Create(const common::ExperimentConfig& config, std::string config_text,
                                                 std::unique_ptr<actor::Env> env,
                                                 std::unique_ptr<actor::Env> eval_env) {
  if (env == nullptr || eval_env == nullptr)
    return InvalidArgumentError("Trainer::Create: env and eval_env are required");
  if (config.control.use_planner_service) {
    return InvalidArgumentError(
        "control.use_planner_service: tdm-train plans in process (set it false); the "
        "planner service runs with tdm-run or tdm-planner beside tdm-actor");
  }
  std::unique_ptr<Trainer> trainer(new Trainer(config, std::move(env)));
  const common::EnvSpec& spec = trainer->env_->spec();
  learner::TrainingRunOptions options;
  options.run_dir = (std::filesystem::path(config.run.output_dir) / config.run.name).string();
  options.config_text = std::move(config_text);
  options.log_name = "train";
  TDM_ASSIGN_OR_RETURN(trainer->run_, learner::TrainingRun::Create(config, spec, options, std::move(eval_env)));
  trainer->policy_ = std::make_unique<actor::Policy>(spec, trainer->run_->tdm().policy());
  if (config.control.mode != common::PlanMode::kDirect) {
    // exploration through an in-process planner (e.g. the pusher's stage heuristic), over
    // what is trained (the TDM networks, or the dynamics model once it has its normalisation)
    TDM_ASSIGN_OR_RETURN(trainer->explore_planner_, planner::Planner::CreateForRun(spec, config, config.seed + 31));
    if (trainer->run_->trained().ready()) TDM_RETURN_IF_ERROR(trainer->InstallNetworks());
    trainer->explore_controller_ = std::make_unique<planner::PlanningController>(
        trainer->explore_planner_.get(), planner::PlanningControllerOptionsFromConfig(config.control),
        trainer->policy_.get());
  }
  trainer->worker_ = std::make_unique<actor::RolloutWorker>(trainer->env_.get(), config.exploration,
                                                            common::RolloutTauMax(config, config.control),
                                                            trainer->run_->rollout_seed());
  return trainer;
}

void Trainer::Store(const common::Episode& episode) {
  const Status added = run_->AddEpisode(episode);
  if (!added.ok()) common::Logger("train")->warn("episode rejected by the replay buffer: {}", added.ToString());
}

Status Trainer::CollectNormalizationEpisodes() {
  actor::UniformController uniform(env_->spec().action_dim, config_.seed * 7919 + 17);
  while (worker_->counters().episodes < run_->trained().normalization_episodes() &&
         worker_->counters().env_steps < config_.run.env_steps) {
    TDM_ASSIGN_OR_RETURN(actor::StepOutcome outcome, worker_->Step(uniform));
    if (outcome.episode.has_value()) Store(*outcome.episode);
  }
  // from what was stored, also when the budget ended first
  TDM_RETURN_IF_ERROR(run_->Normalize());
  return InstallNetworks();
}

Status Trainer::InstallNetworks() { return run_->trained().InstallInto(policy_.get(), explore_planner_.get()); }

Status Trainer::RestoreRollout(const learner::CheckpointExtras& extras) {
  TDM_RETURN_IF_ERROR(worker_->rng().RestoreState(extras.rollout_rng_state));
  // the exploration planner's stream (a checkpoint from before it was saved leaves it fresh)
  if (explore_planner_ && !extras.explore_planner_rng_state.empty()) {
    TDM_RETURN_IF_ERROR(explore_planner_->RestoreRngState(extras.explore_planner_rng_state));
  }
  actor::RolloutCounters counters;
  counters.env_steps = extras.env_steps;
  counters.episodes = extras.episodes;
  counters.sim_truncations = extras.sim_truncations;
  worker_->RestoreCounters(counters);
  // a noise that runs on across episodes continues where it was (one that restarts with each
  // episode restarts anyway)
  if (!extras.ou_noise_state.empty()) {
    TDM_RETURN_IF_ERROR(worker_->noise().SetState(
        Eigen::Map<const Eigen::VectorXd>(extras.ou_noise_state.data(), extras.ou_noise_state.size())));
  }
  // the policy and the exploration planner act with what the checkpoint restored
  TDM_RETURN_IF_ERROR(InstallNetworks());
  if (extras.open_episode_steps > 0) {
    common::Logger("train")->warn(
        "resume: the checkpoint was written {} steps into an episode; those steps are not "
        "in the replay, and training goes on with a new episode",
        extras.open_episode_steps);
  }
  last_print_updates_ = run_->updates();
  last_print_steps_ = extras.env_steps;
  return OkStatus();
}

Status Trainer::Evaluate() {
  const actor::RolloutCounters& counters = worker_->counters();
  return run_->Evaluate(learner::RunPosition{counters.env_steps, counters.episodes, counters.sim_truncations});
}

Status Trainer::SaveCheckpoint() {
  learner::CheckpointExtras extras;
  extras.env_steps = worker_->counters().env_steps;
  extras.episodes = worker_->counters().episodes;
  extras.rollout_rng_state = worker_->rng().SaveState();
  extras.sim_truncations = worker_->counters().sim_truncations;
  extras.open_episode_steps = worker_->episode_steps();
  const Eigen::VectorXd& noise = worker_->noise().state();
  extras.ou_noise_state.assign(noise.data(), noise.data() + noise.size());
  if (explore_planner_) extras.explore_planner_rng_state = explore_planner_->SaveRngState();
  return run_->SaveCheckpoint(std::move(extras));
}

void Trainer::PrintProgress(bool force) {
  const double now = NowSeconds();
  if (!force && now - last_print_time_ < config_.run.progress_every_s) return;
  const int64_t steps = worker_->counters().env_steps;
  const int64_t updates = run_->updates();
  const double dt = std::max(1e-9, now - last_print_time_);
  const double ups = (updates - last_print_updates_) / dt;
  const double sps = (steps - last_print_steps_) / dt;
  const double eta = sps > 0 ? (config_.run.env_steps - steps) / sps : 0.0;
  const std::vector<learner::EvalRow>& rows = run_->rows();
  const std::string eval =
      rows.empty() ? "-" : fmt::format("{:.4f} (at {})", rows.back().final_distance_mean, rows.back().env_steps);
  const learner::UpdateAverages& averages = run_->averages();
  common::Logger("train")->info(
      "step {}/{} ({:.0f}%) | updates {} | {:.0f} updates/s {:.1f} steps/s | eval final distance {} | "
      "{} loss {:.4g} | eta {:.0f}s",
      steps, config_.run.env_steps, 100.0 * steps / std::max<int64_t>(1, config_.run.env_steps), updates, ups, sps,
      eval, run_->trained().loss_name(),
      averages.count > 0 ? averages.critic_loss() : (rows.empty() ? 0.0 : rows.back().critic_loss), eta);
  last_print_time_ = now;
  last_print_updates_ = updates;
  last_print_steps_ = steps;
}

Status Trainer::Run(bool resume, bool overwrite) {
  Result<learner::CheckpointExtras> opened = run_->Open(resume, overwrite);
  if (!opened.ok()) {
    refused_ = true;
    return opened.status();
  }
  const learner::CheckpointExtras resumed = std::move(opened).value();
  auto log = common::Logger("train");
  log->info("training {} on {} for {} env steps, I = {}, batch {}, {} thread(s); run folder {}",
            common::AlgorithmName(config_.algorithm), env_->spec().name, config_.run.env_steps,
            config_.updates_per_env_step, config_.optim.batch_size, config_.run.threads, run_->run_dir());
  start_time_ = last_print_time_ = NowSeconds();
  if (resume) {
    TDM_RETURN_IF_ERROR(RestoreRollout(resumed));
  } else {
    // evaluation needs a model, and the networks their normalisation
    if (!run_->trained().normalized()) TDM_RETURN_IF_ERROR(CollectNormalizationEpisodes());
    TDM_RETURN_IF_ERROR(Evaluate());
  }

  const int64_t budget = config_.run.env_steps;
  int64_t last_checkpoint_steps = worker_->counters().env_steps;
  bool boundary_in_last_stretch = false;  // a checkpoint at a boundary < one horizon before the end
  while (worker_->counters().env_steps < budget) {
    if (stop_ && stop_()) {
      // asked to stop (SIGINT, SIGTERM): keep what was done; --resume continues from here (the
      // steps of an open episode are not in the checkpoint, and a new episode starts)
      TDM_RETURN_IF_ERROR(SaveCheckpoint());
      interrupted_ = true;
      log->warn("stopped at {} env steps, {} updates: checkpoint written to {}/checkpoint.pb; --resume continues",
                worker_->counters().env_steps, run_->updates(), run_->run_dir());
      return OkStatus();
    }
    const int64_t steps_before = worker_->counters().env_steps;
    common::Controller& explorer =
        explore_controller_ ? static_cast<common::Controller&>(*explore_controller_) : *policy_;
    TDM_ASSIGN_OR_RETURN(actor::StepOutcome outcome, worker_->Step(explorer));
    if (outcome.episode.has_value()) Store(*outcome.episode);
    if (worker_->counters().env_steps == steps_before) continue;  // a dropped sim step: no new data

    // I updates per env step once the replay holds a batch (or optim.min_replay_size)
    if (run_->can_update()) {
      for (int i = 0; i < config_.updates_per_env_step; ++i) TDM_RETURN_IF_ERROR(run_->Update());
      TDM_RETURN_IF_ERROR(InstallNetworks());
    }

    const int64_t steps = worker_->counters().env_steps;
    if (config_.eval.every_env_steps > 0 && steps % config_.eval.every_env_steps == 0) {
      TDM_RETURN_IF_ERROR(Evaluate());
    }
    // at an episode boundary, so that a resume starts the next episode as this run would;
    // also at every boundary from which no whole episode fits in the budget, so that a run
    // ending inside an episode has a checkpoint at its last boundary to be extended from
    const bool due = config_.run.checkpoint_every_env_steps > 0 &&
                     steps - last_checkpoint_steps >= config_.run.checkpoint_every_env_steps;
    const bool in_last_stretch = budget - steps < env_->spec().horizon;
    if (!worker_->in_episode() && (due || (in_last_stretch && steps > last_checkpoint_steps))) {
      TDM_RETURN_IF_ERROR(SaveCheckpoint());
      last_checkpoint_steps = steps;
      boundary_in_last_stretch = in_last_stretch;
    }
    PrintProgress(false);
  }
  if (rows().empty() || rows().back().env_steps != worker_->counters().env_steps) TDM_RETURN_IF_ERROR(Evaluate());
  // A run that ends inside an episode keeps the checkpoint of its last episode boundary:
  // one written here would drop the open episode from the replay, and an extension would
  // then differ from a straight run. Its progress rows past that checkpoint are redone
  // (identically) by a resume.
  if (!worker_->in_episode() || !boundary_in_last_stretch) TDM_RETURN_IF_ERROR(SaveCheckpoint());
  PrintProgress(true);
  log->info("done: {} env steps, {} updates in {:.1f}s; final distance {:.4f} +- {:.4f}; results in {}",
            worker_->counters().env_steps, run_->updates(), NowSeconds() - start_time_,
            rows().back().final_distance_mean, rows().back().final_distance_std, run_->run_dir());
  return OkStatus();
}

}  // namespace tdm::apps
