// The field checks of every decoded message (lcmtypes/codec.h): each returns the first
// problem with its field, the bad value and what was expected.
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <string>
#include <vector>

#include "common/plan_mode.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/codec_internal.h"

namespace tdm::wire::codec_internal {

StatusCode CodeFor(const char* reason) {
  const std::string r(reason);
  if (r == kDecodeFailed) return StatusCode::kDataLoss;
  if (r == kSchemaVersionReason || r == kRunIdReason) return StatusCode::kFailedPrecondition;
  return StatusCode::kInvalidArgument;
}

Status Reject(std::string* reason, const char* key, const std::string& where, const std::string& what) {
  *reason = key;
  return Status(CodeFor(key), where + ": " + what);
}

std::string FormatNumber(double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.9g", v);
  return buf;
}

// untrusted strings go into messages clipped, non-printable bytes as '?'
std::string Clip(const std::string& s) {
  std::string out;
  for (size_t i = 0; i < s.size() && i < kMaxSenderInMessages; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (s.size() > kMaxSenderInMessages) out += "...";
  return out;
}
std::string Quote(const std::string& s) { return "'" + Clip(s) + "'"; }

// "lcmt_transition_batch(sender=actor-3)"
std::string Where(const char* type, const std::string& sender) {
  return std::string(type) + "(sender=" + Clip(sender) + ")";
}

namespace {

// ---- field checks; each returns the first problem with field, value and expectation

template <typename Message>
Status CheckHeader(const Message& m, const std::string& run_id, const std::string& where, std::string* reason) {
  if (m.schema_version != kSchemaVersion) {
    return Reject(
        reason, kSchemaVersionReason, where,
        "schema_version is " + std::to_string(m.schema_version) + ", expected " + std::to_string(kSchemaVersion));
  }
  if (m.run_id != run_id) {
    return Reject(reason, kRunIdReason, where, "run_id is " + Quote(m.run_id) + ", expected " + Quote(run_id));
  }
  return OkStatus();
}

Status CheckDim(int64_t value, int64_t expected, const char* field, const std::string& where, std::string* reason) {
  if (value != expected) {
    return Reject(reason, kDimsReason, where,
                  std::string(field) + " is " + std::to_string(value) + ", expected " + std::to_string(expected));
  }
  return OkStatus();
}

// an inclusive range; reason "inconsistent"
Status CheckRange(int64_t value, int64_t lo, int64_t hi, const char* field, const std::string& where,
                  std::string* reason) {
  if (value < lo || value > hi) {
    std::string expected = hi == std::numeric_limits<int64_t>::max() ? ">= " + std::to_string(lo)
                                                                     : std::to_string(lo) + ".." + std::to_string(hi);
    return Reject(reason, kInconsistentReason, where,
                  std::string(field) + " is " + std::to_string(value) + ", expected " + expected);
  }
  return OkStatus();
}
constexpr int64_t kNoMax = std::numeric_limits<int64_t>::max();

Status CheckBool(int8_t value, const char* field, const std::string& where, std::string* reason) {
  return CheckRange(value, 0, 1, field, where, reason);
}
Status CheckBools(const std::vector<int8_t>& values, const char* field, const std::string& where, std::string* reason) {
  for (size_t i = 0; i < values.size(); ++i) {
    if (values[i] != 0 && values[i] != 1) {
      return Reject(
          reason, kInconsistentReason, where,
          std::string(field) + "[" + std::to_string(i) + "] is " + std::to_string(values[i]) + ", expected 0 or 1");
    }
  }
  return OkStatus();
}

template <typename T>
Status CheckFinite(T value, const std::string& field, const std::string& where, std::string* reason) {
  if (!std::isfinite(value)) {
    return Reject(reason, kNonFiniteReason, where,
                  field + " is " + FormatNumber(static_cast<double>(value)) + ", expected a finite number");
  }
  return OkStatus();
}
template <typename T>
Status CheckFinite(const std::vector<T>& values, const char* field, const std::string& where, std::string* reason) {
  for (size_t i = 0; i < values.size(); ++i) {
    if (!std::isfinite(values[i])) {
      return CheckFinite(values[i], std::string(field) + "[" + std::to_string(i) + "]", where, reason);
    }
  }
  return OkStatus();
}
template <typename T>
Status CheckFinite(const std::vector<std::vector<T>>& rows, const char* field, const std::string& where,
                   std::string* reason) {
  for (size_t i = 0; i < rows.size(); ++i) {
    for (size_t j = 0; j < rows[i].size(); ++j) {
      if (!std::isfinite(rows[i][j])) {
        return CheckFinite(rows[i][j], std::string(field) + "[" + std::to_string(i) + "][" + std::to_string(j) + "]",
                           where, reason);
      }
    }
  }
  return OkStatus();
}

// normalised actions: within [-1, 1] up to float rounding
Status CheckAction(float value, const std::string& field, const std::string& where, std::string* reason) {
  if (value < -1.0 - kActionTolerance || value > 1.0 + kActionTolerance) {
    return Reject(reason, kInconsistentReason, where,
                  field + " is " + FormatNumber(value) + ", expected within [-1, 1] (normalised action)");
  }
  return OkStatus();
}

std::string Index(const char* field, size_t i) { return std::string(field) + "[" + std::to_string(i) + "]"; }

}  // namespace

// ---- per-type validation after a successful decode
Status Validate(const lcmt_transition_batch& m, const std::string& run_id, const Dims& dims, std::string* reason) {
  const std::string where = Where("lcmt_transition_batch", m.sender);
  TDM_RETURN_IF_ERROR(CheckHeader(m, run_id, where, reason));
  TDM_RETURN_IF_ERROR(CheckDim(m.obs_dim, dims.obs_dim, "obs_dim", where, reason));
  TDM_RETURN_IF_ERROR(CheckDim(m.action_dim, dims.action_dim, "action_dim", where, reason));
  TDM_RETURN_IF_ERROR(CheckDim(m.goal_dim, dims.goal_dim, "goal_dim", where, reason));
  TDM_RETURN_IF_ERROR(CheckFinite(m.observation, "observation", where, reason));
  TDM_RETURN_IF_ERROR(CheckFinite(m.action, "action", where, reason));
  TDM_RETURN_IF_ERROR(CheckFinite(m.next_observation, "next_observation", where, reason));
  TDM_RETURN_IF_ERROR(CheckFinite(m.rollout_goal, "rollout_goal", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.num_transitions, 1, kMaxTransitions, "num_transitions", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.actor_id, 0, kNoMax, "actor_id", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.seq, 0, kNoMax, "seq", where, reason));
  TDM_RETURN_IF_ERROR(CheckBool(m.resend, "resend", where, reason));
  TDM_RETURN_IF_ERROR(CheckBools(m.terminated, "terminated", where, reason));
  TDM_RETURN_IF_ERROR(CheckBools(m.truncated, "truncated", where, reason));
  const size_t n = static_cast<size_t>(m.num_transitions);
  for (size_t i = 0; i < n; ++i) {
    TDM_RETURN_IF_ERROR(CheckRange(m.step_index[i], 0, kNoMax, Index("step_index", i).c_str(), where, reason));
    for (size_t j = 0; j < m.action[i].size(); ++j) {
      TDM_RETURN_IF_ERROR(
          CheckAction(m.action[i][j], Index("action", i) + "[" + std::to_string(j) + "]", where, reason));
    }
    if (m.terminated[i] && m.truncated[i]) {
      return Reject(reason, kInconsistentReason, where,
                    "transition " + std::to_string(i) + " is both terminated and truncated, expected at most one");
    }
    if ((m.truncated[i] != 0) == m.truncation_reason[i].empty()) {
      return Reject(reason, kInconsistentReason, where,
                    "transition " + std::to_string(i) + ": truncated is " + std::to_string(m.truncated[i]) +
                        " with truncation_reason " + Quote(m.truncation_reason[i]) +
                        ", expected a reason exactly when truncated");
    }
    if (i == 0) continue;
    // consecutive steps within an episode; a new episode follows only an episode end
    if (m.episode_id[i] == m.episode_id[i - 1]) {
      if (m.terminated[i - 1] || m.truncated[i - 1]) {
        return Reject(reason, kInconsistentReason, where,
                      "transition " + std::to_string(i) + " continues episode " + std::to_string(m.episode_id[i]) +
                          " after it ended at transition " + std::to_string(i - 1) + ", expected a new episode_id");
      }
      if (m.step_index[i] != m.step_index[i - 1] + 1) {
        return Reject(reason, kInconsistentReason, where,
                      Index("step_index", i) + " is " + std::to_string(m.step_index[i]) + ", expected " +
                          std::to_string(m.step_index[i - 1] + 1) + " (consecutive within episode " +
                          std::to_string(m.episode_id[i]) + ")");
      }
    } else {
      if (m.episode_id[i] < m.episode_id[i - 1]) {
        return Reject(reason, kInconsistentReason, where,
                      Index("episode_id", i) + " is " + std::to_string(m.episode_id[i]) + ", expected > " +
                          std::to_string(m.episode_id[i - 1]) + " (episode ids increase)");
      }
      if (!m.terminated[i - 1] && !m.truncated[i - 1]) {
        return Reject(reason, kInconsistentReason, where,
                      "episode " + std::to_string(m.episode_id[i]) + " starts at transition " + std::to_string(i) +
                          " but episode " + std::to_string(m.episode_id[i - 1]) +
                          " did not end (terminated or truncated) at transition " + std::to_string(i - 1));
      }
      if (m.step_index[i] != 0) {
        return Reject(reason, kInconsistentReason, where,
                      Index("step_index", i) + " is " + std::to_string(m.step_index[i]) +
                          ", expected 0 (first step of episode " + std::to_string(m.episode_id[i]) + ")");
      }
    }
  }
  return OkStatus();
}

Status Validate(const lcmt_weights_chunk& m, const std::string& run_id, std::string* reason) {
  const std::string where = Where("lcmt_weights_chunk", m.sender);
  TDM_RETURN_IF_ERROR(CheckHeader(m, run_id, where, reason));
  if (m.network.empty()) return Reject(reason, kInconsistentReason, where, "network is '', expected a name");
  TDM_RETURN_IF_ERROR(CheckRange(m.version, 0, kNoMax, "version", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.learner_incarnation, 0, kNoMax, "learner_incarnation", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.num_params, 1, kMaxWeightParams, "num_params", where, reason));
  if (m.total_size != 4 * static_cast<int64_t>(m.num_params)) {
    return Reject(reason, kInconsistentReason, where,
                  "total_size is " + std::to_string(m.total_size) +
                      ", expected 4 * num_params = " + std::to_string(4 * static_cast<int64_t>(m.num_params)));
  }
  TDM_RETURN_IF_ERROR(CheckRange(m.size, 1, kMaxChunkBytes, "size", where, reason));
  if (m.size > m.total_size) {
    return Reject(reason, kInconsistentReason, where,
                  "size is " + std::to_string(m.size) + ", expected <= total_size " + std::to_string(m.total_size));
  }
  // every chunk holds at least one byte and at most kMaxChunkBytes
  const int64_t min_count = (m.total_size + kMaxChunkBytes - 1) / kMaxChunkBytes;
  TDM_RETURN_IF_ERROR(CheckRange(m.chunk_count, min_count, m.total_size, "chunk_count", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.chunk_index, 0, m.chunk_count - 1, "chunk_index", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.crc32, 0, 0xFFFFFFFFLL, "crc32", where, reason));
  return OkStatus();
}

Status Validate(const lcmt_learner_control& m, const std::string& run_id, std::string* reason) {
  const std::string where = Where("lcmt_learner_control", m.sender);
  TDM_RETURN_IF_ERROR(CheckHeader(m, run_id, where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.step_budget, 0, kNoMax, "step_budget", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.env_steps_received, 0, kNoMax, "env_steps_received", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.updates, 0, kNoMax, "updates", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.weights_version, -1, kNoMax, "weights_version", where, reason));
  TDM_RETURN_IF_ERROR(CheckBool(m.stop, "stop", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.num_actors, 0, kMaxActors, "num_actors", where, reason));
  std::set<std::pair<int32_t, int64_t>> streams;
  for (size_t i = 0; i < static_cast<size_t>(m.num_actors); ++i) {
    TDM_RETURN_IF_ERROR(CheckRange(m.actor_id[i], 0, kNoMax, Index("actor_id", i).c_str(), where, reason));
    TDM_RETURN_IF_ERROR(
        CheckRange(m.actor_steps_received[i], 0, kNoMax, Index("actor_steps_received", i).c_str(), where, reason));
    TDM_RETURN_IF_ERROR(CheckRange(m.actor_next_seq[i], 0, kNoMax, Index("actor_next_seq", i).c_str(), where, reason));
    if (!streams.emplace(m.actor_id[i], m.actor_incarnation[i]).second) {
      return Reject(reason, kInconsistentReason, where,
                    "actor " + std::to_string(m.actor_id[i]) + " incarnation " +
                        std::to_string(m.actor_incarnation[i]) + " is listed twice (" + Index("actor_id", i) +
                        "), expected each actor stream once");
    }
  }
  TDM_RETURN_IF_ERROR(CheckRange(m.num_resend, 0, kMaxResend, "num_resend", where, reason));
  for (size_t i = 0; i < static_cast<size_t>(m.num_resend); ++i) {
    TDM_RETURN_IF_ERROR(CheckRange(m.resend_actor[i], 0, kNoMax, Index("resend_actor", i).c_str(), where, reason));
    TDM_RETURN_IF_ERROR(
        CheckRange(m.resend_first_seq[i], 0, kNoMax, Index("resend_first_seq", i).c_str(), where, reason));
    if (m.resend_first_seq[i] > m.resend_last_seq[i]) {
      return Reject(reason, kInconsistentReason, where,
                    Index("resend_last_seq", i) + " is " + std::to_string(m.resend_last_seq[i]) + ", expected >= " +
                        Index("resend_first_seq", i) + " = " + std::to_string(m.resend_first_seq[i]));
    }
  }
  return OkStatus();
}

Status Validate(const lcmt_node_stats& m, const std::string& run_id, std::string* reason) {
  const std::string where = Where("lcmt_node_stats", m.sender);
  TDM_RETURN_IF_ERROR(CheckHeader(m, run_id, where, reason));
  // losses and the evaluation distance are reported as they are (NaN before the first
  // value, inf when diverging: that is the news); uptime and rates must be numbers
  TDM_RETURN_IF_ERROR(CheckFinite(m.uptime_s, "uptime_s", where, reason));
  TDM_RETURN_IF_ERROR(CheckFinite(m.updates_per_s, "updates_per_s", where, reason));
  TDM_RETURN_IF_ERROR(CheckFinite(m.env_steps_per_s, "env_steps_per_s", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.num_drops, 0, kMaxDrops, "num_drops", where, reason));
  for (size_t i = 0; i < static_cast<size_t>(m.num_drops); ++i) {
    TDM_RETURN_IF_ERROR(CheckRange(m.drop_count[i], 0, kNoMax, Index("drop_count", i).c_str(), where, reason));
  }
  TDM_RETURN_IF_ERROR(CheckRange(m.num_counters, 0, kMaxDrops, "num_counters", where, reason));
  return OkStatus();
}

Status Validate(const lcmt_plan_request& m, const std::string& run_id, const Dims& dims, std::string* reason) {
  const std::string where = Where("lcmt_plan_request", m.sender);
  TDM_RETURN_IF_ERROR(CheckHeader(m, run_id, where, reason));
  TDM_RETURN_IF_ERROR(CheckDim(m.obs_dim, dims.obs_dim, "obs_dim", where, reason));
  TDM_RETURN_IF_ERROR(CheckDim(m.goal_dim, dims.goal_dim, "goal_dim", where, reason));
  TDM_RETURN_IF_ERROR(CheckFinite(m.state, "state", where, reason));
  TDM_RETURN_IF_ERROR(CheckFinite(m.goal, "goal", where, reason));
  if (!common::PlanModeFromName(m.mode)) {
    return Reject(reason, kInconsistentReason, where,
                  "mode is " + Quote(m.mode) + ", expected one of " + common::kPlanModeNames);
  }
  TDM_RETURN_IF_ERROR(CheckRange(m.horizon, 1, kMaxHorizon, "horizon", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.num_candidates, 0, kMaxCandidates, "num_candidates", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.segment_steps, 0, kMaxHorizon, "segment_steps", where, reason));
  TDM_RETURN_IF_ERROR(CheckBool(m.use_cem, "use_cem", where, reason));
  TDM_RETURN_IF_ERROR(CheckBool(m.best_effort, "best_effort", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.deadline_utime, 0, kNoMax, "deadline_utime", where, reason));
  return OkStatus();
}

Status Validate(const lcmt_plan_reply& m, const std::string& run_id, const Dims& dims, std::string* reason) {
  const std::string where = Where("lcmt_plan_reply", m.sender);
  TDM_RETURN_IF_ERROR(CheckHeader(m, run_id, where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.status, 0, 4, "status", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.evaluated, 0, kNoMax, "evaluated", where, reason));
  const bool ok = m.status == 0;
  const bool has_plan = ok || m.status == 4;  // a partial plan is a plan
  // an ok reply carries a full plan; an error reply may leave the payload empty
  if (has_plan || m.action_dim != 0) {
    TDM_RETURN_IF_ERROR(CheckDim(m.action_dim, dims.action_dim, "action_dim", where, reason));
  }
  if (has_plan || m.goal_dim != 0) TDM_RETURN_IF_ERROR(CheckDim(m.goal_dim, dims.goal_dim, "goal_dim", where, reason));
  TDM_RETURN_IF_ERROR(CheckFinite(m.compute_ms, "compute_ms", where, reason));
  if (has_plan) {
    TDM_RETURN_IF_ERROR(CheckFinite(m.score, "score", where, reason));
    TDM_RETURN_IF_ERROR(CheckFinite(m.action, "action", where, reason));
    TDM_RETURN_IF_ERROR(CheckFinite(m.predicted_goal, "predicted_goal", where, reason));
    for (size_t i = 0; i < m.action.size(); ++i) {
      TDM_RETURN_IF_ERROR(CheckAction(m.action[i], Index("action", i), where, reason));
    }
  }
  if (ok != m.error.empty()) {
    return Reject(reason, kInconsistentReason, where,
                  "status is " + std::to_string(m.status) + " with error " + Quote(m.error) +
                      ", expected an error text exactly when status != 0");
  }
  if (m.compute_ms < 0) {
    return Reject(reason, kInconsistentReason, where,
                  "compute_ms is " + FormatNumber(m.compute_ms) + ", expected >= 0");
  }
  return OkStatus();
}

Status Validate(const lcmt_robot_command& m, const std::string& run_id, int num_joints, std::string* reason) {
  const std::string where = Where("lcmt_robot_command", m.sender);
  TDM_RETURN_IF_ERROR(CheckHeader(m, run_id, where, reason));
  TDM_RETURN_IF_ERROR(CheckDim(m.num_joints, num_joints, "num_joints", where, reason));
  TDM_RETURN_IF_ERROR(CheckFinite(m.joint_torque, "joint_torque", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.seq, 0, kNoMax, "seq", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.status_seq, -1, kNoMax, "status_seq", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.policy_version, -1, kNoMax, "policy_version", where, reason));
  return OkStatus();
}

Status Validate(const lcmt_robot_status& m, const std::string& run_id, int num_joints, std::string* reason) {
  const std::string where = Where("lcmt_robot_status", m.sender);
  TDM_RETURN_IF_ERROR(CheckHeader(m, run_id, where, reason));
  TDM_RETURN_IF_ERROR(CheckDim(m.num_joints, num_joints, "num_joints", where, reason));
  TDM_RETURN_IF_ERROR(CheckFinite(m.joint_position, "joint_position", where, reason));
  TDM_RETURN_IF_ERROR(CheckFinite(m.joint_velocity, "joint_velocity", where, reason));
  TDM_RETURN_IF_ERROR(CheckFinite(m.measured_torque, "measured_torque", where, reason));
  for (size_t i = 0; i < 3; ++i) {
    TDM_RETURN_IF_ERROR(CheckFinite(m.end_effector_xyz[i], Index("end_effector_xyz", i), where, reason));
  }
  TDM_RETURN_IF_ERROR(CheckRange(m.seq, 0, kNoMax, "seq", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.command_seq, -1, kNoMax, "command_seq", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.mode, 0, 4, "mode", where, reason));
  TDM_RETURN_IF_ERROR(CheckRange(m.fault_flags, 0, 31, "fault_flags", where, reason));
  return OkStatus();
}

Status Validate(const lcmt_robot_estop& m, const std::string& run_id, std::string* reason) {
  const std::string where = Where("lcmt_robot_estop", m.sender);
  TDM_RETURN_IF_ERROR(CheckHeader(m, run_id, where, reason));
  TDM_RETURN_IF_ERROR(CheckBool(m.engaged, "engaged", where, reason));
  return OkStatus();
}

}  // namespace tdm::wire::codec_internal
