#pragma once
// EpisodeAssembler: turns the transition batches of any number of actors into whole
// episodes, and says what is missing. It owns everything the learner keeps per actor:
//  - a stream per (actor id, incarnation), batches in seq order; those ahead of a gap wait
//    (pending) and the gap is asked for again (ResendRanges) until it arrives or
//    give_up_gap_s passes, then it is counted lost and what waited goes on;
//  - the episode being received; an episode must arrive whole and in step order, no
//    longer than the task's horizon, with every observation and goal within the task's
//    per-dimension bounds (EnvSpec::observation_bound x bound_margin);
//  - the bounds on all of it: streams (max_streams; at the cap the longest-idle stream,
//    idle for idle_expire_s, makes room), pending batches per stream and pending bytes in
//    all. A restarted actor (a newer incarnation) starts a new stream and the old stream's
//    unfinished episode is discarded; the old stream itself lives on until it has been quiet
//    for idle_expire_s, so a key holder claiming a newer incarnation of a live actor costs it
//    one episode, not its place. An incarnation older than one whose stream expired is stale.
//  - nothing latches: an incarnation ahead of the wall clock (implausible_incarnation) or a
//    seq further ahead than pending can hold (seq_jump) is refused before it changes a
//    stream, so no single batch can make a real actor's batches stale or duplicates for good.
// Every transition that goes in comes out in an episode or in a drop counted by reason
// (DropCounters on `channel`). It never sees the bus: batches come decoded (run id, sizes
// and finiteness checked by the codec) and authenticated, and tests feed it directly.

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <string>
#include <vector>

#include "common/drop_counters.h"
#include "common/env_spec.h"
#include "common/episode.h"
#include "tdm/lcmt_transition_batch.hpp"

namespace tdm::learner {

struct EpisodeAssemblerOptions {
  int64_t learner_incarnation = 0;       // [us] actors newer than this are heard from seq 0
  size_t max_streams = 256;              // actor ids followed at once
  double idle_expire_s = 30.0;           // [s] a stream this quiet may give its place to a new actor
  size_t max_pending_batches = 1024;     // per stream, behind a gap
  size_t max_pending_bytes = 64u << 20;  // [bytes] behind gaps, all streams together
  double resend_after_s = 0.2;           // [s] ask for a gap (again) after this
  double give_up_gap_s = 5.0;            // [s] then count it lost and move on
  int max_resend_ranges = 32;            // per actor per request
  double bound_margin = 1.0;             // observation/goal bounds are the spec's times this
  // incarnations are their process's start [us, wall clock]: one more than this ahead of the
  // clock is from no process running now (as the weights' and the AuthBus's bound)
  int64_t max_incarnation_ahead_us = 10'000'000;
  std::function<int64_t()> wall_clock_us;  // default wire::WallClockMicros
};

struct EpisodeAssemblerCounters {
  int64_t steps_received = 0;       // transitions taken in order
  int64_t transitions_dropped = 0;  // taken, then thrown away (restart, gap, bound)
  int64_t resend_requests = 0;      // ranges asked for
  int64_t batches_recovered = 0;    // arrived after a resend request
  int64_t batches_lost = 0;         // given up on
  int64_t streams_expired = 0;      // idle streams that made room for a new actor
  int64_t actor_restarts = 0;       // streams restarted by a newer incarnation
};

struct ResendRange {
  int actor_id = 0;
  int64_t incarnation = 0, first_seq = 0, last_seq = 0;
};

struct StreamState {
  int actor_id = 0;
  int64_t incarnation = 0, steps_received = 0, next_seq = 0;
};

class EpisodeAssembler {
 public:
  // `drops` must outlive this; drops are counted on `channel`.
  EpisodeAssembler(const common::EnvSpec& spec, const EpisodeAssemblerOptions& options, common::DropCounters* drops,
                   std::string channel);

  // Takes one batch; returns the episodes it completed, oldest first.
  std::vector<common::Episode> Add(lcmt_transition_batch batch, double now);
  // Gives up on gaps older than give_up_gap_s; returns the episodes that then complete.
  std::vector<common::Episode> CheckGaps(double now);
  // The gaps to ask for now (each stream at most every resend_after_s).
  std::vector<ResendRange> ResendRanges(double now);

  std::vector<StreamState> Streams() const;  // by actor id
  size_t num_streams() const { return streams_.size(); }
  int64_t held_steps() const;  // in episodes still arriving
  size_t pending_bytes() const { return pending_bytes_; }
  const EpisodeAssemblerCounters& counters() const { return counters_; }

 private:
  struct Transition {
    std::vector<float> observation, action, next_observation, goal;
  };
  struct Stream {  // one actor incarnation
    int64_t incarnation = 0;
    int64_t next_seq = 0;
    std::map<int64_t, lcmt_transition_batch> pending;  // arrived ahead of a gap
    size_t pending_bytes = 0;
    double gap_since_s = -1, last_request_s = -1, last_heard_s = 0;
    bool resend_wanted = false;
    int64_t episode_id = -1;
    int64_t refused_episode = INT64_MIN;  // out of bounds: its remaining transitions are dropped
    std::vector<Transition> partial;      // the episode being received
    int64_t steps_received = 0;
  };

  using Key = std::pair<int, int64_t>;  // (actor id, incarnation)
  bool MakeRoom(int actor_id, double now);
  void Consume(int actor_id, Stream& stream, const lcmt_transition_batch& batch, std::vector<common::Episode>* out);
  void DrainPending(int actor_id, Stream& stream, std::vector<common::Episode>* out);
  void DropPending(Stream& stream);
  // Drops a stream: its unfinished episode and what waited behind its gaps are counted.
  std::map<Key, Stream>::iterator Expire(std::map<Key, Stream>::iterator it, double now);
  void DiscardPartial(Stream& stream, const std::string& reason, const std::string& detail);
  // "" if transition i of `batch` is within the bounds, else what is out of them
  std::string OutOfBounds(const lcmt_transition_batch& batch, int i) const;
  void Count(const std::string& reason, const std::string& detail) { drops_->Count(channel_, reason, detail); }

  common::EnvSpec spec_;
  EpisodeAssemblerOptions options_;
  common::DropCounters* drops_;
  std::string channel_;
  std::vector<double> observation_bound_, goal_bound_;  // per dim, margin applied
  std::map<Key, Stream> streams_;
  // the newest incarnation heard per actor id, kept after its streams expire (bounded: an
  // entry per actor id that ever got a stream)
  std::map<int, int64_t> newest_;
  size_t pending_bytes_ = 0;
  EpisodeAssemblerCounters counters_;
};

// The bytes a batch takes in memory (its arrays), for the pending bound.
size_t BatchBytes(const lcmt_transition_batch& batch);

}  // namespace tdm::learner
