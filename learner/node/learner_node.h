#pragma once
// LearnerNode: the learner of a distributed run.
//  - Receives transition batches (TDM_TRANSITIONS) from any number of actors; an
//    EpisodeAssembler (episode_assembler.h) turns them into whole episodes within the task's
//    bounds and says which gaps to ask for again; they go into the replay buffer. Loss that
//    cannot be recovered is counted (DropCounters) and published, never silent.
//  - Rate limiter (learner/rate_limiter.h, Reverb's samples-per-insert): updates = I x env
//    steps stored since the replay first held a batch; the step budget it publishes
//    (TDM_CONTROL) lets actors run at most `step_slack` env steps ahead of the updates,
//    whatever their number. Only stored steps count toward run.env_steps.
//  - Publishes policy weights (TDM_WEIGHTS, chunked + crc) every K updates and
//    re-announces the newest version periodically; TDM_STATS_learner at 1 Hz.
//  - What it trains, its seeds, replay, evaluation, progress rows, checkpoints and --resume are
//    a TrainingRun's (learner/run/training_run.h), as in tdm-train: this node feeds it from
//    the wire. MODEL_BASED trains the dynamics model; its normalisation comes from the first
//    optim.dynamics_normalization_episodes stored episodes, which the actors collect with
//    uniform actions while no model exists; no update is due before it (the warm-up). The
//    model (network and normalisers) goes out as network "dynamics", which the planner
//    service plans through.
//  - Evaluates with its own eval env (optional) every eval.every_env_steps.
//
// Passive: bus handlers plus Tick(), on the thread that pumps the bus.

#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "actor/env.h"
#include "actor/policy.h"
#include "common/bus.h"
#include "common/config.h"
#include "common/drop_counters.h"
#include "common/status.h"
#include "lcmtypes/codec.h"
#include "learner/dynamics_learner.h"
#include "learner/node/episode_assembler.h"
#include "learner/rate_limiter.h"
#include "learner/replay_buffer.h"
#include "learner/run/progress.h"
#include "learner/run/training_run.h"
#include "learner/tdm_learner.h"

namespace tdm::learner {

struct LearnerNodeOptions {
  std::string run_id = "run";
  std::string channel_prefix;
  std::string run_dir;                  // progress.csv, config.pbtxt, checkpoint.pb; "" = none
  std::string config_text;              // written to run_dir/config.pbtxt and checkpoints
  bool resume = false;                  // load run_dir/checkpoint.pb (+ its replay snapshot if there) at start
  bool overwrite = false;               // a new run in a folder that holds one: move that aside (run_folder.h)
  int64_t weights_every_updates = 250;  // publish a new policy version this often
  double weights_reannounce_s = 1.0;    // re-send the newest version this often
  double control_period_s = 0.05;       // TDM_CONTROL at least this often [s]
  double control_min_gap_s = 0.002;     // and on every budget change, at most this often [s]
  double stats_period_s = 1.0;
  int64_t step_slack = 0;             // env steps actors may run ahead; 0 = one horizon
  double resend_after_s = 0.2;        // ask for a missing batch (again) after this
  double give_up_gap_s = 5.0;         // then count it lost and move on
  size_t max_actors = 256;            // actor ids followed at once (idle ones make room)
  double actor_idle_expire_s = 30.0;  // [s] an actor this quiet may give its place to a new one
  double bound_margin = 1.0;          // observations/goals within EnvSpec::observation_bound x this
  double max_tick_s = 0.02;           // update time per Tick before pumping the bus again
};

struct LearnerNodeCounters {
  int64_t steps_received = 0;  // transitions accepted in order (a resumed run's included)
  int64_t steps_stored = 0;    // env steps in whole episodes stored: what the budget counts (the rate limiter's)
  int64_t episodes_stored = 0;
  int64_t transitions_dropped = 0;  // accepted transitions thrown away (restart, lost gap, bounds)
  int64_t resend_requests = 0;
  int64_t batches_recovered = 0;  // arrived after a resend request
  int64_t batches_lost = 0;       // given up on
  int64_t weights_published = 0;
};

class LearnerNode {
 public:
  static Result<std::unique_ptr<LearnerNode>> Create(const common::ExperimentConfig& config,
                                                     const common::EnvSpec& spec, const LearnerNodeOptions& options,
                                                     std::unique_ptr<actor::Env> eval_env, common::Bus* bus);

  // Runs due updates (at most max_tick_s), evaluates, checkpoints, publishes.
  Status Tick();

  // Writes run_dir/checkpoint.pb now (e.g. on SIGINT). No-op without a run_dir.
  Status WriteCheckpointNow() { return SaveCheckpoint(); }

  // The budget is used up and every due update done; the stop flag has been published.
  bool done() const { return done_; }
  LearnerNodeCounters counters() const;
  const common::DropCounters& drops() const { return drops_; }
  // Where the transport's own drops (the AuthBus's) go, so the stats show them too.
  common::DropCounters* mutable_drops() { return &drops_; }
  const TdmLearner& learner() const { return run_->tdm(); }
  const ReplayBuffer& replay() const { return run_->replay(); }
  const std::vector<EvalRow>& rows() const { return run_->rows(); }
  int64_t target_updates() const { return rate_.TargetUpdates(); }
  int64_t incarnation() const { return incarnation_; }
  // Actors (streams) this learner process has heard from.
  size_t actors_heard() const { return assembler_.num_streams(); }
  // Updates are due: the caller should not sleep on the bus.
  bool busy() const { return !done_ && Updates() < target_updates(); }
  int64_t step_budget() const { return rate_.StepBudget(Updates(), steps_held()); }
  // Updates done: the TDM learner's, or the dynamics model's (MODEL_BASED).
  int64_t Updates() const { return run_->updates(); }
  const DynamicsLearner* dynamics() const { return run_->dynamics(); }
  // Env steps of episodes still arriving: neither stored nor thrown away yet.
  int64_t steps_held() const { return assembler_.held_steps(); }
  // The run-wide env steps the actors' accounting counts: stored plus held (a thrown-away
  // episode's steps leave it, so the actors replace them).
  int64_t steps_accounted() const { return rate_.stored_steps() + steps_held(); }

 private:
  LearnerNode(const common::ExperimentConfig& config, const common::EnvSpec& spec, const LearnerNodeOptions& options,
              RateLimiter rate, int64_t incarnation, common::Bus* bus);
  void OnTransitions(lcmt_transition_batch batch);  // decoded and checked (wire::Subscribe)
  void Store(std::vector<common::Episode> episodes);
  Status RunUpdates();
  Status MaybeEvaluate();
  void Publish(const char* channel, const std::vector<uint8_t>& bytes);  // counts failures
  void PublishWeights(bool new_version);
  void PublishControl();
  void PublishStats(double now);
  Status SaveCheckpoint();
  std::string Channel(const char* name) const { return options_.channel_prefix + name; }

  common::ExperimentConfig config_;
  common::EnvSpec spec_;
  LearnerNodeOptions options_;
  common::Bus* bus_;
  wire::Identity identity_;
  wire::Dims dims_;
  std::unique_ptr<TrainingRun> run_;
  common::DropCounters drops_;
  LearnerNodeCounters counters_;  // this node's part (the assembler and the rate limiter keep the rest)
  int64_t resumed_steps_ = 0;     // env steps before a resume
  EpisodeAssembler assembler_;

  RateLimiter rate_;
  int64_t resumed_updates_offset_ = 0;
  int64_t next_eval_steps_ = 0;
  int64_t pending_eval_steps_ = -1;  // an evaluation point reached, waiting for its updates
  int64_t next_checkpoint_steps_ = 0;
  int64_t published_version_ = -1;
  int64_t incarnation_ = 0;  // [us] this learner process's start, stamped on weights
  int64_t last_budget_sent_ = -1;
  std::vector<std::vector<uint8_t>> weights_cache_;  // chunks of the newest version
  bool done_ = false;
  double start_s_ = 0, last_control_s_ = -1e9, last_stats_s_ = 0, last_announce_s_ = 0;
  int64_t last_stats_updates_ = 0, last_stats_steps_ = 0;
  // last, so they end first: no handler runs on a half-destroyed object
  std::vector<common::Subscription> subscriptions_;
};

}  // namespace tdm::learner
