#pragma once
// RemotePlanner: an actor's view of the tdm-planner service as a common::Controller. Act()
// publishes a plan request (TDM_PLAN_REQUEST) and pumps the bus until the matching reply
// (requester = this actor, same request_id) arrives or plan_timeout_ms passes; a reply with
// a plan (status 0, or 4 when best_effort) gives the action, anything else -- timeout, an
// error status, a malformed reply -- falls back to the in-process policy (eq. 9) and is
// counted by cause. After 3 timeouts in a row the planner is taken as gone: the actor acts
// with the policy alone and asks again once a second (each skipped step is counted), so a
// dead planner costs one timeout per second, not one per step.
// Replies to other actors are ignored; late replies to this one are counted and dropped.
// The request's deadline is 80% of plan_timeout_ms, leaving the rest for the reply's trip.
// Not thread-safe: the actor's thread calls Act and (through the bus pump) OnReply.

#include <cstdint>
#include <map>
#include <optional>
#include <string>

#include "common/bus.h"
#include "common/config.h"
#include "common/controller.h"
#include "common/drop_counters.h"
#include "lcmtypes/codec.h"

namespace tdm::actor {

struct RemotePlannerCounters {
  int64_t requests = 0;
  int64_t plans = 0;             // actions that came from the planner (status 0 or 4)
  int64_t partial_plans = 0;     // of which status 4
  int64_t fallback_timeout = 0;  // no reply in time
  int64_t fallback_status = 0;   // a reply without a plan (deadline, invalid, not ready)
  int64_t fallback_skipped = 0;  // steps not even asked (planner taken as gone)
  int64_t late_replies = 0;      // replies after their request had fallen back
  double reply_ms_total = 0;     // request to reply, over `plans`
  int64_t fallbacks() const { return fallback_timeout + fallback_status + fallback_skipped; }
};

class RemotePlanner final : public common::Controller {
 public:
  // `bus`, `fallback` and `drops` must outlive this. The owner subscribes OnReply to the
  // replies (wire::Subscribe<lcmt_plan_reply>, which counts the refused ones) and ends that
  // subscription before this goes.
  // `planner` names the planner to ask ("planner-1"), "" = any.
  RemotePlanner(common::Bus* bus, wire::Identity identity, wire::Dims dims, std::string request_channel,
                const common::ControlConfig& control, common::Controller* fallback, common::DropCounters* drops,
                std::string planner = "");

  Eigen::VectorXd Act(const Eigen::VectorXd& observation, const Eigen::VectorXd& goal, int tau) override;
  int64_t version() const override { return version_; }
  void OnReply(lcmt_plan_reply reply);  // decoded and checked (wire::Subscribe)

  const RemotePlannerCounters& counters() const { return counters_; }
  const std::string& last_error() const { return last_error_; }

 private:
  common::Bus* bus_;
  wire::Identity identity_;
  wire::Dims dims_;
  std::string request_channel_;
  common::ControlConfig control_;
  common::Controller* fallback_;
  common::DropCounters* drops_;
  std::string planner_;
  RemotePlannerCounters counters_;
  int64_t next_request_id_;  // starts at the wall clock [us]: a restarted actor never reuses ids
  bool in_act_ = false;
  int64_t waiting_for_ = 0;  // request id being waited for (0: none)
  std::optional<lcmt_plan_reply> reply_;
  int consecutive_timeouts_ = 0;
  double retry_at_s_ = 0;
  int64_t version_ = 0;
  std::string last_error_;
};

}  // namespace tdm::actor
