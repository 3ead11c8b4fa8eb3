#pragma once
// TrainingRun: one training run, whatever feeds it. tdm-train (apps/trainer.h) drives it from
// its own rollout loop; the learner node (learner/node/learner_node.h) from the wire. It owns:
//  - the seed streams: init, rollout (handed to whoever rolls out), batch sampling and
//    evaluation, all drawn from config.seed in that order;
//  - the replay and the sampling of relabelled batches from it;
//  - what is trained (run_learner.h: the TDM networks or the dynamics model), and its
//    normalisation from the first random-action episodes where the config asks for one;
//  - evaluation on its own env, and the progress rows (progress.csv);
//  - the run folder: claiming it, config.pbtxt, checkpoint.pb with its replay snapshot
//    (checkpoint_io.h; atomic, snapshot first), and resuming from them.
// What only its driver knows (env steps and episodes counted its way, the rollout stream's
// state, an exploration planner's) travels through CheckpointExtras: the driver fills its part
// before SaveCheckpoint and reads it back from Open on a resume.
// Not thread-safe: the driver's thread owns it.

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "actor/env.h"
#include "actor/policy.h"
#include "common/config.h"
#include "common/rng.h"
#include "common/status.h"
#include "learner/batch.h"
#include "learner/dynamics_learner.h"
#include "learner/relabel.h"
#include "learner/replay_buffer.h"
#include "learner/run/checkpoint_io.h"
#include "learner/run/eval_controller.h"
#include "learner/run/progress.h"
#include "learner/run/run_learner.h"
#include "learner/tdm_learner.h"

namespace tdm::learner {

struct TrainingRunOptions {
  std::string run_dir;             // the run folder; "" = a run without files (no checkpoints, no progress.csv)
  std::string config_text;         // the resolved config: config.pbtxt, and every checkpoint
  std::string log_name = "train";  // the logger its lines go to
};

// Where the driver's count of the run stands, for a progress row.
struct RunPosition {
  int64_t env_steps = 0;
  int64_t episodes = 0;
  int64_t sim_truncations = 0;
};

class TrainingRun {
 public:
  // `eval_env` (the task's; may be null: rows then hold no distance) is what it evaluates on.
  // InvalidArgument for a replay smaller than one episode, or a planner the task cannot have.
  static Result<std::unique_ptr<TrainingRun>> Create(const common::ExperimentConfig& config,
                                                     const common::EnvSpec& spec, const TrainingRunOptions& options,
                                                     std::unique_ptr<actor::Env> eval_env);

  // Prepares the run folder. A new run claims it (AlreadyExists if it holds a run, unless
  // `overwrite` moves that aside: run_folder.h), writes config.pbtxt and starts progress.csv. A resume reads
  // checkpoint.pb and its replay snapshot into the learner, the replay and the run's streams, keeps the progress rows
  // up to the checkpoint (later ones are measured again), writes the new config, and returns the checkpoint's extras
  // for the driver's part. NotFound without a checkpoint; InvalidArgument naming the first line the configs differ in
  // (besides what may change between legs: checkpoint_io.h) or a different model; FailedPrecondition for a checkpoint
  // without a replay snapshot; DataLoss if the snapshot does not match it. Without a run_dir: nothing (a resume is
  // InvalidArgument).
  Result<CheckpointExtras> Open(bool resume, bool overwrite);

  // The rollout stream's seed, for whoever rolls out (tdm-train's worker).
  uint64_t rollout_seed() const { return rollout_seed_; }

  // Stores a whole episode; the replay's refusal is returned and counted (rejected_episodes).
  Status AddEpisode(const common::Episode& episode);
  // The learner's normalisation episodes are stored and it has none yet: Normalize is due.
  bool normalization_due() const {
    return !trained_->normalized() && episodes_stored_ >= trained_->normalization_episodes();
  }
  // Computes and sets the learner's normalisation from the replay's transitions (the first
  // episodes, stored with random actions). FailedPrecondition while the replay is empty.
  Status Normalize();
  // The replay size updates may be sampled from: 0 while the learner waits for its normalisation.
  int64_t trainable_replay_size() const { return trained_->ready() ? replay_.size() : 0; }
  // Whether an update can run now: the learner is ready and the replay holds
  // common::MinReplayBeforeUpdates transitions (a batch, unless optim.min_replay_size says more).
  bool can_update() const { return trainable_replay_size() >= common::MinReplayBeforeUpdates(config_); }

  // One update: a relabelled batch sampled from the replay, one gradient step. Requires can_update().
  Status Update();
  int64_t updates() const { return trained_->updates(); }

  // Evaluates (when there is an eval env and eval.every_env_steps > 0) and appends a progress
  // row at `at`, with the averages of the updates since the previous row.
  Status Evaluate(const RunPosition& at);

  // Writes the replay snapshot, then checkpoint.pb, with `extras`' driver fields (env_steps,
  // episodes, rollout stream, exploration planner, open episode, sim truncations) and the run's
  // own (config, sampling and evaluation streams, replay, rejected episodes, eval planner).
  // No-op without a run_dir.
  Status SaveCheckpoint(CheckpointExtras extras);

  const common::ExperimentConfig& config() const { return config_; }
  const std::string& run_dir() const { return options_.run_dir; }
  const RunLearner& trained() const { return *trained_; }              // what is trained
  const TdmLearner& tdm() const { return *tdm_; }                      // idle in a model-based run
  const DynamicsLearner* dynamics() const { return dynamics_.get(); }  // MODEL_BASED only
  const ReplayBuffer& replay() const { return replay_; }
  const std::vector<EvalRow>& rows() const { return rows_; }
  const UpdateAverages& averages() const { return averages_; }  // since the last row
  int64_t rejected_episodes() const { return rejected_episodes_; }
  // Rows of this process whose batch Q mean is above LargestReturn (learner/tdm_targets.h) by
  // more than one reward unit (reward_scale): the critic is diverging. Each first such row after
  // one in range is logged as a warning.
  int64_t critic_out_of_range_rows() const { return critic_out_of_range_rows_; }
  const actor::Env* eval_env() const { return eval_env_.get(); }

 private:
  TrainingRun(const common::ExperimentConfig& config, const common::EnvSpec& spec, const TrainingRunOptions& options,
              std::unique_ptr<actor::Env> eval_env);
  Status WriteConfigFile() const;
  void CheckCriticRange(const EvalRow& row);  // counts and logs a diverging critic
  Result<CheckpointExtras> Resume();

  common::ExperimentConfig config_;
  common::EnvSpec spec_;
  TrainingRunOptions options_;
  std::unique_ptr<actor::Env> eval_env_;
  std::unique_ptr<TdmLearner> tdm_;
  std::unique_ptr<DynamicsLearner> dynamics_;  // MODEL_BASED only
  std::unique_ptr<RunLearner> trained_;        // one of the two
  ReplayBuffer replay_;
  uint64_t rollout_seed_ = 0;
  common::Rng sample_rng_, eval_rng_;
  Batch batch_;
  std::vector<GoalProvenance> provenance_;  // of batch_
  std::unique_ptr<actor::Policy> eval_policy_;
  std::unique_ptr<EvalController> eval_controller_;  // eval_control: the policy or a planner
  std::vector<EvalRow> rows_;
  UpdateAverages averages_;
  int64_t rejected_episodes_ = 0;
  double largest_return_ = 0;  // LargestReturn(config_, spec_)
  int64_t critic_out_of_range_rows_ = 0;
  bool critic_out_of_range_ = false;  // at the last row
  int64_t episodes_stored_ = 0;       // by this process (for the normalisation)
  double start_s_ = 0, last_row_s_ = 0;
  double wall_offset_ = 0;  // wall seconds of the run before a resume
  int64_t last_row_updates_ = 0, last_row_steps_ = 0;
};

}  // namespace tdm::learner
