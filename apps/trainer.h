#pragma once
// Trainer: the deterministic single-process loop behind `tdm-train`, driving a TrainingRun
// (learner/run/training_run.h: seeds, replay, what is trained, evaluation, checkpoints) with
// its own rollouts. One Env steps with the current policy plus OU noise (or through an
// in-process planner, and by MPC through the dynamics model for MODEL_BASED); after every env
// step the run does I = updates_per_env_step relabelled updates (once the replay holds a
// batch); every eval.every_env_steps the run evaluates on its own Env.
//
// Writes into runs/<name>/: config.pbtxt (the resolved config), progress.csv (one row
// per evaluation), checkpoint.pb (with the dynamics model for MODEL_BASED) and its replay
// snapshot replay.<inserted>.snapshot (checkpoint_io.h; both atomic; every
// run.checkpoint_every_env_steps, at the first episode boundary after it, and at the end;
// a run that ends inside an episode keeps the one of its last episode boundary instead, so
// an extension continues exactly as a straight run).
// Prints a progress line at least every run.progress_every_s seconds.
// Same seed and config => the same numbers, whatever run.threads is. A run resumed from its
// last checkpoint continues with the same numbers as one never stopped, planners included
// (their sampling streams are in the checkpoint).
// Not thread-safe; Run() is called once.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "actor/env.h"
#include "actor/policy.h"
#include "actor/rollout.h"
#include "common/config.h"
#include "common/status.h"
#include "learner/run/training_run.h"
#include "planner/planner.h"
#include "planner/planning_controller.h"

namespace tdm::apps {

class Trainer {
 public:
  // `env` is trained on, `eval_env` (the same task) evaluated on; both owned.
  static Result<std::unique_ptr<Trainer>> Create(const common::ExperimentConfig& config, std::string config_text,
                                                 std::unique_ptr<actor::Env> env, std::unique_ptr<actor::Env> eval_env);

  // Trains until run.env_steps. Unavailable if the run folder cannot be written.
  // `resume`: continue the run in the folder from its checkpoint.pb, replay snapshot and
  // progress.csv (rows past the checkpoint are dropped), to this config's run.env_steps
  // (which may be larger than the first budget). The config must otherwise be the
  // checkpoint's (run.threads and run.progress_every_s may differ): InvalidArgument naming
  // the first differing line. NotFound without a checkpoint; FailedPrecondition for a
  // checkpoint without a replay snapshot; DataLoss if the snapshot does not match the
  // checkpoint (learner/run/training_run.h). MODEL_BASED runs resume their dynamics model and
  // its normalisation (their MPC's random stream starts afresh, so their numbers after a
  // resume differ).
  // A new run (not `resume`) in a folder that holds one is AlreadyExists, unless `overwrite`
  // moves the old folder aside (learner/run/run_folder.h).
  // When the stop predicate (set_stop) says so, between two env steps, it writes a checkpoint
  // and returns OK with interrupted() true.
  // A failure before the first env step (the folder's claim or the resume's checks above) leaves
  // the folder as it was and sets refused().
  Status Run(bool resume = false, bool overwrite = false);
  void set_stop(std::function<bool()> stop) { stop_ = std::move(stop); }
  bool interrupted() const { return interrupted_; }
  bool refused() const { return refused_; }

  const std::vector<learner::EvalRow>& rows() const { return run_->rows(); }
  const std::string& run_dir() const { return run_->run_dir(); }
  const learner::TdmLearner& learner() const { return run_->tdm(); }
  const learner::DynamicsLearner* dynamics() const { return run_->dynamics(); }  // MODEL_BASED only
  int64_t critic_out_of_range_rows() const { return run_->critic_out_of_range_rows(); }

 private:
  Trainer(const common::ExperimentConfig& config, std::unique_ptr<actor::Env> env);
  // Applies a resumed checkpoint's rollout part: the rollout and exploration planner streams, the counters.
  Status RestoreRollout(const learner::CheckpointExtras& extras);
  // The random-action episodes before training whose transitions fix the learner's normalisation
  Status CollectNormalizationEpisodes();
  // Stores an episode the worker finished; a refusal is counted by the run and logged
  void Store(const common::Episode& episode);
  // What is trained, into the exploration policy and planner
  Status InstallNetworks();
  Status Evaluate();
  Status SaveCheckpoint();
  void PrintProgress(bool force);

  common::ExperimentConfig config_;
  std::unique_ptr<actor::Env> env_;
  std::unique_ptr<learner::TrainingRun> run_;
  std::unique_ptr<actor::Policy> policy_;
  // control (exploration) through an in-process planner when control.mode is not DIRECT
  std::unique_ptr<planner::Planner> explore_planner_;
  std::unique_ptr<planner::PlanningController> explore_controller_;
  std::unique_ptr<actor::RolloutWorker> worker_;

  std::function<bool()> stop_;  // set_stop
  bool interrupted_ = false;
  bool refused_ = false;
  double start_time_ = 0, last_print_time_ = 0;
  int64_t last_print_updates_ = 0, last_print_steps_ = 0;
};

}  // namespace tdm::apps
