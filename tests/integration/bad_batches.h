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

// A well-formed point2d batch: steps [0, n) of episode 0 of `actor_id`, signed by nobody,
// the last step ending the episode when `ends`; observations (0.1, 0.1, 0, 0).
inline lcmt_transition_batch Point2dBatch(const std::string& run_id, int actor_id, int64_t incarnation, int n,
                                          bool ends) {
  lcmt_transition_batch b;
  wire::StampHeader(wire::Identity{run_id, "intruder"}, &b);
  b.actor_id = actor_id;
  b.incarnation = incarnation;
  b.seq = 0;
  b.policy_version = 0;
  b.resend = false;
  b.obs_dim = 4;
  b.action_dim = 2;
  b.goal_dim = 2;
  b.num_transitions = n;
  for (int t = 0; t < n; ++t) {
    b.episode_id.push_back(0);
    b.step_index.push_back(t);
    b.observation.push_back({0.1f, 0.1f, 0, 0});
    b.action.push_back({0, 0});
    b.next_observation.push_back({0.1f, 0.1f, 0, 0});
    b.rollout_goal.push_back({0.5f, 0.5f});
    b.terminated.push_back(false);
    b.truncated.push_back(ends && t == n - 1);
    b.truncation_reason.push_back(ends && t == n - 1 ? "time_limit" : "");
  }
  return b;
}

inline std::vector<std::pair<std::string, std::vector<uint8_t>>> BadTransitionBatches(const std::string& run_id) {
  lcmt_transition_batch good = Point2dBatch(run_id, 99, 1, 1, true);  // well formed, then corrupted in one way each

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
