#include "lcmtypes/codec.h"

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <exception>
#include <limits>
#include <set>
#include <utility>

#include "common/plan_mode.h"
#include "lcmtypes/weights.h"

namespace tdm::wire {
namespace {

// sane upper bounds on counts (a corrupted count must not turn into a huge allocation)
constexpr int64_t kMaxTransitions = 100000;
constexpr int64_t kMaxResend = 10000;
constexpr int64_t kMaxActors = 10000;
constexpr int64_t kMaxDrops = 10000;
constexpr int64_t kMaxHorizon = 100000;
constexpr int64_t kMaxCandidates = 1 << 20;
constexpr int64_t kMaxWeightParams = int64_t{1} << 26;  // 256 MB of float32
constexpr size_t kMaxSenderInMessages = 64;
constexpr double kActionTolerance = 1e-6;

// ---- reason keys and their status codes
constexpr const char* kDecodeFailed = "decode_failed";
constexpr const char* kSchemaVersionReason = "schema_version";
constexpr const char* kRunIdReason = "run_id";
constexpr const char* kDimsReason = "dims";
constexpr const char* kNonFiniteReason = "non_finite";
constexpr const char* kInconsistentReason = "inconsistent";

StatusCode CodeFor(const char* reason) {
  const std::string r(reason);
  if (r == kDecodeFailed) return StatusCode::kDataLoss;
  if (r == kSchemaVersionReason || r == kRunIdReason) return StatusCode::kFailedPrecondition;
  return StatusCode::kInvalidArgument;
}

// where + what: records the reason key and builds the Status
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

// ---- the wire walker: checks the structure of an LCM encoding without allocating, so
// that a corrupted length never reaches the generated decoder (which resizes vectors to
// whatever count it reads, and throws on negative string lengths)
class WireWalker {
 public:
  WireWalker(const uint8_t* data, size_t size) : data_(data), size_(size) {}

  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }
  size_t consumed() const { return pos_; }

  void Fingerprint(int64_t expected) {
    if (!Need(8, "the type fingerprint")) return;
    const uint64_t got = ReadBigEndian(8);
    if (got != static_cast<uint64_t>(expected)) {
      char buf[128];
      std::snprintf(buf, sizeof(buf), "fingerprint 0x%016llx, expected 0x%016llx (another type, or corrupted)",
                    static_cast<unsigned long long>(got), static_cast<unsigned long long>(expected));
      Fail(buf);
    }
  }
  void Skip(size_t bytes, const char* field) {
    if (Need(bytes, field)) pos_ += bytes;
  }
  int64_t Int32(const char* field) {
    if (!Need(4, field)) return 0;
    return static_cast<int32_t>(static_cast<uint32_t>(ReadBigEndian(4)));
  }
  void String(const char* field) {
    const int64_t length = Int32(field);
    if (!ok()) return;
    if (length < 1 || static_cast<uint64_t>(length) > Left()) {
      Fail(std::string(field) + " has string length " + std::to_string(length) + ", expected 1.." +
           std::to_string(Left()));
      return;
    }
    if (data_[pos_ + static_cast<size_t>(length) - 1] != 0) {
      Fail(std::string(field) + " is not NUL-terminated");
      return;
    }
    pos_ += static_cast<size_t>(length);
  }
  // `count` strings; `count_field` names the field that gave the count
  void Strings(int64_t count, const char* count_field, const char* field) {
    if (!CheckCount(count, count_field, field, /*bounded=*/true)) return;
    for (int64_t i = 0; i < count && ok(); ++i) String(field);
  }
  // a [count] array of elem_bytes-sized values
  void Array(int64_t count, const char* count_field, size_t elem_bytes, const char* field) {
    if (!CheckCount(count, count_field, field, /*bounded=*/true)) return;
    Bytes(static_cast<uint64_t>(count) * elem_bytes, std::string(count_field) + " = " + std::to_string(count), field);
  }
  // a [outer][inner] array
  void Array2(int64_t outer, const char* outer_field, int64_t inner, const char* inner_field, size_t elem_bytes,
              const char* field) {
    if (!CheckCount(outer, outer_field, field, /*bounded=*/true)) return;
    if (!CheckCount(inner, inner_field, field, /*bounded=*/false)) return;
    // outer * inner * elem_bytes without overflow: inner * elem_bytes < 2^35
    const uint64_t row_bytes = static_cast<uint64_t>(inner) * elem_bytes;
    if (row_bytes != 0 && static_cast<uint64_t>(outer) > Left() / row_bytes) {
      Fail(std::string(field) + " needs " + std::to_string(outer) + " x " + std::to_string(row_bytes) + " bytes (" +
           outer_field + " = " + std::to_string(outer) + ", " + inner_field + " = " + std::to_string(inner) +
           "), only " + std::to_string(Left()) + " left");
      return;
    }
    Bytes(static_cast<uint64_t>(outer) * static_cast<uint64_t>(inner) * elem_bytes,
          std::string(outer_field) + " = " + std::to_string(outer) + ", " + inner_field + " = " + std::to_string(inner),
          field);
  }
  void End() {
    if (ok() && pos_ != size_) {
      Fail(std::to_string(size_ - pos_) + " trailing bytes after the message (" + std::to_string(pos_) + " bytes)");
    }
  }

 private:
  size_t Left() const { return size_ - pos_; }
  bool Need(size_t bytes, const char* field) {
    if (!ok()) return false;
    if (bytes > Left()) {
      Fail(std::string("truncated at ") + field + " (needs " + std::to_string(bytes) + " bytes, " +
           std::to_string(Left()) + " left)");
      return false;
    }
    return true;
  }
  // a count is >= 0; an outer count (bounded) is also <= the bytes left, so the decoder's
  // resize to it stays small; inner dimensions are bounded by the byte total instead
  bool CheckCount(int64_t count, const char* count_field, const char* field, bool bounded) {
    if (!ok()) return false;
    if (count < 0 || (bounded && static_cast<uint64_t>(count) > Left())) {
      Fail(std::string(count_field) + " is " + std::to_string(count) + " (for " + field + "), expected 0.." +
           std::to_string(Left()) + " (the bytes left)");
      return false;
    }
    return true;
  }
  void Bytes(uint64_t bytes, const std::string& counts, const char* field) {
    if (bytes > Left()) {
      Fail(std::string(field) + " needs " + std::to_string(bytes) + " bytes (" + counts + "), only " +
           std::to_string(Left()) + " left");
      return;
    }
    pos_ += static_cast<size_t>(bytes);
  }
  uint64_t ReadBigEndian(size_t bytes) {
    uint64_t v = 0;
    for (size_t i = 0; i < bytes; ++i) v = (v << 8) | data_[pos_ + i];
    pos_ += bytes;
    return v;
  }
  void Fail(const std::string& what) {
    if (error_.empty()) error_ = "at byte " + std::to_string(pos_) + ": " + what;
  }

  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
  std::string error_;
};

// every message starts with utime, schema_version, run_id, sender
void WalkHeader(WireWalker& w) {
  w.Skip(8, "utime");
  w.Skip(4, "schema_version");
  w.String("run_id");
  w.String("sender");
}

// ---- one walk per type, field by field as in lcmtypes/*.lcm (round-trip tests keep them
// in step with the generated code: a walk that disagrees rejects every valid message)
void Walk(WireWalker& w, const lcmt_transition_batch*) {
  WalkHeader(w);
  w.Skip(4 + 8 + 8 + 8 + 1, "actor_id..resend");
  const int64_t obs_dim = w.Int32("obs_dim");
  const int64_t action_dim = w.Int32("action_dim");
  const int64_t goal_dim = w.Int32("goal_dim");
  const int64_t n = w.Int32("num_transitions");
  w.Array(n, "num_transitions", 8, "episode_id");
  w.Array(n, "num_transitions", 4, "step_index");
  w.Array2(n, "num_transitions", obs_dim, "obs_dim", 4, "observation");
  w.Array2(n, "num_transitions", action_dim, "action_dim", 4, "action");
  w.Array2(n, "num_transitions", obs_dim, "obs_dim", 4, "next_observation");
  w.Array2(n, "num_transitions", goal_dim, "goal_dim", 4, "rollout_goal");
  w.Array(n, "num_transitions", 1, "terminated");
  w.Array(n, "num_transitions", 1, "truncated");
  w.Strings(n, "num_transitions", "truncation_reason");
}
void Walk(WireWalker& w, const lcmt_weights_chunk*) {
  WalkHeader(w);
  w.String("network");
  w.Skip(8 + 8 + 4 + 4 + 8 + 8 + 4, "version..num_params");
  const int64_t size = w.Int32("size");
  w.Array(size, "size", 1, "data");
}
void Walk(WireWalker& w, const lcmt_learner_control*) {
  WalkHeader(w);
  w.Skip(8 * 4 + 1, "step_budget..stop");
  const int64_t actors = w.Int32("num_actors");
  w.Array(actors, "num_actors", 4, "actor_id");
  w.Array(actors, "num_actors", 8, "actor_incarnation");
  w.Array(actors, "num_actors", 8, "actor_steps_received");
  w.Array(actors, "num_actors", 8, "actor_next_seq");
  const int64_t n = w.Int32("num_resend");
  w.Array(n, "num_resend", 4, "resend_actor");
  w.Array(n, "num_resend", 8, "resend_incarnation");
  w.Array(n, "num_resend", 8, "resend_first_seq");
  w.Array(n, "num_resend", 8, "resend_last_seq");
}
void Walk(WireWalker& w, const lcmt_node_stats*) {
  WalkHeader(w);
  w.String("role");
  w.Skip(12 * 8, "uptime_s..weights_lag");
  const int64_t n = w.Int32("num_drops");
  w.Strings(n, "num_drops", "drop_channel");
  w.Strings(n, "num_drops", "drop_reason");
  w.Array(n, "num_drops", 8, "drop_count");
  const int64_t c = w.Int32("num_counters");
  w.Strings(c, "num_counters", "counter_name");
  w.Array(c, "num_counters", 8, "counter_value");
}
void Walk(WireWalker& w, const lcmt_plan_request*) {
  WalkHeader(w);
  w.String("planner");
  w.Skip(8, "request_id");
  w.String("mode");
  w.Skip(4 + 4 + 4 + 1 + 1 + 8, "horizon..deadline_utime");
  const int64_t obs_dim = w.Int32("obs_dim");
  w.Array(obs_dim, "obs_dim", 4, "state");
  const int64_t goal_dim = w.Int32("goal_dim");
  w.Array(goal_dim, "goal_dim", 4, "goal");
}
void Walk(WireWalker& w, const lcmt_plan_reply*) {
  WalkHeader(w);
  w.String("requester");
  w.Skip(8 + 1, "request_id, status");
  w.String("error");
  w.Skip(8 + 8 + 4 + 8, "weights_version..evaluated");
  const int64_t action_dim = w.Int32("action_dim");
  w.Array(action_dim, "action_dim", 4, "action");
  const int64_t goal_dim = w.Int32("goal_dim");
  w.Array(goal_dim, "goal_dim", 4, "predicted_goal");
}
void Walk(WireWalker& w, const lcmt_robot_command*) {
  WalkHeader(w);
  w.Skip(8 + 8 + 8, "seq, status_seq, policy_version");
  const int64_t n = w.Int32("num_joints");
  w.Array(n, "num_joints", 8, "joint_torque");
}
void Walk(WireWalker& w, const lcmt_robot_status*) {
  WalkHeader(w);
  w.Skip(8 + 8 + 1 + 4, "seq..fault_flags");
  const int64_t n = w.Int32("num_joints");
  w.Array(n, "num_joints", 8, "joint_position");
  w.Array(n, "num_joints", 8, "joint_velocity");
  w.Array(n, "num_joints", 8, "measured_torque");
  w.Skip(3 * 8, "end_effector_xyz");
}
void Walk(WireWalker& w, const lcmt_robot_estop*) {
  WalkHeader(w);
  w.Skip(1, "engaged");
  w.String("reason");
}

// structure walk, then LCM's decode (which checks the fingerprint again); any failure,
// including an exception from the generated code, is "decode_failed"
template <typename Message>
Status DecodeBytes(const uint8_t* data, size_t size, Message* message, std::string* reason) {
  const std::string where = Message::getTypeName();
  if (data == nullptr && size > 0) return Reject(reason, kDecodeFailed, where, "null data");
  if (size > static_cast<size_t>(std::numeric_limits<int>::max())) {
    return Reject(reason, kDecodeFailed, where, std::to_string(size) + " bytes, too large to decode");
  }
  WireWalker walker(data, size);
  walker.Fingerprint(Message::getHash());
  Walk(walker, static_cast<const Message*>(nullptr));
  walker.End();
  if (!walker.ok()) {
    return Reject(reason, kDecodeFailed, where,
                  "not a valid encoding (" + std::to_string(size) + " bytes) " + walker.error());
  }
  int decoded = -1;
  try {
    decoded = message->decode(data, 0, static_cast<int>(size));
  } catch (const std::exception& e) {
    return Reject(reason, kDecodeFailed, where, std::string("decode threw: ") + e.what());
  } catch (...) {
    return Reject(reason, kDecodeFailed, where, "decode threw");
  }
  if (decoded < 0)
    return Reject(reason, kDecodeFailed, where, "LCM decode failed (returned " + std::to_string(decoded) + ")");
  if (static_cast<size_t>(decoded) != size) {
    return Reject(reason, kDecodeFailed, where,
                  "decoded " + std::to_string(decoded) + " of " + std::to_string(size) + " bytes (trailing bytes)");
  }
  return OkStatus();
}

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

// decode + validate; `reason` is cleared on success
template <typename Message, typename... Args>
Result<Message> DecodeAndValidate(const uint8_t* data, size_t size, std::string* reason, const Args&... args) {
  std::string local_reason;
  if (reason == nullptr) reason = &local_reason;
  reason->clear();
  Message message;
  TDM_RETURN_IF_ERROR(DecodeBytes(data, size, &message, reason));
  TDM_RETURN_IF_ERROR(Validate(message, args..., reason));
  return message;
}

}  // namespace

Result<lcmt_transition_batch> DecodeTransitionBatch(const uint8_t* data, size_t size, const std::string& run_id,
                                                    const Dims& dims, std::string* reason) {
  return DecodeAndValidate<lcmt_transition_batch>(data, size, reason, run_id, dims);
}

Result<lcmt_weights_chunk> DecodeWeightsChunk(const uint8_t* data, size_t size, const std::string& run_id,
                                              std::string* reason) {
  return DecodeAndValidate<lcmt_weights_chunk>(data, size, reason, run_id);
}

Result<lcmt_learner_control> DecodeLearnerControl(const uint8_t* data, size_t size, const std::string& run_id,
                                                  std::string* reason) {
  return DecodeAndValidate<lcmt_learner_control>(data, size, reason, run_id);
}

Result<lcmt_node_stats> DecodeNodeStats(const uint8_t* data, size_t size, const std::string& run_id,
                                        std::string* reason) {
  return DecodeAndValidate<lcmt_node_stats>(data, size, reason, run_id);
}

Result<lcmt_plan_request> DecodePlanRequest(const uint8_t* data, size_t size, const std::string& run_id,
                                            const Dims& dims, std::string* reason) {
  return DecodeAndValidate<lcmt_plan_request>(data, size, reason, run_id, dims);
}

Result<lcmt_plan_request> DecodePlanRequestUnvalidated(const uint8_t* data, size_t size, std::string* reason) {
  std::string local_reason;
  if (reason == nullptr) reason = &local_reason;
  reason->clear();
  lcmt_plan_request message;
  TDM_RETURN_IF_ERROR(DecodeBytes(data, size, &message, reason));
  return message;
}

Status ValidatePlanRequest(const lcmt_plan_request& message, const std::string& run_id, const Dims& dims,
                           std::string* reason) {
  std::string local_reason;
  if (reason == nullptr) reason = &local_reason;
  reason->clear();
  return Validate(message, run_id, dims, reason);
}

Result<lcmt_plan_reply> DecodePlanReply(const uint8_t* data, size_t size, const std::string& run_id, const Dims& dims,
                                        std::string* reason) {
  return DecodeAndValidate<lcmt_plan_reply>(data, size, reason, run_id, dims);
}

Result<lcmt_robot_command> DecodeRobotCommand(const uint8_t* data, size_t size, const std::string& run_id,
                                              int num_joints, std::string* reason) {
  return DecodeAndValidate<lcmt_robot_command>(data, size, reason, run_id, num_joints);
}

Result<lcmt_robot_status> DecodeRobotStatus(const uint8_t* data, size_t size, const std::string& run_id, int num_joints,
                                            std::string* reason) {
  return DecodeAndValidate<lcmt_robot_status>(data, size, reason, run_id, num_joints);
}

Result<lcmt_robot_estop> DecodeRobotEstop(const uint8_t* data, size_t size, const std::string& run_id,
                                          std::string* reason) {
  return DecodeAndValidate<lcmt_robot_estop>(data, size, reason, run_id);
}

void SetStatsTables(const common::DropCounters& drops, std::initializer_list<std::pair<const char*, double>> counters,
                    lcmt_node_stats* stats) {
  std::vector<std::pair<std::string, double>> named;
  named.reserve(counters.size());
  for (const auto& [name, value] : counters) named.emplace_back(name, value);
  SetStatsTables(drops, named, stats);
}

void SetStatsTables(const common::DropCounters& drops, const std::vector<std::pair<std::string, double>>& counters,
                    lcmt_node_stats* stats) {
  stats->drop_channel.clear();
  stats->drop_reason.clear();
  stats->drop_count.clear();
  for (const auto& e : drops.Snapshot()) {
    stats->drop_channel.push_back(e.channel);
    stats->drop_reason.push_back(e.reason);
    stats->drop_count.push_back(e.count);
  }
  stats->num_drops = static_cast<int32_t>(stats->drop_count.size());
  stats->counter_name.clear();
  stats->counter_value.clear();
  for (const auto& [name, value] : counters) {
    stats->counter_name.push_back(name);
    stats->counter_value.push_back(value);
  }
  stats->num_counters = static_cast<int32_t>(stats->counter_name.size());
}

uint32_t Crc32(const uint8_t* data, size_t size) {
  // reflected polynomial 0xEDB88320, init and final xor 0xFFFFFFFF (zlib's crc32)
  static const std::array<uint32_t, 256> kTable = [] {
    std::array<uint32_t, 256> table{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      table[i] = c;
    }
    return table;
  }();
  uint32_t crc = 0xFFFFFFFFu;
  for (size_t i = 0; i < size; ++i) crc = kTable[(crc ^ data[i]) & 0xFFu] ^ (crc >> 8);
  return crc ^ 0xFFFFFFFFu;
}

int64_t WallClockMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace tdm::wire
