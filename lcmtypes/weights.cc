#include "lcmtypes/weights.h"

#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include "common/check.h"

namespace tdm::wire {
namespace {

// partial versions kept at once; a further one abandons the oldest
constexpr size_t kMaxPartialVersions = 4;
// how far a learner's clock may run ahead of ours (the AuthBus's clock-skew bound)
constexpr int64_t kMaxIncarnationAheadUs = 10'000'000;

std::vector<uint8_t> ToLittleEndianBytes(const Eigen::VectorXf& params) {
  std::vector<uint8_t> bytes(static_cast<size_t>(params.size()) * 4);
  for (Eigen::Index i = 0; i < params.size(); ++i) {
    uint32_t bits = 0;
    const float value = params[i];
    std::memcpy(&bits, &value, 4);
    for (int b = 0; b < 4; ++b) bytes[static_cast<size_t>(i) * 4 + static_cast<size_t>(b)] = (bits >> (8 * b)) & 0xFFu;
  }
  return bytes;
}

Eigen::VectorXf FromLittleEndianBytes(const std::vector<uint8_t>& bytes) {
  Eigen::VectorXf params(static_cast<Eigen::Index>(bytes.size() / 4));
  for (Eigen::Index i = 0; i < params.size(); ++i) {
    uint32_t bits = 0;
    for (int b = 0; b < 4; ++b)
      bits |= static_cast<uint32_t>(bytes[static_cast<size_t>(i) * 4 + static_cast<size_t>(b)]) << (8 * b);
    float value = 0.0f;
    std::memcpy(&value, &bits, 4);
    params[i] = value;
  }
  return params;
}

std::string Describe(const lcmt_weights_chunk& chunk) {
  return "weights chunk (network=" + chunk.network + ", version=" + std::to_string(chunk.version) + ", chunk " +
         std::to_string(chunk.chunk_index) + "/" + std::to_string(chunk.chunk_count) + ", sender=" + chunk.sender + ")";
}

}  // namespace

std::vector<lcmt_weights_chunk> ChunkWeights(const std::string& network, int64_t version, const Eigen::VectorXf& params,
                                             const Identity& identity, int64_t learner_incarnation) {
  TDM_CHECK(params.size() > 0, "ChunkWeights({}, version {}): empty parameter vector", network, version);
  TDM_CHECK(params.size() <= std::numeric_limits<int32_t>::max() / 4, "ChunkWeights({}): {} params do not fit", network,
            params.size());
  TDM_CHECK(version >= 0, "ChunkWeights({}): version {} < 0", network, version);
  // payload: float32 little endian, one crc32 over the whole of it
  const std::vector<uint8_t> payload = ToLittleEndianBytes(params);
  const uint32_t crc = Crc32(payload.data(), payload.size());
  const size_t count = (payload.size() + kMaxChunkBytes - 1) / kMaxChunkBytes;

  std::vector<lcmt_weights_chunk> chunks(count);
  for (size_t i = 0; i < count; ++i) {
    lcmt_weights_chunk& c = chunks[i];
    StampHeader(identity, &c);
    c.network = network;
    c.version = version;
    c.learner_incarnation = learner_incarnation;
    c.chunk_index = static_cast<int32_t>(i);
    c.chunk_count = static_cast<int32_t>(count);
    c.total_size = static_cast<int64_t>(payload.size());
    c.crc32 = static_cast<int64_t>(crc);
    c.num_params = static_cast<int32_t>(params.size());
    const size_t begin = i * static_cast<size_t>(kMaxChunkBytes);
    const size_t end = std::min(payload.size(), begin + static_cast<size_t>(kMaxChunkBytes));
    c.data.assign(payload.begin() + static_cast<std::ptrdiff_t>(begin),
                  payload.begin() + static_cast<std::ptrdiff_t>(end));
    c.size = static_cast<int32_t>(c.data.size());
  }
  return chunks;
}

WeightsAssembler::WeightsAssembler(std::string network, int64_t expected_params, common::DropCounters* drops,
                                   std::string channel)
    : network_(std::move(network)), expected_params_(expected_params), drops_(drops), channel_(std::move(channel)) {
  TDM_CHECK(drops_ != nullptr, "WeightsAssembler({}): drops must not be null", network_);
  TDM_CHECK(expected_params_ > 0, "WeightsAssembler({}): expected_params {} <= 0", network_, expected_params_);
}

std::optional<AssembledWeights> WeightsAssembler::Add(const lcmt_weights_chunk& chunk) {
  const auto drop = [&](const char* reason, const std::string& why) {
    drops_->Count(channel_, reason, Describe(chunk) + ": " + why);
    return std::nullopt;
  };

  // who and what: only our network, at our size
  if (chunk.network != network_)
    return drop("network", "network is '" + chunk.network + "', expected '" + network_ + "'");
  if (chunk.num_params != expected_params_) {
    return drop("dims",
                "num_params is " + std::to_string(chunk.num_params) + ", expected " + std::to_string(expected_params_));
  }
  // a restarted learner counts versions from its checkpoint again: follow the newest one, but
  // only once a whole, valid version of it is in (a chunk alone changes nothing)
  if (chunk.learner_incarnation < learner_incarnation_) {
    return drop("stale_incarnation", "learner incarnation " + std::to_string(chunk.learner_incarnation) +
                                         " is older than " + std::to_string(learner_incarnation_));
  }
  // an incarnation is its learner's start time: one from the future is no learner's
  if (chunk.learner_incarnation > WallClockMicros() + kMaxIncarnationAheadUs) {
    return drop("implausible_incarnation", "learner incarnation " + std::to_string(chunk.learner_incarnation) +
                                               " is more than " + std::to_string(kMaxIncarnationAheadUs / 1000000) +
                                               " s ahead of this node's clock (" + std::to_string(WallClockMicros()) +
                                               "): no learner started then");
  }
  const bool newer_learner = chunk.learner_incarnation > learner_incarnation_;
  // versions already applied: the newest one comes back with every re-announcement
  if (!newer_learner && chunk.version == applied_version_) {
    ++duplicates_;  // expected: not a loss, so not a drop
    return std::nullopt;
  }
  if (!newer_learner && chunk.version < applied_version_) {
    return drop("stale", "version " + std::to_string(chunk.version) + " is older than the applied version " +
                             std::to_string(applied_version_));
  }
  // the chunk must describe itself consistently (DecodeWeightsChunk checks this too)
  const int64_t total_size = 4 * expected_params_;
  if (chunk.total_size != total_size || chunk.chunk_count < 1 || chunk.chunk_count > total_size ||
      chunk.chunk_index < 0 || chunk.chunk_index >= chunk.chunk_count || chunk.size <= 0 ||
      chunk.size > kMaxChunkBytes || static_cast<size_t>(chunk.size) != chunk.data.size() ||
      static_cast<int64_t>(chunk.chunk_count) * kMaxChunkBytes < total_size) {
    return drop("inconsistent", "total_size " + std::to_string(chunk.total_size) + " (expected " +
                                    std::to_string(total_size) + "), size " + std::to_string(chunk.size) + " with " +
                                    std::to_string(chunk.data.size()) + " data bytes");
  }
  const uint32_t crc = static_cast<uint32_t>(chunk.crc32 & 0xFFFFFFFFLL);

  // find or start the partial version; at most kMaxPartialVersions are kept
  const Key key{chunk.learner_incarnation, chunk.version};
  auto it = partial_.find(key);
  if (it == partial_.end()) {
    if (partial_.size() >= kMaxPartialVersions) {
      auto oldest = partial_.begin();
      if (key < oldest->first) {
        return drop("abandoned", "older than all " + std::to_string(partial_.size()) + " versions being assembled");
      }
      drops_->Count(channel_, "abandoned",
                    "version " + std::to_string(oldest->first.second) + " of " + network_ + " abandoned incomplete (" +
                        std::to_string(oldest->second.received) + "/" + std::to_string(oldest->second.chunk_count) +
                        " chunks): more than " + std::to_string(kMaxPartialVersions) + " versions in flight");
      partial_.erase(oldest);
    }
    Partial fresh;
    fresh.chunk_count = chunk.chunk_count;
    fresh.total_size = chunk.total_size;
    fresh.crc32 = crc;
    fresh.chunks.resize(static_cast<size_t>(chunk.chunk_count));
    it = partial_.emplace(key, std::move(fresh)).first;
  }
  Partial& partial = it->second;
  if (partial.chunk_count != chunk.chunk_count || partial.total_size != chunk.total_size || partial.crc32 != crc) {
    return drop("inconsistent", "chunk_count " + std::to_string(chunk.chunk_count) + ", crc32 " + std::to_string(crc) +
                                    " disagree with earlier chunks of this version (" +
                                    std::to_string(partial.chunk_count) + ", " + std::to_string(partial.crc32) + ")");
  }
  std::vector<uint8_t>& slot = partial.chunks[static_cast<size_t>(chunk.chunk_index)];
  if (!slot.empty()) {
    if (slot == chunk.data) {
      ++duplicates_;
      return std::nullopt;
    }
    return drop("inconsistent", "a different chunk with this index was already received");
  }
  slot = chunk.data;
  ++partial.received;
  if (partial.received < partial.chunk_count) return std::nullopt;

  // complete: reassemble, then verify size and checksum before anything is handed out
  const int64_t version = chunk.version;
  std::vector<uint8_t> payload;
  payload.reserve(static_cast<size_t>(partial.total_size));
  for (const std::vector<uint8_t>& piece : partial.chunks) payload.insert(payload.end(), piece.begin(), piece.end());
  const uint32_t expected_crc = partial.crc32;
  partial_.erase(it);
  if (static_cast<int64_t>(payload.size()) != total_size) {
    return drop("inconsistent",
                "reassembled " + std::to_string(payload.size()) + " bytes, expected " + std::to_string(total_size));
  }
  const uint32_t actual_crc = Crc32(payload.data(), payload.size());
  if (actual_crc != expected_crc) {
    return drop("crc", "crc32 of the reassembled payload is " + std::to_string(actual_crc) + ", expected " +
                           std::to_string(expected_crc) + " (version discarded; a re-announcement recovers it)");
  }
  AssembledWeights weights;
  weights.network = network_;
  weights.version = version;
  weights.params = FromLittleEndianBytes(payload);
  for (Eigen::Index i = 0; i < weights.params.size(); ++i) {
    if (!std::isfinite(weights.params[i])) {
      return drop("non_finite", "parameter " + std::to_string(i) + " is not finite, version not applied");
    }
    if (std::abs(weights.params[i]) > kMaxParamMagnitude) {
      return drop("implausible", "parameter " + std::to_string(i) + " is " + std::to_string(weights.params[i]) +
                                     ", expected |p| <= " + std::to_string(kMaxParamMagnitude) +
                                     " (no trained network holds such a weight), version not applied");
    }
  }
  if (validate_) {
    const Status valid = validate_(weights.params);
    if (!valid.ok()) return drop("rejected_params", valid.message() + ", version not applied");
  }

  // adopted: follow this learner; older partial versions can never be applied now
  learner_incarnation_ = chunk.learner_incarnation;
  applied_version_ = version;
  for (auto older = partial_.begin(); older != partial_.end() && older->first < key;) {
    drops_->Count(channel_, "abandoned",
                  "version " + std::to_string(older->first.second) + " of " + network_ + " abandoned incomplete (" +
                      std::to_string(older->second.received) + "/" + std::to_string(older->second.chunk_count) +
                      " chunks): version " + std::to_string(version) + " completed first");
    older = partial_.erase(older);
  }
  return weights;
}

}  // namespace tdm::wire
