#include "learner/node/learner_node.h"

#include <chrono>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "actor/rollout.h"
#include "common/gemm.h"
#include "common/log.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/typed_subscribe.h"
#include "lcmtypes/weights.h"
#include "learner/node/checkpoint_io.h"
#include "learner/node/replay_snapshot.h"
#include "learner/node/run_folder.h"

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
                         const LearnerNodeOptions& options, RateLimiter rate, int64_t incarnation,
                         std::unique_ptr<actor::Env> eval_env, common::Bus* bus)
    : config_(config),
      spec_(spec),
      options_(options),
      eval_env_(std::move(eval_env)),
      bus_(bus),
      replay_(spec, config.replay.capacity),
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
  if (spec.horizon > config.replay.capacity) {
    return InvalidArgumentError(
        fmt::format("replay.capacity: {} (expected >= the task horizon {})", config.replay.capacity, spec.horizon));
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
  rate_options.min_replay_size = config.optim.batch_size;
  TDM_ASSIGN_OR_RETURN(RateLimiter rate, RateLimiter::Create(rate_options));
  if (options.max_actors < 1) {
    return InvalidArgumentError(fmt::format("max_actors: {} (expected >= 1)", options.max_actors));
  }
  if (!(options.bound_margin >= 1.0)) {
    return InvalidArgumentError(fmt::format("bound_margin: {} (expected >= 1)", options.bound_margin));
  }
  std::unique_ptr<LearnerNode> node(
      new LearnerNode(config, spec, options, rate, wire::WallClockMicros(), std::move(eval_env), bus));
  node->identity_ = wire::Identity{options.run_id, "learner"};
  node->dims_ = wire::Dims{spec.observation_dim, spec.action_dim, spec.goal_dim()};
  // the same seed streams as tdm-train: init, (rollout: actors), sampling, evaluation
  common::Rng master(config.seed);
  common::Rng init_rng(master.NextSeed());
  master.NextSeed();
  node->sample_rng_.Seed(master.NextSeed());
  node->eval_rng_.Seed(master.NextSeed());
  TDM_ASSIGN_OR_RETURN(node->learner_, TdmLearner::Create(spec, config, init_rng));
  // drawn after the TDM networks, as tdm-train does
  if (model_based) {
    TDM_ASSIGN_OR_RETURN(node->dynamics_, DynamicsLearner::Create(spec, config, init_rng));
  }
  node->eval_policy_ = std::make_unique<actor::Policy>(spec, node->learner_->policy());
  TDM_ASSIGN_OR_RETURN(node->eval_controller_, EvalController::Create(config, spec));

  auto log = common::Logger("learner");
  if (!options.run_dir.empty()) {
    TDM_RETURN_IF_ERROR(ClaimRunFolder(options.run_dir, RunFolderUseOf(options.resume, options.overwrite)));
    // a resumed run's config is written once the checkpoint has accepted it (below)
    if (!options.resume) std::ofstream(options.run_dir + "/config.pbtxt", std::ios::trunc) << options.config_text;
    const std::string csv = options.run_dir + "/progress.csv";
    if (!(options.resume && std::filesystem::exists(csv))) TDM_RETURN_IF_ERROR(StartProgressCsv(csv));
  }
  if (options.resume) {
    CheckpointExtras extras;
    const std::string path = options.run_dir + "/checkpoint.pb";
    TDM_RETURN_IF_ERROR(ReadCheckpoint(path, node->learner_.get(), &extras, node->dynamics_.get()));
    TDM_RETURN_IF_ERROR(CheckResumeConfig(extras.config_text, config));
    TDM_RETURN_IF_ERROR(CheckResumeModel(path, extras.model_fingerprint, spec));
    node->resumed_updates_offset_ = node->Updates();
    node->resumed_steps_ = extras.env_steps;
    if (!extras.learner_rng_state.empty())
      TDM_RETURN_IF_ERROR(node->sample_rng_.RestoreState(extras.learner_rng_state));
    if (!extras.eval_rng_state.empty()) TDM_RETURN_IF_ERROR(node->eval_rng_.RestoreState(extras.eval_rng_state));
    const std::string snapshot = ResumeSnapshotPath(options.run_dir, extras.replay_inserted);
    const bool have_snapshot = std::filesystem::exists(snapshot);
    if (have_snapshot) TDM_RETURN_IF_ERROR(ReadReplaySnapshot(snapshot, &node->replay_));
    TDM_RETURN_IF_ERROR(
        CheckResumeReplay(snapshot, have_snapshot ? node->replay_.total_inserted() : -1, extras.replay_inserted));
    if (have_snapshot && extras.replay_inserted <= 0) {
      log->warn(
          "{}: the checkpoint recorded no replay snapshot (an older tdm-learner), so this one cannot be checked "
          "against it",
          snapshot);
    }
    // the restored data has had its updates: only new data adds to the target
    node->rate_.Resume(extras.env_steps, node->resumed_updates_offset_, node->TrainableReplaySize());
    std::ofstream(options.run_dir + "/config.pbtxt", std::ios::trunc) << options.config_text;
    log->info("resumed from {}: {} env steps, {} updates, {} transitions of replay restored", path, extras.env_steps,
              node->resumed_updates_offset_, node->replay_.size());
  }
  node->next_eval_steps_ = node->rate_.stored_steps();
  node->next_checkpoint_steps_ = node->rate_.stored_steps() + config.run.checkpoint_every_env_steps;
  node->start_s_ = node->last_stats_s_ = node->last_row_s_ = NowSeconds();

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
  log->info("learner up: task {}, I = {}, batch {}, budget {} env steps, run {}", spec.name,
            config.updates_per_env_step, config.optim.batch_size, config.run.env_steps, options.run_id);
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
    Status added = replay_.AddEpisode(episode);
    if (added.ok()) {
      ++counters_.episodes_stored;
      if (dynamics_ && !dynamics_->has_stats() &&
          counters_.episodes_stored >= config_.optim.dynamics_normalization_episodes) {
        const Status normalized = NormalizeDynamics();
        if (!normalized.ok())
          drops_.Count(Channel(wire::kTransitionsChannel), "normalization_failed", normalized.message());
      }
      rate_.OnStored(rate_.stored_steps() + length, TrainableReplaySize());
    } else {
      counters_.transitions_dropped += length;
      drops_.Count(Channel(wire::kTransitionsChannel), "replay_rejected", added.message());
    }
  }
}

Status LearnerNode::NormalizeDynamics() {
  const int64_t n = replay_.size();
  Eigen::MatrixXf obs(spec_.observation_dim, n), act(spec_.action_dim, n), next(spec_.observation_dim, n);
  for (int64_t i = 0; i < n; ++i) {
    const int64_t g = replay_.oldest() + i;
    obs.col(i) = replay_.observation(g);
    act.col(i) = replay_.action(g);
    next.col(i) = replay_.next_observation(g);
  }
  TDM_ASSIGN_OR_RETURN(DynamicsStats stats, ComputeDynamicsStats(obs, act, next));
  dynamics_->SetStats(stats);
  common::Logger("learner")->info("model-based: normalisation from the first {} episodes ({} transitions)",
                                  counters_.episodes_stored, n);
  PublishWeights(/*new_version=*/true);
  return OkStatus();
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
    TDM_RETURN_IF_ERROR(SampleBatch(replay_, config_.relabel, config_.seed, config_.optim.batch_size, sample_rng_,
                                    &batch_, &provenance_));
    UpdateStats stats;
    if (dynamics_) {
      stats.critic_loss = dynamics_->Update(batch_);  // the model's loss, as tdm-train reports it
      averages_.Add(stats);
    } else {
      stats = learner_->Update(batch_);
      averages_.Add(stats);
      averages_.AddHealth(stats, batch_, provenance_, replay_.total_inserted());
    }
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
  if (dynamics_ && !dynamics_->has_stats()) return OkStatus();
  if (Updates() < rate_.UpdatesDueAt(pending_eval_steps_)) return OkStatus();
  EvalRow row;
  if (eval_env_ != nullptr && dynamics_ && eval_controller_->planner() != nullptr) {
    TDM_ASSIGN_OR_RETURN(planner::DynamicsModel model, PlannerDynamics(spec_, *dynamics_));
    eval_controller_->planner()->SetDynamics(std::move(model));
  }
  if (eval_env_ != nullptr) {
    TDM_ASSIGN_OR_RETURN(actor::EvalResult eval,
                         eval_controller_->Evaluate(*learner_, eval_policy_.get(), *eval_env_, eval_rng_));
    row.final_distance_mean = eval.mean;
    row.final_distance_std = eval.stddev;
  }
  const double now = NowSeconds();
  row.env_steps = pending_eval_steps_;
  row.updates = Updates();
  row.episodes = counters_.episodes_stored;
  averages_.MoveInto(&row);
  row.updates_per_s = (row.updates - last_row_updates_) / std::max(1e-9, now - last_row_s_);
  row.env_steps_per_s = (row.env_steps - last_row_steps_) / std::max(1e-9, now - last_row_s_);
  row.wall_s = now - start_s_;
  row.replay_size = replay_.size();
  row.nonfinite_updates = dynamics_ ? dynamics_->nonfinite()
                                    : learner_->counters().critic_nonfinite + learner_->counters().policy_nonfinite;
  row.rejected_episodes = drops_.Total();
  rows_.push_back(row);
  last_row_s_ = now;
  last_row_updates_ = row.updates;
  last_row_steps_ = row.env_steps;
  pending_eval_steps_ = -1;
  if (!options_.run_dir.empty()) TDM_RETURN_IF_ERROR(AppendProgressCsv(options_.run_dir + "/progress.csv", row));
  common::Logger("learner")->info("eval at {} env steps ({} updates): final distance {:.4f} +- {:.4f}", row.env_steps,
                                  row.updates, row.final_distance_mean, row.final_distance_std);
  return OkStatus();
}

Status LearnerNode::SaveCheckpoint() {
  if (options_.run_dir.empty()) return OkStatus();
  CheckpointExtras extras;
  extras.config_text = options_.config_text;
  extras.env_steps = rate_.stored_steps();
  extras.episodes = counters_.episodes_stored;
  extras.learner_rng_state = sample_rng_.SaveState();
  extras.eval_rng_state = eval_rng_.SaveState();
  // the snapshot first, under its own name, as tdm-train does: a crash at any point leaves
  // a checkpoint on disk beside the snapshot it recorded
  std::string snapshot;
  if (options_.replay_snapshot) {
    extras.replay_inserted = replay_.total_inserted();
    snapshot = ReplaySnapshotPath(options_.run_dir, extras.replay_inserted);
    TDM_RETURN_IF_ERROR(WriteReplaySnapshot(snapshot, replay_));
  }
  TDM_RETURN_IF_ERROR(WriteCheckpoint(options_.run_dir + "/checkpoint.pb", *learner_, extras, dynamics_.get()));
  if (!snapshot.empty()) RemoveStaleSnapshots(options_.run_dir, snapshot);
  return OkStatus();
}

// ---- out ----

void LearnerNode::Publish(const char* channel, const std::vector<uint8_t>& bytes) {
  const Status sent = bus_->Publish(Channel(channel), bytes);
  if (!sent.ok()) drops_.Count(Channel(channel), "publish_failed", sent.message());
}

void LearnerNode::PublishWeights(bool new_version) {
  if (new_version) {
    // what goes out: the dynamics model, once it has a normalisation (the planner service plans
    // through it); or the policy first (actors wait for it) and the critic (eq. 8 / eq. 7)
    std::vector<std::pair<const char*, const Eigen::VectorXf*>> networks;
    Eigen::VectorXf packed_model;
    if (dynamics_) {
      if (!dynamics_->has_stats()) return;
      const Result<planner::DynamicsModel> model = PlannerDynamics(spec_, *dynamics_);
      if (!model.ok()) {
        drops_.Count(Channel(wire::kWeightsChannel), "unpublishable_model", model.status().message());
        return;
      }
      packed_model = planner::PackDynamics(*model);
      networks.emplace_back("dynamics", &packed_model);
    } else {
      networks.emplace_back("policy", &learner_->policy().params());
      networks.emplace_back("critic", &learner_->critic().params());
    }
    published_version_ = Updates();
    weights_cache_.clear();
    for (const auto& [name, params] : networks) {
      for (const auto& chunk : wire::ChunkWeights(name, published_version_, *params, identity_, incarnation_)) {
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
  stats.replay_size = replay_.size();
  stats.episodes = counters_.episodes_stored;
  stats.critic_loss = averages_.critic_loss();
  stats.policy_loss = averages_.policy_loss();
  stats.eval_final_distance = rows_.empty() ? -1.0 : rows_.back().final_distance_mean;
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
      if (config_.eval.every_env_steps > 0 && (rows_.empty() || rows_.back().env_steps < rate_.stored_steps())) {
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
