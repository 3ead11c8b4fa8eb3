#pragma once
// What the codec tests share: one good message of every type, the decoders bound to a run and
// dims, and ExpectRejected.

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"

namespace tdm::wire {

const std::string kRun = "run-1";
const Identity kActor{"run-1", "actor-3"};
const Dims kDims{17, 7, 17};  // reacher7dof
constexpr int kJoints = 7;
const float kNan = std::numeric_limits<float>::quiet_NaN();

// ---- good messages, one per type

// two episodes: 10 (steps 7, 8; terminated) and 11 (steps 0, 1; truncated by time limit)
inline lcmt_transition_batch MakeBatch() {
  lcmt_transition_batch m;
  StampHeader(kActor, &m);
  m.actor_id = 3;
  m.incarnation = 1700000000000000;
  m.seq = 42;
  m.policy_version = 9;
  m.resend = 0;
  m.obs_dim = kDims.obs_dim;
  m.action_dim = kDims.action_dim;
  m.goal_dim = kDims.goal_dim;
  m.num_transitions = 4;
  m.episode_id = {10, 10, 11, 11};
  m.step_index = {7, 8, 0, 1};
  for (int i = 0; i < 4; ++i) {
    std::vector<float> obs(17), next(17), action(7), goal(17);
    for (int j = 0; j < 17; ++j) {
      obs[j] = 0.1f * static_cast<float>(i) + 0.01f * static_cast<float>(j);
      next[j] = obs[j] + 0.5f;
      goal[j] = -0.25f * static_cast<float>(j);
    }
    for (int j = 0; j < 7; ++j) action[j] = (j % 2 == 0 ? 1.0f : -0.5f) * static_cast<float>(i) / 3.0f;
    m.observation.push_back(obs);
    m.next_observation.push_back(next);
    m.action.push_back(action);
    m.rollout_goal.push_back(goal);
  }
  m.terminated = {0, 1, 0, 0};
  m.truncated = {0, 0, 0, 1};
  m.truncation_reason = {"", "", "", "time_limit"};
  return m;
}

inline lcmt_weights_chunk MakeChunk() {
  Eigen::VectorXf params(10);
  for (int i = 0; i < 10; ++i) params[i] = 0.5f * static_cast<float>(i) - 2.0f;
  return ChunkWeights("policy", 12, params, Identity{kRun, "learner"}).at(0);
}

inline lcmt_learner_control MakeControl() {
  lcmt_learner_control m;
  StampHeader(Identity{kRun, "learner"}, &m);
  m.step_budget = 5000;
  m.env_steps_received = 4200;
  m.updates = 42000;
  m.weights_version = 41000;
  m.stop = 0;
  m.num_actors = 2;
  m.actor_id = {0, 3};
  m.actor_incarnation = {111, 222};
  m.actor_steps_received = {2000, 2200};
  m.actor_next_seq = {40, 44};
  m.num_resend = 2;
  m.resend_actor = {0, 3};
  m.resend_incarnation = {111, 222};
  m.resend_first_seq = {5, 9};
  m.resend_last_seq = {5, 12};
  return m;
}

inline lcmt_node_stats MakeStats() {
  lcmt_node_stats m;
  StampHeader(Identity{kRun, "learner"}, &m);
  m.role = "learner";
  m.uptime_s = 12.5;
  m.env_steps = 1000;
  m.updates = 10000;
  m.updates_per_s = 800.0;
  m.env_steps_per_s = 80.0;
  m.replay_size = 1000;
  m.episodes = 10;
  m.critic_loss = 0.25;
  m.policy_loss = -3.5;
  m.eval_final_distance = std::numeric_limits<double>::quiet_NaN();  // none yet: allowed
  m.weights_version = 9000;
  m.weights_lag = 0;
  m.num_drops = 2;
  m.drop_channel = {kTransitionsChannel, kWeightsChannel};
  m.drop_reason = {"dims", "stale"};
  m.drop_count = {3, 1};
  m.num_counters = 2;
  m.counter_name = {"replies_ok", "plan_ms_p50"};
  m.counter_value = {12.0, 3.5};
  return m;
}

inline lcmt_plan_request MakeRequest() {
  lcmt_plan_request m;
  StampHeader(kActor, &m);
  m.planner = "planner-1";
  m.request_id = 77;
  m.mode = "goal_sampling";
  m.horizon = 15;
  m.num_candidates = 512;
  m.segment_steps = 5;
  m.use_cem = 1;
  m.best_effort = 0;
  m.deadline_utime = m.utime + 50000;
  m.obs_dim = kDims.obs_dim;
  m.state.assign(17, 0.25f);
  m.goal_dim = kDims.goal_dim;
  m.goal.assign(17, -0.5f);
  return m;
}

inline lcmt_plan_reply MakeReply() {
  lcmt_plan_reply m;
  StampHeader(Identity{kRun, "planner-0"}, &m);
  m.requester = "actor-3";
  m.request_id = 77;
  m.status = 0;
  m.error = "";
  m.weights_version = 9000;
  m.compute_ms = 3.25;
  m.score = -1.5f;
  m.evaluated = 10000;
  m.action_dim = kDims.action_dim;
  m.action = {1.0f, -1.0f, 0.0f, 0.5f, -0.5f, 0.25f, 0.999f};
  m.goal_dim = kDims.goal_dim;
  m.predicted_goal.assign(17, 0.125f);
  return m;
}

inline lcmt_robot_command MakeCommand() {
  lcmt_robot_command m;
  StampHeader(Identity{kRun, "bridge-0"}, &m);
  m.seq = 100;
  m.status_seq = 499;
  m.policy_version = 9;
  m.num_joints = kJoints;
  m.joint_torque = {1.0, -2.0, 0.5, 0.0, 3.0, -0.25, 0.125};
  return m;
}

inline lcmt_robot_status MakeStatus() {
  lcmt_robot_status m;
  StampHeader(Identity{kRun, "robot-sim"}, &m);
  m.seq = 500;
  m.command_seq = 99;
  m.mode = 1;
  m.fault_flags = 0;
  m.num_joints = kJoints;
  m.joint_position.assign(kJoints, 0.1);
  m.joint_velocity.assign(kJoints, -0.2);
  m.measured_torque.assign(kJoints, 0.3);
  m.end_effector_xyz[0] = 0.5;
  m.end_effector_xyz[1] = -0.1;
  m.end_effector_xyz[2] = 0.3;
  return m;
}

inline lcmt_robot_estop MakeEstop() {
  lcmt_robot_estop m;
  StampHeader(Identity{kRun, "operator"}, &m);
  m.engaged = 1;
  m.reason = "operator pressed the button";
  return m;
}

// ---- decoders bound to our run and dims
inline Result<lcmt_transition_batch> DecodeBatch(const std::vector<uint8_t>& b, std::string* reason) {
  return DecodeTransitionBatch(b.data(), b.size(), kRun, kDims, reason);
}
inline Result<lcmt_weights_chunk> DecodeChunk(const std::vector<uint8_t>& b, std::string* reason) {
  return DecodeWeightsChunk(b.data(), b.size(), kRun, reason);
}
inline Result<lcmt_learner_control> DecodeControl(const std::vector<uint8_t>& b, std::string* reason) {
  return DecodeLearnerControl(b.data(), b.size(), kRun, reason);
}
inline Result<lcmt_node_stats> DecodeStats(const std::vector<uint8_t>& b, std::string* reason) {
  return DecodeNodeStats(b.data(), b.size(), kRun, reason);
}
inline Result<lcmt_plan_request> DecodeRequest(const std::vector<uint8_t>& b, std::string* reason) {
  return DecodePlanRequest(b.data(), b.size(), kRun, kDims, reason);
}
inline Result<lcmt_plan_reply> DecodeReply(const std::vector<uint8_t>& b, std::string* reason) {
  return DecodePlanReply(b.data(), b.size(), kRun, kDims, reason);
}
inline Result<lcmt_robot_command> DecodeCommand(const std::vector<uint8_t>& b, std::string* reason) {
  return DecodeRobotCommand(b.data(), b.size(), kRun, kJoints, reason);
}
inline Result<lcmt_robot_status> DecodeStatus(const std::vector<uint8_t>& b, std::string* reason) {
  return DecodeRobotStatus(b.data(), b.size(), kRun, kJoints, reason);
}
inline Result<lcmt_robot_estop> DecodeEstop(const std::vector<uint8_t>& b, std::string* reason) {
  return DecodeRobotEstop(b.data(), b.size(), kRun, reason);
}

// Expects `bad` to be rejected with `code` and `reason` (and a message containing
// `text`), and `good` to decode right after.
template <typename Message>
void ExpectRejected(Result<Message> (*decode)(const std::vector<uint8_t>&, std::string*),
                    const std::vector<uint8_t>& bad, const std::vector<uint8_t>& good, StatusCode code,
                    const std::string& reason, const std::string& text = "") {
  std::string got_reason;
  Result<Message> rejected = decode(bad, &got_reason);
  ASSERT_FALSE(rejected.ok()) << "accepted a bad " << Message::getTypeName();
  EXPECT_EQ(rejected.status().code(), code) << rejected.status().ToString();
  EXPECT_EQ(got_reason, reason) << rejected.status().ToString();
  EXPECT_NE(rejected.status().message().find(text), std::string::npos)
      << "message: " << rejected.status().message() << "\nexpected to contain: " << text;
  std::string good_reason = "stale";
  Result<Message> accepted = decode(good, &good_reason);
  EXPECT_TRUE(accepted.ok()) << accepted.status().ToString();
  EXPECT_EQ(good_reason, "");
}

template <typename Message>
std::vector<uint8_t> EncodeWith(Message m, const std::function<void(Message&)>& change) {
  change(m);
  return Encode(m);
}

}  // namespace tdm::wire
