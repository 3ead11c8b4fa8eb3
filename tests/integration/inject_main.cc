// tdm-inject (test tool): publishes one of each kind of bad message a node must survive,
// on the given LCM URL: a transition batch of another run, a truncated one, one with wrong
// dims, one with a NaN (point2d dims), and a stale weights chunk for the policy.
//   tdm-inject URL RUN_ID POLICY_PARAMS [KEY_FILE [values]]
// Without KEY_FILE the messages go out unsigned, as an outsider's would (nodes drop them as
// auth_missing); with it they are signed with the run key, as an insider's or a buggy node's
// would be, so the decoders' own checks must catch them.
// `values` sends instead, signed, well-formed messages whose values no honest node sends (the
// insider rows of bench/RESULTS.md section 16), after hearing one real TDM_CONTROL:
//  - a control with step_budget INT64_MAX, and asking actor 0 to re-send [0, INT64_MAX];
//  - a whole finite policy version from a learner "started" at INT64_MAX - 1 us, and one with
//    a NaN from a learner started now;
//  - an episode whose observation is 1e30 (finite), and one that goes past the horizon.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <optional>
#include <string>

#include "bad_batches.h"
#include "common/drop_counters.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/node_bus.h"
#include "lcmtypes/weights.h"

namespace {

constexpr int64_t kLatest = std::numeric_limits<int64_t>::max();
constexpr int kPoint2dHorizon = 25;

// one point2d transition batch of `n` steps of episode 0 from fake actor `actor_id`, started now
tdm::lcmt_transition_batch Episode(const std::string& run_id, int actor_id, int n, bool ends) {
  return tdm::testing::Point2dBatch(run_id, actor_id, tdm::wire::WallClockMicros(), n, ends);
}

int InjectValues(tdm::wire::NodeBus& bus, const std::string& run_id, int policy_params) {
  // a real control first: the budget to keep, and actor 0's incarnation to aim the resend at
  std::optional<tdm::lcmt_learner_control> heard;
  auto controls = bus.bus()->Subscribe(tdm::wire::kControlChannel, [&](std::string_view, const uint8_t* d, size_t n) {
    std::string reason;
    auto control = tdm::wire::DecodeLearnerControl(d, n, run_id, &reason);
    if (control.ok() && control->num_actors > 0) heard = *control;
  });
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (!heard && std::chrono::steady_clock::now() < until) (void)bus.bus()->HandleFor(std::chrono::milliseconds(20));
  if (!heard) {
    std::fprintf(stderr, "tdm-inject values: heard no TDM_CONTROL listing an actor in 10 s\n");
    return 1;
  }
  auto publish = [&](const char* channel, const std::vector<uint8_t>& bytes) {
    (void)bus.bus()->Publish(channel, bytes);
  };
  const tdm::wire::Identity learner{run_id, "learner"};
  tdm::lcmt_learner_control open = *heard;
  tdm::wire::StampHeader(learner, &open);
  open.step_budget = kLatest;
  open.num_resend = 0;
  open.resend_actor.clear();
  open.resend_incarnation.clear();
  open.resend_first_seq.clear();
  open.resend_last_seq.clear();
  publish(tdm::wire::kControlChannel, tdm::wire::Encode(open));
  tdm::lcmt_learner_control resend = *heard;
  tdm::wire::StampHeader(learner, &resend);
  resend.num_resend = 1;
  resend.resend_actor = {heard->actor_id[0]};
  resend.resend_incarnation = {heard->actor_incarnation[0]};
  resend.resend_first_seq = {0};
  resend.resend_last_seq = {kLatest};
  publish(tdm::wire::kControlChannel, tdm::wire::Encode(resend));

  const Eigen::VectorXf plausible = Eigen::VectorXf::Constant(policy_params, 0.01f);
  for (const auto& chunk : tdm::wire::ChunkWeights("policy", kLatest, plausible, learner, kLatest - 1)) {
    publish(tdm::wire::kWeightsChannel, tdm::wire::Encode(chunk));
  }
  Eigen::VectorXf nan = plausible;
  nan[0] = std::numeric_limits<float>::quiet_NaN();
  for (const auto& chunk : tdm::wire::ChunkWeights("policy", kLatest, nan, learner, tdm::wire::WallClockMicros())) {
    publish(tdm::wire::kWeightsChannel, tdm::wire::Encode(chunk));
  }

  tdm::lcmt_transition_batch huge = Episode(run_id, 901, 3, true);
  huge.observation[1][0] = 1e30f;
  publish(tdm::wire::kTransitionsChannel, tdm::wire::Encode(huge));
  publish(tdm::wire::kTransitionsChannel, tdm::wire::Encode(Episode(run_id, 902, kPoint2dHorizon + 1, false)));
  std::printf(
      "injected, signed: a budget of INT64_MAX, a resend of [0, INT64_MAX] for actor %d, two bad policy "
      "versions (%d params), an episode at 1e30 and one past the horizon\n",
      heard->actor_id[0], policy_params);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 4 || argc > 6 || (argc == 6 && std::strcmp(argv[5], "values") != 0)) {
    std::fprintf(stderr, "usage: tdm-inject URL RUN_ID POLICY_PARAMS [KEY_FILE [values]]\n");
    return 2;
  }
  tdm::wire::AuthOptions auth;
  auth.insecure = argc == 4;
  if (argc >= 5) {
    auto key = tdm::wire::ReadKeyFile(argv[4]);
    if (!key.ok()) {
      std::fprintf(stderr, "%s\n", key.status().ToString().c_str());
      return 2;
    }
    auth.run_key = *key;
  }
  const std::string run_id = argv[2];
  tdm::common::DropCounters drops;
  auto bus = tdm::wire::OpenNodeBus(argv[1], auth, "intruder", &drops);
  if (!bus.ok()) {
    std::fprintf(stderr, "%s\n", bus.status().ToString().c_str());
    return 1;
  }
  const tdm::wire::Identity intruder{run_id, "intruder"};
  if (argc == 6 && std::strcmp(argv[5], "values") == 0) return InjectValues(*bus, run_id, std::atoi(argv[3]));
  for (const auto& [reason, bytes] : tdm::testing::BadTransitionBatches(run_id)) {
    (void)bus->bus()->Publish(tdm::wire::kTransitionsChannel, bytes);
  }
  // stale: version 0 from a learner incarnation older than any real one
  const Eigen::VectorXf params = Eigen::VectorXf::Zero(std::atoi(argv[3]));
  for (const auto& chunk : tdm::wire::ChunkWeights("policy", 0, params, intruder, /*learner_incarnation=*/1)) {
    (void)bus->bus()->Publish(tdm::wire::kWeightsChannel, tdm::wire::Encode(chunk));
  }
  std::printf("injected 4 bad transition batches and %s stale weights, %s\n", argv[3],
              auth.insecure ? "unsigned" : "signed with the run key");
  return 0;
}
