#pragma once
// Weights over the wire: a parameter vector is cut into chunks under 64 KB
// (lcmt_weights_chunk), each tagged with (network, version, index, count, total size,
// crc32); WeightsAssembler puts them back together and hands out a version only when every
// chunk arrived and the checksum matches. Older versions than the newest applied one are
// dropped as "stale"; chunks of the applied version itself (re-announcements) and repeated
// chunks lose nothing and are only tallied in duplicates(); a version is "abandoned" when a
// newer one completes or when more than 4 versions are being assembled at once (the oldest
// goes). Every drop is counted. Versions are ordered within one learner incarnation: chunks
// from a newer incarnation (a restarted learner) restart the ordering, chunks from an older
// one are dropped as "stale_incarnation".
// ChunkWeights is pure; a WeightsAssembler is owned by one thread.

#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "common/drop_counters.h"
#include "lcmtypes/codec.h"

namespace tdm::wire {

// kMaxChunkBytes (codec.h): the largest chunk payload
// No network trained here holds a weight this large; a version that does is refused.
inline constexpr float kMaxParamMagnitude = 1e4f;

// The chunks for `params`, headers stamped with `identity`.
// `learner_incarnation` identifies the publishing learner process (its start time [us]).
std::vector<lcmt_weights_chunk> ChunkWeights(const std::string& network, int64_t version, const Eigen::VectorXf& params,
                                             const Identity& identity, int64_t learner_incarnation = 0);

struct AssembledWeights {
  std::string network;
  int64_t version = 0;
  Eigen::VectorXf params;
};

class WeightsAssembler {
 public:
  // `network` names the only network accepted; `expected_params` its size (others are
  // dropped as "dims"). Drops are counted in `drops` (must outlive this) on `channel`.
  WeightsAssembler(std::string network, int64_t expected_params, common::DropCounters* drops, std::string channel);

  // Adds one decoded chunk; returns the full weights when this chunk completed a version
  // newer than the last one returned.
  std::optional<AssembledWeights> Add(const lcmt_weights_chunk& chunk);

  // A check every complete version must pass before it is returned (say, a trial forward pass
  // giving finite actions); a failing one is dropped as "rejected_params" with nothing changed.
  void SetValidator(std::function<Status(const Eigen::VectorXf& params)> validate) { validate_ = std::move(validate); }

  int64_t applied_version() const { return applied_version_; }
  // Chunks that repeated what was already held (re-announcements): expected, not drops.
  int64_t duplicates() const { return duplicates_; }

 private:
  struct Partial {
    int32_t chunk_count = 0;
    int64_t total_size = 0;
    uint32_t crc32 = 0;
    std::vector<std::vector<uint8_t>> chunks;
    int32_t received = 0;
  };
  std::string network_;
  int64_t expected_params_;
  common::DropCounters* drops_;
  std::string channel_;
  int64_t applied_version_ = -1;
  int64_t duplicates_ = 0;
  int64_t learner_incarnation_ = 0;         // of the learner whose versions we follow
  using Key = std::pair<int64_t, int64_t>;  // (learner incarnation, version)
  std::map<Key, Partial> partial_;          // at most a few kept
  std::function<Status(const Eigen::VectorXf&)> validate_;
};

}  // namespace tdm::wire
