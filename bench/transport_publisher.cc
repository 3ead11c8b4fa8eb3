// The transport bench's publisher: one actor-like process (see transport_bench.cc).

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

namespace tdm::bench::transport {

// batch `seq` of a stream of reacher-shaped transitions: transition t = seq * n + i is step
// t % 100 of episode t / 100, the last step truncated by the time limit; values in [-1, 1]
lcmt_transition_batch MakeBatch(const wire::Identity& identity, int actor_id, int64_t incarnation, int64_t seq, int n,
                                uint32_t* lcg) {
  auto next = [lcg] {
    *lcg = *lcg * 1664525u + 1013904223u;
    return static_cast<float>(*lcg >> 8) * (2.0f / 16777216.0f) - 1.0f;
  };
  lcmt_transition_batch b;
  wire::StampHeader(identity, &b);
  b.actor_id = actor_id;
  b.incarnation = incarnation;
  b.seq = seq;
  b.policy_version = 0;
  b.resend = false;
  b.obs_dim = kObsDim;
  b.action_dim = kActionDim;
  b.goal_dim = kGoalDim;
  b.num_transitions = n;
  b.episode_id.resize(n);
  b.step_index.resize(n);
  b.observation.assign(n, std::vector<float>(kObsDim));
  b.next_observation.assign(n, std::vector<float>(kObsDim));
  b.action.assign(n, std::vector<float>(kActionDim));
  b.rollout_goal.assign(n, std::vector<float>(kGoalDim));
  b.terminated.assign(n, 0);
  b.truncated.assign(n, 0);
  b.truncation_reason.assign(n, "");
  for (int i = 0; i < n; ++i) {
    const int64_t t = seq * n + i;
    b.episode_id[i] = t / kHorizon;
    b.step_index[i] = static_cast<int32_t>(t % kHorizon);
    for (float& x : b.observation[i]) x = next();
    for (float& x : b.next_observation[i]) x = next();
    for (float& x : b.action[i]) x = next();
    for (float& x : b.rollout_goal[i]) x = next();
    if (t % kHorizon == kHorizon - 1) {
      b.truncated[i] = 1;
      b.truncation_reason[i] = "time_limit";
    }
  }
  return b;
}

int RunPublisher(const Flags& f) {
  tdm::common::DropCounters drops;
  auto bus = wire::LcmBus::Create(f.url, &drops);
  if (!bus.ok()) {
    std::fprintf(stderr, "publisher %d: %s\n", f.id, bus.status().ToString().c_str());
    return 1;
  }
  std::unique_ptr<wire::AuthBus> auth =
      tdm::bench::SignedBus(f.key, bus->get(), "actor-" + std::to_string(f.id), &drops);
  tdm::common::Bus* net = auth ? static_cast<tdm::common::Bus*>(auth.get()) : bus->get();
  const wire::Identity identity{f.run_id, "actor-" + std::to_string(f.id)};
  const wire::Dims dims{kObsDim, kActionDim, kGoalDim};
  const int64_t incarnation = wire::WallClockMicros();
  struct Sent {
    int64_t seq;
    std::vector<uint8_t> bytes;
  };
  std::deque<Sent> ring;
  int64_t resent = 0, resend_misses = 0, resend_requests = 0, controls = 0, tail_resends = 0;
  int64_t next_seq = 0;  // batches published so far
  double last_publish_s = 0, last_tail_resend_s = 0;

  // resend requests, answered as ActorNode::Resend does
  auto on_control = [&](std::string_view, const uint8_t* data, size_t size) {
    std::string reason;
    auto control = wire::DecodeLearnerControl(data, size, f.run_id, &reason);
    if (!control.ok()) {
      drops.Count(wire::kControlChannel, reason, control.status().message());
      return;
    }
    ++controls;
    auto resend = [&](int64_t first, int64_t last) {
      for (int64_t seq = first; seq <= last; ++seq) {
        bool found = false;
        for (const Sent& sent : ring) {
          if (sent.seq != seq) continue;
          auto batch = wire::DecodeTransitionBatch(sent.bytes.data(), sent.bytes.size(), f.run_id, dims, &reason);
          if (batch.ok()) {
            batch->resend = true;
            wire::StampHeader(identity, &*batch);
            (void)net->Publish(wire::kTransitionsChannel, wire::Encode(*batch));
            ++resent;
            found = true;
          }
          break;
        }
        if (!found) ++resend_misses;
      }
    };
    // ActorNode's lost-tail rule: the learner lacks my newest batches and nothing later
    // will show it the gap, so re-send them after resend_tail_after_s of quiet
    for (int i = 0; i < control->num_actors; ++i) {
      if (control->actor_id[i] != f.id || control->actor_incarnation[i] != incarnation) continue;
      const double now = NowS();
      if (control->actor_next_seq[i] < next_seq && now - last_publish_s > kResendTailAfterS &&
          now - last_tail_resend_s > kResendTailAfterS) {
        last_tail_resend_s = now;
        ++tail_resends;
        resend(control->actor_next_seq[i], next_seq - 1);
      }
    }
    for (int i = 0; i < control->num_resend; ++i) {
      if (control->resend_actor[i] != f.id || control->resend_incarnation[i] != incarnation) continue;
      ++resend_requests;
      resend(control->resend_first_seq[i], control->resend_last_seq[i]);
    }
  };
  auto control_subscription = net->Subscribe(wire::kControlChannel, on_control);
  if (!control_subscription.ok()) {
    std::fprintf(stderr, "publisher %d: %s\n", f.id, control_subscription.status().ToString().c_str());
    return 1;
  }
  tdm::bench::TellParent("ready id=" + std::to_string(f.id) + " incarnation=" + std::to_string(incarnation));
  if (!tdm::bench::ReadStdinLine().has_value()) return 0;  // "go"

  // paced publishing: batch k is due at start + k * batch / rate; pump the bus meanwhile
  const int64_t total = std::max<int64_t>(1, static_cast<int64_t>(f.rate * f.seconds / f.batch + 0.5));
  const double interval = f.batch / f.rate;
  uint32_t lcg = 12345u + 7919u * static_cast<uint32_t>(f.id);
  std::mt19937_64 loss_rng(777u + 31u * static_cast<uint64_t>(f.id));  // independent per publisher
  std::bernoulli_distribution skip(f.inject_loss);
  int64_t published_failures = 0, injected = 0;
  double max_behind_s = 0;
  const double start = NowS();
  for (int64_t k = 0; k < total;) {
    const double due = start + static_cast<double>(k) * interval;
    const double now = NowS();
    if (now >= due) {
      max_behind_s = std::max(max_behind_s, now - due);
      std::vector<uint8_t> bytes = wire::Encode(MakeBatch(identity, f.id, incarnation, k, f.batch, &lcg));
      if (f.inject_loss > 0 && skip(loss_rng)) {
        ++injected;  // "lost on the wire": only the ring has it
      } else if (!net->Publish(wire::kTransitionsChannel, bytes).ok()) {
        ++published_failures;
      }
      ring.push_back(Sent{k, std::move(bytes)});
      while (static_cast<int>(ring.size()) > f.ring) ring.pop_front();
      ++k;
      next_seq = k;
      last_publish_s = NowS();
      continue;
    }
    const double wait_ms = (due - now) * 1e3;
    if (wait_ms >= 1.0) {
      (void)net->HandleFor(std::chrono::milliseconds(static_cast<int>(wait_ms)));
    } else {
      (void)net->HandleFor(std::chrono::milliseconds(0));
      std::this_thread::sleep_for(std::chrono::duration<double>(due - NowS()));
    }
  }
  // the window is total batches x interval (the last batch opens its own interval)
  const double elapsed = std::max(NowS() - start, static_cast<double>(total) * interval);
  char line[256];
  std::snprintf(line, sizeof(line),
                "done id=%d batches=%lld elapsed_s=%.4f max_behind_ms=%.2f publish_failures=%lld injected=%lld", f.id,
                static_cast<long long>(total), elapsed, max_behind_s * 1e3, static_cast<long long>(published_failures),
                static_cast<long long>(injected));
  tdm::bench::TellParent(line);

  // keep answering resends until the parent closes our stdin
  while (!tdm::bench::StdinClosed()) (void)net->HandleFor(std::chrono::milliseconds(5));
  std::snprintf(line, sizeof(line),
                "final id=%d resent=%lld resend_misses=%lld resend_requests=%lld tail_resends=%lld controls=%lld", f.id,
                static_cast<long long>(resent), static_cast<long long>(resend_misses),
                static_cast<long long>(resend_requests), static_cast<long long>(tail_resends),
                static_cast<long long>(controls));
  tdm::bench::TellParent(line);
  return 0;
}

}  // namespace tdm::bench::transport
