#include "actor/node/remote_planner.h"

#include <algorithm>
#include <chrono>

#include <fmt/format.h>

#include "common/plan_mode.h"

namespace tdm::actor {

namespace {

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

constexpr int kTimeoutsBeforeBackoff = 3;
constexpr double kPlannerShareOfTimeout = 0.8;
constexpr double kBackoffS = 1.0;

}  // namespace

RemotePlanner::RemotePlanner(common::Bus* bus, wire::Identity identity, wire::Dims dims, std::string request_channel,
                             const common::ControlConfig& control, common::Controller* fallback,
                             common::DropCounters* drops, std::string planner)
    : bus_(bus),
      identity_(std::move(identity)),
      dims_(dims),
      request_channel_(std::move(request_channel)),
      control_(control),
      fallback_(fallback),
      drops_(drops),
      planner_(std::move(planner)),
      next_request_id_(wire::WallClockMicros()) {}

Eigen::VectorXd RemotePlanner::Act(const Eigen::VectorXd& observation, const Eigen::VectorXd& goal, int tau) {
  const double start = NowSeconds();
  // a nested call (a bus handler acting while this one pumps) would steal our reply
  if (in_act_ || (consecutive_timeouts_ >= kTimeoutsBeforeBackoff && start < retry_at_s_)) {
    ++counters_.fallback_skipped;
    version_ = fallback_->version();
    return fallback_->Act(observation, goal, tau);
  }
  lcmt_plan_request request;
  wire::StampHeader(identity_, &request);
  request.planner = planner_;
  request.request_id = next_request_id_++;
  request.mode = common::PlanModeName(control_.mode);
  request.horizon = tau + 1;
  request.num_candidates = control_.num_candidates;
  request.segment_steps = control_.segment_steps;
  request.use_cem = control_.use_cem;
  request.best_effort = control_.best_effort;
  // the planner must finish early enough for the reply to travel: 80% of our wait
  request.deadline_utime =
      request.utime + static_cast<int64_t>(control_.plan_timeout_ms * kPlannerShareOfTimeout * 1000);
  request.obs_dim = static_cast<int32_t>(observation.size());
  request.goal_dim = static_cast<int32_t>(goal.size());
  for (int i = 0; i < observation.size(); ++i) request.state.push_back(static_cast<float>(observation[i]));
  for (int i = 0; i < goal.size(); ++i) request.goal.push_back(static_cast<float>(goal[i]));
  ++counters_.requests;
  in_act_ = true;
  waiting_for_ = request.request_id;
  reply_.reset();
  const Status sent = bus_->Publish(request_channel_, wire::Encode(request));
  if (!sent.ok()) drops_->Count(request_channel_, "publish_failed", sent.message());

  // pump the bus until our reply or the timeout (other handlers run meanwhile, as usual)
  const double timeout_s = control_.plan_timeout_ms / 1e3;
  while (!reply_) {
    const double left = start + timeout_s - NowSeconds();
    if (left <= 0) break;
    const auto wait = std::chrono::milliseconds(std::max<int64_t>(1, static_cast<int64_t>(left * 1e3)));
    if (!bus_->HandleFor(std::min(wait, std::chrono::milliseconds(5))).ok()) break;
  }
  if (!reply_) (void)bus_->HandleFor(std::chrono::milliseconds(0));  // one last look at what arrived
  waiting_for_ = 0;
  in_act_ = false;
  if (!reply_) {
    ++counters_.fallback_timeout;
    if (++consecutive_timeouts_ >= kTimeoutsBeforeBackoff) retry_at_s_ = NowSeconds() + kBackoffS;
    last_error_ = fmt::format("no reply to request {} within {} ms", request.request_id, control_.plan_timeout_ms);
    version_ = fallback_->version();
    return fallback_->Act(observation, goal, tau);
  }
  consecutive_timeouts_ = 0;
  const lcmt_plan_reply reply = std::move(*reply_);
  reply_.reset();
  if (reply.status != 0 && reply.status != 4) {
    ++counters_.fallback_status;
    last_error_ = fmt::format("status {}: {}", reply.status, reply.error);
    version_ = fallback_->version();
    return fallback_->Act(observation, goal, tau);
  }
  ++counters_.plans;
  if (reply.status == 4) ++counters_.partial_plans;
  counters_.reply_ms_total += (NowSeconds() - start) * 1e3;
  version_ = reply.weights_version;
  Eigen::VectorXd action(dims_.action_dim);
  for (int i = 0; i < dims_.action_dim; ++i) action[i] = reply.action[i];
  return action;
}

void RemotePlanner::OnReply(lcmt_plan_reply reply) {
  if (reply.requester != identity_.sender) return;  // another actor's
  if (waiting_for_ == 0 || reply.request_id != waiting_for_) {
    ++counters_.late_replies;
    return;
  }
  reply_ = std::move(reply);
}

}  // namespace tdm::actor
