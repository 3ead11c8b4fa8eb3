#pragma once
// ActorNode: one actor of a distributed run. Owns an Env and steps it with the newest
// complete policy weights from the learner (TDM_WEIGHTS) plus OU noise; publishes each
// finished episode as transition batches (TDM_TRANSITIONS) with (actor_id, incarnation,
// seq); keeps the last batches in a bounded ring and re-sends them when the learner asks
// (TDM_CONTROL); starts a new episode only while its estimate of the run-wide env steps is
// under the learner's step budget, so the update/step ratio holds however many actors
// run (each may overshoot by at most one episode); publishes TDM_STATS_<sender> at 1 Hz.
// The env may be the hardware bridge (actor/hardware): it hears the weights' freshness before
// each step, counts into the node's drops, and its counters join the stats; an env that says
// Unavailable (the robot does not answer, an e-stop) makes the node wait and retry.
// With control.use_planner_service the actions come from tdm-planner (RemotePlanner: a late
// reply falls back to the policy and is counted); OU noise goes on top either way.
//
// Passive: bus handlers plus Tick(). Whoever owns the bus pumps it (HandleFor) and calls
// Tick() on the same thread; nothing here blocks. Not thread-safe otherwise.

#include <cstdint>
#include <deque>
#include <memory>
#include <set>
#include <string>
#include <vector>

#include "actor/env.h"
#include "actor/node/remote_planner.h"
#include "actor/policy.h"
#include "actor/rollout.h"
#include "common/bus.h"
#include "common/config.h"
#include "common/drop_counters.h"
#include "common/status.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/weights.h"

namespace tdm::actor {

// The seed of actor `actor_id`'s streams in a run of seed `run_seed` (tdm-actor without --seed,
// tdm-run): distinct per actor, the same on every restart.
inline uint64_t ActorSeed(uint64_t run_seed, int actor_id) {
  return run_seed * 1000003ULL + 7919ULL * static_cast<uint64_t>(actor_id + 1);
}

struct ActorNodeOptions {
  int actor_id = 0;  // unique in the run
  std::string run_id = "run";
  std::string channel_prefix;       // prepended to every channel name
  int max_batch_transitions = 200;  // transitions per TDM_TRANSITIONS message
  int resend_ring_batches = 256;    // batches kept for resends
  int steps_per_tick = 25;          // env steps per Tick at most (keeps the bus pumped)
  double stats_period_s = 1.0;
  double resend_tail_after_s = 0.5;  // re-send unacknowledged newest batches after this quiet time
  double resend_bytes_per_s = 16e6;  // re-sent bytes at most this fast (1 s burst); the rest waits for the next ask
  uint64_t seed = 0;                 // rollout seed (actor-specific)
};

struct ActorNodeCounters {
  int64_t env_steps = 0;
  int64_t episodes = 0;
  int64_t batches_sent = 0;
  int64_t batches_resent = 0;
  int64_t resend_misses = 0;  // asked for a batch no longer in the ring
  int64_t budget_waits = 0;   // ticks spent waiting on the step budget
  int64_t weights_applied = 0;
  int64_t env_unavailable = 0;  // Reset/Step said the env cannot run now (waited, retried)
};

class ActorNode {
 public:
  // Subscribes on `bus` (must outlive the node). The env is owned.
  static Result<std::unique_ptr<ActorNode>> Create(const common::ExperimentConfig& config,
                                                   const ActorNodeOptions& options, std::unique_ptr<Env> env,
                                                   common::Bus* bus);

  // Does up to steps_per_tick env steps if weights and budget allow, publishes finished
  // episodes, answers resend requests, publishes stats when due.
  Status Tick();

  // A control message from the learner has arrived.
  bool heard_learner() const { return have_control_; }
  // Seconds since the last control message from the learner, or since the node was made.
  double learner_quiet_s() const;
  bool stopped() const { return stopped_; }  // the learner said the run is over
  // A stop that does not list this process counts only when sent this long after its start
  // [us]: past the wire's clock skew bound, so no earlier run's stop can be it.
  static constexpr int64_t kStopAfterStartUs = 11'000'000;
  bool waiting() const { return waiting_; }  // the last Tick could not step (no weights / budget)
  const ActorNodeCounters& counters() const { return counters_; }
  const common::DropCounters& drops() const { return drops_; }
  // Where the transport's own drops (the AuthBus's) go, so the stats show them too.
  common::DropCounters* mutable_drops() { return &drops_; }
  int64_t policy_version() const { return policy_->version(); }
  // The planner-service client when control.use_planner_service (else null).
  const RemotePlanner* remote_planner() const { return remote_.get(); }
  int64_t incarnation() const { return incarnation_; }
  // The env's own counters (the hardware bridge's), as in the stats.
  std::vector<std::pair<std::string, double>> env_counters() const { return env_->Counters(); }

 private:
  ActorNode(const common::ExperimentConfig& config, const ActorNodeOptions& options, std::unique_ptr<Env> env,
            common::Bus* bus);
  void OnWeights(const lcmt_weights_chunk& chunk);      // decoded and checked (wire::Subscribe)
  void OnControl(const lcmt_learner_control& control);  // decoded and checked
  common::Controller& controller() { return remote_ ? static_cast<common::Controller&>(*remote_) : *policy_; }
  Status PublishEpisode(const common::Episode& episode);
  // Re-sends what the ring holds of [first, last], each batch at most once per `done` set
  // (one control message), within the byte budget.
  void Resend(int64_t first, int64_t last, std::set<int64_t>* done);
  void PublishStats();
  std::string Channel(const char* name) const { return options_.channel_prefix + name; }

  common::ExperimentConfig config_;
  ActorNodeOptions options_;
  std::unique_ptr<Env> env_;
  common::Bus* bus_;
  wire::Identity identity_;
  wire::Dims dims_;
  std::unique_ptr<Policy> policy_;
  std::unique_ptr<RemotePlanner> remote_;        // control.use_planner_service
  std::unique_ptr<common::Controller> uniform_;  // control.mode MODEL_BASED: the planner's fallback
  std::unique_ptr<RolloutWorker> worker_;
  std::unique_ptr<wire::WeightsAssembler> assembler_;
  common::DropCounters drops_;
  ActorNodeCounters counters_;
  int64_t non_finite_actions_ = 0;  // the worker's count already counted as drops
  int64_t incarnation_ = 0;
  int64_t next_seq_ = 0;
  struct Sent {
    int64_t seq = 0;
    int64_t steps_through = 0;  // env steps published up to and including this batch
    std::vector<uint8_t> bytes;
  };
  std::deque<Sent> ring_;  // the newest batches, for resends and in-flight accounting
  int64_t steps_published_ = 0;

  // from the learner's control messages
  bool have_weights_ = false;
  bool have_control_ = false;
  int64_t step_budget_ = 0;
  int64_t run_steps_received_ = 0;
  int64_t my_acked_steps_ = 0;  // steps in batches the learner has (from actor_next_seq)
  int64_t learner_weights_version_ = 0;
  bool stopped_ = false;
  bool waiting_ = false;
  bool in_episode_ = false;
  double last_control_s_ = 0, last_unavailable_log_s_ = -1e9;
  double start_s_ = 0, last_stats_s_ = 0, last_publish_s_ = 0, last_tail_resend_s_ = 0;
  double resend_tokens_ = 0, resend_refill_s_ = 0;  // the resend byte budget (token bucket)
  int64_t last_stats_steps_ = 0;
  // last, so they end first: no handler runs on a half-destroyed object
  std::vector<common::Subscription> subscriptions_;
};

}  // namespace tdm::actor
