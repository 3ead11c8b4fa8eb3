#pragma once
// What the transport bench's two sides share: reacher's shapes, the protocol's periods, the
// flags. transport_bench.cc is the receiver and main; transport_publisher.cc one actor.

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "child_process.h"
#include "lcmtypes/codec.h"

namespace tdm::bench::transport {

using tdm::lcmt_learner_control;
using tdm::lcmt_transition_batch;
using tdm::bench::ChildProcess;
namespace wire = tdm::wire;

constexpr int kObsDim = 17, kActionDim = 7, kGoalDim = 17;  // reacher7dof
constexpr int kHorizon = 100;                               // reacher7dof episode length
constexpr double kControlPeriodS = 0.05;                    // LearnerNodeOptions defaults
constexpr double kResendAfterS = 0.2;
constexpr double kGiveUpGapS = 5.0;
constexpr double kResendTailAfterS = 0.5;  // ActorNodeOptions::resend_tail_after_s

inline double NowS() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

struct Flags {
  std::string key;  // --key FILE: every message signed and checked (lcmtypes/auth_bus.h); "" = plain LcmBus
  std::string role = "receiver";
  std::string url = "udpm://239.255.76.67:7668?ttl=0";
  std::string run_id;
  int publishers = 4;
  std::vector<double> rates = {5000, 10000, 20000, 40000};
  double rate = 0;  // publisher: its own transitions/s
  double seconds = 5;
  int batch = 50;
  int ring = 256;
  double busy_ms = 0;
  double inject_loss = 0;           // publisher: fraction of first sends skipped on purpose (kept in the ring)
  std::string receiver = "mirror";  // "mirror" (LearnerNode's protocol, here) or "learner" (the real one)
  std::string config = std::string(TDM_SOURCE_DIR) + "/deploy/configs/reacher7dof.pbtxt";
  int id = 0;
};

// Batch `seq` of a stream of reacher-shaped transitions: transition t = seq * n + i is step
// t % 100 of episode t / 100, the last step truncated by the time limit; values in [-1, 1].
lcmt_transition_batch MakeBatch(const wire::Identity& identity, int actor_id, int64_t incarnation, int64_t seq, int n,
                                uint32_t* lcg);

// One publisher process (--role publisher): paced batches, the resend ring, the lost-tail rule.
int RunPublisher(const Flags& f);

}  // namespace tdm::bench::transport
