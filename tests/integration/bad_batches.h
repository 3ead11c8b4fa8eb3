#pragma once
// The bad transition batches every node must survive, shared by the in-process tests and
// the tdm-inject tool: (expected drop reason, encoded bytes) for a batch of another run,
// a truncated one, one with wrong dims and one with a NaN, at point2d dims (4, 2, 2).

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "lcmtypes/codec.h"

namespace tdm::testing {

inline std::vector<std::pair<std::string, std::vector<uint8_t>>> BadTransitionBatches(const std::string& run_id) {
  lcmt_transition_batch good;  // well formed, then corrupted in one way each
  wire::StampHeader(wire::Identity{run_id, "intruder"}, &good);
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

  std::vector<std::pair<std::string, std::vector<uint8_t>>> bad;
  auto other_run = good;
  other_run.run_id = run_id + "-other";
  bad.emplace_back("run_id", wire::Encode(other_run));
  const auto bytes = wire::Encode(good);
  bad.emplace_back("decode_failed", std::vector<uint8_t>(bytes.begin(), bytes.begin() + bytes.size() / 2));
  auto wrong_dims = good;
  wrong_dims.obs_dim = 3;
  wrong_dims.observation = {{0, 0, 0}};
  wrong_dims.next_observation = {{0, 0, 0}};
  bad.emplace_back("dims", wire::Encode(wrong_dims));
  auto nan = good;
  nan.observation[0][1] = std::nanf("");
  bad.emplace_back("non_finite", wire::Encode(nan));
  return bad;
}

}  // namespace tdm::testing
