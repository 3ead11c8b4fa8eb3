#include "learner/run/training_run.h"

#include <algorithm>
#include <chrono>
#include <filesystem>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "common/log.h"
#include "learner/run/atomic_file.h"
#include "learner/run/replay_snapshot.h"
#include "learner/run/run_folder.h"
#include "learner/tdm_targets.h"

namespace tdm::learner {
namespace {

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

TrainingRun::TrainingRun(const common::ExperimentConfig& config, const common::EnvSpec& spec,
                         const TrainingRunOptions& options, std::unique_ptr<actor::Env> eval_env)
    : config_(config),
      spec_(spec),
      options_(options),
      eval_env_(std::move(eval_env)),
      replay_(spec, config.replay.capacity) {}

Result<std::unique_ptr<TrainingRun>> TrainingRun::Create(const common::ExperimentConfig& config,
                                                         const common::EnvSpec& spec, const TrainingRunOptions& options,
                                                         std::unique_ptr<actor::Env> eval_env) {
  if (spec.horizon > config.replay.capacity) {
    return InvalidArgumentError(
        fmt::format("replay.capacity: {} (expected >= the task horizon {})", config.replay.capacity, spec.horizon));
  }
  std::unique_ptr<TrainingRun> run(new TrainingRun(config, spec, options, std::move(eval_env)));
  // independent streams for init, rollouts, batch sampling and evaluation, all from the seed
  common::Rng master(config.seed);
  common::Rng init_rng(master.NextSeed());
  run->rollout_seed_ = master.NextSeed();
  run->sample_rng_.Seed(master.NextSeed());
  run->eval_rng_.Seed(master.NextSeed());
  TDM_ASSIGN_OR_RETURN(run->tdm_, TdmLearner::Create(spec, config, init_rng));
  if (config.algorithm == common::Algorithm::kModelBased) {
    // drawn from the init stream after the TDM networks (which idle)
    TDM_ASSIGN_OR_RETURN(run->dynamics_, DynamicsLearner::Create(spec, config, init_rng));
    run->trained_ = MakeModelRunLearner(config, spec, run->dynamics_.get());
  } else {
    run->trained_ = MakeTdmRunLearner(config, run->tdm_.get(), run->eval_env_.get());
  }
  run->eval_policy_ = std::make_unique<actor::Policy>(spec, run->tdm_->policy());
  TDM_ASSIGN_OR_RETURN(run->eval_controller_, EvalController::Create(config, spec));
  run->largest_return_ = LargestReturn(config, spec);
  run->start_s_ = run->last_row_s_ = NowSeconds();
  return run;
}

Status TrainingRun::WriteConfigFile() const {
  // atomically: a kill while a resume rewrites it leaves the old config or the new one
  return WriteFileAtomically(options_.run_dir + "/config.pbtxt", options_.config_text.data(),
                             options_.config_text.size());
}

Result<CheckpointExtras> TrainingRun::Open(bool resume, bool overwrite) {
  start_s_ = last_row_s_ = NowSeconds();
  if (options_.run_dir.empty()) {
    if (resume) return InvalidArgumentError("TrainingRun: a resume needs the run folder to resume from");
    return CheckpointExtras{};
  }
  TDM_RETURN_IF_ERROR(ClaimRunFolder(options_.run_dir, RunFolderUseOf(resume, overwrite)));
  if (resume) return Resume();  // the folder's files stay as they are until the checkpoint is accepted
  TDM_RETURN_IF_ERROR(WriteConfigFile());
  TDM_RETURN_IF_ERROR(StartProgressCsv(options_.run_dir + "/progress.csv"));
  return CheckpointExtras{};
}

Result<CheckpointExtras> TrainingRun::Resume() {
  const std::string checkpoint = options_.run_dir + "/checkpoint.pb";
  CheckpointExtras extras;
  TDM_RETURN_IF_ERROR(ReadCheckpoint(checkpoint, tdm_.get(), &extras, dynamics_.get()));
  TDM_RETURN_IF_ERROR(CheckResumeConfig(extras.config_text, config_));
  TDM_RETURN_IF_ERROR(CheckResumeModel(checkpoint, extras.model_fingerprint, spec_));
  if (extras.replay_inserted <= 0) {
    return FailedPreconditionError(fmt::format(
        "--resume: {} was written without a replay snapshot (by an older tdm); start the run again", checkpoint));
  }
  const std::string snapshot = ResumeSnapshotPath(options_.run_dir, extras.replay_inserted);
  // a missing snapshot is data loss, named as such by the check
  const bool have_snapshot = std::filesystem::exists(snapshot);
  if (have_snapshot) TDM_RETURN_IF_ERROR(ReadReplaySnapshot(snapshot, &replay_));
  TDM_RETURN_IF_ERROR(
      CheckResumeReplay(snapshot, have_snapshot ? replay_.total_inserted() : -1, extras.replay_inserted));
  TDM_RETURN_IF_ERROR(sample_rng_.RestoreState(extras.learner_rng_state));
  TDM_RETURN_IF_ERROR(eval_rng_.RestoreState(extras.eval_rng_state));
  // the evaluation planner's stream (a checkpoint from before it was saved leaves it fresh)
  if (eval_controller_->planner() != nullptr && !extras.eval_planner_rng_state.empty()) {
    TDM_RETURN_IF_ERROR(eval_controller_->planner()->RestoreRngState(extras.eval_planner_rng_state));
  }
  rejected_episodes_ = extras.rejected_episodes;
  // the updates since the last row, so the next row averages what a run that never stopped would
  averages_ = extras.update_averages;
  // the curve up to the checkpoint; rows written after it are measured again
  const std::string csv = options_.run_dir + "/progress.csv";
  TDM_ASSIGN_OR_RETURN(std::vector<EvalRow> rows, ReadProgressCsv(csv));
  for (const EvalRow& row : rows) {
    if (row.env_steps > extras.env_steps) break;
    rows_.push_back(row);
  }
  // in one atomic replace: a kill during the resume leaves the old curve or the new one
  TDM_RETURN_IF_ERROR(WriteProgressCsv(csv, rows_));
  wall_offset_ = rows_.empty() ? 0.0 : rows_.back().wall_s;
  TDM_RETURN_IF_ERROR(WriteConfigFile());  // the new budget
  last_row_updates_ = updates();
  last_row_steps_ = extras.env_steps;
  common::Logger(options_.log_name)
      ->info("resumed from {}: {} env steps, {} updates, {} transitions of replay restored, {} progress rows kept",
             checkpoint, extras.env_steps, updates(), replay_.size(), rows_.size());
  return extras;
}

Status TrainingRun::AddEpisode(const common::Episode& episode) {
  Status added = replay_.AddEpisode(episode);
  if (!added.ok()) {
    ++rejected_episodes_;
    return added;
  }
  ++episodes_stored_;
  return OkStatus();
}

Status TrainingRun::Normalize() {
  const int64_t n = replay_.size();
  if (n == 0) {
    return FailedPreconditionError(
        fmt::format("the normalisation needs at least one whole random episode, and none is stored (run.env_steps {})",
                    config_.run.env_steps));
  }
  NormalizationData data{Eigen::MatrixXf(spec_.observation_dim, n), Eigen::MatrixXf(spec_.action_dim, n),
                         Eigen::MatrixXf(spec_.observation_dim, n)};
  for (int64_t i = 0; i < n; ++i) {
    const int64_t g = replay_.oldest() + i;
    data.observations.col(i) = replay_.observation(g);
    data.actions.col(i) = replay_.action(g);
    data.next_observations.col(i) = replay_.next_observation(g);
  }
  TDM_RETURN_IF_ERROR(trained_->Normalize(data));
  common::Logger(options_.log_name)
      ->info("{} normalisation from the first {} episodes ({} transitions)", trained_->normalization_name(),
             episodes_stored_, n);
  return OkStatus();
}

Status TrainingRun::Update() {
  TDM_RETURN_IF_ERROR(SampleBatch(replay_, config_.relabel, config_.seed, config_.optim.batch_size, sample_rng_,
                                  &batch_, &provenance_));
  trained_->Update(batch_, provenance_, replay_.total_inserted(), &averages_);
  return OkStatus();
}

Status TrainingRun::Evaluate(const RunPosition& at) {
  EvalRow row;
  if (eval_env_ != nullptr && config_.eval.every_env_steps > 0) {
    TDM_ASSIGN_OR_RETURN(actor::EvalResult eval,
                         eval_controller_->Evaluate(*trained_, eval_policy_.get(), *eval_env_, eval_rng_));
    row.final_distance_mean = eval.mean;
    row.final_distance_std = eval.stddev;
    row.late_distance_mean = eval.late_distance_mean;
  }
  const double now = NowSeconds();
  row.env_steps = at.env_steps;
  row.updates = updates();
  row.episodes = at.episodes;
  averages_.MoveInto(&row);
  const double dt = std::max(1e-9, now - last_row_s_);
  row.updates_per_s = (row.updates - last_row_updates_) / dt;
  row.env_steps_per_s = (row.env_steps - last_row_steps_) / dt;
  row.wall_s = wall_offset_ + now - start_s_;
  row.replay_size = replay_.size();
  row.nonfinite_updates = trained_->nonfinite();
  row.sim_truncations = at.sim_truncations;
  row.rejected_episodes = rejected_episodes_;
  rows_.push_back(row);
  last_row_s_ = now;
  last_row_updates_ = row.updates;
  last_row_steps_ = row.env_steps;
  if (!options_.run_dir.empty()) TDM_RETURN_IF_ERROR(AppendProgressCsv(options_.run_dir + "/progress.csv", row));
  common::Logger(options_.log_name)
      ->info("eval at {} env steps ({} updates): final distance {:.4f} +- {:.4f} over {} episodes", row.env_steps,
             row.updates, row.final_distance_mean, row.final_distance_std, config_.eval.episodes);
  CheckCriticRange(row);
  return OkStatus();
}

void TrainingRun::CheckCriticRange(const EvalRow& row) {
  // an untrained critic's outputs scatter around 0 by a fraction of a reward unit; one unit
  // above the ceiling is no longer noise
  const bool out = row.q_mean > largest_return_ + config_.optim.reward_scale;
  if (out) ++critic_out_of_range_rows_;
  if (out && !critic_out_of_range_) {
    common::Logger(options_.log_name)
        ->warn(
            "critic diverging at {} env steps: batch Q mean {:.4g}, above {:.4g}, the largest return this "
            "task's rewards allow (docs/learning_health.md §12)",
            row.env_steps, row.q_mean, largest_return_);
  } else if (!out && critic_out_of_range_) {
    common::Logger(options_.log_name)
        ->info("critic back in range at {} env steps: batch Q mean {:.4g}", row.env_steps, row.q_mean);
  }
  critic_out_of_range_ = out;
}

Status TrainingRun::SaveCheckpoint(CheckpointExtras extras) {
  if (options_.run_dir.empty()) return OkStatus();
  extras.config_text = options_.config_text;
  extras.learner_rng_state = sample_rng_.SaveState();
  extras.eval_rng_state = eval_rng_.SaveState();
  extras.replay_inserted = replay_.total_inserted();
  extras.rejected_episodes = rejected_episodes_;
  extras.update_averages = averages_;
  if (eval_controller_->planner() != nullptr)
    extras.eval_planner_rng_state = eval_controller_->planner()->SaveRngState();
  // the snapshot first, under its own name: a crash at any point leaves a checkpoint on
  // disk beside the snapshot it recorded
  const std::string snapshot = ReplaySnapshotPath(options_.run_dir, extras.replay_inserted);
  TDM_RETURN_IF_ERROR(WriteReplaySnapshot(snapshot, replay_));
  const std::string path = options_.run_dir + "/checkpoint.pb";
  TDM_RETURN_IF_ERROR(WriteCheckpoint(path, *tdm_, extras, dynamics_.get()));
  RemoveStaleSnapshots(options_.run_dir, snapshot);
  common::Logger(options_.log_name)
      ->info("checkpoint written: {} ({} env steps, {} updates)", path, extras.env_steps, updates());
  return OkStatus();
}

}  // namespace tdm::learner
