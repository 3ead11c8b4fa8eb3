#include "learner/node/learner_node.h"

#include <chrono>
#include <filesystem>
#include <fstream>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "actor/rollout.h"
#include "common/gemm.h"
#include "common/log.h"
#include "learner/node/checkpoint_io.h"
#include "learner/node/replay_snapshot.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/weights.h"

namespace tdm::learner {
namespace {

constexpr int kMaxResendRangesPerActor = 32;  // per control message
// streams (actor ids) followed at once; more are refused, so forged or stray ids cannot grow
// the state or the control message without bound
constexpr size_t kMaxStreams = 256;
// batches held behind a gap per stream; beyond it the gap is given up at once
constexpr size_t kMaxPendingBatches = 1024;

double NowSeconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

LearnerNode::LearnerNode(const common::ExperimentConfig& config, const common::EnvSpec& spec,
                         const LearnerNodeOptions& options, std::unique_ptr<actor::Env> eval_env, common::Bus* bus)
    : config_(config),
      spec_(spec),
      options_(options),
      eval_env_(std::move(eval_env)),
      bus_(bus),
      replay_(spec, config.replay.capacity) {}

Result<std::unique_ptr<LearnerNode>> LearnerNode::Create(const common::ExperimentConfig& config,
                                                         const common::EnvSpec& spec,
                                                         const LearnerNodeOptions& options,
                                                         std::unique_ptr<actor::Env> eval_env, common::Bus* bus) {
  if (bus == nullptr) return InvalidArgumentError("LearnerNode::Create: bus is required");
  if (config.algorithm == common::Algorithm::kModelBased) {
    return InvalidArgumentError("algorithm: MODEL_BASED (expected TDM, DDPG, DDPG_SPARSE or HER: the model-based "
                                "baseline trains in tdm-train only)");
  }
  if (spec.horizon > config.replay.capacity) {
    return InvalidArgumentError(
        fmt::format("replay.capacity: {} (expected >= the task horizon {})", config.replay.capacity, spec.horizon));
  }
  std::unique_ptr<LearnerNode> node(new LearnerNode(config, spec, options, std::move(eval_env), bus));
  if (node->options_.step_slack <= 0) node->options_.step_slack = spec.horizon;
  node->identity_ = wire::Identity{options.run_id, "learner"};
  node->incarnation_ = wire::WallClockMicros();
  node->dims_ = wire::Dims{spec.observation_dim, spec.action_dim, spec.goal_dim()};
  // the same seed streams as tdm-train: init, (rollout: actors), sampling, evaluation
  common::Rng master(config.seed);
  common::Rng init_rng(master.NextSeed());
  master.NextSeed();
  node->sample_rng_.Seed(master.NextSeed());
  node->eval_rng_.Seed(master.NextSeed());
  TDM_ASSIGN_OR_RETURN(node->learner_, TdmLearner::Create(spec, config, init_rng));
  node->eval_policy_ = std::make_unique<actor::Policy>(spec, node->learner_->policy());
  TDM_ASSIGN_OR_RETURN(node->eval_controller_, EvalController::Create(config, spec));

  auto log = common::Logger("learner");
  if (!options.run_dir.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(options.run_dir, ec);
    if (ec) return UnavailableError(fmt::format("cannot create run folder {}: {}", options.run_dir, ec.message()));
    // a resumed run's config is written once the checkpoint has accepted it (below)
    if (!options.resume) std::ofstream(options.run_dir + "/config.pbtxt", std::ios::trunc) << options.config_text;
    const std::string csv = options.run_dir + "/progress.csv";
    if (!(options.resume && std::filesystem::exists(csv))) TDM_RETURN_IF_ERROR(StartProgressCsv(csv));
  }
  if (options.resume) {
    CheckpointExtras extras;
    const std::string path = options.run_dir + "/checkpoint.pb";
    TDM_RETURN_IF_ERROR(ReadCheckpoint(path, node->learner_.get(), &extras));
    TDM_RETURN_IF_ERROR(CheckResumeConfig(extras.config_text, config));
    node->resumed_updates_offset_ = node->learner_->counters().updates;
    node->counters_.steps_received = extras.env_steps;
    if (!extras.learner_rng_state.empty()) TDM_RETURN_IF_ERROR(node->sample_rng_.RestoreState(extras.learner_rng_state));
    if (!extras.eval_rng_state.empty()) TDM_RETURN_IF_ERROR(node->eval_rng_.RestoreState(extras.eval_rng_state));
    const std::string snapshot = ResumeSnapshotPath(options.run_dir, extras.replay_inserted);
    const bool have_snapshot = std::filesystem::exists(snapshot);
    if (have_snapshot) TDM_RETURN_IF_ERROR(ReadReplaySnapshot(snapshot, &node->replay_));
    TDM_RETURN_IF_ERROR(
        CheckResumeReplay(snapshot, have_snapshot ? node->replay_.total_inserted() : -1, extras.replay_inserted));
    if (have_snapshot && extras.replay_inserted <= 0) {
      log->warn("{}: the checkpoint recorded no replay snapshot (an older tdm-learner), so this one cannot be checked "
                "against it",
                snapshot);
    }
    if (node->replay_.size() >= config.optim.batch_size) {
      // the restored data has had its updates: only new data adds to the target
      node->trainable_at_steps_ = node->replay_.total_inserted();
      node->trainable_at_run_steps_ = node->counters_.steps_received;
    }
    std::ofstream(options.run_dir + "/config.pbtxt", std::ios::trunc) << options.config_text;
    log->info("resumed from {}: {} env steps, {} updates, {} transitions of replay restored", path, extras.env_steps,
              node->resumed_updates_offset_, node->replay_.size());
  }
  node->next_eval_steps_ = node->counters_.steps_received;
  node->next_checkpoint_steps_ = node->counters_.steps_received + config.run.checkpoint_every_env_steps;
  node->start_s_ = node->last_stats_s_ = node->last_row_s_ = NowSeconds();

  LearnerNode* self = node.get();
  std::weak_ptr<int> alive = node->alive_;
  TDM_RETURN_IF_ERROR(bus->Subscribe(node->Channel(wire::kTransitionsChannel),
                                     [self, alive](std::string_view, const uint8_t* d, size_t n) {
                                       if (!alive.expired()) self->OnTransitions(d, n);
                                     }));
  node->PublishWeights(/*new_version=*/true);
  log->info("learner up: task {}, I = {}, batch {}, budget {} env steps, run {}", spec.name,
            config.updates_per_env_step, config.optim.batch_size, config.run.env_steps, options.run_id);
  return node;
}

// ---- transitions in ----

void LearnerNode::OnTransitions(const uint8_t* data, size_t size) {
  std::string reason;
  auto batch = wire::DecodeTransitionBatch(data, size, options_.run_id, dims_, &reason);
  const std::string channel = Channel(wire::kTransitionsChannel);
  if (!batch.ok()) {
    drops_.Count(channel, reason, batch.status().message());
    return;
  }
  if (streams_.count(batch->actor_id) == 0 && streams_.size() >= kMaxStreams) {
    drops_.Count(channel, "too_many_actors",
                 fmt::format("actor {}: already {} actors in this run (expected at most {})", batch->actor_id,
                             streams_.size(), kMaxStreams));
    return;
  }
  auto [it, fresh] = streams_.try_emplace(batch->actor_id);
  Stream& stream = it->second;
  if (fresh) {
    // the first batch this learner process sees from the actor. An actor that started
    // after this learner must be heard from seq 0 (a lost first batch is a gap); one
    // that was already running (a learner restart) is joined where it is, not a loss
    stream.incarnation = batch->incarnation;
    stream.next_seq = batch->incarnation > incarnation_ ? 0 : batch->seq;
  } else if (batch->incarnation < stream.incarnation) {
    drops_.Count(channel, "stale_incarnation",
                 fmt::format("actor {} incarnation {} < current {}", batch->actor_id, batch->incarnation,
                             stream.incarnation));
    return;
  } else if (batch->incarnation > stream.incarnation) {
    // the actor restarted: what it had not finished is gone with the old process
    DiscardPartial(stream, "actor_restart", fmt::format("actor {} restarted (incarnation {} -> {})", batch->actor_id,
                                                        stream.incarnation, batch->incarnation));
    if (!stream.pending.empty()) {
      counters_.batches_lost += static_cast<int64_t>(stream.pending.size());
      drops_.Count(channel, "actor_restart_pending",
                   fmt::format("actor {}: {} batches waiting behind a gap died with incarnation {}", batch->actor_id,
                               stream.pending.size(), stream.incarnation));
    }
    const int64_t steps = stream.steps_received;
    stream = Stream{};
    stream.incarnation = batch->incarnation;
    stream.steps_received = steps;
    stream.next_seq = batch->seq;
    common::Logger("learner")->info("actor {} rejoined with incarnation {}", batch->actor_id, batch->incarnation);
  }
  if (batch->seq < stream.next_seq || stream.pending.count(batch->seq) > 0) {
    if (!batch->resend) drops_.Count(channel, "duplicate", fmt::format("actor {} seq {}", batch->actor_id, batch->seq));
    return;
  }
  if (batch->seq > stream.next_seq) {
    if (stream.pending.size() >= kMaxPendingBatches) {
      drops_.Count(channel, "pending_overflow",
                   fmt::format("actor {}: {} batches already wait behind the gap at seq {} (expected at most {}); "
                               "seq {} dropped, a resend recovers it",
                               batch->actor_id, stream.pending.size(), stream.next_seq, kMaxPendingBatches,
                               batch->seq));
      return;
    }
    if (stream.gap_since_s < 0) stream.gap_since_s = NowSeconds();
    stream.resend_wanted = true;
    stream.pending.emplace(batch->seq, std::move(batch).value());
    return;
  }
  if (batch->resend) ++counters_.batches_recovered;
  Consume(it->first, stream, *batch);
  // drain what was waiting behind the gap
  while (!stream.pending.empty() && stream.pending.begin()->first == stream.next_seq) {
    auto node = stream.pending.extract(stream.pending.begin());
    if (node.mapped().resend) ++counters_.batches_recovered;
    Consume(it->first, stream, node.mapped());
  }
  if (stream.pending.empty()) {
    stream.gap_since_s = -1;
    stream.resend_wanted = false;
  } else {
    stream.gap_since_s = NowSeconds();  // progress: give the remaining gaps their full time
  }
}

void LearnerNode::DiscardPartial(Stream& stream, const std::string& reason, const std::string& detail) {
  if (stream.partial.empty()) return;
  counters_.transitions_dropped += static_cast<int64_t>(stream.partial.size());
  drops_.Count(Channel(wire::kTransitionsChannel), reason,
               fmt::format("{} ({} transitions of episode {})", detail, stream.partial.size(), stream.episode_id));
  stream.partial.clear();
  stream.episode_id = -1;
}

void LearnerNode::Consume(int actor_id, Stream& stream, const lcmt_transition_batch& batch) {
  stream.next_seq = batch.seq + 1;
  const std::string channel = Channel(wire::kTransitionsChannel);
  for (int i = 0; i < batch.num_transitions; ++i) {
    ++stream.steps_received;
    ++counters_.steps_received;
    // an episode must arrive whole and in order
    if (batch.episode_id[i] != stream.episode_id) {
      DiscardPartial(stream, "episode_incomplete",
                     fmt::format("actor {}: episode {} ended without its last step", actor_id, stream.episode_id));
      if (batch.step_index[i] != 0) {
        ++counters_.transitions_dropped;
        drops_.Count(channel, "episode_start_missing",
                     fmt::format("actor {}: episode {} starts at step {}", actor_id, batch.episode_id[i],
                                 batch.step_index[i]));
        continue;
      }
      stream.episode_id = batch.episode_id[i];
    } else if (batch.step_index[i] != static_cast<int32_t>(stream.partial.size())) {
      DiscardPartial(stream, "episode_out_of_order",
                     fmt::format("actor {}: episode {} step {} after {} steps", actor_id, stream.episode_id,
                                 batch.step_index[i], stream.partial.size()));
      continue;
    }
    if (static_cast<int>(stream.partial.size()) >= spec_.horizon) {
      // no episode of this task is longer than its horizon
      DiscardPartial(stream, "episode_too_long",
                     fmt::format("actor {}: episode {} goes past the task horizon {}", actor_id, stream.episode_id,
                                 spec_.horizon));
      ++counters_.transitions_dropped;
      continue;
    }
    stream.partial.push_back(
        Transition{batch.observation[i], batch.action[i], batch.next_observation[i], batch.rollout_goal[i]});
    if (!(batch.terminated[i] || batch.truncated[i])) continue;

    // a whole episode: into the replay buffer
    const int length = static_cast<int>(stream.partial.size());
    common::Episode episode;
    episode.id = stream.episode_id;
    episode.observations.resize(spec_.observation_dim, length + 1);
    episode.actions.resize(spec_.action_dim, length);
    for (int t = 0; t < length; ++t) {
      const Transition& tr = stream.partial[t];
      for (int d = 0; d < spec_.observation_dim; ++d) episode.observations(d, t) = tr.observation[d];
      for (int d = 0; d < spec_.action_dim; ++d) episode.actions(d, t) = tr.action[d];
    }
    for (int d = 0; d < spec_.observation_dim; ++d) {
      episode.observations(d, length) = stream.partial.back().next_observation[d];
    }
    episode.goal = Eigen::Map<const Eigen::VectorXf>(stream.partial.front().goal.data(), spec_.goal_dim()).cast<double>();
    episode.terminated = batch.terminated[i];
    episode.truncated = batch.truncated[i];
    episode.truncation_reason = batch.truncation_reason[i];
    Status added = replay_.AddEpisode(episode);
    if (added.ok()) {
      ++counters_.episodes_stored;
    } else {
      counters_.transitions_dropped += length;
      drops_.Count(channel, "replay_rejected", added.message());
    }
    stream.partial.clear();
    stream.episode_id = -1;
  }
}

void LearnerNode::CheckGaps(double now) {
  for (auto& [actor_id, stream] : streams_) {
    if (stream.pending.empty()) continue;
    if (now - stream.gap_since_s < options_.give_up_gap_s) continue;
    // give up on the missing batches: count them, skip to what did arrive
    const int64_t first_pending = stream.pending.begin()->first;
    const int64_t lost = first_pending - stream.next_seq;
    counters_.batches_lost += lost;
    drops_.Count(Channel(wire::kTransitionsChannel), "unrecovered_batch",
                 fmt::format("actor {}: batches {}..{} never arrived", actor_id, stream.next_seq, first_pending - 1));
    DiscardPartial(stream, "episode_lost_in_gap", fmt::format("actor {}: gap before seq {}", actor_id, first_pending));
    stream.next_seq = first_pending;
    while (!stream.pending.empty() && stream.pending.begin()->first == stream.next_seq) {
      auto node = stream.pending.extract(stream.pending.begin());
      Consume(actor_id, stream, node.mapped());
    }
    stream.gap_since_s = stream.pending.empty() ? -1 : now;
    stream.resend_wanted = !stream.pending.empty();
  }
}

// ---- updates ----

int64_t LearnerNode::target_updates() const {
  if (trainable_at_steps_ < 0) return 0;
  return resumed_updates_offset_ +
         static_cast<int64_t>(config_.updates_per_env_step) * (replay_.total_inserted() - trainable_at_steps_);
}

int64_t LearnerNode::step_budget() const {
  const int64_t base = counters_.steps_received - replay_.total_inserted();  // steps before this replay's data
  if (trainable_at_steps_ < 0) return counters_.steps_received + options_.step_slack;
  const int64_t consumed = (learner_->counters().updates - resumed_updates_offset_) / config_.updates_per_env_step;
  return std::min(config_.run.env_steps, base + trainable_at_steps_ + consumed + options_.step_slack);
}

Status LearnerNode::RunUpdates() {
  if (trainable_at_steps_ < 0 && replay_.size() >= config_.optim.batch_size) {
    trainable_at_steps_ = replay_.total_inserted();
    trainable_at_run_steps_ = counters_.steps_received;
  }
  const double deadline = NowSeconds() + options_.max_tick_s;
  while (learner_->counters().updates < target_updates() && NowSeconds() < deadline) {
    TDM_RETURN_IF_ERROR(SampleBatch(replay_, config_.relabel, config_.optim.batch_size, sample_rng_, &batch_));
    const UpdateStats stats = learner_->Update(batch_);
    averages_.Add(stats);
    if ((learner_->counters().updates - resumed_updates_offset_) % options_.weights_every_updates == 0) {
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
  if (pending_eval_steps_ < 0 && counters_.steps_received >= next_eval_steps_) {
    pending_eval_steps_ = next_eval_steps_;
    next_eval_steps_ += every;
  }
  if (pending_eval_steps_ < 0) return OkStatus();
  const int64_t due = trainable_at_run_steps_ < 0
                          ? 0
                          : resumed_updates_offset_ + static_cast<int64_t>(config_.updates_per_env_step) *
                                                          std::max<int64_t>(0, pending_eval_steps_ - trainable_at_run_steps_);
  if (learner_->counters().updates < std::min(due, target_updates())) return OkStatus();
  EvalRow row;
  if (eval_env_ != nullptr) {
    TDM_ASSIGN_OR_RETURN(actor::EvalResult eval,
                         eval_controller_->Evaluate(*learner_, eval_policy_.get(), *eval_env_, eval_rng_));
    row.final_distance_mean = eval.mean;
    row.final_distance_std = eval.stddev;
  }
  const double now = NowSeconds();
  row.env_steps = pending_eval_steps_;
  row.updates = learner_->counters().updates;
  row.episodes = counters_.episodes_stored;
  averages_.MoveInto(&row);
  row.updates_per_s = (row.updates - last_row_updates_) / std::max(1e-9, now - last_row_s_);
  row.env_steps_per_s = (row.env_steps - last_row_steps_) / std::max(1e-9, now - last_row_s_);
  row.wall_s = now - start_s_;
  row.replay_size = replay_.size();
  row.nonfinite_updates = learner_->counters().critic_nonfinite + learner_->counters().policy_nonfinite;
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
  extras.env_steps = counters_.steps_received;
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
  TDM_RETURN_IF_ERROR(WriteCheckpoint(options_.run_dir + "/checkpoint.pb", *learner_, extras));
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
    published_version_ = learner_->counters().updates;
    weights_cache_.clear();
    // the policy first (actors wait for it); the critic for the planner's eq. 8 / eq. 7
    for (const auto& chunk : wire::ChunkWeights("policy", published_version_, learner_->policy().params(), identity_,
                                                   incarnation_)) {
      weights_cache_.push_back(wire::Encode(chunk));
    }
    for (const auto& chunk : wire::ChunkWeights("critic", published_version_, learner_->critic().params(), identity_,
                                                   incarnation_)) {
      weights_cache_.push_back(wire::Encode(chunk));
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
  control.env_steps_received = counters_.steps_received;
  control.updates = learner_->counters().updates;
  control.weights_version = published_version_;
  control.stop = done_;
  const double now = NowSeconds();
  for (auto& [actor_id, stream] : streams_) {
    control.actor_id.push_back(actor_id);
    control.actor_incarnation.push_back(stream.incarnation);
    control.actor_steps_received.push_back(stream.steps_received);
    control.actor_next_seq.push_back(stream.next_seq);
    if (stream.resend_wanted && now - stream.last_request_s >= options_.resend_after_s) {
      // every missing range: before the first pending batch and between pending batches
      int64_t expected = stream.next_seq;
      int ranges = 0;
      for (const auto& [seq, batch] : stream.pending) {
        if (seq > expected && ranges < kMaxResendRangesPerActor) {
          control.resend_actor.push_back(actor_id);
          control.resend_incarnation.push_back(stream.incarnation);
          control.resend_first_seq.push_back(expected);
          control.resend_last_seq.push_back(seq - 1);
          ++ranges;
          ++counters_.resend_requests;
        }
        expected = seq + 1;
      }
      stream.last_request_s = now;
    }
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
  stats.env_steps = counters_.steps_received;
  stats.updates = learner_->counters().updates;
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
  wire::SetStatsTables(drops_, {{std::string("gemm_kernel_") + common::GemmKernelName(common::ActiveGemmKernel()), 1.0}},
                       &stats);
  Publish(wire::kStatsChannel, wire::Encode(stats));
  common::Logger("learner")->info(
      "env steps {}/{} | updates {} ({:.0f}/s) | replay {} | actors {} | weights v{} | drops {}",
      stats.env_steps, config_.run.env_steps, stats.updates, stats.updates_per_s, stats.replay_size, streams_.size(),
      published_version_, drops_.Summary().empty() ? "none" : drops_.Summary());
  last_stats_s_ = now;
  last_stats_updates_ = stats.updates;
  last_stats_steps_ = stats.env_steps;
}

Status LearnerNode::Tick() {
  const double now = NowSeconds();
  CheckGaps(now);
  if (!done_) {
    TDM_RETURN_IF_ERROR(RunUpdates());
    TDM_RETURN_IF_ERROR(MaybeEvaluate());
    if (config_.run.checkpoint_every_env_steps > 0 && counters_.steps_received >= next_checkpoint_steps_ &&
        learner_->counters().updates >= target_updates()) {
      TDM_RETURN_IF_ERROR(SaveCheckpoint());
      next_checkpoint_steps_ = counters_.steps_received + config_.run.checkpoint_every_env_steps;
    }
    // the budget is spent and the updates for it done: wrap up
    if (counters_.steps_received >= config_.run.env_steps && learner_->counters().updates >= target_updates()) {
      if (config_.eval.every_env_steps > 0 && (rows_.empty() || rows_.back().env_steps < counters_.steps_received)) {
        pending_eval_steps_ = counters_.steps_received;  // the final point, all updates done
        TDM_RETURN_IF_ERROR(MaybeEvaluate());
      }
      TDM_RETURN_IF_ERROR(SaveCheckpoint());
      PublishWeights(true);
      done_ = true;
      common::Logger("learner")->info("done: {} env steps, {} updates", counters_.steps_received,
                                      learner_->counters().updates);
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
