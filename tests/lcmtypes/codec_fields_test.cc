// The codec, type by type: each message's own fields (dims, NaN, inconsistent fields, sizes)
// are rejected with the right code and reason, and the next good message still decodes.

#include "lcmtypes/codec.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "common/drop_counters.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/weights.h"

#include "codec_test_util.h"

namespace tdm::wire {
namespace {

// ---- transition batches

TEST(CodecTransitionBatch, RoundTrip_KeepsEveryField) {
  const lcmt_transition_batch sent = MakeBatch();
  const std::vector<uint8_t> bytes = Encode(sent);
  std::string reason;
  Result<lcmt_transition_batch> got = DecodeBatch(bytes, &reason);
  ASSERT_TRUE(got.ok()) << got.status().ToString();
  EXPECT_EQ(got->utime, sent.utime);
  EXPECT_EQ(got->schema_version, kSchemaVersion);
  EXPECT_EQ(got->run_id, "run-1");
  EXPECT_EQ(got->sender, "actor-3");
  EXPECT_EQ(got->actor_id, 3);
  EXPECT_EQ(got->incarnation, sent.incarnation);
  EXPECT_EQ(got->seq, 42);
  EXPECT_EQ(got->policy_version, 9);
  EXPECT_EQ(got->num_transitions, 4);
  EXPECT_EQ(got->episode_id, sent.episode_id);
  EXPECT_EQ(got->step_index, sent.step_index);
  EXPECT_EQ(got->observation, sent.observation);
  EXPECT_EQ(got->action, sent.action);
  EXPECT_EQ(got->next_observation, sent.next_observation);
  EXPECT_EQ(got->rollout_goal, sent.rollout_goal);
  EXPECT_EQ(got->terminated, sent.terminated);
  EXPECT_EQ(got->truncated, sent.truncated);
  EXPECT_EQ(got->truncation_reason, sent.truncation_reason);
}

TEST(CodecTransitionBatch, WrongObsDim_DimsWithFieldAndValues) {
  const std::vector<uint8_t> good = Encode(MakeBatch());
  lcmt_transition_batch m = MakeBatch();
  m.obs_dim = 12;
  for (auto& row : m.observation) row.resize(12);
  for (auto& row : m.next_observation) row.resize(12);
  ExpectRejected(&DecodeBatch, Encode(m), good, StatusCode::kInvalidArgument, "dims",
                 "lcmt_transition_batch(sender=actor-3): obs_dim is 12, expected 17");
}

TEST(CodecTransitionBatch, WrongActionAndGoalDim_Dims) {
  const std::vector<uint8_t> good = Encode(MakeBatch());
  lcmt_transition_batch m = MakeBatch();
  m.action_dim = 6;
  for (auto& row : m.action) row.resize(6);
  ExpectRejected(&DecodeBatch, Encode(m), good, StatusCode::kInvalidArgument, "dims", "action_dim is 6, expected 7");
  m = MakeBatch();
  m.goal_dim = 2;
  for (auto& row : m.rollout_goal) row.resize(2);
  ExpectRejected(&DecodeBatch, Encode(m), good, StatusCode::kInvalidArgument, "dims", "goal_dim is 2, expected 17");
}

TEST(CodecTransitionBatch, NanOrInf_NonFiniteNamesFieldAndIndex) {
  const std::vector<uint8_t> good = Encode(MakeBatch());
  using B = lcmt_transition_batch;
  ExpectRejected(&DecodeBatch, EncodeWith<B>(MakeBatch(), [](B& m) { m.observation[1][2] = kNan; }), good,
                 StatusCode::kInvalidArgument, "non_finite", "observation[1][2] is nan");
  ExpectRejected(
      &DecodeBatch,
      EncodeWith<B>(MakeBatch(), [](B& m) { m.next_observation[3][16] = std::numeric_limits<float>::infinity(); }),
      good, StatusCode::kInvalidArgument, "non_finite", "next_observation[3][16] is inf");
  ExpectRejected(&DecodeBatch, EncodeWith<B>(MakeBatch(), [](B& m) { m.action[0][6] = kNan; }), good,
                 StatusCode::kInvalidArgument, "non_finite", "action[0][6]");
  ExpectRejected(&DecodeBatch, EncodeWith<B>(MakeBatch(), [](B& m) { m.rollout_goal[2][0] = -kNan; }), good,
                 StatusCode::kInvalidArgument, "non_finite", "rollout_goal[2][0]");
}

TEST(CodecTransitionBatch, InconsistentFields_Inconsistent) {
  const std::vector<uint8_t> good = Encode(MakeBatch());
  using B = lcmt_transition_batch;
  struct Bad {
    std::function<void(B&)> change;
    std::string text;
  };
  const std::vector<Bad> bad = {
      {[](B& m) {
         m.num_transitions = 0;
         m.episode_id.clear();
         m.step_index.clear();
         m.observation.clear();
         m.action.clear();
         m.next_observation.clear();
         m.rollout_goal.clear();
         m.terminated.clear();
         m.truncated.clear();
         m.truncation_reason.clear();
       },
       "num_transitions is 0, expected 1..100000"},
      {[](B& m) { m.actor_id = -1; }, "actor_id is -1, expected >= 0"},
      {[](B& m) { m.seq = -5; }, "seq is -5, expected >= 0"},
      {[](B& m) { m.step_index[1] = 9; }, "step_index[1] is 9, expected 8"},
      {[](B& m) { m.step_index[0] = -1; }, "step_index[0] is -1"},
      {[](B& m) { m.step_index[2] = 3; }, "step_index[2] is 3, expected 0"},
      {[](B& m) { m.truncated[3] = 1, m.truncation_reason[3] = ""; }, "expected a reason exactly when truncated"},
      {[](B& m) { m.truncation_reason[0] = "time_limit"; }, "expected a reason exactly when truncated"},
      {[](B& m) { m.truncated[1] = 1, m.truncation_reason[1] = "time_limit"; }, "both terminated and truncated"},
      {[](B& m) { m.terminated[1] = 0; }, "did not end"},
      {[](B& m) { m.terminated[0] = 1; }, "continues episode 10 after it ended"},
      {[](B& m) {
         m.episode_id = {10, 10, 9, 9};
       },
       "episode_id[2] is 9, expected > 10"},
      {[](B& m) { m.action[2][3] = 1.5f; }, "action[2][3] is 1.5, expected within [-1, 1]"},
      {[](B& m) { m.action[0][0] = -1.01f; }, "action[0][0]"},
      {[](B& m) { m.terminated[2] = 2; }, "terminated[2] is 2, expected 0 or 1"},
      {[](B& m) { m.resend = 7; }, "resend is 7"},
  };
  for (const Bad& b : bad) {
    SCOPED_TRACE(b.text);
    ExpectRejected(&DecodeBatch, EncodeWith<B>(MakeBatch(), b.change), good, StatusCode::kInvalidArgument,
                   "inconsistent", b.text);
  }
  // rounding at the action bounds is tolerated
  lcmt_transition_batch m = MakeBatch();
  m.action[0][0] = std::nextafter(1.0f, 2.0f);
  EXPECT_TRUE(DecodeBatch(Encode(m), nullptr).ok());
}

TEST(CodecTransitionBatch, OneTransition_Accepted) {
  lcmt_transition_batch m = MakeBatch();
  m.num_transitions = 1;
  m.episode_id.resize(1);
  m.step_index.resize(1);
  m.observation.resize(1);
  m.action.resize(1);
  m.next_observation.resize(1);
  m.rollout_goal.resize(1);
  m.terminated.resize(1);
  m.truncated.resize(1);
  m.truncation_reason.resize(1);
  std::string reason;
  auto result = DecodeBatch(Encode(m), &reason);
  EXPECT_TRUE(result.ok()) << result.status().ToString();
}

// a corrupted count must not become an allocation of that size
TEST(CodecTransitionBatch, HugeCountInBytes_DecodeFailedWithoutAllocating) {
  lcmt_transition_batch m = MakeBatch();
  std::vector<uint8_t> bytes = Encode(m);
  // num_transitions follows: hash 8, utime 8, schema 4, run_id 4+6, sender 4+8,
  // actor_id 4, incarnation 8, seq 8, policy_version 8, resend 1, 3 dims 12
  const size_t at = 8 + 8 + 4 + (4 + 6) + (4 + 8) + 4 + 8 + 8 + 8 + 1 + 12;
  ASSERT_EQ(bytes[at + 3], 4);  // big-endian 4
  for (uint32_t huge : {0x7FFFFFFFu, 0x80000000u, 0xFFFFFFFFu, 100000000u}) {
    std::vector<uint8_t> bad = bytes;
    bad[at] = static_cast<uint8_t>(huge >> 24);
    bad[at + 1] = static_cast<uint8_t>(huge >> 16);
    bad[at + 2] = static_cast<uint8_t>(huge >> 8);
    bad[at + 3] = static_cast<uint8_t>(huge);
    ExpectRejected(&DecodeBatch, bad, bytes, StatusCode::kDataLoss, "decode_failed",
                   "num_transitions is " + std::to_string(static_cast<int32_t>(huge)) + " (for episode_id)");
  }
}

// a node counts every rejection by (channel, reason)
TEST(CodecTransitionBatch, RejectionCountedByChannelAndReason) {
  common::DropCounters drops;
  const std::vector<uint8_t> good = Encode(MakeBatch());
  const std::vector<uint8_t> bad(good.begin(), good.end() - 1);
  for (const std::vector<uint8_t>* bytes : {&bad, &good, &bad}) {
    std::string reason;
    auto result = DecodeBatch(*bytes, &reason);
    if (!result.ok()) drops.Count(kTransitionsChannel, reason, result.status().message());
  }
  EXPECT_EQ(drops.Get(kTransitionsChannel, "decode_failed"), 2);
  EXPECT_EQ(drops.Total(), 2);
}

// ---- weights chunks

TEST(CodecWeightsChunk, InconsistentFields_Inconsistent) {
  const std::vector<uint8_t> good = Encode(MakeChunk());
  using C = lcmt_weights_chunk;
  struct Bad {
    std::function<void(C&)> change;
    std::string text;
  };
  const std::vector<Bad> bad = {
      {[](C& m) { m.chunk_index = 1; }, "chunk_index is 1, expected 0..0"},
      {[](C& m) { m.chunk_index = -1; }, "chunk_index is -1"},
      {[](C& m) { m.chunk_count = 0; }, "chunk_count is 0"},
      {[](C& m) { m.total_size = 44; }, "total_size is 44, expected 4 * num_params = 40"},
      {[](C& m) { m.size = 0, m.data.clear(); }, "size is 0, expected 1..60000"},
      {[](C& m) { m.network = ""; }, "network is ''"},
      {[](C& m) { m.num_params = 0, m.total_size = 0; }, "num_params is 0"},
      {[](C& m) { m.crc32 = -1; }, "crc32 is -1"},
      {[](C& m) { m.version = -3; }, "version is -3"},
  };
  for (const Bad& b : bad) {
    SCOPED_TRACE(b.text);
    ExpectRejected(&DecodeChunk, EncodeWith<C>(MakeChunk(), b.change), good, StatusCode::kInvalidArgument,
                   "inconsistent", b.text);
  }
}

// ---- learner control

TEST(CodecLearnerControl, InconsistentResend_Inconsistent) {
  const std::vector<uint8_t> good = Encode(MakeControl());
  using L = lcmt_learner_control;
  ExpectRejected(&DecodeControl, EncodeWith<L>(MakeControl(), [](L& m) { m.resend_last_seq[1] = 8; }), good,
                 StatusCode::kInvalidArgument, "inconsistent",
                 "resend_last_seq[1] is 8, expected >= resend_first_seq[1] = 9");
  ExpectRejected(&DecodeControl, EncodeWith<L>(MakeControl(), [](L& m) { m.resend_actor[0] = -2; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "resend_actor[0] is -2");
  ExpectRejected(&DecodeControl, EncodeWith<L>(MakeControl(), [](L& m) { m.step_budget = -1; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "step_budget is -1");
  ExpectRejected(&DecodeControl, EncodeWith<L>(MakeControl(), [](L& m) { m.stop = 3; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "stop is 3");
  ExpectRejected(&DecodeControl, EncodeWith<L>(MakeControl(), [](L& m) { m.actor_next_seq[1] = -1; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "actor_next_seq[1] is -1");
  ExpectRejected(&DecodeControl, EncodeWith<L>(MakeControl(), [](L& m) { m.actor_steps_received[0] = -7; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "actor_steps_received[0] is -7");
  ExpectRejected(&DecodeControl, EncodeWith<L>(MakeControl(), [](L& m) { m.actor_id[1] = -3; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "actor_id[1] is -3");
  ExpectRejected(&DecodeControl,
                 EncodeWith<L>(MakeControl(), [](L& m) { m.actor_id[1] = 0, m.actor_incarnation[1] = 111; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "actor 0 incarnation 111 is listed twice");
  // the same actor restarted (another incarnation) may appear twice
  lcmt_learner_control restarted = MakeControl();
  restarted.actor_id[1] = 0;
  EXPECT_TRUE(DecodeControl(Encode(restarted), nullptr).ok());
}

// ---- node stats

TEST(CodecNodeStats, NanLossAndDistanceReported_NanRateRejected) {
  const std::vector<uint8_t> good = Encode(MakeStats());
  using S = lcmt_node_stats;
  lcmt_node_stats diverged = MakeStats();
  diverged.critic_loss = std::numeric_limits<double>::infinity();
  diverged.policy_loss = std::numeric_limits<double>::quiet_NaN();
  auto result = DecodeStats(Encode(diverged), nullptr);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_TRUE(std::isinf(result->critic_loss));
  EXPECT_TRUE(std::isnan(result->eval_final_distance));
  ExpectRejected(&DecodeStats,
                 EncodeWith<S>(MakeStats(), [](S& m) { m.updates_per_s = std::numeric_limits<double>::quiet_NaN(); }),
                 good, StatusCode::kInvalidArgument, "non_finite", "updates_per_s is nan");
  ExpectRejected(&DecodeStats, EncodeWith<S>(MakeStats(), [](S& m) { m.drop_count[1] = -1; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "drop_count[1] is -1");
}

// ---- planner

TEST(CodecPlanRequest, BadFields_Rejected) {
  const std::vector<uint8_t> good = Encode(MakeRequest());
  using P = lcmt_plan_request;
  ExpectRejected(&DecodeRequest, EncodeWith<P>(MakeRequest(), [](P& m) { m.horizon = 0; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "horizon is 0, expected 1..100000");
  ExpectRejected(&DecodeRequest, EncodeWith<P>(MakeRequest(), [](P& m) { m.mode = "psychic"; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "mode is 'psychic', expected one of direct");
  ExpectRejected(&DecodeRequest, EncodeWith<P>(MakeRequest(), [](P& m) { m.num_candidates = -1; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "num_candidates is -1");
  ExpectRejected(&DecodeRequest, EncodeWith<P>(MakeRequest(), [](P& m) { m.obs_dim = 3, m.state.resize(3); }), good,
                 StatusCode::kInvalidArgument, "dims", "lcmt_plan_request(sender=actor-3): obs_dim is 3, expected 17");
  ExpectRejected(&DecodeRequest, EncodeWith<P>(MakeRequest(), [](P& m) { m.goal_dim = 0, m.goal.clear(); }), good,
                 StatusCode::kInvalidArgument, "dims", "goal_dim is 0, expected 17");
  ExpectRejected(&DecodeRequest, EncodeWith<P>(MakeRequest(), [](P& m) { m.state[4] = kNan; }), good,
                 StatusCode::kInvalidArgument, "non_finite", "state[4] is nan");
  for (const char* mode : {"direct", "goal_sampling", "multi_step", "model_based", "pusher_stages"}) {
    lcmt_plan_request m = MakeRequest();
    m.mode = mode;
    EXPECT_TRUE(DecodeRequest(Encode(m), nullptr).ok()) << mode;
  }
}

TEST(CodecPlanReply, BadFields_Rejected) {
  const std::vector<uint8_t> good = Encode(MakeReply());
  using R = lcmt_plan_reply;
  ExpectRejected(&DecodeReply, EncodeWith<R>(MakeReply(), [](R& m) { m.status = 5; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "status is 5, expected 0..4");
  ExpectRejected(&DecodeReply, EncodeWith<R>(MakeReply(), [](R& m) { m.error = "oops"; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "expected an error text exactly when status != 0");
  ExpectRejected(&DecodeReply, EncodeWith<R>(MakeReply(), [](R& m) { m.status = 1; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "expected an error text exactly when status != 0");
  ExpectRejected(&DecodeReply, EncodeWith<R>(MakeReply(), [](R& m) { m.action[1] = -1.5f; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "action[1] is -1.5");
  ExpectRejected(&DecodeReply, EncodeWith<R>(MakeReply(), [](R& m) { m.predicted_goal[0] = kNan; }), good,
                 StatusCode::kInvalidArgument, "non_finite", "predicted_goal[0] is nan");
  ExpectRejected(&DecodeReply, EncodeWith<R>(MakeReply(), [](R& m) { m.action_dim = 2, m.action.resize(2); }), good,
                 StatusCode::kInvalidArgument, "dims", "action_dim is 2, expected 7");
  ExpectRejected(&DecodeReply, EncodeWith<R>(MakeReply(), [](R& m) { m.compute_ms = -1.0; }), good,
                 StatusCode::kInvalidArgument, "inconsistent", "compute_ms is -1");
}

TEST(CodecPlanReply, PartialReplyCarriesAFullPlan) {
  lcmt_plan_reply m = MakeReply();
  m.status = 4;
  m.error = "deadline reached after 2500 of 10000 candidates; best so far";
  auto result = DecodeReply(Encode(m), nullptr);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->status, 4);
  m.action_dim = 0;
  m.action.clear();
  std::string reason;
  EXPECT_FALSE(DecodeReply(Encode(m), &reason).ok());  // status 4 without an action
  EXPECT_EQ(reason, "dims");
  m = MakeReply();
  m.status = 5;
  EXPECT_FALSE(DecodeReply(Encode(m), &reason).ok());
}

TEST(CodecPlanReply, ErrorReplyWithoutPlan_Accepted) {
  lcmt_plan_reply m = MakeReply();
  m.status = 3;
  m.error = "not ready: no weights yet";
  m.action_dim = 0;
  m.action.clear();
  m.goal_dim = 0;
  m.predicted_goal.clear();
  m.score = -std::numeric_limits<float>::infinity();  // unused when status != 0
  auto result = DecodeReply(Encode(m), nullptr);
  ASSERT_TRUE(result.ok()) << result.status().ToString();
  EXPECT_EQ(result->status, 3);
}

// ---- robot

TEST(CodecRobot, BadFields_Rejected) {
  const std::vector<uint8_t> command = Encode(MakeCommand());
  using C = lcmt_robot_command;
  ExpectRejected(&DecodeCommand, EncodeWith<C>(MakeCommand(), [](C& m) { m.num_joints = 6, m.joint_torque.resize(6); }),
                 command, StatusCode::kInvalidArgument, "dims",
                 "lcmt_robot_command(sender=bridge-0): num_joints is 6, expected 7");
  ExpectRejected(&DecodeCommand, EncodeWith<C>(MakeCommand(), [](C& m) { m.joint_torque[5] = std::nan(""); }), command,
                 StatusCode::kInvalidArgument, "non_finite", "joint_torque[5] is nan");
  ExpectRejected(&DecodeCommand, EncodeWith<C>(MakeCommand(), [](C& m) { m.seq = -1; }), command,
                 StatusCode::kInvalidArgument, "inconsistent", "seq is -1");
  ExpectRejected(&DecodeCommand, EncodeWith<C>(MakeCommand(), [](C& m) { m.status_seq = -2; }), command,
                 StatusCode::kInvalidArgument, "inconsistent", "status_seq is -2");

  const std::vector<uint8_t> status = Encode(MakeStatus());
  using S = lcmt_robot_status;
  ExpectRejected(&DecodeStatus, EncodeWith<S>(MakeStatus(), [](S& m) { m.mode = 5; }), status,
                 StatusCode::kInvalidArgument, "inconsistent", "mode is 5, expected 0..4");
  ExpectRejected(&DecodeStatus, EncodeWith<S>(MakeStatus(), [](S& m) { m.fault_flags = 64; }), status,
                 StatusCode::kInvalidArgument, "inconsistent", "fault_flags is 64, expected 0..31");
  ExpectRejected(&DecodeStatus, EncodeWith<S>(MakeStatus(), [](S& m) { m.command_seq = -2; }), status,
                 StatusCode::kInvalidArgument, "inconsistent", "command_seq is -2");
  ExpectRejected(&DecodeStatus, EncodeWith<S>(MakeStatus(), [](S& m) { m.joint_velocity[2] = std::nan(""); }), status,
                 StatusCode::kInvalidArgument, "non_finite", "joint_velocity[2] is nan");
  ExpectRejected(&DecodeStatus, EncodeWith<S>(MakeStatus(), [](S& m) { m.end_effector_xyz[2] = HUGE_VAL; }), status,
                 StatusCode::kInvalidArgument, "non_finite", "end_effector_xyz[2] is inf");
  ExpectRejected(&DecodeStatus,
                 EncodeWith<S>(MakeStatus(),
                               [](S& m) {
                                 m.num_joints = 2;
                                 m.joint_position.resize(2);
                                 m.joint_velocity.resize(2);
                                 m.measured_torque.resize(2);
                               }),
                 status, StatusCode::kInvalidArgument, "dims", "num_joints is 2, expected 7");

  const std::vector<uint8_t> estop = Encode(MakeEstop());
  using E = lcmt_robot_estop;
  ExpectRejected(&DecodeEstop, EncodeWith<E>(MakeEstop(), [](E& m) { m.engaged = 2; }), estop,
                 StatusCode::kInvalidArgument, "inconsistent", "engaged is 2, expected 0..1");
  auto result = DecodeEstop(estop, nullptr);
  ASSERT_TRUE(result.ok());
  EXPECT_EQ(result->reason, "operator pressed the button");
}

}  // namespace
}  // namespace tdm::wire
