#include "learner/node/learner_node.h"

#include <chrono>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "actor/rollout.h"
#include "common/gemm.h"
#include "common/log.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/typed_subscribe.h"
#include "lcmtypes/weights.h"

namespace tdm::learner {
namespace {

constexpr int kMaxResendRangesPerActor = 32;  // per control message
// batches held behind a gap per stream, and bytes in all; beyond them a batch is dropped
// (and recovered by a resend once the gap closes)
constexpr size_t kMaxPendingBatches = 1024;
constexpr size_t kMaxPendingBytes = size_t{64} << 20;

EpisodeAssemblerOptions AssemblerOptions(const LearnerNodeOptions& options, int64_t incarnation) {
  EpisodeAssemblerOptions out;
  out.learner_incarnation = incarnation;
  out.max_streams = options.max_actors;
  out.idle_expire_s = options.actor_idle_expire_s;
  out.max_pending_batches = kMaxPendingBatches;
  out.max_pending_bytes = kMaxPendingBytes;
  out.resend_after_s = options.resend_after_s;
  out.give_up_gap_s = options.give_up_gap_s;
  out.max_resend_ranges = kMaxResendRangesPerActor;
  out.bound_margin = options.bound_margin;
  return out;
}

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

LearnerNode::LearnerNode(const common::ExperimentConfig& config, const common::EnvSpec& spec,
                         const LearnerNodeOptions& options, RateLimiter rate, int64_t incarnation, common::Bus* bus)
    : config_(config),
      spec_(spec),
      options_(options),
      bus_(bus),
      assembler_(spec, AssemblerOptions(options, incarnation), &drops_,
                 options.channel_prefix + wire::kTransitionsChannel),
      rate_(rate),
      incarnation_(incarnation) {}

Result<std::unique_ptr<LearnerNode>> LearnerNode::Create(const common::ExperimentConfig& config,
                                                         const common::EnvSpec& spec, const LearnerNodeOptions& options,
                                                         std::unique_ptr<actor::Env> eval_env, common::Bus* bus) {
  if (bus == nullptr) return InvalidArgumentError("LearnerNode::Create: bus is required");
  const bool model_based = config.algorithm == common::Algorithm::kModelBased;
  if (model_based && !(config.control.mode == common::PlanMode::kModelBased && config.control.use_planner_service)) {
    return InvalidArgumentError(fmt::format(
        "control: mode {}, use_planner_service {} with algorithm MODEL_BASED (expected mode MODEL_BASED through "
        "the planner service: a distributed run's actors plan in tdm-planner; --set control.use_planner_service=true)",
        common::PlanModeName(config.control.mode), config.control.use_planner_service));
  }
  if (config.optim.input_normalization_episodes != 0) {
    return InvalidArgumentError(fmt::format(
        "optim.input_normalization_episodes: {} (expected 0 in a distributed or embedded run, whose actors have no "
        "random-action phase for a TDM; tdm-train supports it)",
        config.optim.input_normalization_episodes));
  }
  RateLimiterOptions rate_options;
  rate_options.updates_per_env_step = config.updates_per_env_step;
  rate_options.step_slack = options.step_slack > 0 ? options.step_slack : spec.horizon;
  rate_options.env_steps = config.run.env_steps;
  rate_options.min_replay_size = common::MinReplayBeforeUpdates(config);
  TDM_ASSIGN_OR_RETURN(RateLimiter rate, RateLimiter::Create(rate_options));
  if (options.max_actors < 1) {
    return InvalidArgumentError(fmt::format("max_actors: {} (expected >= 1)", options.max_actors));
  }
  if (!(options.bound_margin >= 1.0)) {
    return InvalidArgumentError(fmt::format("bound_margin: {} (expected >= 1)", options.bound_margin));
  }
  std::unique_ptr<LearnerNode> node(new LearnerNode(config, spec, options, rate, wire::WallClockMicros(), bus));
  node->identity_ = wire::Identity{options.run_id, "learner"};
  node->dims_ = wire::Dims{spec.observation_dim, spec.action_dim, spec.goal_dim()};
  // the same run as tdm-train's: seeds (the rollout stream is the actors'), replay, learner,
  // evaluation, checkpoints
  TrainingRunOptions run_options;
  run_options.run_dir = options.run_dir;
  run_options.config_text = options.config_text;
  run_options.log_name = "learner";
  TDM_ASSIGN_OR_RETURN(node->run_, TrainingRun::Create(config, spec, run_options, std::move(eval_env)));
  TDM_ASSIGN_OR_RETURN(const CheckpointExtras resumed, node->run_->Open(options.resume, options.overwrite));
  if (options.resume) {
    node->resumed_updates_offset_ = node->Updates();
    node->resumed_steps_ = resumed.env_steps;
    node->counters_.episodes_stored = resumed.episodes;
    // the restored data has had its updates: only new data adds to the target
    node->rate_.Resume(resumed.env_steps, node->resumed_updates_offset_, node->run_->trainable_replay_size());
  }
  // the next evaluation point: the start, or the first one past the rows kept
  const int64_t every = config.eval.every_env_steps;
  const std::vector<EvalRow>& rows = node->run_->rows();
  node->next_eval_steps_ =
      rows.empty() || every <= 0 ? node->rate_.stored_steps() : (rows.back().env_steps / every + 1) * every;
  node->next_checkpoint_steps_ = node->rate_.stored_steps() + config.run.checkpoint_every_env_steps;
  node->start_s_ = node->last_stats_s_ = NowSeconds();

  LearnerNode* self = node.get();
  const std::string run_id = options.run_id;
  const wire::Dims dims = node->dims_;
  TDM_RETURN_IF_ERROR(common::Keep(wire::Subscribe<lcmt_transition_batch>(
                                       bus, node->Channel(wire::kTransitionsChannel), &node->drops_,
                                       [run_id, dims](const uint8_t* d, size_t n, std::string* why) {
                                         return wire::DecodeTransitionBatch(d, n, run_id, dims, why);
                                       },
                                       [self](lcmt_transition_batch batch) { self->OnTransitions(std::move(batch)); }),
                                   &node->subscriptions_));
  node->PublishWeights(/*new_version=*/true);
  common::Logger("learner")->info("learner up: task {}, I = {}, batch {}, budget {} env steps, run {}", spec.name,
                                  config.updates_per_env_step, config.optim.batch_size, config.run.env_steps,
                                  options.run_id);
  return node;
}

// ---- transitions in ----

void LearnerNode::OnTransitions(lcmt_transition_batch batch) {
  const int64_t incarnation = batch.incarnation;
  const int actor_id = batch.actor_id;
  const size_t heard = assembler_.num_streams();
  const int64_t restarts = assembler_.counters().actor_restarts;
  Store(assembler_.Add(std::move(batch), NowSeconds()));
  if (assembler_.counters().actor_restarts > restarts) {
    common::Logger("learner")->info("actor {} rejoined with incarnation {}", actor_id, incarnation);
  } else if (assembler_.num_streams() > heard) {
    common::Logger("learner")->info("actor {} joined with incarnation {}", actor_id, incarnation);
  }
}

void LearnerNode::Store(std::vector<common::Episode> episodes) {
  for (common::Episode& episode : episodes) {
    const int length = episode.length();
    const Status added = run_->AddEpisode(episode);
    if (!added.ok()) {
      counters_.transitions_dropped += length;
      drops_.Count(Channel(wire::kTransitionsChannel), "replay_rejected", added.message());
      continue;
    }
    ++counters_.episodes_stored;
    if (run_->normalization_due()) {
      const Status normalized = run_->Normalize();
      if (normalized.ok()) {
        PublishWeights(/*new_version=*/true);
      } else {
        drops_.Count(Channel(wire::kTransitionsChannel), "normalization_failed", normalized.message());
      }
    }
    rate_.OnStored(rate_.stored_steps() + length, run_->trainable_replay_size());
  }
}

LearnerNodeCounters LearnerNode::counters() const {
  LearnerNodeCounters c = counters_;
  const EpisodeAssemblerCounters& a = assembler_.counters();
  c.steps_stored = rate_.stored_steps();
  c.steps_received = resumed_steps_ + a.steps_received;
  c.transitions_dropped += a.transitions_dropped;
  c.resend_requests = a.resend_requests;
  c.batches_recovered = a.batches_recovered;
  c.batches_lost = a.batches_lost;
  return c;
}

// ---- updates ----

Status LearnerNode::RunUpdates() {
  const double deadline = NowSeconds() + options_.max_tick_s;
  while (Updates() < target_updates() && NowSeconds() < deadline) {
    TDM_RETURN_IF_ERROR(run_->Update());
    if ((Updates() - resumed_updates_offset_) % options_.weights_every_updates == 0) {
      PublishWeights(true);
    }
  }
  return OkStatus();
}

Status LearnerNode::MaybeEvaluate() {
  const int64_t every = config_.eval.every_env_steps;
  if (every <= 0) return OkStatus();
  // an evaluation point is reached when the env steps pass it; it is taken once the
  // updates due for the data up to that point are done (actors run ahead of the updates)
  if (pending_eval_steps_ < 0 && rate_.stored_steps() >= next_eval_steps_) {
    pending_eval_steps_ = next_eval_steps_;
    next_eval_steps_ += every;
  }
  if (pending_eval_steps_ < 0) return OkStatus();
  // a model-based run evaluates once it has a model (the first point waits for the normalisation)
  if (!run_->trained().ready()) return OkStatus();
  if (Updates() < rate_.UpdatesDueAt(pending_eval_steps_)) return OkStatus();
  TDM_RETURN_IF_ERROR(run_->Evaluate(RunPosition{pending_eval_steps_, counters_.episodes_stored, 0}));
  pending_eval_steps_ = -1;
  return OkStatus();
}

Status LearnerNode::SaveCheckpoint() {
  CheckpointExtras extras;
  extras.env_steps = rate_.stored_steps();
  extras.episodes = counters_.episodes_stored;
  return run_->SaveCheckpoint(std::move(extras));
}

// ---- out ----

void LearnerNode::Publish(const char* channel, const std::vector<uint8_t>& bytes) {
  const Status sent = bus_->Publish(Channel(channel), bytes);
  if (!sent.ok()) drops_.Count(Channel(channel), "publish_failed", sent.message());
}

void LearnerNode::PublishWeights(bool new_version) {
  if (new_version) {
    // what goes out: the policy first (actors wait for it) and the critic, or the dynamics
    // model once it has a normalisation (the planner service plans through it)
    const Result<std::vector<WireNetwork>> networks = run_->trained().WireNetworks();
    if (!networks.ok()) {
      drops_.Count(Channel(wire::kWeightsChannel), "unpublishable_model", networks.status().message());
      return;
    }
    if (networks->empty()) return;
    published_version_ = Updates();
    weights_cache_.clear();
    for (const auto& [name, params] : *networks) {
      for (const auto& chunk : wire::ChunkWeights(name, published_version_, params, identity_, incarnation_)) {
        weights_cache_.push_back(wire::Encode(chunk));
      }
    }
    ++counters_.weights_published;
  }
  for (const auto& bytes : weights_cache_) Publish(wire::kWeightsChannel, bytes);
  last_announce_s_ = NowSeconds();
}

void LearnerNode::PublishControl() {
  lcmt_learner_control control;
  wire::StampHeader(identity_, &control);
  control.step_budget = step_budget();
  last_budget_sent_ = control.step_budget;
  control.env_steps_received = steps_accounted();
  control.updates = Updates();
  control.weights_version = published_version_;
  control.stop = done_;
  const double now = NowSeconds();
  for (const StreamState& stream : assembler_.Streams()) {
    control.actor_id.push_back(stream.actor_id);
    control.actor_incarnation.push_back(stream.incarnation);
    control.actor_steps_received.push_back(stream.steps_received);
    control.actor_next_seq.push_back(stream.next_seq);
  }
  for (const ResendRange& range : assembler_.ResendRanges(now)) {
    control.resend_actor.push_back(range.actor_id);
    control.resend_incarnation.push_back(range.incarnation);
    control.resend_first_seq.push_back(range.first_seq);
    control.resend_last_seq.push_back(range.last_seq);
  }
  control.num_actors = static_cast<int32_t>(control.actor_id.size());
  control.num_resend = static_cast<int32_t>(control.resend_actor.size());
  Publish(wire::kControlChannel, wire::Encode(control));
  last_control_s_ = now;
}

void LearnerNode::PublishStats(double now) {
  lcmt_node_stats stats;
  wire::StampHeader(identity_, &stats);
  const double dt = std::max(1e-9, now - last_stats_s_);
  stats.role = "learner";
  stats.uptime_s = now - start_s_;
  stats.env_steps = rate_.stored_steps();
  stats.updates = Updates();
  stats.updates_per_s = (stats.updates - last_stats_updates_) / dt;
  stats.env_steps_per_s = (stats.env_steps - last_stats_steps_) / dt;
  stats.replay_size = run_->replay().size();
  stats.episodes = counters_.episodes_stored;
  stats.critic_loss = run_->averages().critic_loss();
  stats.policy_loss = run_->averages().policy_loss();
  stats.eval_final_distance = rows().empty() ? -1.0 : rows().back().final_distance_mean;
  stats.weights_version = published_version_;
  stats.weights_lag = 0;
  // the GEMM kernel this learner runs (common/gemm.h), as a 1-valued counter named after it
  wire::SetStatsTables(
      drops_, {{std::string("gemm_kernel_") + common::GemmKernelName(common::ActiveGemmKernel()), 1.0}}, &stats);
  Publish(wire::StatsChannel(identity_.sender).c_str(), wire::Encode(stats));
  // progress as tdm-train prints it: the share of the budget, the env-step rate since this
  // learner started (a resumed run counts from its resume) and the time left at that rate
  const double budget = static_cast<double>(std::max<int64_t>(1, config_.run.env_steps));
  const double run_s = std::max(1e-9, now - start_s_);
  const double rate = static_cast<double>(stats.env_steps - resumed_steps_) / run_s;
  const double left = std::max(0.0, budget - static_cast<double>(stats.env_steps));
  const std::string eta = rate > 0 ? fmt::format("{:.0f}s", left / rate) : std::string("?");
  common::Logger("learner")->info(
      "env steps {}/{} ({:.0f}%) {:.0f} steps/s eta {} | updates {} ({:.0f}/s) | replay {} | actors {} | weights v{} "
      "| drops {}",
      stats.env_steps, config_.run.env_steps, 100.0 * std::min(1.0, stats.env_steps / budget), rate, eta, stats.updates,
      stats.updates_per_s, stats.replay_size, assembler_.num_streams(), published_version_,
      drops_.Summary().empty() ? "none" : drops_.Summary());
  last_stats_s_ = now;
  last_stats_updates_ = stats.updates;
  last_stats_steps_ = stats.env_steps;
}

Status LearnerNode::Tick() {
  const double now = NowSeconds();
  Store(assembler_.CheckGaps(now));
  if (!done_) {
    TDM_RETURN_IF_ERROR(RunUpdates());
    TDM_RETURN_IF_ERROR(MaybeEvaluate());
    if (config_.run.checkpoint_every_env_steps > 0 && rate_.stored_steps() >= next_checkpoint_steps_ &&
        Updates() >= target_updates()) {
      TDM_RETURN_IF_ERROR(SaveCheckpoint());
      next_checkpoint_steps_ = rate_.stored_steps() + config_.run.checkpoint_every_env_steps;
    }
    // the budget is stored and the updates for it done: wrap up
    if (rate_.Finished(Updates())) {
      if (config_.eval.every_env_steps > 0 && (rows().empty() || rows().back().env_steps < rate_.stored_steps())) {
        pending_eval_steps_ = rate_.stored_steps();  // the final point, all updates done
        TDM_RETURN_IF_ERROR(MaybeEvaluate());
      }
      TDM_RETURN_IF_ERROR(SaveCheckpoint());
      PublishWeights(true);
      done_ = true;
      common::Logger("learner")->info("done: {} env steps stored ({} received), {} updates", rate_.stored_steps(),
                                      counters().steps_received, Updates());
    }
  }
  if (now - last_announce_s_ >= options_.weights_reannounce_s) PublishWeights(false);
  // control goes out periodically, and as soon as the budget moves (waiting actors resume)
  const double since = now - last_control_s_;
  if (done_ || since >= options_.control_period_s ||
      (step_budget() != last_budget_sent_ && since >= options_.control_min_gap_s)) {
    PublishControl();
  }
  if (now - last_stats_s_ >= options_.stats_period_s) PublishStats(now);
  return OkStatus();
}

}  // namespace tdm::learner
