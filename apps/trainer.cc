#include "apps/trainer.h"

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "actor/uniform_controller.h"
#include "common/log.h"
#include "common/proto/config_io.h"
#include "learner/node/atomic_file.h"
#include "learner/node/checkpoint_io.h"
#include "learner/node/replay_snapshot.h"
#include "learner/node/run_folder.h"

namespace tdm::apps {

// checkpoints, progress files and the dynamics model, from the learner
using learner::CheckpointExtras;
using learner::CheckResumeConfig;
using learner::CheckResumeReplay;
using learner::ComputeDynamicsStats;
using learner::DynamicsStats;
using learner::PlannerDynamics;
using learner::ReadCheckpoint;
using learner::ReadProgressCsv;
using learner::ReadReplaySnapshot;
using learner::RemoveStaleSnapshots;
using learner::ReplaySnapshotPath;
using learner::ResumeSnapshotPath;
using learner::StartProgressCsv;
using learner::UpdateStats;
using learner::WriteCheckpoint;
using learner::WriteReplaySnapshot;

namespace {

// salts the seed of the normalisation's goal stream, apart from every other stream of the seed
constexpr uint64_t kNormalizationGoalSalt = 0x6e6f726d676f616cULL;  // "normgoal"

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

Trainer::Trainer(const common::ExperimentConfig& config, std::string config_text, std::unique_ptr<actor::Env> env,
                 std::unique_ptr<actor::Env> eval_env)
    : config_(config),
      config_text_(std::move(config_text)),
      env_(std::move(env)),
      eval_env_(std::move(eval_env)),
      replay_(env_->spec(), config.replay.capacity) {}

Result<std::unique_ptr<Trainer>> Trainer::Create(const common::ExperimentConfig& config, std::string config_text,
                                                 std::unique_ptr<actor::Env> env,
                                                 std::unique_ptr<actor::Env> eval_env) {
  if (env == nullptr || eval_env == nullptr)
    return InvalidArgumentError("Trainer::Create: env and eval_env are required");
  if (env->spec().horizon > config.replay.capacity) {
    return InvalidArgumentError(fmt::format("replay.capacity: {} (expected >= the task horizon {})",
                                            config.replay.capacity, env->spec().horizon));
  }
  if (config.control.use_planner_service) {
    return InvalidArgumentError(
        "control.use_planner_service: tdm-train plans in process (set it false); the "
        "planner service runs with tdm-run or tdm-planner beside tdm-actor");
  }
  std::unique_ptr<Trainer> trainer(new Trainer(config, std::move(config_text), std::move(env), std::move(eval_env)));
  // independent streams for init, rollouts, batch sampling and evaluation, all from the seed
  common::Rng master(config.seed);
  common::Rng init_rng(master.NextSeed());
  const uint64_t rollout_seed = master.NextSeed();
  trainer->sample_rng_.Seed(master.NextSeed());
  trainer->eval_rng_.Seed(master.NextSeed());
  TDM_ASSIGN_OR_RETURN(trainer->learner_, TdmLearner::Create(trainer->env_->spec(), config, init_rng));
  trainer->policy_ = std::make_unique<actor::Policy>(trainer->env_->spec(), trainer->learner_->policy());
  TDM_ASSIGN_OR_RETURN(trainer->eval_controller_, EvalController::Create(config, trainer->env_->spec()));
  if (config.algorithm == common::Algorithm::kModelBased) {
    TDM_ASSIGN_OR_RETURN(trainer->dynamics_, DynamicsLearner::Create(trainer->env_->spec(), config, init_rng));
  }
  if (config.control.mode != common::PlanMode::kDirect) {
    // exploration through an in-process planner (e.g. the pusher's stage heuristic), over the
    // learner's current networks (or the dynamics model)
    const common::EnvSpec& spec = trainer->env_->spec();
    TDM_ASSIGN_OR_RETURN(trainer->explore_planner_, planner::Planner::CreateForRun(spec, config, config.seed + 31));
    if (!trainer->dynamics_) {
      TDM_RETURN_IF_ERROR(
          trainer->explore_planner_->SetTdmNetworks(trainer->learner_->policy(), trainer->learner_->critic(), 0));
    }
    trainer->explore_controller_ = std::make_unique<planner::PlanningController>(
        trainer->explore_planner_.get(), planner::PlanningControllerOptionsFromConfig(config.control),
        trainer->policy_.get());
  }
  trainer->worker_ = std::make_unique<actor::RolloutWorker>(
      trainer->env_.get(), config.exploration, common::RolloutTauMax(config, config.control), rollout_seed);
  return trainer;
}

int Trainer::NormalizationEpisodes() const {
  return dynamics_ ? config_.optim.dynamics_normalization_episodes : config_.optim.input_normalization_episodes;
}

Status Trainer::CollectNormalizationEpisodes() {
  actor::UniformController uniform(env_->spec().action_dim, config_.seed * 7919 + 17);
  std::vector<common::Episode> episodes;
  int64_t transitions = 0;
  while (worker_->counters().episodes < NormalizationEpisodes() &&
         worker_->counters().env_steps < config_.run.env_steps) {
    TDM_ASSIGN_OR_RETURN(actor::StepOutcome outcome, worker_->Step(uniform));
    if (!outcome.episode.has_value()) continue;
    transitions += outcome.episode->length();
    if (!replay_.AddEpisode(*outcome.episode).ok()) ++rejected_episodes_;
    episodes.push_back(std::move(*outcome.episode));
  }
  const common::EnvSpec& spec = env_->spec();
  Eigen::MatrixXf obs(spec.observation_dim, transitions), act(spec.action_dim, transitions),
      next(spec.observation_dim, transitions);
  int64_t col = 0;
  for (const common::Episode& e : episodes) {
    for (int t = 0; t < e.length(); ++t, ++col) {
      obs.col(col) = e.observations.col(t).cast<float>();
      next.col(col) = e.observations.col(t + 1).cast<float>();
      act.col(col) = e.actions.col(t).cast<float>();
    }
  }
  if (transitions == 0) {
    return FailedPreconditionError(fmt::format(
        "the normalisation needs at least one whole random episode, and run.env_steps {} ends before the first",
        config_.run.env_steps));
  }
  if (!dynamics_) {
    // as many rollout goals as transitions, from their own stream of the seed (rlkit draws
    // num_pretrain_paths x path length of them)
    common::Rng goal_rng(common::Rng(config_.seed ^ kNormalizationGoalSalt).NextSeed());
    Eigen::MatrixXf goals(spec.goal_dim(), transitions);
    for (int64_t i = 0; i < transitions; ++i) goals.col(i) = env_->SampleGoal(goal_rng).cast<float>();
    TDM_ASSIGN_OR_RETURN(learner::InputNormalization normalization,
                         learner::ComputeInputNormalization(obs, act, goals));
    TDM_RETURN_IF_ERROR(learner_->SetInputNormalization(normalization));
    common::Logger("train")->info("input normalisation from {} random episodes ({} transitions)", episodes.size(),
                                  transitions);
    return PublishNetworks();
  }
  TDM_ASSIGN_OR_RETURN(DynamicsStats stats, ComputeDynamicsStats(obs, act, next));
  dynamics_->SetStats(stats);
  common::Logger("train")->info("model-based: normalisation from {} random episodes ({} transitions)", episodes.size(),
                                transitions);
  return InstallDynamics();
}

Status Trainer::PublishNetworks() {
  TDM_RETURN_IF_ERROR(policy_->SetParams(learner_->policy().params(), learner_->counters().updates));
  if (explore_planner_) {
    TDM_RETURN_IF_ERROR(explore_planner_->SetTdmParams(learner_->policy().params(), learner_->critic().params(),
                                                       learner_->counters().updates));
  }
  return OkStatus();
}

Result<planner::DynamicsModel> Trainer::CurrentDynamics() const { return PlannerDynamics(env_->spec(), *dynamics_); }

Status Trainer::InstallDynamics() {
  if (!explore_planner_) return OkStatus();
  TDM_ASSIGN_OR_RETURN(planner::DynamicsModel model, CurrentDynamics());
  explore_planner_->SetDynamics(std::move(model));
  return OkStatus();
}

Status Trainer::PrepareRunDir(bool resume, bool overwrite) {
  namespace fs = std::filesystem;
  run_dir_ = (fs::path(config_.run.output_dir) / config_.run.name).string();
  TDM_RETURN_IF_ERROR(learner::ClaimRunFolder(run_dir_, learner::RunFolderUseOf(resume, overwrite)));
  if (resume) return OkStatus();  // the folder's files stay as they are until Resume accepts them
  TDM_RETURN_IF_ERROR(WriteConfigFile());
  return StartProgressCsv(run_dir_ + "/progress.csv");
}

Status Trainer::WriteConfigFile() const {
  // atomically: a kill while a resume rewrites it leaves the old config or the new one
  return learner::WriteFileAtomically(run_dir_ + "/config.pbtxt", config_text_.data(), config_text_.size());
}

Status Trainer::Resume() {
  const std::string checkpoint = run_dir_ + "/checkpoint.pb";
  CheckpointExtras extras;
  TDM_RETURN_IF_ERROR(ReadCheckpoint(checkpoint, learner_.get(), &extras, dynamics_.get()));
  const std::string snapshot = ResumeSnapshotPath(run_dir_, extras.replay_inserted);
  TDM_RETURN_IF_ERROR(CheckResumeConfig(extras.config_text, config_));
  TDM_RETURN_IF_ERROR(learner::CheckResumeModel(checkpoint, extras.model_fingerprint, learner_->spec()));
  if (extras.replay_inserted <= 0) {
    return FailedPreconditionError(
        fmt::format("--resume: {} was written without a replay snapshot (an older "
                    "tdm-train); start the run again",
                    checkpoint));
  }
  TDM_RETURN_IF_ERROR(ReadReplaySnapshot(snapshot, &replay_));
  TDM_RETURN_IF_ERROR(CheckResumeReplay(snapshot, replay_.total_inserted(), extras.replay_inserted));
  TDM_RETURN_IF_ERROR(sample_rng_.RestoreState(extras.learner_rng_state));
  TDM_RETURN_IF_ERROR(worker_->rng().RestoreState(extras.rollout_rng_state));
  TDM_RETURN_IF_ERROR(eval_rng_.RestoreState(extras.eval_rng_state));
  // planners' streams (a checkpoint from before they were saved leaves them fresh)
  if (explore_planner_ && !extras.explore_planner_rng_state.empty()) {
    TDM_RETURN_IF_ERROR(explore_planner_->RestoreRngState(extras.explore_planner_rng_state));
  }
  if (eval_controller_->planner() != nullptr && !extras.eval_planner_rng_state.empty()) {
    TDM_RETURN_IF_ERROR(eval_controller_->planner()->RestoreRngState(extras.eval_planner_rng_state));
  }
  actor::RolloutCounters counters;
  counters.env_steps = extras.env_steps;
  counters.episodes = extras.episodes;
  counters.sim_truncations = extras.sim_truncations;
  worker_->RestoreCounters(counters);
  rejected_episodes_ = extras.rejected_episodes;
  if (dynamics_) {
    TDM_RETURN_IF_ERROR(policy_->SetParams(learner_->policy().params(), learner_->counters().updates));
    TDM_RETURN_IF_ERROR(InstallDynamics());
  } else {
    TDM_RETURN_IF_ERROR(PublishNetworks());
  }
  // the curve up to the checkpoint; rows written after it are measured again
  const std::string csv = run_dir_ + "/progress.csv";
  TDM_ASSIGN_OR_RETURN(std::vector<EvalRow> rows, ReadProgressCsv(csv));
  for (const EvalRow& row : rows) {
    if (row.env_steps > extras.env_steps) break;
    rows_.push_back(row);
  }
  // in one atomic replace: a kill during the resume leaves the old curve or the new one
  TDM_RETURN_IF_ERROR(learner::WriteProgressCsv(csv, rows_));
  wall_offset_ = rows_.empty() ? 0.0 : rows_.back().wall_s;
  TDM_RETURN_IF_ERROR(WriteConfigFile());  // the new budget
  if (extras.open_episode_steps > 0) {
    common::Logger("train")->warn(
        "resume: the checkpoint was written {} steps into an episode; those steps are not "
        "in the replay, and training goes on with a new episode",
        extras.open_episode_steps);
  }
  last_row_updates_ = last_print_updates_ = Updates();
  last_row_steps_ = last_print_steps_ = extras.env_steps;
  common::Logger("train")->info("resumed from {}: {} env steps, {} updates, {} transitions of replay, {} progress rows",
                                checkpoint, extras.env_steps, Updates(), replay_.size(), rows_.size());
  return OkStatus();
}

Status Trainer::EvaluateAndRecord() {
  EvalRow row;
  if (config_.eval.every_env_steps > 0) {
    if (dynamics_ && eval_controller_->planner() != nullptr) {
      TDM_ASSIGN_OR_RETURN(planner::DynamicsModel model, CurrentDynamics());
      eval_controller_->planner()->SetDynamics(std::move(model));
    }
    TDM_ASSIGN_OR_RETURN(actor::EvalResult eval,
                         eval_controller_->Evaluate(*learner_, policy_.get(), *eval_env_, eval_rng_));
    row.final_distance_mean = eval.mean;
    row.final_distance_std = eval.stddev;
  }
  const double now = NowSeconds();
  const auto& counters = worker_->counters();
  row.env_steps = counters.env_steps;
  row.updates = Updates();
  row.episodes = counters.episodes;
  averages_.MoveInto(&row);
  const double dt = std::max(1e-9, now - last_row_time_);
  row.updates_per_s = (row.updates - last_row_updates_) / dt;
  row.env_steps_per_s = (row.env_steps - last_row_steps_) / dt;
  row.wall_s = wall_offset_ + now - start_time_;
  row.replay_size = replay_.size();
  row.nonfinite_updates = NonfiniteUpdates();
  row.sim_truncations = counters.sim_truncations;
  row.rejected_episodes = rejected_episodes_;
  rows_.push_back(row);
  last_row_time_ = now;
  last_row_updates_ = row.updates;
  last_row_steps_ = row.env_steps;

  TDM_RETURN_IF_ERROR(AppendProgressCsv(run_dir_ + "/progress.csv", row));
  common::Logger("train")->info("eval at {} env steps: final distance {:.4f} +- {:.4f} over {} episodes", row.env_steps,
                                row.final_distance_mean, row.final_distance_std, config_.eval.episodes);
  return OkStatus();
}

Status Trainer::SaveCheckpoint() {
  CheckpointExtras extras;
  extras.config_text = config_text_;
  extras.env_steps = worker_->counters().env_steps;
  extras.episodes = worker_->counters().episodes;
  extras.learner_rng_state = sample_rng_.SaveState();
  extras.rollout_rng_state = worker_->rng().SaveState();
  extras.eval_rng_state = eval_rng_.SaveState();
  extras.replay_inserted = replay_.total_inserted();
  extras.sim_truncations = worker_->counters().sim_truncations;
  extras.rejected_episodes = rejected_episodes_;
  extras.open_episode_steps = worker_->episode_steps();
  if (explore_planner_) extras.explore_planner_rng_state = explore_planner_->SaveRngState();
  if (eval_controller_->planner() != nullptr)
    extras.eval_planner_rng_state = eval_controller_->planner()->SaveRngState();
  // the snapshot first, under its own name: a crash at any point leaves a checkpoint on
  // disk beside the snapshot it recorded
  const std::string snapshot = ReplaySnapshotPath(run_dir_, extras.replay_inserted);
  TDM_RETURN_IF_ERROR(WriteReplaySnapshot(snapshot, replay_));
  const std::string path = run_dir_ + "/checkpoint.pb";
  TDM_RETURN_IF_ERROR(WriteCheckpoint(path, *learner_, extras, dynamics_.get()));
  RemoveStaleSnapshots(run_dir_, snapshot);
  common::Logger("train")->info("checkpoint written: {} ({} env steps, {} updates)", path, extras.env_steps, Updates());
  return OkStatus();
}

int64_t Trainer::Updates() const { return dynamics_ ? dynamics_->updates() : learner_->counters().updates; }

int64_t Trainer::NonfiniteUpdates() const {
  if (dynamics_) return dynamics_->nonfinite();
  return learner_->counters().critic_nonfinite + learner_->counters().policy_nonfinite;
}

void Trainer::PrintProgress(bool force) {
  const double now = NowSeconds();
  if (!force && now - last_print_time_ < config_.run.progress_every_s) return;
  const int64_t steps = worker_->counters().env_steps;
  const int64_t updates = Updates();
  const double dt = std::max(1e-9, now - last_print_time_);
  const double ups = (updates - last_print_updates_) / dt;
  const double sps = (steps - last_print_steps_) / dt;
  const double eta = sps > 0 ? (config_.run.env_steps - steps) / sps : 0.0;
  std::string eval =
      rows_.empty() ? "-" : fmt::format("{:.4f} (at {})", rows_.back().final_distance_mean, rows_.back().env_steps);
  common::Logger("train")->info(
      "step {}/{} ({:.0f}%) | updates {} | {:.0f} updates/s {:.1f} steps/s | eval final distance {} | "
      "{} loss {:.4g} | eta {:.0f}s",
      steps, config_.run.env_steps, 100.0 * steps / std::max<int64_t>(1, config_.run.env_steps), updates, ups, sps,
      eval, dynamics_ ? "model" : "critic",
      averages_.count > 0 ? averages_.critic_loss() : (rows_.empty() ? 0.0 : rows_.back().critic_loss), eta);
  last_print_time_ = now;
  last_print_updates_ = updates;
  last_print_steps_ = steps;
}

Status Trainer::Run(bool resume, bool overwrite) {
  TDM_RETURN_IF_ERROR(PrepareRunDir(resume, overwrite));
  auto log = common::Logger("train");
  log->info("training {} on {} for {} env steps, I = {}, batch {}, {} thread(s); run folder {}",
            common::AlgorithmName(config_.algorithm), env_->spec().name, config_.run.env_steps,
            config_.updates_per_env_step, config_.optim.batch_size, config_.run.threads, run_dir_);
  start_time_ = last_row_time_ = last_print_time_ = NowSeconds();
  if (resume) {
    TDM_RETURN_IF_ERROR(Resume());
  } else {
    // evaluation needs a model, and the networks their normalisation
    if (NormalizationEpisodes() > 0) TDM_RETURN_IF_ERROR(CollectNormalizationEpisodes());
    TDM_RETURN_IF_ERROR(EvaluateAndRecord());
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
                worker_->counters().env_steps, Updates(), run_dir_);
      return OkStatus();
    }
    const int64_t steps_before = worker_->counters().env_steps;
    common::Controller& explorer =
        explore_controller_ ? static_cast<common::Controller&>(*explore_controller_) : *policy_;
    TDM_ASSIGN_OR_RETURN(actor::StepOutcome outcome, worker_->Step(explorer));
    if (outcome.episode.has_value()) {
      Status added = replay_.AddEpisode(*outcome.episode);
      if (!added.ok()) {
        ++rejected_episodes_;
        log->warn("episode rejected by the replay buffer: {}", added.ToString());
      }
    }
    if (worker_->counters().env_steps == steps_before) continue;  // a dropped sim step: no new data

    // I updates per env step once the replay holds a batch
    if (dynamics_ && replay_.size() >= config_.optim.batch_size) {
      for (int i = 0; i < config_.updates_per_env_step; ++i) {
        TDM_RETURN_IF_ERROR(
            SampleBatch(replay_, config_.relabel, config_.seed, config_.optim.batch_size, sample_rng_, &batch_));
        UpdateStats stats;
        stats.critic_loss = dynamics_->Update(batch_);
        averages_.Add(stats);
      }
      TDM_RETURN_IF_ERROR(InstallDynamics());
    } else if (replay_.size() >= config_.optim.batch_size) {
      for (int i = 0; i < config_.updates_per_env_step; ++i) {
        TDM_RETURN_IF_ERROR(SampleBatch(replay_, config_.relabel, config_.seed, config_.optim.batch_size, sample_rng_,
                                        &batch_, &provenance_));
        const UpdateStats stats = learner_->Update(batch_);
        averages_.Add(stats);
        averages_.AddHealth(stats, batch_, provenance_, replay_.total_inserted());
      }
      TDM_RETURN_IF_ERROR(PublishNetworks());
    }

    const int64_t steps = worker_->counters().env_steps;
    if (config_.eval.every_env_steps > 0 && steps % config_.eval.every_env_steps == 0) {
      TDM_RETURN_IF_ERROR(EvaluateAndRecord());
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
  if (rows_.empty() || rows_.back().env_steps != worker_->counters().env_steps)
    TDM_RETURN_IF_ERROR(EvaluateAndRecord());
  // A run that ends inside an episode keeps the checkpoint of its last episode boundary:
  // one written here would drop the open episode from the replay, and an extension would
  // then differ from a straight run. Its progress rows past that checkpoint are redone
  // (identically) by a resume.
  if (!worker_->in_episode() || !boundary_in_last_stretch) TDM_RETURN_IF_ERROR(SaveCheckpoint());
  PrintProgress(true);
  log->info("done: {} env steps, {} updates in {:.1f}s; final distance {:.4f} +- {:.4f}; results in {}",
            worker_->counters().env_steps, Updates(), NowSeconds() - start_time_, rows_.back().final_distance_mean,
            rows_.back().final_distance_std, run_dir_);
  return OkStatus();
}

}  // namespace tdm::apps
