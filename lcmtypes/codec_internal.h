#pragma once
// What codec.cc (the wire walk and the decoders) and codec_validate.cc (the field checks)
// share; nothing outside lcmtypes includes it.

#include <cstddef>
#include <cstdint>
#include <string>

#include "common/status.h"
#include "lcmtypes/codec.h"

namespace tdm::wire::codec_internal {

// sane upper bounds on counts (a corrupted count must not turn into a huge allocation)
inline constexpr int64_t kMaxTransitions = 100000;
inline constexpr int64_t kMaxResend = 10000;
inline constexpr int64_t kMaxActors = 10000;
inline constexpr int64_t kMaxDrops = 10000;
inline constexpr int64_t kMaxHorizon = 100000;
inline constexpr int64_t kMaxCandidates = 1 << 20;
inline constexpr int64_t kMaxWeightParams = int64_t{1} << 26;  // 256 MB of float32
inline constexpr size_t kMaxSenderInMessages = 64;
inline constexpr double kActionTolerance = 1e-6;

// ---- reason keys and their status codes
inline constexpr const char* kDecodeFailed = "decode_failed";
inline constexpr const char* kSchemaVersionReason = "schema_version";
inline constexpr const char* kRunIdReason = "run_id";
inline constexpr const char* kDimsReason = "dims";
inline constexpr const char* kNonFiniteReason = "non_finite";
inline constexpr const char* kInconsistentReason = "inconsistent";

StatusCode CodeFor(const char* reason);
// where + what: records the reason key and builds the Status
Status Reject(std::string* reason, const char* key, const std::string& where, const std::string& what);
std::string FormatNumber(double v);
// untrusted strings go into messages clipped, non-printable bytes as '?'
std::string Clip(const std::string& s);
std::string Quote(const std::string& s);
// "lcmt_transition_batch(sender=actor-3)"
std::string Where(const char* type, const std::string& sender);

// per-type validation after a successful decode (codec_validate.cc): the first problem, with
// its field, value and expectation, and `reason` set to its key
Status Validate(const lcmt_transition_batch& m, const std::string& run_id, const Dims& dims, std::string* reason);
Status Validate(const lcmt_weights_chunk& m, const std::string& run_id, std::string* reason);
Status Validate(const lcmt_learner_control& m, const std::string& run_id, std::string* reason);
Status Validate(const lcmt_node_stats& m, const std::string& run_id, std::string* reason);
Status Validate(const lcmt_plan_request& m, const std::string& run_id, const Dims& dims, std::string* reason);
Status Validate(const lcmt_plan_reply& m, const std::string& run_id, const Dims& dims, std::string* reason);
Status Validate(const lcmt_robot_command& m, const std::string& run_id, int num_joints, std::string* reason);
Status Validate(const lcmt_robot_status& m, const std::string& run_id, int num_joints, std::string* reason);
Status Validate(const lcmt_robot_estop& m, const std::string& run_id, std::string* reason);

}  // namespace tdm::wire::codec_internal
