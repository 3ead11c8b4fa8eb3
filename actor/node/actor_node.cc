#include "actor/node/actor_node.h"

#include <chrono>
#include <cmath>
#include <limits>

#include <fmt/format.h>

#include <spdlog/spdlog.h>

#include "actor/uniform_controller.h"
#include "common/log.h"
#include "common/tdm_networks.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/typed_subscribe.h"

namespace tdm::actor {
namespace {

constexpr int kMaxResendRanges = 64;

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

common::Mlp PolicyNetwork(const common::EnvSpec& spec, const common::NetworkConfig& net) {
  return common::Mlp(common::TdmPolicyShape(spec, net));
}

}  // namespace

ActorNode::ActorNode(const common::ExperimentConfig& config, const ActorNodeOptions& options, std::unique_ptr<Env> env,
                     common::Bus* bus)
    : config_(config), options_(options), env_(std::move(env)), bus_(bus) {}

Result<std::unique_ptr<ActorNode>> ActorNode::Create(const common::ExperimentConfig& config,
                                                     const ActorNodeOptions& options, std::unique_ptr<Env> env,
                                                     common::Bus* bus) {
  if (env == nullptr || bus == nullptr) return InvalidArgumentError("ActorNode::Create: env and bus are required");
  if (options.actor_id < 0) return InvalidArgumentError(fmt::format("actor_id: {} (expected >= 0)", options.actor_id));
  if (options.max_batch_transitions < 1 || options.resend_ring_batches < 1 || options.steps_per_tick < 1) {
    return InvalidArgumentError(
        "ActorNodeOptions: max_batch_transitions, resend_ring_batches, steps_per_tick must be >= 1");
  }
  if (!(options.resend_bytes_per_s > 0)) {
    return InvalidArgumentError(fmt::format("resend_bytes_per_s: {} (expected > 0)", options.resend_bytes_per_s));
  }
  std::unique_ptr<ActorNode> node(new ActorNode(config, options, std::move(env), bus));
  const common::EnvSpec& spec = node->env_->spec();
  node->identity_ = wire::Identity{options.run_id, fmt::format("actor-{}", options.actor_id)};
  node->dims_ = wire::Dims{spec.observation_dim, spec.action_dim, spec.goal_dim()};
  node->policy_ = std::make_unique<Policy>(spec, PolicyNetwork(spec, config.policy));
  node->worker_ = std::make_unique<RolloutWorker>(node->env_.get(), config.exploration,
                                                  common::RolloutTauMax(config, config.control), options.seed);
  node->assembler_ = std::make_unique<wire::WeightsAssembler>("policy", node->policy_->network().num_params(),
                                                              &node->drops_, node->Channel(wire::kWeightsChannel));
  // weights whose forward pass gives a NaN action never reach the env
  const Policy* policy = node->policy_.get();
  const int tau_max = common::RolloutTauMax(config, config.control);
  node->assembler_->SetValidator(
      [policy, tau_max](const Eigen::VectorXf& params) { return policy->TrialForward(params, tau_max); });
  if (config.control.use_planner_service) {
    if (config.control.mode == common::PlanMode::kDirect) {
      return InvalidArgumentError(
          "control.use_planner_service is true with control.mode DIRECT: direct needs no "
          "planner; set a planner mode (GOAL_SAMPLING, MULTI_STEP, ...) or turn it off");
    }
    // a model-based run has no policy: until the planner has a model (and whenever it cannot
    // answer) the actor acts uniformly, which is what the model's normalisation needs
    common::Controller* fallback = node->policy_.get();
    if (config.control.mode == common::PlanMode::kModelBased) {
      node->uniform_ = std::make_unique<UniformController>(spec.action_dim, options.seed * 7919 + 17);
      fallback = node->uniform_.get();
      node->have_weights_ = true;  // no policy weights will come, and none are needed
    }
    node->remote_ = std::make_unique<RemotePlanner>(
        bus, node->identity_, node->dims_, node->Channel(wire::kPlanRequestChannel), config.control, fallback,
        &node->drops_,
        config.control.num_planners > 0 ? fmt::format("planner-{}", options.actor_id % config.control.num_planners)
                                        : std::string());
  } else if (config.control.mode != common::PlanMode::kDirect) {
    return InvalidArgumentError(
        "control.mode is not DIRECT but control.use_planner_service is false: actors plan "
        "only through tdm-planner (evaluation plans in process via eval_control)");
  }
  node->incarnation_ = wire::WallClockMicros();
  node->start_s_ = node->last_stats_s_ = node->last_control_s_ = node->resend_refill_s_ = NowSeconds();
  node->resend_tokens_ = options.resend_bytes_per_s;
  node->env_->UseDropCounters(&node->drops_);
  ActorNode* self = node.get();
  const std::string run_id = options.run_id;
  TDM_RETURN_IF_ERROR(common::Keep(wire::Subscribe<lcmt_weights_chunk>(
                                       bus, node->Channel(wire::kWeightsChannel), &node->drops_,
                                       [run_id](const uint8_t* d, size_t n, std::string* why) {
                                         return wire::DecodeWeightsChunk(d, n, run_id, why);
                                       },
                                       [self](lcmt_weights_chunk chunk) { self->OnWeights(chunk); }),
                                   &node->subscriptions_));
  if (node->remote_) {
    const wire::Dims dims = node->dims_;
    TDM_RETURN_IF_ERROR(common::Keep(wire::Subscribe<lcmt_plan_reply>(
                                         bus, node->Channel(wire::kPlanReplyChannel), &node->drops_,
                                         [run_id, dims](const uint8_t* d, size_t n, std::string* why) {
                                           return wire::DecodePlanReply(d, n, run_id, dims, why);
                                         },
                                         [self](lcmt_plan_reply reply) { self->remote_->OnReply(std::move(reply)); }),
                                     &node->subscriptions_));
  }
  TDM_RETURN_IF_ERROR(common::Keep(wire::Subscribe<lcmt_learner_control>(
                                       bus, node->Channel(wire::kControlChannel), &node->drops_,
                                       [run_id](const uint8_t* d, size_t n, std::string* why) {
                                         return wire::DecodeLearnerControl(d, n, run_id, why);
                                       },
                                       [self](lcmt_learner_control control) { self->OnControl(control); }),
                                   &node->subscriptions_));
  common::Logger(node->identity_.sender)
      ->info("{} up: task {}, incarnation {}, run {}", node->identity_.sender, spec.name, node->incarnation_,
             options.run_id);
  return node;
}

void ActorNode::OnWeights(const lcmt_weights_chunk& chunk) {
  const std::string channel = Channel(wire::kWeightsChannel);
  if (chunk.network != "policy") return;  // other networks are for other nodes
  auto assembled = assembler_->Add(chunk);
  if (!assembled) return;
  Status applied = policy_->SetParams(assembled->params, assembled->version);
  if (!applied.ok()) {
    drops_.Count(channel, "rejected_params", applied.message());
    return;
  }
  have_weights_ = true;
  ++counters_.weights_applied;
}

void ActorNode::OnControl(const lcmt_learner_control& control) {
  // the learner's budget is at most the run's, plus the steps of episodes it is still
  // receiving (at most a horizon per actor it lists): anything above is not from a learner
  // of this run, and none of the message is followed
  const int64_t horizon = std::max(1, env_->spec().horizon);
  const int64_t most = config_.run.env_steps + horizon * std::max<int64_t>(1, control.num_actors);
  if (control.step_budget > most || control.env_steps_received > most) {
    drops_.Count(Channel(wire::kControlChannel), "implausible_budget",
                 fmt::format("step_budget {} / env_steps_received {} (expected at most {}: run.env_steps {} + a "
                             "horizon of {} per listed actor)",
                             control.step_budget, control.env_steps_received, most, config_.run.env_steps, horizon));
    return;
  }
  // a stop ends this actor only if it is meant for it: the learner lists this process (it has
  // heard it), or the stop was sent well after this process started. An earlier run's stop,
  // replayed with the same key and run id to a new run's actors before their learner has
  // heard them, is neither (and none of it is followed).
  if (control.stop) {
    bool lists_me = false;
    for (int i = 0; i < control.num_actors; ++i) {
      lists_me |= control.actor_id[i] == options_.actor_id && control.actor_incarnation[i] == incarnation_;
    }
    const int64_t after_start_us = control.utime - incarnation_;
    if (!lists_me && after_start_us < kStopAfterStartUs) {
      drops_.Count(Channel(wire::kControlChannel), "stop_not_for_this_actor",
                   fmt::format("a stop that does not list actor {} incarnation {} and was sent {:.1f} s after it "
                               "started (expected one listing it, or sent at least {:.0f} s after its start: an "
                               "earlier run's stop?)",
                               options_.actor_id, incarnation_, after_start_us * 1e-6, kStopAfterStartUs * 1e-6));
      return;
    }
  }
  have_control_ = true;
  last_control_s_ = NowSeconds();
  step_budget_ = control.step_budget;
  run_steps_received_ = control.env_steps_received;
  learner_weights_version_ = control.weights_version;
  if (control.stop) stopped_ = true;
  // my steps the learner has: those published in batches before its next expected seq.
  // A learner that does not list me yet (just started or restarted) has counted whatever
  // it kept of mine in env_steps_received already: only my unpublished steps are in flight.
  my_acked_steps_ = steps_published_;
  for (int i = 0; i < control.num_actors; ++i) {
    if (control.actor_id[i] != options_.actor_id || control.actor_incarnation[i] != incarnation_) continue;
    const int64_t next = control.actor_next_seq[i];
    my_acked_steps_ = 0;
    // the learner lacks my newest batches and no later one will show it the gap (a lost
    // tail): send the newest again, at most every resend_tail_after_s; once it arrives
    // the learner sees any gap before it and asks for exactly that
    const double now = NowSeconds();
    if (next < next_seq_ && now - last_publish_s_ > options_.resend_tail_after_s &&
        now - last_tail_resend_s_ > options_.resend_tail_after_s) {
      last_tail_resend_s_ = now;
      std::set<int64_t> tail;
      Resend(next_seq_ - 1, next_seq_ - 1, &tail);
    }
    if (next <= 0) break;
    if (!ring_.empty() && next - 1 >= ring_.back().seq) {
      my_acked_steps_ = ring_.back().steps_through;
    } else {
      for (const Sent& sent : ring_) {
        if (sent.seq == next - 1) my_acked_steps_ = sent.steps_through;
      }
    }
  }
  // at most kMaxResendRanges ranges per control message are honoured (the learner sends
  // at most 32 per actor); each costs at most one pass over the ring, and a batch asked for
  // by several ranges of one message goes out once
  int honoured = 0;
  std::set<int64_t> resent;
  for (int i = 0; i < control.num_resend; ++i) {
    if (control.resend_actor[i] == options_.actor_id && control.resend_incarnation[i] == incarnation_) {
      if (++honoured > kMaxResendRanges) {
        drops_.Count(Channel(wire::kControlChannel), "too_many_resend_ranges",
                     fmt::format("control asks for more than {} resend ranges of actor {}; the rest ignored",
                                 kMaxResendRanges, options_.actor_id));
        break;
      }
      Resend(control.resend_first_seq[i], control.resend_last_seq[i], &resent);
    }
  }
}

void ActorNode::Resend(int64_t first, int64_t last, std::set<int64_t>* done) {
  // walk the ring, not the range: a request for [0, INT64_MAX] costs one pass over what we
  // hold, and what is not held any more is counted once
  if (last < first) return;
  const double now = NowSeconds();
  const double burst = options_.resend_bytes_per_s;  // one second's worth
  resend_tokens_ = std::min(burst, resend_tokens_ + (now - resend_refill_s_) * options_.resend_bytes_per_s);
  resend_refill_s_ = now;
  int64_t found = 0;
  for (const Sent& sent : ring_) {
    if (sent.seq < first || sent.seq > last) continue;
    ++found;
    if (!done->insert(sent.seq).second) continue;  // already re-sent for this message
    if (resend_tokens_ < static_cast<double>(sent.bytes.size())) {
      drops_.Count(Channel(wire::kControlChannel), "resend_budget",
                   fmt::format("actor {}: re-sending seq {} would pass {:.0f} bytes/s; it waits for the next ask",
                               options_.actor_id, sent.seq, options_.resend_bytes_per_s));
      break;
    }
    resend_tokens_ -= static_cast<double>(sent.bytes.size());
    // re-send the stored encoding with the resend flag set
    std::string reason;
    auto batch = wire::DecodeTransitionBatch(sent.bytes.data(), sent.bytes.size(), options_.run_id, dims_, &reason);
    if (!batch.ok()) continue;
    batch->resend = true;
    wire::StampHeader(identity_, &*batch);
    const Status published = bus_->Publish(Channel(wire::kTransitionsChannel), wire::Encode(*batch));
    if (!published.ok()) drops_.Count(Channel(wire::kTransitionsChannel), "publish_failed", published.message());
    ++counters_.batches_resent;
  }
  // misses: the part of the range we ever sent (seq < next_seq_) but no longer hold
  const int64_t sent_last = std::min(last, next_seq_ - 1);
  if (sent_last >= first) counters_.resend_misses += (sent_last - first + 1) - found;
}

Status ActorNode::PublishEpisode(const common::Episode& episode) {
  const int length = episode.length();
  for (int t0 = 0; t0 < length; t0 += options_.max_batch_transitions) {
    const int t1 = std::min(length, t0 + options_.max_batch_transitions);
    const int n = t1 - t0;
    lcmt_transition_batch batch;
    wire::StampHeader(identity_, &batch);
    batch.actor_id = options_.actor_id;
    batch.incarnation = incarnation_;
    batch.seq = next_seq_++;
    batch.policy_version = policy_->version();
    batch.resend = false;
    batch.obs_dim = dims_.obs_dim;
    batch.action_dim = dims_.action_dim;
    batch.goal_dim = dims_.goal_dim;
    batch.num_transitions = n;
    batch.episode_id.assign(n, episode.id);
    batch.step_index.resize(n);
    batch.observation.assign(n, std::vector<float>(dims_.obs_dim));
    batch.next_observation.assign(n, std::vector<float>(dims_.obs_dim));
    batch.action.assign(n, std::vector<float>(dims_.action_dim));
    batch.rollout_goal.assign(n, std::vector<float>(dims_.goal_dim));
    batch.terminated.assign(n, false);
    batch.truncated.assign(n, false);
    batch.truncation_reason.assign(n, "");
    for (int i = 0; i < n; ++i) {
      const int t = t0 + i;
      batch.step_index[i] = t;
      for (int d = 0; d < dims_.obs_dim; ++d) {
        batch.observation[i][d] = static_cast<float>(episode.observations(d, t));
        batch.next_observation[i][d] = static_cast<float>(episode.observations(d, t + 1));
      }
      for (int d = 0; d < dims_.action_dim; ++d) batch.action[i][d] = static_cast<float>(episode.actions(d, t));
      for (int d = 0; d < dims_.goal_dim; ++d) batch.rollout_goal[i][d] = static_cast<float>(episode.goal[d]);
    }
    if (t1 == length) {
      batch.terminated[n - 1] = episode.terminated;
      batch.truncated[n - 1] = !episode.terminated;
      batch.truncation_reason[n - 1] = episode.terminated ? "" : episode.truncation_reason;
    }
    std::vector<uint8_t> bytes = wire::Encode(batch);
    // a failed send is a gap like a lost packet: the batch stays in the ring for a resend
    const Status sent = bus_->Publish(Channel(wire::kTransitionsChannel), bytes);
    if (!sent.ok()) drops_.Count(Channel(wire::kTransitionsChannel), "publish_failed", sent.message());
    steps_published_ += n;
    last_publish_s_ = NowSeconds();
    ring_.push_back(Sent{batch.seq, steps_published_, std::move(bytes)});
    while (static_cast<int>(ring_.size()) > options_.resend_ring_batches) ring_.pop_front();
    ++counters_.batches_sent;
  }
  return OkStatus();
}

double ActorNode::learner_quiet_s() const { return NowSeconds() - last_control_s_; }

Status ActorNode::Tick() {
  waiting_ = false;
  if (!stopped_) {
    for (int i = 0; i < options_.steps_per_tick; ++i) {
      if (!worker_->in_episode()) {
        // a new episode only with weights and while the run-wide steps are under budget;
        // a started episode always finishes (the learner trains on whole episodes only)
        const int64_t estimate = run_steps_received_ + (counters_.env_steps - my_acked_steps_);
        if (!have_weights_ || !have_control_ || estimate >= step_budget_) {
          waiting_ = true;
          ++counters_.budget_waits;
          break;
        }
      }
      env_->SetWeightsInfo(WeightsInfo{policy_->version(), learner_weights_version_, NowSeconds() - last_control_s_});
      Result<StepOutcome> stepped = worker_->Step(controller());
      if (!stepped.ok() && stepped.status().code() == StatusCode::kUnavailable) {
        // the env cannot run now (a robot that does not answer, an e-stop): wait and retry
        ++counters_.env_unavailable;
        waiting_ = true;
        const double now = NowSeconds();
        if (now - last_unavailable_log_s_ >= 5.0) {
          common::Logger(identity_.sender)
              ->warn("{} waits for its env ({} times so far): {}", identity_.sender, counters_.env_unavailable,
                     stepped.status().message());
          last_unavailable_log_s_ = now;
        }
        break;
      }
      TDM_ASSIGN_OR_RETURN(StepOutcome outcome, std::move(stepped));
      if (worker_->counters().non_finite_actions > non_finite_actions_) {
        non_finite_actions_ = worker_->counters().non_finite_actions;
        drops_.Count(Channel(wire::kWeightsChannel), "non_finite_action",
                     fmt::format("policy version {} gave a non-finite action; the episode ended there (truncated)",
                                 policy_->version()));
      }
      counters_.env_steps = worker_->counters().env_steps;
      counters_.episodes = worker_->counters().episodes;
      if (outcome.episode.has_value()) TDM_RETURN_IF_ERROR(PublishEpisode(*outcome.episode));
    }
  }
  if (NowSeconds() - last_stats_s_ >= options_.stats_period_s) PublishStats();
  return OkStatus();
}

void ActorNode::PublishStats() {
  const double now = NowSeconds();
  lcmt_node_stats stats;
  wire::StampHeader(identity_, &stats);
  stats.role = "actor";
  stats.uptime_s = now - start_s_;
  stats.env_steps = counters_.env_steps;
  stats.updates = 0;
  stats.updates_per_s = 0;
  stats.env_steps_per_s = (counters_.env_steps - last_stats_steps_) / std::max(1e-9, now - last_stats_s_);
  stats.replay_size = 0;
  stats.episodes = counters_.episodes;
  stats.critic_loss = 0;
  stats.policy_loss = 0;
  stats.eval_final_distance = -1.0;  // actors do not evaluate
  stats.weights_version = policy_->version();
  stats.weights_lag = std::max<int64_t>(0, learner_weights_version_ - policy_->version());
  std::vector<std::pair<std::string, double>> counters = env_->Counters();
  counters.emplace_back("env_unavailable", static_cast<double>(counters_.env_unavailable));
  if (remote_) {
    const RemotePlannerCounters& c = remote_->counters();
    counters.insert(counters.end(),
                    {{"plan_requests", static_cast<double>(c.requests)},
                     {"plans", static_cast<double>(c.plans)},
                     {"partial_plans", static_cast<double>(c.partial_plans)},
                     {"plan_fallback_timeout", static_cast<double>(c.fallback_timeout)},
                     {"plan_fallback_status", static_cast<double>(c.fallback_status)},
                     {"plan_fallback_skipped", static_cast<double>(c.fallback_skipped)},
                     {"plan_late_replies", static_cast<double>(c.late_replies)},
                     {"plan_reply_ms_mean", c.plans > 0 ? c.reply_ms_total / static_cast<double>(c.plans) : 0.0}});
  }
  wire::SetStatsTables(drops_, counters, &stats);
  const std::string channel = options_.channel_prefix + wire::StatsChannel(identity_.sender);
  const Status sent = bus_->Publish(channel, wire::Encode(stats));
  if (!sent.ok()) drops_.Count(channel, "publish_failed", sent.message());
  last_stats_s_ = now;
  last_stats_steps_ = counters_.env_steps;
}

}  // namespace tdm::actor
