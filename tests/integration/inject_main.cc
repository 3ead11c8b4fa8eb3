// tdm-inject (test tool): publishes one of each kind of bad message a node must survive,
// on the given LCM URL: a transition batch of another run, a truncated one, one with wrong
// dims, one with a NaN (point2d dims), and a stale weights chunk for the policy.
//   tdm-inject URL RUN_ID POLICY_PARAMS [KEY_FILE]
// Without KEY_FILE the messages go out unsigned, as an outsider's would (nodes drop them as
// auth_missing); with it they are signed with the run key, as an insider's or a buggy node's
// would be, so the decoders' own checks must catch them.

#include <cstdio>
#include <cstdlib>
#include <string>

#include "bad_batches.h"
#include "common/drop_counters.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/node_bus.h"
#include "lcmtypes/weights.h"

int main(int argc, char** argv) {
  if (argc != 4 && argc != 5) {
    std::fprintf(stderr, "usage: tdm-inject URL RUN_ID POLICY_PARAMS [KEY_FILE]\n");
    return 2;
  }
  tdm::wire::AuthOptions auth;
  auth.insecure = argc == 4;
  if (argc == 5) {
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
