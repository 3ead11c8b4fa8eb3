#pragma once
// The codec: the only code that knows the wire format. Encodes our LCM types and decodes
// + validates every incoming message before any node logic sees it.
//
// A decode either returns a message that passed every check or a Status naming the field,
// the bad value and the expected one, together with a short `reason` key (for
// DropCounters): "decode_failed" (not the type / truncated / trailing bytes),
// "schema_version", "run_id", "dims", "non_finite", "inconsistent" (counts, indices, flags,
// ranges that do not agree). Status codes: decode_failed -> kDataLoss; schema_version and
// run_id -> kFailedPrecondition; dims, non_finite, inconsistent -> kInvalidArgument.
// Decoders never throw and never abort; a corrupted count is rejected before it can become
// an allocation.
// Pure functions; thread-safe.

#include <cstdint>
#include <initializer_list>
#include <string>
#include <vector>

#include "common/drop_counters.h"
#include "common/status.h"
#include "tdm/lcmt_learner_control.hpp"
#include "tdm/lcmt_node_stats.hpp"
#include "tdm/lcmt_plan_reply.hpp"
#include "tdm/lcmt_plan_request.hpp"
#include "tdm/lcmt_robot_command.hpp"
#include "tdm/lcmt_robot_estop.hpp"
#include "tdm/lcmt_robot_status.hpp"
#include "tdm/lcmt_transition_batch.hpp"
#include "tdm/lcmt_weights_chunk.hpp"

namespace tdm::wire {

// The largest payload of one weights chunk [bytes] (a chunk and its trailer stay under 64 KB).
inline constexpr int kMaxChunkBytes = 60000;

inline constexpr int32_t kSchemaVersion = 1;

// Who is speaking: stamped into every outgoing header, and the run id every incoming
// header must carry.
struct Identity {
  std::string run_id;
  std::string sender;
};

// Task dimensions a message must match.
struct Dims {
  int obs_dim = 0;
  int action_dim = 0;
  int goal_dim = 0;
};

// Sets utime (now, wall clock), schema_version, run_id and sender of any lcmt_* message.
template <typename Message>
void StampHeader(const Identity& identity, Message* message);

// Serialises any lcmt_* message (sizes taken from the vectors; callers set the num_* fields).
template <typename Message>
std::vector<uint8_t> Encode(const Message& message);

// Decoders. `reason` (not null) receives the drop reason key on error.
Result<lcmt_transition_batch> DecodeTransitionBatch(const uint8_t* data, size_t size, const std::string& run_id,
                                                    const Dims& dims, std::string* reason);
Result<lcmt_weights_chunk> DecodeWeightsChunk(const uint8_t* data, size_t size, const std::string& run_id,
                                              std::string* reason);
Result<lcmt_learner_control> DecodeLearnerControl(const uint8_t* data, size_t size, const std::string& run_id,
                                                  std::string* reason);
Result<lcmt_node_stats> DecodeNodeStats(const uint8_t* data, size_t size, const std::string& run_id,
                                        std::string* reason);
Result<lcmt_plan_request> DecodePlanRequest(const uint8_t* data, size_t size, const std::string& run_id,
                                            const Dims& dims, std::string* reason);
// The planner answers even a malformed request (with the error), so it decodes the
// structure alone first (reason "decode_failed" only) and validates separately.
Result<lcmt_plan_request> DecodePlanRequestUnvalidated(const uint8_t* data, size_t size, std::string* reason);
Status ValidatePlanRequest(const lcmt_plan_request& message, const std::string& run_id, const Dims& dims,
                           std::string* reason);
Result<lcmt_plan_reply> DecodePlanReply(const uint8_t* data, size_t size, const std::string& run_id, const Dims& dims,
                                        std::string* reason);
Result<lcmt_robot_command> DecodeRobotCommand(const uint8_t* data, size_t size, const std::string& run_id,
                                              int num_joints, std::string* reason);
Result<lcmt_robot_status> DecodeRobotStatus(const uint8_t* data, size_t size, const std::string& run_id, int num_joints,
                                            std::string* reason);
Result<lcmt_robot_estop> DecodeRobotEstop(const uint8_t* data, size_t size, const std::string& run_id,
                                          std::string* reason);

// Fills the drop table of a stats message from `drops` (every (channel, reason) counted so
// far) and its role counters from `counters` (name, value), setting num_drops/num_counters.
void SetStatsTables(const common::DropCounters& drops, std::initializer_list<std::pair<const char*, double>> counters,
                    lcmt_node_stats* stats);
// The same with counters built at run time (an Env's own counters, say).
void SetStatsTables(const common::DropCounters& drops, const std::vector<std::pair<std::string, double>>& counters,
                    lcmt_node_stats* stats);

// CRC-32 (IEEE 802.3, reflected, as zlib's crc32) of `size` bytes.
uint32_t Crc32(const uint8_t* data, size_t size);

// ---- implementation of the templates ----
int64_t WallClockMicros();

template <typename Message>
void StampHeader(const Identity& identity, Message* message) {
  message->utime = WallClockMicros();
  message->schema_version = kSchemaVersion;
  message->run_id = identity.run_id;
  message->sender = identity.sender;
}

template <typename Message>
std::vector<uint8_t> Encode(const Message& message) {
  std::vector<uint8_t> bytes(static_cast<size_t>(message.getEncodedSize()));
  message.encode(bytes.data(), 0, static_cast<int>(bytes.size()));
  return bytes;
}

}  // namespace tdm::wire
