#include "planner/node/planner_node.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <exception>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "common/gemm.h"
#include "common/log.h"
#include "common/percentile.h"
#include "common/tdm_networks.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/typed_subscribe.h"

namespace tdm::planner {

namespace {

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

Result<std::unique_ptr<PlannerNode>> PlannerNode::Create(const common::ExperimentConfig& config,
                                                         const common::EnvSpec& spec, const PlannerNodeOptions& options,
                                                         common::Bus* bus) {
  if (bus == nullptr) return InvalidArgumentError("PlannerNode::Create: bus is required");
  if (options.planner_id < 0 || !(options.stats_period_s > 0) || !(options.max_plan_ms > 0)) {
    return InvalidArgumentError(
        fmt::format("PlannerNodeOptions: planner_id {} (expected >= 0), stats_period_s {} "
                    "(expected > 0), max_plan_ms {} (expected > 0)",
                    options.planner_id, options.stats_period_s, options.max_plan_ms));
  }
  std::unique_ptr<PlannerNode> node(new PlannerNode(spec, options, bus));
  TDM_ASSIGN_OR_RETURN(node->planner_, Planner::CreateForRun(spec, config, config.seed + 17));
  node->identity_ = wire::Identity{options.run_id, fmt::format("planner-{}", options.planner_id)};
  node->dims_ = wire::Dims{spec.observation_dim, spec.action_dim, spec.goal_dim()};
  node->policy_shape_ = std::make_unique<common::Mlp>(common::TdmPolicyShape(spec, config.policy));
  node->critic_shape_ = std::make_unique<common::Mlp>(common::TdmCriticShape(spec, config.critic));
  const std::string weights = node->Channel(wire::kWeightsChannel);
  node->policy_assembler_ =
      std::make_unique<wire::WeightsAssembler>("policy", node->policy_shape_->num_params(), &node->drops_, weights);
  node->critic_assembler_ =
      std::make_unique<wire::WeightsAssembler>("critic", node->critic_shape_->num_params(), &node->drops_, weights);
  // a model-based run's model: network and normalisers in one vector (planner/dynamics_model.h);
  // a version that does not make a valid model is dropped before it replaces the last one
  node->dynamics_shape_ = common::DynamicsShape(spec, config.critic);
  node->dynamics_assembler_ = std::make_unique<wire::WeightsAssembler>(
      "dynamics", PackedDynamicsSize(spec, node->dynamics_shape_), &node->drops_, weights);
  node->dynamics_assembler_->SetValidator([spec, shape = node->dynamics_shape_](const Eigen::VectorXf& packed) {
    return UnpackDynamics(spec, shape, packed, 0).status();
  });
  node->start_s_ = node->last_stats_s_ = NowSeconds();
  PlannerNode* self = node.get();
  const std::string run_id = options.run_id;
  TDM_RETURN_IF_ERROR(common::Keep(wire::Subscribe<lcmt_weights_chunk>(
                                       bus, weights, &node->drops_,
                                       [run_id](const uint8_t* d, size_t n, std::string* why) {
                                         return wire::DecodeWeightsChunk(d, n, run_id, why);
                                       },
                                       [self](lcmt_weights_chunk chunk) { self->OnWeights(chunk); }),
                                   &node->subscriptions_));
  // decoded here, checked in OnRequest: a request that decodes gets an answer, even a refusal
  TDM_RETURN_IF_ERROR(common::Keep(
      wire::Subscribe<lcmt_plan_request>(
          bus, node->Channel(wire::kPlanRequestChannel), &node->drops_,
          [](const uint8_t* d, size_t n, std::string* why) { return wire::DecodePlanRequestUnvalidated(d, n, why); },
          [self](lcmt_plan_request request) { self->OnRequest(request); }),
      &node->subscriptions_));
  common::Logger(node->identity_.sender)
      ->info("{} up: task {}, run {}, {} candidates, {} thread(s)", node->identity_.sender, spec.name, options.run_id,
             config.planner.num_candidates, config.planner.threads);
  return node;
}

void PlannerNode::OnWeights(const lcmt_weights_chunk& chunk) {
  const std::string channel = Channel(wire::kWeightsChannel);
  std::optional<wire::AssembledWeights> done;
  if (chunk.network == "policy") {
    done = policy_assembler_->Add(chunk);
    if (done) policy_pending_ = std::move(done);
  } else if (chunk.network == "critic") {
    done = critic_assembler_->Add(chunk);
    if (done) critic_pending_ = std::move(done);
  } else if (chunk.network == "dynamics") {
    done = dynamics_assembler_->Add(chunk);
    if (!done) return;
    Result<DynamicsModel> model = UnpackDynamics(spec_, dynamics_shape_, done->params, done->version);
    if (!model.ok()) {
      drops_.Count(channel, "rejected_params", model.status().message());
      return;
    }
    planner_->SetDynamics(std::move(model).value());
    dynamics_version_ = done->version;
    if (++counters_.weights_applied == 1) {
      common::Logger(identity_.sender)
          ->info("{}: ready: serving plans with model v{}", identity_.sender, done->version);
    }
    return;
  } else {
    return;  // another node's network
  }
  // install a policy and critic of the same version together
  if (!policy_pending_ || !critic_pending_ || policy_pending_->version != critic_pending_->version) return;
  Status applied = planner_->has_tdm() ? planner_->SetTdmParams(policy_pending_->params, critic_pending_->params,
                                                                policy_pending_->version)
                                       : OkStatus();
  if (!planner_->has_tdm()) {
    policy_shape_->params() = policy_pending_->params;
    critic_shape_->params() = critic_pending_->params;
    applied = planner_->SetTdmNetworks(*policy_shape_, *critic_shape_, policy_pending_->version);
  }
  if (!applied.ok()) {
    drops_.Count(channel, "rejected_params", applied.message());
  } else if (++counters_.weights_applied == 1) {
    common::Logger(identity_.sender)
        ->info("{}: ready: serving plans with weights v{}", identity_.sender, planner_->tdm_version());
  }
  policy_pending_.reset();
  critic_pending_.reset();
}

void PlannerNode::OnRequest(const lcmt_plan_request& request) {
  const std::string channel = Channel(wire::kPlanRequestChannel);
  if (!request.planner.empty() && request.planner != identity_.sender) return;  // another planner's
  ++counters_.requests;
  std::string reason;
  const Status valid = wire::ValidatePlanRequest(request, options_.run_id, dims_, &reason);
  if (!valid.ok()) {
    drops_.Count(channel, reason, valid.message());
    // a request from another run is not ours to answer
    if (reason != "run_id") Reply(request, 2, valid.message(), nullptr);
    return;
  }
  try {
    Answer(request);
  } catch (const std::exception& e) {  // e.g. bad_alloc: a handler must not throw
    drops_.Count(channel, "plan_failed", e.what());
    Reply(request, 1, fmt::format("planning failed: {}", e.what()), nullptr);
  }
}

void PlannerNode::Tick() {
  if (NowSeconds() - last_stats_s_ >= options_.stats_period_s) PublishStats();
}

void PlannerNode::Answer(const lcmt_plan_request& m) {
  const int64_t now_us = wire::WallClockMicros();
  if (m.deadline_utime > 0 && now_us >= m.deadline_utime) {
    Reply(m, 1,
          fmt::format("deadline_utime {} passed {:.1f} ms before planning began (sent {:.1f} ms ago)", m.deadline_utime,
                      (now_us - m.deadline_utime) / 1e3, (now_us - m.utime) / 1e3),
          nullptr);
    return;
  }
  auto mode = ParsePlanMode(m.mode);
  if (!mode.ok()) {  // the codec already checked; kept for safety
    Reply(m, 2, mode.status().message(), nullptr);
    return;
  }
  PlanRequest request;
  request.mode = *mode;
  request.state = Eigen::Map<const Eigen::VectorXf>(m.state.data(), m.obs_dim).cast<double>();
  request.goal = Eigen::Map<const Eigen::VectorXf>(m.goal.data(), m.goal_dim).cast<double>();
  request.horizon = m.horizon;
  request.num_candidates = m.num_candidates;
  request.segment_steps = m.segment_steps;
  request.use_cem = m.use_cem != 0;
  const int64_t max_us = static_cast<int64_t>(options_.max_plan_ms * 1000);
  const int64_t budget_us = m.deadline_utime > 0 ? std::min(m.deadline_utime - now_us, max_us) : max_us;
  request.deadline = Clock::now() + std::chrono::microseconds(budget_us);
  auto plan = planner_->Plan(request);
  if (!plan.ok()) {
    const StatusCode code = plan.status().code();
    const int8_t status = code == StatusCode::kFailedPrecondition ? 3 : code == StatusCode::kDeadlineExceeded ? 1 : 2;
    Reply(m, status, plan.status().message(), nullptr);
    return;
  }
  plan_ms_.push_back(plan->compute_ms);
  if (!plan->action.allFinite() || !plan->predicted_goal.allFinite() || !std::isfinite(plan->score)) {
    Reply(m, 3, "the networks produced a non-finite plan (weights diverged?); not ready", nullptr);
    return;
  }
  if (!plan->deadline_exceeded) {
    Reply(m, 0, "", &*plan);
  } else if (m.best_effort) {
    Reply(m, 4,
          fmt::format("deadline reached after {:.1f} ms with {} candidates scored; best plan so far", plan->compute_ms,
                      plan->evaluated),
          &*plan);
  } else {
    Reply(m, 1,
          fmt::format("deadline exceeded: planning took {:.1f} ms, {} candidates scored", plan->compute_ms,
                      plan->evaluated),
          nullptr);
  }
}

void PlannerNode::Reply(const lcmt_plan_request& request, int8_t status, const std::string& error,
                        const PlanResult* plan) {
  lcmt_plan_reply reply;
  wire::StampHeader(identity_, &reply);
  reply.requester = request.sender;
  reply.request_id = request.request_id;
  reply.status = status;
  reply.error = error;
  reply.weights_version = plan ? plan->weights_version : planner_->tdm_version();
  reply.compute_ms = plan ? plan->compute_ms : 0.0;
  reply.score = plan ? static_cast<float>(plan->score) : 0.0f;
  reply.evaluated = plan ? plan->evaluated : 0;
  if (plan) {
    for (int i = 0; i < plan->action.size(); ++i) {
      reply.action.push_back(static_cast<float>(std::clamp(plan->action[i], -1.0, 1.0)));
    }
    for (int i = 0; i < plan->predicted_goal.size(); ++i) {
      reply.predicted_goal.push_back(static_cast<float>(plan->predicted_goal[i]));
    }
  }
  reply.action_dim = static_cast<int32_t>(reply.action.size());
  reply.goal_dim = static_cast<int32_t>(reply.predicted_goal.size());
  switch (status) {
    case 0: ++counters_.replies_ok; break;
    case 1: ++counters_.replies_deadline; break;
    case 2: ++counters_.replies_invalid; break;
    case 3: ++counters_.replies_not_ready; break;
    default: ++counters_.replies_partial; break;
  }
  if (status != 0 && status != 4) {
    common::Logger(identity_.sender)
        ->debug("request {} from {}: status {}: {}", request.request_id, request.sender, status, error);
  }
  const Status sent = bus_->Publish(Channel(wire::kPlanReplyChannel), wire::Encode(reply));
  if (!sent.ok()) drops_.Count(Channel(wire::kPlanReplyChannel), "publish_failed", sent.message());
}

void PlannerNode::PublishStats() {
  const double now = NowSeconds();
  lcmt_node_stats stats;
  wire::StampHeader(identity_, &stats);
  stats.role = "planner";
  stats.uptime_s = now - start_s_;
  stats.env_steps = 0;
  stats.updates = 0;
  stats.updates_per_s = 0;
  stats.env_steps_per_s = 0;
  stats.replay_size = 0;
  stats.episodes = 0;
  stats.critic_loss = 0;
  stats.policy_loss = 0;
  stats.eval_final_distance = -1.0;
  stats.weights_version = weights_version();
  stats.weights_lag = 0;
  wire::SetStatsTables(drops_,
                       {{std::string("gemm_kernel_") + common::GemmKernelName(common::ActiveGemmKernel()), 1.0},
                        {"requests", static_cast<double>(counters_.requests)},
                        {"replies_ok", static_cast<double>(counters_.replies_ok)},
                        {"replies_deadline", static_cast<double>(counters_.replies_deadline)},
                        {"replies_invalid", static_cast<double>(counters_.replies_invalid)},
                        {"replies_not_ready", static_cast<double>(counters_.replies_not_ready)},
                        {"replies_partial", static_cast<double>(counters_.replies_partial)},
                        {"plans_last_period", static_cast<double>(plan_ms_.size())},
                        {"plan_ms_p50", common::Percentile(plan_ms_, 0.5)},
                        {"plan_ms_p99", common::Percentile(plan_ms_, 0.99)}},
                       &stats);
  const std::string channel = options_.channel_prefix + wire::StatsChannel(identity_.sender);
  const Status sent = bus_->Publish(channel, wire::Encode(stats));
  if (!sent.ok()) drops_.Count(channel, "publish_failed", sent.message());
  plan_ms_.clear();
  last_stats_s_ = now;
}

}  // namespace tdm::planner
