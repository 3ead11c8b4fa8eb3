#pragma once
// PlannerNode: the tdm-planner service. Follows the learner's newest TDM weights (policy and
// critic of one version, TDM_WEIGHTS) and answers plan requests (TDM_PLAN_REQUEST) from any
// number of actors on TDM_PLAN_REPLY, one request at a time in arrival order. A request is
// planned inside its bus handler, so whoever pumps the bus (this process's loop, or the one
// thread of an embedded run, where an actor waiting for its reply pumps it) gets the reply
// published before the next message is dispatched; requests wait in the transport's queue
// meanwhile, and one that expired there is answered with status 1 without planning.
//
// Every request gets exactly one reply, addressed by (requester, request_id):
//   0 ok; 1 deadline exceeded (it expired in the queue or while planning; no plan);
//   2 invalid request (the error names the field, the value and what was expected);
//   3 not ready (no weights yet for that mode); 4 partial (the deadline stopped planning and
//   the request set best_effort: the best plan so far is in the reply).
// A request addressed to another planner (its `planner` field names one) is left to that one.
// Bytes that do not decode as a request at all cannot be answered; they are counted as drops
// (like every rejected message) and published in TDM_STATS_<sender> at 1 Hz, with the reply counts
// and the plan-time p50/p99 of the last period as counters.
//
// Passive: bus handlers plan and reply; Tick() publishes stats when due. Handlers and Tick run
// on the thread that pumps the bus. Not thread-safe otherwise.

#include <cstdint>
#include <deque>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "common/bus.h"
#include "common/config.h"
#include "common/drop_counters.h"
#include "common/env_spec.h"
#include "common/status.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/weights.h"
#include "planner/planner.h"

namespace tdm::planner {

struct PlannerNodeOptions {
  int planner_id = 0;  // sender "planner-<id>"
  std::string run_id = "run";
  std::string channel_prefix;
  double stats_period_s = 1.0;
  // A request without a deadline (deadline_utime 0), or with a later one, gets this much
  // planning time at most, so no request can hold the service (and the weights) for long.
  double max_plan_ms = 2000.0;
};

struct PlannerNodeCounters {
  int64_t requests = 0;  // decoded requests
  int64_t replies_ok = 0;
  int64_t replies_deadline = 0;
  int64_t replies_invalid = 0;
  int64_t replies_not_ready = 0;
  int64_t replies_partial = 0;
  int64_t weights_applied = 0;
};

class PlannerNode {
 public:
  static Result<std::unique_ptr<PlannerNode>> Create(const common::ExperimentConfig& config,
                                                     const common::EnvSpec& spec, const PlannerNodeOptions& options,
                                                     common::Bus* bus);

  // Publishes stats when due.
  void Tick();

  const PlannerNodeCounters& counters() const { return counters_; }
  const common::DropCounters& drops() const { return drops_; }
  // Where the transport's own drops (the AuthBus's) go, so the stats show them too.
  common::DropCounters* mutable_drops() { return &drops_; }
  // The TDM networks' version, or the dynamics model's (a model-based run).
  int64_t weights_version() const { return planner_->has_tdm() ? planner_->tdm_version() : dynamics_version_; }
  Planner& planner() { return *planner_; }

 private:
  PlannerNode(const common::EnvSpec& spec, const PlannerNodeOptions& options, common::Bus* bus)
      : spec_(spec), options_(options), bus_(bus) {}
  void OnWeights(const lcmt_weights_chunk& chunk);   // decoded and checked (wire::Subscribe)
  void OnRequest(const lcmt_plan_request& request);  // decoded (wire::Subscribe), not yet checked
  void Answer(const lcmt_plan_request& request);
  void Reply(const lcmt_plan_request& request, int8_t status, const std::string& error, const PlanResult* plan);
  void PublishStats();
  std::string Channel(const char* name) const { return options_.channel_prefix + name; }

  common::EnvSpec spec_;
  PlannerNodeOptions options_;
  common::Bus* bus_;
  wire::Identity identity_;
  wire::Dims dims_;
  std::unique_ptr<Planner> planner_;
  std::unique_ptr<common::Mlp> policy_shape_, critic_shape_;  // network shapes for the first install
  std::unique_ptr<wire::WeightsAssembler> policy_assembler_, critic_assembler_;
  std::optional<wire::AssembledWeights> policy_pending_, critic_pending_;
  std::unique_ptr<wire::WeightsAssembler> dynamics_assembler_;  // network "dynamics" (model_based)
  common::MlpShape dynamics_shape_;
  int64_t dynamics_version_ = -1;
  common::DropCounters drops_;
  PlannerNodeCounters counters_;
  std::vector<double> plan_ms_;  // compute times since the last stats
  double start_s_ = 0, last_stats_s_ = 0;
  // last, so they end first: no handler runs on a half-destroyed object
  std::vector<common::Subscription> subscriptions_;
};

}  // namespace tdm::planner
