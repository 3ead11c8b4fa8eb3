#pragma once
// Trainer: the deterministic single-process TDM loop behind `tdm-train` (also the baselines:
// DDPG/HER through the same TdmLearner; MODEL_BASED trains a DynamicsLearner and explores and
// evaluates by MPC through it, after optim.dynamics_normalization_episodes random episodes). One Env steps
// with the current policy plus OU noise; after every env step the learner runs
// I = updates_per_env_step relabelled updates (once the replay holds a batch); every
// eval.every_env_steps a separate Env runs noise-free evaluation episodes.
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
#include "learner/dynamics_learner.h"
#include "learner/node/eval_controller.h"
#include "learner/node/progress.h"
#include "learner/relabel.h"
#include "learner/replay_buffer.h"
#include "learner/tdm_learner.h"

namespace tdm::apps {

// the learner's parts the trainer assembles
using learner::Batch;
using learner::DynamicsLearner;
using learner::EvalController;
using learner::EvalRow;
using learner::ReplayBuffer;
using learner::TdmLearner;
using learner::UpdateAverages;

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
  // checkpoint. MODEL_BASED runs resume their dynamics model and its normalisation (their
  // MPC's random stream starts afresh, so their numbers after a resume differ).
  // A new run (not `resume`) in a folder that holds one is AlreadyExists, unless `overwrite`
  // moves the old folder aside (learner/node/run_folder.h).
  // When the stop predicate (set_stop) says so, between two env steps, it writes a checkpoint
  // and returns OK with interrupted() true.
  Status Run(bool resume = false, bool overwrite = false);
  void set_stop(std::function<bool()> stop) { stop_ = std::move(stop); }
  bool interrupted() const { return interrupted_; }

  const std::vector<EvalRow>& rows() const { return rows_; }
  const std::string& run_dir() const { return run_dir_; }
  const TdmLearner& learner() const { return *learner_; }
  const DynamicsLearner* dynamics() const { return dynamics_.get(); }  // MODEL_BASED only

 private:
  Trainer(const common::ExperimentConfig& config, std::string config_text, std::unique_ptr<actor::Env> env,
          std::unique_ptr<actor::Env> eval_env);
  Status PrepareRunDir(bool resume, bool overwrite);
  Status WriteConfigFile() const;
  Status Resume();
  Status EvaluateAndRecord();
  Status SaveCheckpoint();
  // The random-action episodes before training whose transitions fix a normalisation: the
  // dynamics model's (MODEL_BASED) or the networks' inputs' (optim.input_normalization_episodes)
  Status CollectNormalizationEpisodes();
  int NormalizationEpisodes() const;  // how many; 0 = none
  // The learner's networks (on raw inputs) into the exploration policy and planner
  Status PublishNetworks();
  // MODEL_BASED: the current dynamics model (net + fixed normalisation)
  Result<planner::DynamicsModel> CurrentDynamics() const;
  // MODEL_BASED: the current dynamics model into the exploration planner (after each update;
  // the evaluation planner gets it when an evaluation starts)
  Status InstallDynamics();
  void PrintProgress(bool force);
  // Gradient steps so far and how many were refused as non-finite: the dynamics model's for
  // MODEL_BASED (whose TdmLearner idles), else the TDM / DDPG / HER learner's.
  int64_t Updates() const;
  int64_t NonfiniteUpdates() const;

  common::ExperimentConfig config_;
  std::string config_text_;
  std::unique_ptr<actor::Env> env_, eval_env_;
  std::unique_ptr<TdmLearner> learner_;
  std::unique_ptr<DynamicsLearner> dynamics_;  // MODEL_BASED only (learner_ then idles)
  std::unique_ptr<actor::Policy> policy_;
  std::unique_ptr<EvalController> eval_controller_;  // eval_control: the policy or a planner
  // control (exploration) through an in-process planner when control.mode is not DIRECT
  std::unique_ptr<planner::Planner> explore_planner_;
  std::unique_ptr<planner::PlanningController> explore_controller_;
  std::unique_ptr<actor::RolloutWorker> worker_;
  ReplayBuffer replay_;
  common::Rng sample_rng_, eval_rng_;
  Batch batch_;
  std::string run_dir_;
  std::vector<EvalRow> rows_;
  int64_t rejected_episodes_ = 0;

  // running sums since the last row / progress line
  std::function<bool()> stop_;  // set_stop
  bool interrupted_ = false;
  UpdateAverages averages_;                          // since the last progress row
  std::vector<learner::GoalProvenance> provenance_;  // of batch_
  double start_time_ = 0, last_row_time_ = 0, last_print_time_ = 0;
  double wall_offset_ = 0;  // wall seconds of the run before a resume
  int64_t last_row_updates_ = 0, last_row_steps_ = 0, last_print_updates_ = 0, last_print_steps_ = 0;
};

}  // namespace tdm::apps
