// Transition batches from N actor-like publisher processes to one learner-like receiver over
// LCM udpm on this host, at paced offered rates; reports what arrived, what was lost on the
// first send, what the resend protocol recovered and what stayed lost.
//
//   tdm_transport_bench [--url udpm://239.255.76.67:7668?ttl=0] [--publishers 4]
//                       [--rates 5000,10000,20000,40000] [--seconds 5] [--batch 50]
//                       [--busy-ms 0] [--ring 256] [--inject-loss 0] [--receiver mirror|learner]
//                       [--key FILE]   (every message signed and checked, as the nodes do)
// Prints one line per rate.
//
// Publishers are separate processes (this binary re-executed with --role publisher), each
// with its own LcmBus, so every one has its own socket, as actors on one host do. Each
// publishes lcmt_transition_batch messages at reacher dims (obs 17, action 7, goal 17;
// episodes of 100 steps, consecutive seq) paced to rate / publishers transitions/s, keeps
// its last --ring batches (ActorNode's resend_ring_batches default, 256) and answers resend
// requests on TDM_CONTROL as ActorNode::Resend does (decode the stored bytes, set resend,
// restamp, publish), including ActorNode's lost-tail rule (when a control message shows the
// learner lacks its newest batches and it has published nothing for 0.5 s, it re-sends them).
// The receiver (this process) decodes every batch with the codec and runs LearnerNode's
// gap protocol: batches are consumed in seq order per (actor, incarnation); one arriving
// ahead of a gap waits in a pending map; every 50 ms (control_period_s) it publishes an
// lcmt_learner_control whose resend entries ask, per stream whose gap is open and was last
// asked for >= 0.2 s ago (resend_after_s), for [next_seq, first pending seq - 1]; a gap
// still open 5 s (give_up_gap_s) after it opened is given up (lost). Between bus pumps
// it can burn --busy-ms of CPU (LearnerNode runs up to max_tick_s = 20 ms of updates per
// Tick between HandleFor(1 ms) calls when it is behind).
// Two deliberate differences from LearnerNode, both so the bench sees every loss:
// streams start at seq 0 (LearnerNode starts at the first seq it sees, so a lost seq 0
// would go unnoticed), and each publisher's last seq reaches the receiver through the
// pipe, so a gap at the very end is asked for like any other (besides the publishers'
// own lost-tail re-send, which the real LearnerNode relies on).
// --receiver learner replaces the mirror with the real LearnerNode (reacher config, one
// update thread, I = 25, so it is always behind and runs 20 ms of updates per Tick, with
// the tdm-learner loop HandleFor + Tick); its counters are reported instead
// (batches_recovered, resend_requests; unrecovered = published - accepted).
// --inject-loss p makes each publisher skip the first send of a fraction p of its batches
// (they stay in the ring), to exercise recovery at a known loss rate.
//
// Per rate: offered and published transitions/s; delivered = transitions accepted in seq
// order by the end of the drain (publishing window, plus until every gap is closed or 1 s
// past the 5 s give-up), per second of the publishing window; first_time = originals that
// arrived, per second; first_time_lost = batches whose original never arrived; recovered =
// of those, accepted from a resend; unrecovered = batches not accepted by the end.

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "actor/mujoco/tasks.h"
#include "bench_flags.h"
#include "child_process.h"
#include "common/drop_counters.h"
#include "common/log.h"
#include "common/proto/config_io.h"
#include "lcmtypes/auth_bus.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/lcm_bus.h"
#include "learner/node/learner_node.h"
#include "signed_bus.h"

#include "transport_bench.h"

namespace {

using namespace tdm::bench::transport;  // NOLINT: this binary's own parts

// Parses the command line into `f`; returns -1 to go on, else the exit code.
int ParseFlags(int argc, char** argv, Flags* f) {
  const Flags d;
  auto parsed = tdm::bench::BenchFlags::Parse(
      argc, argv, "tdm_transport_bench",
      "Transitions per second from N actor processes to one receiver over LCM, with the resend protocol.",
      {{"--role", "receiver (the benchmark) or publisher (a child it starts)", d.role},
       {"--url", "the LCM the processes share", d.url},
       {"--run-id", "publisher: the run id to publish under", ""},
       {"--publishers", "receiver: publisher processes", std::to_string(d.publishers)},
       {"--rates", "receiver: offered transitions/s in total, comma-separated", "5000,10000,20000,40000"},
       {"--rate", "publisher: its own transitions/s", "0"},
       {"--seconds", "timed run per rate [s]", "5"},
       {"--batch", "transitions per message", std::to_string(d.batch)},
       {"--ring", "publisher: messages kept for resends", std::to_string(d.ring)},
       {"--busy-ms", "receiver: extra work per message [ms]", "0"},
       {"--inject-loss", "publisher: fraction of first sends skipped on purpose", "0"},
       {"--receiver", "mirror (the learner's protocol, here) or learner (the real node)", d.receiver},
       {"--config", "receiver learner: the experiment config", d.config},
       {"--id", "publisher: its index", "0"},
       {"--key", "sign and check every message with this key file; - or empty: plain LCM", ""}});
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const tdm::bench::BenchFlags& flags = std::get<tdm::bench::BenchFlags>(parsed);
  f->role = flags.Choice("--role", {"receiver", "publisher"});
  f->receiver = flags.Choice("--receiver", {"mirror", "learner"});
  f->url = flags.Text("--url");
  f->run_id = flags.Text("--run-id");
  f->publishers = static_cast<int>(flags.Int("--publishers", 1, 64));
  f->rates = flags.NumberList("--rates", 1, 1e7);
  f->rate = flags.Number("--rate", 0, 1e7);
  f->seconds = flags.Number("--seconds", 0.1, 3600);
  f->batch = static_cast<int>(flags.Int("--batch", 1, 100000));
  f->ring = static_cast<int>(flags.Int("--ring", 1, 1 << 20));
  f->busy_ms = flags.Number("--busy-ms", 0, 10000);
  f->inject_loss = flags.Number("--inject-loss", 0, 1);
  f->config = flags.Text("--config");
  f->id = static_cast<int>(flags.Int("--id", 0, 63));
  f->key = flags.Text("--key");
  return -1;
}

// "key=value key=value" -> value of key (0 if absent)
double Field(const std::string& line, const std::string& key) {
  std::istringstream in(line);
  std::string word;
  while (in >> word) {
    if (word.rfind(key + "=", 0) == 0) return std::atof(word.c_str() + key.size() + 1);
  }
  return 0;
}

// ---- receiver (the learner's side of the protocol) ----

struct Stream {
  int64_t incarnation = -1;
  int64_t next_seq = 0;
  std::map<int64_t, lcmt_transition_batch> pending;  // arrived ahead of a gap
  double gap_since_s = -1, last_request_s = -1;
  bool resend_wanted = false;
  int64_t last_seq = -1;       // from the publisher's "done" line; -1 while publishing
  std::vector<uint8_t> first;  // per seq: 1 if the original (resend = false) arrived
  int64_t consumed = 0, transitions = 0, recovered = 0, lost = 0, duplicates = 0, resend_requests = 0;
  size_t max_pending = 0;
  double last_consumed_s = 0;
  double max_gap_s = 0;  // longest time a gap stayed open before it was filled
};

struct Point {
  double offered = 0, published_rate = 0, delivered_rate = 0, received_first_rate = 0;
  // unrecovered: batches not accepted in order by the end of the drain (1 s past give-up)
  // never_arrived (mirror): batches of which neither the original nor a resend arrived
  // dropped (learner): accepted transitions LearnerNode then discarded (episodes cut by a gap)
  int64_t never_arrived = -1, dropped_transitions = -1, tail_resends = 0;
  int64_t batches = 0, first_lost = 0, recovered = 0, unrecovered = 0, resend_requests = 0, resent = 0,
          resend_misses = 0, decode_drops = 0, duplicates = 0, injected = 0, max_pending = 0, learner_updates = 0,
          learner_batches_lost = 0;
  double max_behind_ms = 0, drain_s = 0, max_gap_ms = 0;
  std::string learner_drops;
};

class Receiver {
 public:
  Receiver(tdm::common::Bus* bus, std::string run_id, int publishers)
      : bus_(bus), run_id_(std::move(run_id)), streams_(static_cast<size_t>(publishers)) {}

  void OnTransitions(const uint8_t* data, size_t size) {
    std::string reason;
    auto batch = wire::DecodeTransitionBatch(data, size, run_id_, dims_, &reason);
    if (!batch.ok()) {
      drops_.Count(wire::kTransitionsChannel, reason, batch.status().message());
      return;
    }
    if (batch->actor_id < 0 || batch->actor_id >= static_cast<int>(streams_.size())) {
      drops_.Count(wire::kTransitionsChannel, "unknown_actor", std::to_string(batch->actor_id));
      return;
    }
    Stream& s = streams_[static_cast<size_t>(batch->actor_id)];
    if (s.incarnation < 0) s.incarnation = batch->incarnation;
    if (batch->incarnation != s.incarnation) {
      drops_.Count(wire::kTransitionsChannel, "incarnation", std::to_string(batch->incarnation));
      return;
    }
    const auto seq = static_cast<size_t>(batch->seq);
    if (!batch->resend) {
      if (s.first.size() <= seq) s.first.resize(seq + 1, 0);
      s.first[seq] = 1;
      first_transitions_ += batch->num_transitions;
    }
    if (batch->seq < s.next_seq || s.pending.count(batch->seq) > 0) {
      ++s.duplicates;
      return;
    }
    if (batch->seq > s.next_seq) {
      if (s.gap_since_s < 0) s.gap_since_s = NowS();
      s.resend_wanted = true;
      s.pending.emplace(batch->seq, std::move(batch).value());
      s.max_pending = std::max(s.max_pending, s.pending.size());
      return;
    }
    if (batch->resend) ++s.recovered;
    Consume(s, *batch);
    while (!s.pending.empty() && s.pending.begin()->first == s.next_seq) {
      auto node = s.pending.extract(s.pending.begin());
      if (node.mapped().resend) ++s.recovered;
      Consume(s, node.mapped());
    }
    if (s.pending.empty()) {
      if (s.gap_since_s >= 0) s.max_gap_s = std::max(s.max_gap_s, NowS() - s.gap_since_s);
      s.gap_since_s = -1;
      s.resend_wanted = false;
    }
  }

  // end of the measurement: every batch not consumed by now counts as lost
  void GiveUpAll() {
    for (Stream& s : streams_) {
      while (s.next_seq <= s.last_seq) {
        const int64_t end = s.pending.empty() ? s.last_seq + 1 : s.pending.begin()->first;
        s.lost += end - s.next_seq;
        s.next_seq = end;
        while (!s.pending.empty() && s.pending.begin()->first == s.next_seq) {
          auto node = s.pending.extract(s.pending.begin());
          Consume(s, node.mapped());
        }
      }
    }
  }

  // LearnerNode::CheckGaps, plus the tail gap once the publisher's last seq is known
  void CheckGaps(double now) {
    for (Stream& s : streams_) {
      if (s.pending.empty() && s.last_seq >= s.next_seq) {
        if (s.gap_since_s < 0) s.gap_since_s = now;
        s.resend_wanted = true;
      }
      if (!s.resend_wanted || now - s.gap_since_s < kGiveUpGapS) continue;
      const int64_t end = s.pending.empty() ? s.last_seq + 1 : s.pending.begin()->first;
      s.lost += end - s.next_seq;
      s.next_seq = end;
      while (!s.pending.empty() && s.pending.begin()->first == s.next_seq) {
        auto node = s.pending.extract(s.pending.begin());
        Consume(s, node.mapped());
      }
      s.resend_wanted = !s.pending.empty();
      s.gap_since_s = s.pending.empty() ? -1 : now;
    }
  }

  // LearnerNode::PublishControl: budget fields filled, resend requests for open gaps
  void PublishControl(double now) {
    lcmt_learner_control control;
    wire::StampHeader(identity_, &control);
    control.step_budget = int64_t{1} << 60;
    control.updates = 0;
    control.weights_version = 0;
    control.stop = false;
    int64_t received = 0;
    for (size_t id = 0; id < streams_.size(); ++id) {
      Stream& s = streams_[id];
      received += s.transitions;
      if (s.incarnation < 0) continue;
      control.actor_id.push_back(static_cast<int32_t>(id));
      control.actor_incarnation.push_back(s.incarnation);
      control.actor_steps_received.push_back(s.transitions);
      control.actor_next_seq.push_back(s.next_seq);
      if (s.resend_wanted && now - s.last_request_s >= kResendAfterS) {
        const int64_t end = s.pending.empty() ? s.last_seq + 1 : s.pending.begin()->first;
        control.resend_actor.push_back(static_cast<int32_t>(id));
        control.resend_incarnation.push_back(s.incarnation);
        control.resend_first_seq.push_back(s.next_seq);
        control.resend_last_seq.push_back(end - 1);
        s.last_request_s = now;
        ++s.resend_requests;
      }
    }
    control.env_steps_received = received;
    control.num_actors = static_cast<int32_t>(control.actor_id.size());
    control.num_resend = static_cast<int32_t>(control.resend_actor.size());
    (void)bus_->Publish(wire::kControlChannel, wire::Encode(control));
  }

  bool Complete() const {
    for (const Stream& s : streams_) {
      if (s.last_seq < 0 || s.next_seq <= s.last_seq || !s.pending.empty()) return false;
    }
    return true;
  }

  std::vector<Stream>& streams() { return streams_; }
  const tdm::common::DropCounters& drops() const { return drops_; }
  int64_t first_transitions() const { return first_transitions_; }
  void set_incarnation(int id, int64_t incarnation) { streams_[static_cast<size_t>(id)].incarnation = incarnation; }

 private:
  void Consume(Stream& s, const lcmt_transition_batch& batch) {
    s.next_seq = batch.seq + 1;
    ++s.consumed;
    s.transitions += batch.num_transitions;
    s.last_consumed_s = NowS();
  }

  tdm::common::Bus* bus_;
  std::string run_id_;
  wire::Identity identity_{run_id_, "learner"};
  wire::Dims dims_{kObsDim, kActionDim, kGoalDim};
  std::vector<Stream> streams_;
  tdm::common::DropCounters drops_;
  int64_t first_transitions_ = 0;
};

void BusyFor(double ms) {
  const double end = NowS() + ms * 1e-3;
  volatile double sink = 0;  // keeps the spin from being optimised away
  while (NowS() < end) sink = sink + 1.0;
}

// the real LearnerNode on the reacher config: updates run (I = 25, one thread), no eval env,
// no run folder, a budget the bench never reaches
std::unique_ptr<tdm::learner::LearnerNode> MakeLearner(const Flags& f, const std::string& run_id,
                                                       tdm::common::Bus* bus) {
  auto config =
      tdm::common::LoadConfigFile(f.config, {"run.env_steps=1000000000000", "run.threads=1"}, tdm::actor::TaskNames());
  if (!config.ok()) {
    std::fprintf(stderr, "%s\n", config.status().ToString().c_str());
    std::exit(2);
  }
  auto env = tdm::actor::MakeTask(config->task);
  if (!env.ok()) std::exit(2);
  tdm::learner::LearnerNodeOptions options;
  options.run_id = run_id;
  auto node = tdm::learner::LearnerNode::Create(*config, (*env)->spec(), options, nullptr, bus);
  if (!node.ok()) {
    std::fprintf(stderr, "%s\n", node.status().ToString().c_str());
    std::exit(1);
  }
  return std::move(node).value();
}

Point RunPoint(const Flags& f, double offered, int index) {
  Point p;
  p.offered = offered;
  const std::string run_id = "transport-" + std::to_string(getpid()) + "-" + std::to_string(index);
  tdm::common::DropCounters bus_drops;
  auto bus = wire::LcmBus::Create(f.url, &bus_drops);
  if (!bus.ok()) {
    std::fprintf(stderr, "%s\n", bus.status().ToString().c_str());
    std::exit(1);
  }
  std::unique_ptr<wire::AuthBus> auth = tdm::bench::SignedBus(f.key, bus->get(), "learner", &bus_drops);
  tdm::common::Bus* net = auth ? static_cast<tdm::common::Bus*>(auth.get()) : bus->get();
  const bool real = f.receiver == "learner";
  Receiver receiver(net, run_id, f.publishers);
  std::unique_ptr<tdm::learner::LearnerNode> learner;
  tdm::common::Subscription transitions_subscription;
  if (real) {
    learner = MakeLearner(f, run_id, net);
  } else {
    auto subscribed = net->Subscribe(
        wire::kTransitionsChannel, [&](std::string_view, const uint8_t* d, size_t n) { receiver.OnTransitions(d, n); });
    if (subscribed.ok()) transitions_subscription = std::move(subscribed).value();
  }

  // start the publishers, wait until each has its bus, then let them go together
  std::vector<std::unique_ptr<ChildProcess>> children;
  char rate[64];
  std::snprintf(rate, sizeof(rate), "%.3f", offered / f.publishers);
  for (int i = 0; i < f.publishers; ++i) {
    children.push_back(ChildProcess::Spawn({"--role",        "publisher",
                                            "--id",          std::to_string(i),
                                            "--url",         f.url,
                                            "--run-id",      run_id,
                                            "--rate",        rate,
                                            "--seconds",     std::to_string(f.seconds),
                                            "--batch",       std::to_string(f.batch),
                                            "--ring",        std::to_string(f.ring),
                                            "--inject-loss", std::to_string(f.inject_loss),
                                            "--key",         f.key.empty() ? "-" : f.key}));
  }
  for (int i = 0; i < f.publishers; ++i) {
    auto line = children[static_cast<size_t>(i)]->WaitLine(10.0);
    if (!line || line->rfind("ready", 0) != 0) {
      std::fprintf(stderr, "publisher %d did not start\n", i);
      std::exit(1);
    }
    receiver.set_incarnation(i, static_cast<int64_t>(Field(*line, "incarnation")));
  }
  for (auto& c : children) c->WriteLine("go");
  const double start = NowS();

  // the learner's loop (tdm-learner main): HandleFor(0 while updates are due, else 1 ms),
  // then the tick (the real LearnerNode::Tick, or busy work + gaps + control for the mirror)
  double last_control = -1e9, all_done_at = -1, max_elapsed = 0;
  int done = 0;
  for (;;) {
    (void)net->HandleFor(std::chrono::milliseconds(real && learner->busy() ? 0 : 1));
    const double now = NowS();
    if (real) {
      if (!learner->Tick().ok()) {
        std::fprintf(stderr, "LearnerNode::Tick failed\n");
        std::exit(1);
      }
    } else {
      if (f.busy_ms > 0 && all_done_at < 0) BusyFor(f.busy_ms);
      receiver.CheckGaps(now);
      if (now - last_control >= kControlPeriodS) {
        receiver.PublishControl(now);
        last_control = now;
      }
    }
    for (int i = 0; i < f.publishers; ++i) {
      for (const std::string& line : children[static_cast<size_t>(i)]->ReadLines()) {
        if (line.rfind("done", 0) != 0) continue;
        receiver.streams()[static_cast<size_t>(i)].last_seq = static_cast<int64_t>(Field(line, "batches")) - 1;
        p.batches += static_cast<int64_t>(Field(line, "batches"));
        max_elapsed = std::max(max_elapsed, Field(line, "elapsed_s"));
        p.max_behind_ms = std::max(p.max_behind_ms, Field(line, "max_behind_ms"));
        p.injected += static_cast<int64_t>(Field(line, "injected"));
        if (++done == f.publishers) all_done_at = now;
      }
    }
    if (all_done_at < 0) continue;
    const bool complete = real ? learner->counters().steps_received >= p.batches * f.batch : receiver.Complete();
    if (complete || now - all_done_at > kGiveUpGapS + 1.0) break;
  }
  // delivered = consumed in order by the end of the drain; then whatever is missing is lost
  int64_t transitions = 0;
  for (const Stream& s : receiver.streams()) transitions += s.transitions;
  receiver.GiveUpAll();
  for (auto& c : children) c->CloseStdin();
  for (auto& c : children) {
    if (auto line = c->WaitLine(10.0)) {
      p.resent += static_cast<int64_t>(Field(*line, "resent"));
      p.resend_misses += static_cast<int64_t>(Field(*line, "resend_misses"));
      p.tail_resends += static_cast<int64_t>(Field(*line, "tail_resends"));
    }
    c->Wait();
  }

  double last_consumed = start;
  if (real) {
    // LearnerNode's own counters; it cannot tell an original from a late one, so the
    // first-time loss is what it had to recover or give up, and what never arrived
    const auto& c = learner->counters();
    transitions = c.steps_received;
    p.recovered = c.batches_recovered;
    p.resend_requests = c.resend_requests;
    p.unrecovered = p.batches - c.steps_received / f.batch;
    p.first_lost = p.recovered + p.unrecovered;
    p.dropped_transitions = c.transitions_dropped;
    p.decode_drops = learner->drops().Total();
    p.learner_updates = learner->learner().counters().updates;
    p.learner_batches_lost = c.batches_lost;
    p.learner_drops = learner->drops().Summary();
  } else {
    for (const Stream& s : receiver.streams()) {
      for (int64_t seq = 0; seq <= s.last_seq; ++seq) {
        if (seq >= static_cast<int64_t>(s.first.size()) || s.first[static_cast<size_t>(seq)] == 0) ++p.first_lost;
      }
      p.recovered += s.recovered;
      p.never_arrived = std::max<int64_t>(0, p.never_arrived) + s.lost;
      p.resend_requests += s.resend_requests;
      p.duplicates += s.duplicates;
      p.max_pending = std::max(p.max_pending, static_cast<int64_t>(s.max_pending));
      p.max_gap_ms = std::max(p.max_gap_ms, 1e3 * s.max_gap_s);
      last_consumed = std::max(last_consumed, s.last_consumed_s);
    }
    p.decode_drops = receiver.drops().Total();
    p.unrecovered = p.batches - transitions / f.batch;
  }
  p.published_rate = static_cast<double>(p.batches) * f.batch / max_elapsed;
  p.delivered_rate = static_cast<double>(transitions) / max_elapsed;
  p.received_first_rate = real ? p.delivered_rate : static_cast<double>(receiver.first_transitions()) / max_elapsed;
  p.drain_s = std::max(0.0, last_consumed - start - max_elapsed);
  return p;
}

int RunReceiver(const Flags& f) {
  uint32_t lcg = 1;
  const size_t message_bytes = wire::Encode(MakeBatch({"run", "actor-0"}, 0, 0, 0, f.batch, &lcg)).size();
  std::printf(
      "# tdm_transport_bench: %d publisher processes -> 1 receiver, %s, batch %d transitions "
      "(%zu-byte messages), %.1f s per rate, receiver %s (busy %.1f ms per pump), ring %d, injected loss %.4f\n",
      f.publishers, f.url.c_str(), f.batch, message_bytes, f.seconds, f.receiver.c_str(), f.busy_ms, f.ring,
      f.inject_loss);
  int index = 0;
  for (double offered : f.rates) {
    const Point p = RunPoint(f, offered, index++);
    std::printf(
        "offered=%.0f published=%.0f delivered=%.0f first_time=%.0f transitions/s | batches=%lld "
        "first_time_lost=%lld (%.3f%%) recovered=%lld unrecovered=%lld",
        p.offered, p.published_rate, p.delivered_rate, p.received_first_rate, static_cast<long long>(p.batches),
        static_cast<long long>(p.first_lost), 100.0 * p.first_lost / std::max<int64_t>(1, p.batches),
        static_cast<long long>(p.recovered), static_cast<long long>(p.unrecovered));
    if (p.never_arrived >= 0) std::printf(" never_arrived=%lld", static_cast<long long>(p.never_arrived));
    if (p.dropped_transitions >= 0)
      std::printf(" dropped_transitions=%lld", static_cast<long long>(p.dropped_transitions));
    std::printf(
        " | resend_requests=%lld tail_resends=%lld resent=%lld resend_misses=%lld duplicates=%lld "
        "decode_drops=%lld injected=%lld "
        "| max_gap_open_ms=%.0f max_pending=%lld publisher_max_behind_ms=%.1f drain_after_publish_s=%.2f\n",
        static_cast<long long>(p.resend_requests), static_cast<long long>(p.tail_resends),
        static_cast<long long>(p.resent), static_cast<long long>(p.resend_misses), static_cast<long long>(p.duplicates),
        static_cast<long long>(p.decode_drops), static_cast<long long>(p.injected), p.max_gap_ms,
        static_cast<long long>(p.max_pending), p.max_behind_ms, p.drain_s);
    if (f.receiver == "learner") {
      std::printf("  learner: updates=%lld batches_lost=%lld drops={%s}\n", static_cast<long long>(p.learner_updates),
                  static_cast<long long>(p.learner_batches_lost), p.learner_drops.c_str());
    }
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  tdm::bench::transport::Flags flags;
  if (const int code = ParseFlags(argc, argv, &flags); code >= 0) return code;
  tdm::common::InitLogging();  // TDM_LOG_LEVEL (the learner and actor nodes log at info)
  if (flags.role == "publisher") return RunPublisher(flags);
  return RunReceiver(flags);
}
