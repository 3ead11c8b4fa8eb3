// tdm-inject (test tool): publishes one of each kind of bad message a node must survive,
// on the given LCM URL: a transition batch of another run, a truncated one, one with wrong
// dims, one with a NaN (point2d dims), and a stale weights chunk for the policy.
//   tdm-inject URL RUN_ID POLICY_PARAMS

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>

#include "common/drop_counters.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/lcm_bus.h"
#include "lcmtypes/weights.h"

int main(int argc, char** argv) {
  if (argc != 4) {
    std::fprintf(stderr, "usage: tdm-inject URL RUN_ID POLICY_PARAMS\n");
    return 2;
  }
  const std::string run_id = argv[2];
  tdm::common::DropCounters drops;
  auto bus = tdm::wire::LcmBus::Create(argv[1], &drops);
  if (!bus.ok()) {
    std::fprintf(stderr, "%s\n", bus.status().ToString().c_str());
    return 1;
  }
  const tdm::wire::Identity intruder{run_id, "intruder"};
  tdm::lcmt_transition_batch good;
  tdm::wire::StampHeader(intruder, &good);
  good.actor_id = 99;
  good.incarnation = 1;
  good.seq = 0;
  good.policy_version = 0;
  good.resend = false;
  good.obs_dim = 4;
  good.action_dim = 2;
  good.goal_dim = 2;
  good.num_transitions = 1;
  good.episode_id = {0};
  good.step_index = {0};
  good.observation = {{0, 0, 0, 0}};
  good.action = {{0, 0}};
  good.next_observation = {{0, 0, 0, 0}};
  good.rollout_goal = {{0.5f, 0.5f}};
  good.terminated = {false};
  good.truncated = {true};
  good.truncation_reason = {"time_limit"};
  const std::string channel = tdm::wire::kTransitionsChannel;
  auto other_run = good;
  other_run.run_id = run_id + "-other";
  (void)(*bus)->Publish(channel, tdm::wire::Encode(other_run));
  const auto bytes = tdm::wire::Encode(good);
  (void)(*bus)->Publish(channel, std::vector<uint8_t>(bytes.begin(), bytes.begin() + bytes.size() / 2));
  auto wrong_dims = good;
  wrong_dims.obs_dim = 3;
  wrong_dims.observation = {{0, 0, 0}};
  wrong_dims.next_observation = {{0, 0, 0}};
  (void)(*bus)->Publish(channel, tdm::wire::Encode(wrong_dims));
  auto nan = good;
  nan.observation[0][1] = std::nanf("");
  (void)(*bus)->Publish(channel, tdm::wire::Encode(nan));
  // stale: version 0 from a learner incarnation older than any real one
  const Eigen::VectorXf params = Eigen::VectorXf::Zero(std::atoi(argv[3]));
  for (const auto& chunk : tdm::wire::ChunkWeights("policy", 0, params, intruder, /*learner_incarnation=*/1)) {
    (void)(*bus)->Publish(tdm::wire::kWeightsChannel, tdm::wire::Encode(chunk));
  }
  std::printf("injected 4 bad transition batches and %s stale weights\n", argv[3]);
  return 0;
}
