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
#include "lcmtypes/codec_internal.h"

namespace tdm::wire {

using namespace codec_internal;  // NOLINT: the shared reason keys, bounds and checks

namespace {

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
