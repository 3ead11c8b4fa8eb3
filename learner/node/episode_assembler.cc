#include "learner/node/episode_assembler.h"

#include <cmath>
#include <limits>
#include <utility>

#include <fmt/format.h>

#include "lcmtypes/codec.h"

namespace tdm::learner {

size_t BatchBytes(const lcmt_transition_batch& batch) {
  size_t floats = 0;
  for (const auto* rows : {&batch.observation, &batch.action, &batch.next_observation, &batch.rollout_goal}) {
    for (const auto& row : *rows) floats += row.size();
  }
  return sizeof(batch) + floats * sizeof(float) +
         static_cast<size_t>(batch.num_transitions) * (sizeof(int64_t) + sizeof(int32_t) + 2);
}

EpisodeAssembler::EpisodeAssembler(const common::EnvSpec& spec, const EpisodeAssemblerOptions& options,
                                   common::DropCounters* drops, std::string channel)
    : spec_(spec), options_(options), drops_(drops), channel_(std::move(channel)) {
  if (!options_.wall_clock_us) options_.wall_clock_us = [] { return wire::WallClockMicros(); };
  const double inf = std::numeric_limits<double>::infinity();
  observation_bound_.assign(spec.observation_dim, inf);
  if (static_cast<int>(spec.observation_bound.size()) == spec.observation_dim) {
    for (int d = 0; d < spec.observation_dim; ++d) {
      observation_bound_[d] = spec.observation_bound[d] * options.bound_margin;
    }
  }
  goal_bound_.assign(spec.goal_dim(), inf);
  for (int i = 0; i < spec.goal_dim(); ++i) goal_bound_[i] = observation_bound_[spec.goal.indices[i]];
}

std::string EpisodeAssembler::OutOfBounds(const lcmt_transition_batch& batch, int i) const {
  auto check = [&](const std::vector<float>& row, const std::vector<double>& bound, const char* field) -> std::string {
    for (size_t d = 0; d < row.size() && d < bound.size(); ++d) {
      if (std::abs(static_cast<double>(row[d])) > bound[d]) {
        return fmt::format("{}[{}][{}] is {:g}, expected |x| <= {:g} ({} bound)", field, i, d, row[d], bound[d],
                           spec_.name);
      }
    }
    return "";
  };
  std::string bad = check(batch.observation[i], observation_bound_, "observation");
  if (bad.empty()) bad = check(batch.next_observation[i], observation_bound_, "next_observation");
  if (bad.empty()) bad = check(batch.rollout_goal[i], goal_bound_, "rollout_goal");
  return bad;
}

bool EpisodeAssembler::MakeRoom(int actor_id, double now) {
  if (streams_.size() < options_.max_streams) return true;
  // at the cap: the longest-idle stream gives its place, if it has been idle long enough
  auto oldest = streams_.end();
  for (auto it = streams_.begin(); it != streams_.end(); ++it) {
    if (oldest == streams_.end() || it->second.last_heard_s < oldest->second.last_heard_s) oldest = it;
  }
  if (oldest == streams_.end() || now - oldest->second.last_heard_s < options_.idle_expire_s) {
    Count("too_many_actors", fmt::format("actor {}: already {} actors in this run (expected at most {}), none idle "
                                         "for {} s",
                                         actor_id, streams_.size(), options_.max_streams, options_.idle_expire_s));
    return false;
  }
  Expire(oldest, now);
  return true;
}

std::map<EpisodeAssembler::Key, EpisodeAssembler::Stream>::iterator EpisodeAssembler::Expire(
    std::map<Key, Stream>::iterator it, double now) {
  Stream& idle = it->second;
  DiscardPartial(idle, "stream_expired",
                 fmt::format("actor {} incarnation {} idle for {:.0f} s", it->first.first, it->first.second,
                             now - idle.last_heard_s));
  if (!idle.pending.empty()) {
    counters_.batches_lost += static_cast<int64_t>(idle.pending.size());
    Count("stream_expired_pending",
          fmt::format("actor {}: {} batches behind a gap", it->first.first, idle.pending.size()));
    DropPending(idle);
  }
  ++counters_.streams_expired;
  return streams_.erase(it);
}

std::vector<common::Episode> EpisodeAssembler::Add(lcmt_transition_batch batch, double now) {
  std::vector<common::Episode> out;
  const int64_t clock_us = options_.wall_clock_us();
  if (batch.incarnation > clock_us + options_.max_incarnation_ahead_us) {
    Count("implausible_incarnation",
          fmt::format("actor {}: incarnation {} is {:.1f} s ahead of this node's clock (expected at most {:.0f} s): "
                      "no actor started then",
                      batch.actor_id, batch.incarnation, (batch.incarnation - clock_us) / 1e6,
                      options_.max_incarnation_ahead_us / 1e6));
    return out;
  }
  const Key key{batch.actor_id, batch.incarnation};
  auto found = streams_.find(key);
  if (found == streams_.end()) {
    auto newest = newest_.find(batch.actor_id);
    if (newest != newest_.end() && batch.incarnation < newest->second) {
      // an older process of an actor whose stream is gone (expired, or never had one here)
      Count("stale_incarnation",
            fmt::format("actor {} incarnation {} < current {}", batch.actor_id, batch.incarnation, newest->second));
      return out;
    }
    if (!MakeRoom(batch.actor_id, now)) return out;
    int64_t steps = 0;
    // the same process again after its stream expired: joined where it is (its old batches
    // are stored or counted already)
    const bool returning = newest != newest_.end() && newest->second == batch.incarnation;
    if (newest != newest_.end() && !returning) {
      // the actor restarted: what its old process had not finished is gone with it. The old
      // stream stays (a live process claimed to be restarted goes on from its next episode)
      auto old = streams_.find(Key{batch.actor_id, newest->second});
      if (old != streams_.end()) {
        DiscardPartial(old->second, "actor_restart",
                       fmt::format("actor {} restarted (incarnation {} -> {})", batch.actor_id, newest->second,
                                   batch.incarnation));
        steps = old->second.steps_received;
      }
      ++counters_.actor_restarts;
    }
    newest_[batch.actor_id] = batch.incarnation;
    found = streams_.emplace(key, Stream{}).first;
    // the first batch this learner process sees from this process. One that started after
    // this learner must be heard from seq 0 (a lost first batch is a gap); one that was
    // already running (a learner restart) is joined where it is, not a loss
    found->second.incarnation = batch.incarnation;
    found->second.steps_received = steps;
    found->second.next_seq = (batch.incarnation > options_.learner_incarnation && !returning) ? 0 : batch.seq;
    found->second.last_heard_s = now;
  }
  const int actor_id = batch.actor_id;
  Stream& stream = found->second;
  if (batch.incarnation == stream.incarnation && batch.seq > stream.next_seq &&
      batch.seq - stream.next_seq > static_cast<int64_t>(options_.max_pending_batches)) {
    // an actor runs a few batches ahead of what the learner holds at most (its budget stops
    // it): a batch this far ahead would, given up on, skip the stream past every real one
    Count("seq_jump", fmt::format("actor {}: seq {} with seq {} expected next (expected at most {} ahead)", actor_id,
                                  batch.seq, stream.next_seq, options_.max_pending_batches));
    return out;
  }
  stream.last_heard_s = now;
  if (batch.seq < stream.next_seq || stream.pending.count(batch.seq) > 0) {
    if (!batch.resend) Count("duplicate", fmt::format("actor {} seq {}", actor_id, batch.seq));
    return out;
  }
  if (batch.seq > stream.next_seq) {
    const size_t bytes = BatchBytes(batch);
    if (stream.pending.size() >= options_.max_pending_batches || pending_bytes_ + bytes > options_.max_pending_bytes) {
      Count("pending_overflow",
            fmt::format("actor {}: {} batches ({} bytes in all streams) already wait behind the gap at seq {} "
                        "(expected at most {} batches, {} bytes); seq {} dropped, a resend recovers it",
                        actor_id, stream.pending.size(), pending_bytes_, stream.next_seq, options_.max_pending_batches,
                        options_.max_pending_bytes, batch.seq));
      return out;
    }
    if (stream.gap_since_s < 0) stream.gap_since_s = now;
    stream.resend_wanted = true;
    stream.pending_bytes += bytes;
    pending_bytes_ += bytes;
    stream.pending.emplace(batch.seq, std::move(batch));
    return out;
  }
  if (batch.resend) ++counters_.batches_recovered;
  Consume(actor_id, stream, batch, &out);
  DrainPending(actor_id, stream, &out);
  if (stream.pending.empty()) {
    stream.gap_since_s = -1;
    stream.resend_wanted = false;
  } else {
    stream.gap_since_s = now;  // progress: give the remaining gaps their full time
  }
  return out;
}

void EpisodeAssembler::DrainPending(int actor_id, Stream& stream, std::vector<common::Episode>* out) {
  while (!stream.pending.empty() && stream.pending.begin()->first == stream.next_seq) {
    auto node = stream.pending.extract(stream.pending.begin());
    const size_t bytes = BatchBytes(node.mapped());
    stream.pending_bytes -= bytes;
    pending_bytes_ -= bytes;
    if (node.mapped().resend) ++counters_.batches_recovered;
    Consume(actor_id, stream, node.mapped(), out);
  }
}

void EpisodeAssembler::DropPending(Stream& stream) {
  pending_bytes_ -= stream.pending_bytes;
  stream.pending_bytes = 0;
  stream.pending.clear();
}

std::vector<common::Episode> EpisodeAssembler::CheckGaps(double now) {
  std::vector<common::Episode> out;
  // superseded streams (an older incarnation of an actor id) quiet for idle_expire_s go
  for (auto it = streams_.begin(); it != streams_.end();) {
    const auto newest = newest_.find(it->first.first);
    const bool superseded = newest != newest_.end() && it->first.second < newest->second;
    if (superseded && now - it->second.last_heard_s >= options_.idle_expire_s) {
      it = Expire(it, now);
    } else {
      ++it;
    }
  }
  for (auto& [key, stream] : streams_) {
    const int actor_id = key.first;
    if (stream.pending.empty()) continue;
    if (now - stream.gap_since_s < options_.give_up_gap_s) continue;
    // give up on the missing batches: count them, skip to what did arrive
    const int64_t first_pending = stream.pending.begin()->first;
    const int64_t lost = first_pending - stream.next_seq;
    counters_.batches_lost += lost;
    Count("unrecovered_batch",
          fmt::format("actor {}: batches {}..{} never arrived", actor_id, stream.next_seq, first_pending - 1));
    DiscardPartial(stream, "episode_lost_in_gap", fmt::format("actor {}: gap before seq {}", actor_id, first_pending));
    stream.next_seq = first_pending;
    DrainPending(actor_id, stream, &out);
    stream.gap_since_s = stream.pending.empty() ? -1 : now;
    stream.resend_wanted = !stream.pending.empty();
  }
  return out;
}

std::vector<ResendRange> EpisodeAssembler::ResendRanges(double now) {
  std::vector<ResendRange> ranges;
  for (auto& [key, stream] : streams_) {
    const int actor_id = key.first;
    if (!stream.resend_wanted || now - stream.last_request_s < options_.resend_after_s) continue;
    // every missing range: before the first pending batch and between pending batches
    int64_t expected = stream.next_seq;
    int asked = 0;
    for (const auto& [seq, batch] : stream.pending) {
      if (seq > expected && asked < options_.max_resend_ranges) {
        ranges.push_back(ResendRange{actor_id, stream.incarnation, expected, seq - 1});
        ++asked;
        ++counters_.resend_requests;
      }
      expected = seq + 1;
    }
    stream.last_request_s = now;
  }
  return ranges;
}

std::vector<StreamState> EpisodeAssembler::Streams() const {
  std::vector<StreamState> states;
  states.reserve(streams_.size());
  for (const auto& [key, stream] : streams_) {
    states.push_back(StreamState{key.first, stream.incarnation, stream.steps_received, stream.next_seq});
  }
  return states;
}

int64_t EpisodeAssembler::held_steps() const {
  int64_t held = 0;
  for (const auto& [key, stream] : streams_) held += static_cast<int64_t>(stream.partial.size());
  return held;
}

void EpisodeAssembler::DiscardPartial(Stream& stream, const std::string& reason, const std::string& detail) {
  if (stream.partial.empty()) return;
  counters_.transitions_dropped += static_cast<int64_t>(stream.partial.size());
  Count(reason, fmt::format("{} ({} transitions of episode {})", detail, stream.partial.size(), stream.episode_id));
  stream.partial.clear();
  stream.episode_id = -1;
}

void EpisodeAssembler::Consume(int actor_id, Stream& stream, const lcmt_transition_batch& batch,
                               std::vector<common::Episode>* out) {
  stream.next_seq = batch.seq + 1;
  for (int i = 0; i < batch.num_transitions; ++i) {
    ++stream.steps_received;
    ++counters_.steps_received;
    if (stream.episode_id < 0 && batch.episode_id[i] == stream.refused_episode) {
      ++counters_.transitions_dropped;  // the rest of an episode refused as out of bounds
      continue;
    }
    // an episode must arrive whole and in order
    if (batch.episode_id[i] != stream.episode_id) {
      DiscardPartial(stream, "episode_incomplete",
                     fmt::format("actor {}: episode {} ended without its last step", actor_id, stream.episode_id));
      if (batch.step_index[i] != 0) {
        ++counters_.transitions_dropped;
        Count("episode_start_missing", fmt::format("actor {}: episode {} starts at step {}", actor_id,
                                                   batch.episode_id[i], batch.step_index[i]));
        continue;
      }
      stream.episode_id = batch.episode_id[i];
    } else if (batch.step_index[i] != static_cast<int32_t>(stream.partial.size())) {
      DiscardPartial(stream, "episode_out_of_order",
                     fmt::format("actor {}: episode {} step {} after {} steps", actor_id, stream.episode_id,
                                 batch.step_index[i], stream.partial.size()));
      ++counters_.transitions_dropped;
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
    if (const std::string bad = OutOfBounds(batch, i); !bad.empty()) {
      // physically impossible data: the whole episode goes, so nothing of it is learned from
      const size_t refused = stream.partial.size() + 1;
      counters_.transitions_dropped += static_cast<int64_t>(refused);
      Count("out_of_bounds", fmt::format("actor {}: episode {} refused ({} transitions so far): {}", actor_id,
                                         stream.episode_id, refused, bad));
      stream.partial.clear();
      stream.refused_episode = stream.episode_id;
      stream.episode_id = -1;
      continue;
    }
    stream.partial.push_back(
        Transition{batch.observation[i], batch.action[i], batch.next_observation[i], batch.rollout_goal[i]});
    if (!(batch.terminated[i] || batch.truncated[i])) continue;

    // a whole episode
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
    episode.goal =
        Eigen::Map<const Eigen::VectorXf>(stream.partial.front().goal.data(), spec_.goal_dim()).cast<double>();
    episode.terminated = batch.terminated[i];
    episode.truncated = batch.truncated[i];
    episode.truncation_reason = batch.truncation_reason[i];
    out->push_back(std::move(episode));
    stream.partial.clear();
    stream.episode_id = -1;
  }
}

}  // namespace tdm::learner
