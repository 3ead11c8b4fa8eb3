// Weights over the wire: chunking, reassembly in any order, recovery of lost chunks by
// re-announcement, checksum failures, stale and abandoned versions, all counted.

#include "lcmtypes/weights.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <limits>
#include <random>
#include <vector>

#include "common/drop_counters.h"
#include "lcmtypes/channels.h"

namespace tdm::wire {
namespace {

const Identity kLearner{"run-1", "learner"};
constexpr int kParams = 40000;  // 160000 bytes: chunks of 60000, 60000, 40000

Eigen::VectorXf MakeParams(int n, float offset) {
  Eigen::VectorXf params(n);
  for (int i = 0; i < n; ++i) params[i] = offset + 0.001f * static_cast<float>(i) - static_cast<float>(i % 7);
  return params;
}

// every chunk crosses the wire through the codec, as in a node
lcmt_weights_chunk OverTheWire(const lcmt_weights_chunk& chunk) {
  const std::vector<uint8_t> bytes = Encode(chunk);
  std::string reason;
  Result<lcmt_weights_chunk> decoded = DecodeWeightsChunk(bytes.data(), bytes.size(), "run-1", &reason);
  EXPECT_TRUE(decoded.ok()) << decoded.status().ToString();
  return decoded.ok() ? *decoded : chunk;
}

class WeightsTest : public ::testing::Test {
 protected:
  int64_t Drops(const char* reason) const { return drops_.Get(kWeightsChannel, reason); }
  // feeds chunks, returns how many completions happened (the last one kept in `last_`)
  int Feed(const std::vector<lcmt_weights_chunk>& chunks) {
    int completed = 0;
    for (const lcmt_weights_chunk& c : chunks) {
      std::optional<AssembledWeights> w = assembler_.Add(OverTheWire(c));
      if (w.has_value()) {
        ++completed;
        last_ = std::move(*w);
      }
    }
    return completed;
  }

  common::DropCounters drops_;
  WeightsAssembler assembler_{"policy", kParams, &drops_, kWeightsChannel};
  AssembledWeights last_;
};

TEST(ChunkWeights, SplitsUnderTheLimitWithOneCrcOfTheWholePayload) {
  const Eigen::VectorXf params = MakeParams(kParams, 0.5f);
  const std::vector<lcmt_weights_chunk> chunks = ChunkWeights("policy", 7, params, kLearner);
  ASSERT_EQ(chunks.size(), 3u);
  // payload: float32 little endian
  std::vector<uint8_t> payload;
  for (int i = 0; i < kParams; ++i) {
    uint32_t bits = 0;
    std::memcpy(&bits, &params[i], 4);
    for (int b = 0; b < 4; ++b) payload.push_back(static_cast<uint8_t>(bits >> (8 * b)));
  }
  const uint32_t crc = Crc32(payload.data(), payload.size());
  std::vector<uint8_t> joined;
  for (size_t i = 0; i < chunks.size(); ++i) {
    const lcmt_weights_chunk& c = chunks[i];
    EXPECT_EQ(c.run_id, "run-1");
    EXPECT_EQ(c.sender, "learner");
    EXPECT_EQ(c.schema_version, kSchemaVersion);
    EXPECT_EQ(c.network, "policy");
    EXPECT_EQ(c.version, 7);
    EXPECT_EQ(c.chunk_index, static_cast<int32_t>(i));
    EXPECT_EQ(c.chunk_count, 3);
    EXPECT_EQ(c.total_size, 4 * kParams);
    EXPECT_EQ(c.num_params, kParams);
    EXPECT_EQ(c.crc32, static_cast<int64_t>(crc));
    EXPECT_LE(c.size, kMaxChunkBytes);
    EXPECT_EQ(static_cast<size_t>(c.size), c.data.size());
    EXPECT_LT(Encode(c).size(), 64u * 1024u);  // one UDP datagram
    joined.insert(joined.end(), c.data.begin(), c.data.end());
  }
  EXPECT_EQ(chunks[0].size, 60000);
  EXPECT_EQ(chunks[2].size, 40000);
  EXPECT_EQ(joined, payload);
}

TEST(ChunkWeights, SmallNetworkIsOneChunk) {
  const std::vector<lcmt_weights_chunk> chunks = ChunkWeights("policy", 0, MakeParams(3, 1.0f), kLearner);
  ASSERT_EQ(chunks.size(), 1u);
  EXPECT_EQ(chunks[0].size, 12);
}

TEST_F(WeightsTest, InOrder_CompletesOnTheLastChunkBitExact) {
  const Eigen::VectorXf params = MakeParams(kParams, 0.25f);
  const std::vector<lcmt_weights_chunk> chunks = ChunkWeights("policy", 5, params, kLearner);
  EXPECT_FALSE(assembler_.Add(OverTheWire(chunks[0])).has_value());
  EXPECT_FALSE(assembler_.Add(OverTheWire(chunks[1])).has_value());
  std::optional<AssembledWeights> w = assembler_.Add(OverTheWire(chunks[2]));
  ASSERT_TRUE(w.has_value());
  EXPECT_EQ(w->network, "policy");
  EXPECT_EQ(w->version, 5);
  ASSERT_EQ(w->params.size(), kParams);
  EXPECT_EQ(std::memcmp(w->params.data(), params.data(), sizeof(float) * kParams), 0);
  EXPECT_EQ(assembler_.applied_version(), 5);
  EXPECT_EQ(drops_.Total(), 0);
}

TEST_F(WeightsTest, Shuffled_CompletesOnceAllArrived) {
  const Eigen::VectorXf params = MakeParams(kParams, -1.0f);
  std::vector<lcmt_weights_chunk> chunks = ChunkWeights("policy", 3, params, kLearner);
  std::mt19937 rng(7);
  for (int trial = 0; trial < 5; ++trial) {
    std::shuffle(chunks.begin(), chunks.end(), rng);
    for (lcmt_weights_chunk& c : chunks) c.version = 10 + trial;
    EXPECT_EQ(Feed(chunks), 1);
    EXPECT_EQ(last_.version, 10 + trial);
    EXPECT_TRUE(last_.params == params);
  }
  EXPECT_EQ(drops_.Total(), 0);
}

TEST_F(WeightsTest, RestartedLearner_RestartsVersionOrdering_OldIncarnationIsStale) {
  const Eigen::VectorXf a = MakeParams(kParams, 1.0f), b = MakeParams(kParams, 2.0f);
  EXPECT_EQ(Feed(ChunkWeights("policy", 5000, a, kLearner, /*learner_incarnation=*/100)), 1);
  // the learner restarts from a checkpoint at fewer updates: its versions count from there
  EXPECT_EQ(Feed(ChunkWeights("policy", 3000, b, kLearner, /*learner_incarnation=*/200)), 1);
  EXPECT_EQ(last_.version, 3000);
  EXPECT_TRUE(last_.params == b);
  // a straggler from the dead incarnation is refused, whatever its version
  EXPECT_EQ(Feed(ChunkWeights("policy", 9000, a, kLearner, /*learner_incarnation=*/100)), 0);
  EXPECT_EQ(Drops("stale_incarnation"), 3);  // each of its 3 chunks
  EXPECT_EQ(assembler_.applied_version(), 3000);
}

// Nothing latches: a "newer learner" whose only version is bad (NaN, huge, refused by the
// node's trial forward pass), that never completes a version, or whose incarnation lies in
// the future (INT64_MAX), changes nothing, and the real learner's next version is still taken.
TEST_F(WeightsTest, ANewerIncarnationIsFollowedOnlyOnceAWholeValidVersionOfItIsIn) {
  const Eigen::VectorXf good = MakeParams(kParams, 1.0f);
  EXPECT_EQ(Feed(ChunkWeights("policy", 100, good, kLearner, /*learner_incarnation=*/100)), 1);
  const int64_t latest = std::numeric_limits<int64_t>::max();
  EXPECT_EQ(Feed(ChunkWeights("policy", latest, good, kLearner, latest)), 0);
  EXPECT_EQ(Drops("implausible_incarnation"), 3);  // each chunk: no learner started in the future
  Eigen::VectorXf nan = good;
  nan[5] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(Feed(ChunkWeights("policy", latest, nan, kLearner, 201)), 0);
  EXPECT_EQ(Drops("non_finite"), 1);
  Eigen::VectorXf huge = good;
  huge[7] = 3e38f;
  EXPECT_EQ(Feed(ChunkWeights("policy", latest, huge, kLearner, 202)), 0);
  EXPECT_EQ(Drops("implausible"), 1);
  const auto half = ChunkWeights("policy", latest, good, kLearner, 203);
  EXPECT_EQ(Feed({half[0]}), 0);  // one chunk of a newer incarnation: nothing changes yet
  EXPECT_EQ(Feed(ChunkWeights("policy", 200, good, kLearner, /*learner_incarnation=*/100)), 1);
  EXPECT_EQ(last_.version, 200);
  // a validator (the actor's trial forward pass) that refuses a version: not adopted either
  assembler_.SetValidator([](const Eigen::VectorXf& p) {
    return p[0] > 1.5f ? InvalidArgumentError("trial forward pass: action[0] is nan") : OkStatus();
  });
  EXPECT_EQ(Feed(ChunkWeights("policy", latest, MakeParams(kParams, 2.0f), kLearner, 204)), 0);
  EXPECT_EQ(Drops("rejected_params"), 1);
  EXPECT_EQ(Feed(ChunkWeights("policy", 300, good, kLearner, /*learner_incarnation=*/100)), 1);
  EXPECT_EQ(assembler_.applied_version(), 300);
  EXPECT_EQ(Drops("stale_incarnation"), 0);
}

TEST_F(WeightsTest, LostChunk_NeverYieldsWeights_ReannouncementCompletes) {
  const Eigen::VectorXf params = MakeParams(kParams, 2.0f);
  const std::vector<lcmt_weights_chunk> chunks = ChunkWeights("policy", 8, params, kLearner);
  EXPECT_EQ(Feed({chunks[0], chunks[2]}), 0);  // chunk 1 lost
  EXPECT_EQ(assembler_.applied_version(), -1);
  // the learner re-announces the same version: all chunks again
  EXPECT_EQ(Feed(chunks), 1);
  EXPECT_EQ(last_.version, 8);
  EXPECT_TRUE(last_.params == params);
  // chunk 0 came twice before completion; chunk 2 comes after it (version already applied)
  EXPECT_EQ(assembler_.duplicates(), 2);
  EXPECT_EQ(drops_.Total(), 0);  // repeats lose nothing: not drops
  // later re-announcements are duplicates, not drops of anything new
  EXPECT_EQ(Feed(chunks), 0);
  EXPECT_EQ(assembler_.duplicates(), 5);
  EXPECT_EQ(drops_.Total(), 0);
}

TEST_F(WeightsTest, CorruptedPayload_FailsCrc_ReannouncementRecovers) {
  const Eigen::VectorXf params = MakeParams(kParams, 0.0f);
  const std::vector<lcmt_weights_chunk> chunks = ChunkWeights("policy", 4, params, kLearner);
  std::vector<lcmt_weights_chunk> corrupted = chunks;
  corrupted[1].data[1234] ^= 0x10;
  EXPECT_EQ(Feed(corrupted), 0);
  EXPECT_EQ(Drops("crc"), 1);
  EXPECT_EQ(assembler_.applied_version(), -1);
  EXPECT_EQ(Feed(chunks), 1);
  EXPECT_TRUE(last_.params == params);
  EXPECT_EQ(drops_.Total(), 1);
}

TEST_F(WeightsTest, OlderVersion_Stale_SameVersion_Duplicate) {
  EXPECT_EQ(Feed(ChunkWeights("policy", 6, MakeParams(kParams, 1.0f), kLearner)), 1);
  EXPECT_EQ(Feed(ChunkWeights("policy", 5, MakeParams(kParams, 9.0f), kLearner)), 0);
  EXPECT_EQ(Drops("stale"), 3);
  EXPECT_EQ(last_.version, 6);
  EXPECT_EQ(Feed(ChunkWeights("policy", 7, MakeParams(kParams, 2.0f), kLearner)), 1);
  EXPECT_EQ(last_.version, 7);
}

TEST_F(WeightsTest, MoreThanFourPartialVersions_OldestAbandonedAndCounted) {
  // the first chunk only of versions 1..5
  for (int64_t v = 1; v <= 5; ++v) {
    EXPECT_EQ(Feed({ChunkWeights("policy", v, MakeParams(kParams, static_cast<float>(v)), kLearner)[0]}), 0);
  }
  EXPECT_EQ(Drops("abandoned"), 1);  // version 1
  // version 1 is gone: its remaining chunks start over, and are the oldest, so dropped
  const auto v1 = ChunkWeights("policy", 1, MakeParams(kParams, 1.0f), kLearner);
  EXPECT_EQ(Feed({v1[1], v1[2]}), 0);
  EXPECT_EQ(Drops("abandoned"), 3);
  // version 4 completes: 2 and 3 can never be applied now
  const Eigen::VectorXf p4 = MakeParams(kParams, 4.0f);
  const auto v4 = ChunkWeights("policy", 4, p4, kLearner);
  EXPECT_EQ(Feed({v4[1], v4[2]}), 1);
  EXPECT_EQ(last_.version, 4);
  EXPECT_TRUE(last_.params == p4);
  EXPECT_EQ(Drops("abandoned"), 5);
  // version 5 is still being assembled and completes
  const Eigen::VectorXf p5 = MakeParams(kParams, 5.0f);
  const auto v5 = ChunkWeights("policy", 5, p5, kLearner);
  EXPECT_EQ(Feed({v5[2], v5[1]}), 1);
  EXPECT_EQ(last_.version, 5);
  EXPECT_TRUE(last_.params == p5);
}

TEST_F(WeightsTest, WrongNetworkOrSize_Dropped) {
  EXPECT_EQ(Feed(ChunkWeights("critic", 1, MakeParams(kParams, 1.0f), kLearner)), 0);
  EXPECT_EQ(Drops("network"), 3);
  EXPECT_EQ(Feed(ChunkWeights("policy", 1, MakeParams(100, 1.0f), kLearner)), 0);
  EXPECT_EQ(Drops("dims"), 1);
  EXPECT_EQ(Feed(ChunkWeights("policy", 1, MakeParams(kParams, 1.0f), kLearner)), 1);
}

TEST_F(WeightsTest, ChunkDisagreeingWithItsVersion_Inconsistent) {
  const auto a = ChunkWeights("policy", 2, MakeParams(kParams, 1.0f), kLearner);
  const auto b = ChunkWeights("policy", 2, MakeParams(kParams, 3.0f), kLearner);  // same version, other bytes
  EXPECT_EQ(Feed({a[0], b[1]}), 0);
  EXPECT_EQ(Drops("inconsistent"), 1);  // crc disagrees with chunk 0's
  lcmt_weights_chunk other_payload = a[0];
  other_payload.data[0] ^= 1;
  EXPECT_EQ(Feed({other_payload}), 0);  // index 0 again with other bytes
  EXPECT_EQ(Drops("inconsistent"), 2);
  EXPECT_EQ(Feed({a[1], a[2]}), 1);
}

TEST_F(WeightsTest, NonFiniteParams_NotApplied) {
  Eigen::VectorXf params = MakeParams(kParams, 1.0f);
  params[123] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(Feed(ChunkWeights("policy", 1, params, kLearner)), 0);
  EXPECT_EQ(Drops("non_finite"), 1);
  EXPECT_EQ(assembler_.applied_version(), -1);
}

}  // namespace
}  // namespace tdm::wire
