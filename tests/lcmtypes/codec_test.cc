// The codec: round trips for every type, and every kind of bad input (corrupted,
// truncated, trailing bytes, another type, schema version, run id) returns the right code and
// reason, after which the next good message still decodes. Each type's own fields (dims, NaN,
// inconsistent fields) are in codec_fields_test.cc.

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

// ---- the same checks for every type: a table of (type, good bytes, decode -> re-encode)
struct Case {
  std::string type;
  std::vector<uint8_t> good;
  std::function<Status(const std::vector<uint8_t>&, const std::string&, std::string*, std::vector<uint8_t>*)> decode;
};

template <typename Message, typename DecodeFn>
Case MakeCase(const Message& message, DecodeFn decode) {
  return Case{Message::getTypeName(), Encode(message),
              [decode](const std::vector<uint8_t>& bytes, const std::string& run_id, std::string* reason,
                       std::vector<uint8_t>* reencoded) -> Status {
                Result<Message> result = decode(bytes.data(), bytes.size(), run_id, reason);
                if (!result.ok()) return result.status();
                if (reencoded != nullptr) *reencoded = Encode(*result);
                return OkStatus();
              }};
}

std::vector<Case> AllCases() {
  std::vector<Case> cases;
  cases.push_back(MakeCase(MakeBatch(), [](const uint8_t* d, size_t s, const std::string& r, std::string* why) {
    return DecodeTransitionBatch(d, s, r, kDims, why);
  }));
  cases.push_back(MakeCase(MakeChunk(), [](const uint8_t* d, size_t s, const std::string& r, std::string* why) {
    return DecodeWeightsChunk(d, s, r, why);
  }));
  cases.push_back(MakeCase(MakeControl(), [](const uint8_t* d, size_t s, const std::string& r, std::string* why) {
    return DecodeLearnerControl(d, s, r, why);
  }));
  cases.push_back(MakeCase(MakeStats(), [](const uint8_t* d, size_t s, const std::string& r, std::string* why) {
    return DecodeNodeStats(d, s, r, why);
  }));
  cases.push_back(MakeCase(MakeRequest(), [](const uint8_t* d, size_t s, const std::string& r, std::string* why) {
    return DecodePlanRequest(d, s, r, kDims, why);
  }));
  cases.push_back(MakeCase(MakeReply(), [](const uint8_t* d, size_t s, const std::string& r, std::string* why) {
    return DecodePlanReply(d, s, r, kDims, why);
  }));
  cases.push_back(MakeCase(MakeCommand(), [](const uint8_t* d, size_t s, const std::string& r, std::string* why) {
    return DecodeRobotCommand(d, s, r, kJoints, why);
  }));
  cases.push_back(MakeCase(MakeStatus(), [](const uint8_t* d, size_t s, const std::string& r, std::string* why) {
    return DecodeRobotStatus(d, s, r, kJoints, why);
  }));
  cases.push_back(MakeCase(MakeEstop(), [](const uint8_t* d, size_t s, const std::string& r, std::string* why) {
    return DecodeRobotEstop(d, s, r, why);
  }));
  return cases;
}

TEST(Codec, EveryType_RoundTrip_ReencodesToTheSameBytes) {
  for (const Case& c : AllCases()) {
    std::string reason = "x";
    std::vector<uint8_t> reencoded;
    Status status = c.decode(c.good, kRun, &reason, &reencoded);
    EXPECT_TRUE(status.ok()) << c.type << ": " << status.ToString();
    EXPECT_EQ(reason, "") << c.type;
    EXPECT_EQ(reencoded, c.good) << c.type;
  }
}

TEST(Codec, EveryType_TruncatedAtAnyByte_DecodeFailed) {
  for (const Case& c : AllCases()) {
    for (size_t n = 0; n < c.good.size(); ++n) {
      std::vector<uint8_t> prefix(c.good.begin(), c.good.begin() + static_cast<std::ptrdiff_t>(n));
      std::string reason;
      Status status = c.decode(prefix, kRun, &reason, nullptr);
      ASSERT_FALSE(status.ok()) << c.type << " accepted " << n << " of " << c.good.size() << " bytes";
      EXPECT_EQ(status.code(), StatusCode::kDataLoss) << c.type << " at " << n << ": " << status.ToString();
      EXPECT_EQ(reason, "decode_failed") << c.type << " at " << n;
    }
    EXPECT_TRUE(c.decode(c.good, kRun, nullptr, nullptr).ok()) << c.type;
  }
}

TEST(Codec, EveryType_TrailingGarbage_DecodeFailed) {
  for (const Case& c : AllCases()) {
    std::vector<uint8_t> longer = c.good;
    longer.push_back(0);
    std::string reason;
    Status status = c.decode(longer, kRun, &reason, nullptr);
    EXPECT_EQ(status.code(), StatusCode::kDataLoss) << c.type << ": " << status.ToString();
    EXPECT_EQ(reason, "decode_failed") << c.type;
    EXPECT_NE(status.message().find("trailing"), std::string::npos) << status.message();
    EXPECT_TRUE(c.decode(c.good, kRun, nullptr, nullptr).ok()) << c.type;
  }
}

TEST(Codec, EveryType_MessageOfAnotherType_DecodeFailed) {
  const std::vector<Case> cases = AllCases();
  for (const Case& decoder : cases) {
    for (const Case& other : cases) {
      if (&decoder == &other) continue;
      std::string reason;
      Status status = decoder.decode(other.good, kRun, &reason, nullptr);
      EXPECT_EQ(status.code(), StatusCode::kDataLoss) << decoder.type << " given " << other.type;
      EXPECT_EQ(reason, "decode_failed") << decoder.type << " given " << other.type;
      EXPECT_NE(status.message().find("fingerprint"), std::string::npos) << status.message();
    }
  }
}

TEST(Codec, EveryType_OtherSchemaVersion_Rejected) {
  for (const Case& c : AllCases()) {
    // fingerprint (8 bytes) and utime (8 bytes), then schema_version, big endian
    std::vector<uint8_t> bad = c.good;
    bad[16] = 0;
    bad[17] = 0;
    bad[18] = 0;
    bad[19] = 2;
    std::string reason;
    Status status = c.decode(bad, kRun, &reason, nullptr);
    EXPECT_EQ(status.code(), StatusCode::kFailedPrecondition) << c.type << ": " << status.ToString();
    EXPECT_EQ(reason, "schema_version") << c.type;
    EXPECT_NE(status.message().find("schema_version is 2, expected 1"), std::string::npos) << status.message();
    EXPECT_TRUE(c.decode(c.good, kRun, nullptr, nullptr).ok()) << c.type;
  }
}

TEST(Codec, EveryType_OtherRunId_Rejected) {
  for (const Case& c : AllCases()) {
    std::string reason;
    Status status = c.decode(c.good, "run-2", &reason, nullptr);
    EXPECT_EQ(status.code(), StatusCode::kFailedPrecondition) << c.type << ": " << status.ToString();
    EXPECT_EQ(reason, "run_id") << c.type;
    EXPECT_NE(status.message().find("run_id is 'run-1', expected 'run-2'"), std::string::npos) << status.message();
    EXPECT_TRUE(c.decode(c.good, kRun, nullptr, nullptr).ok()) << c.type;
  }
}

// every single-byte corruption either decodes to something valid or is rejected with a
// known reason: never a crash, a throw or a huge allocation
TEST(Codec, EveryType_AnyCorruptedByte_RejectedOrValidNeverCrashes) {
  const std::set<std::string> known = {"decode_failed", "schema_version", "run_id",
                                       "dims",          "non_finite",     "inconsistent"};
  for (const Case& c : AllCases()) {
    int rejected = 0;
    for (size_t i = 0; i < c.good.size(); ++i) {
      for (uint8_t flip : {uint8_t{0x01}, uint8_t{0x80}, uint8_t{0xFF}}) {
        std::vector<uint8_t> bad = c.good;
        bad[i] ^= flip;
        std::string reason;
        Status status = c.decode(bad, kRun, &reason, nullptr);
        if (status.ok()) continue;
        ++rejected;
        EXPECT_EQ(known.count(reason), 1u) << c.type << " byte " << i << ": reason '" << reason << "'";
        EXPECT_FALSE(status.message().empty());
      }
    }
    EXPECT_GT(rejected, 0) << c.type;
    EXPECT_TRUE(c.decode(c.good, kRun, nullptr, nullptr).ok()) << c.type;
  }
}

// random bytes behind a right fingerprint: the structure walk rejects them cheaply
TEST(Codec, EveryType_RandomBytesAfterFingerprint_DecodeFailedOrValid) {
  std::mt19937 rng(1234);
  for (const Case& c : AllCases()) {
    for (int trial = 0; trial < 300; ++trial) {
      std::vector<uint8_t> bytes(c.good.begin(), c.good.begin() + 8);
      const size_t extra = rng() % (2 * c.good.size());
      for (size_t i = 0; i < extra; ++i) bytes.push_back(static_cast<uint8_t>(rng()));
      std::string reason;
      Status status = c.decode(bytes, kRun, &reason, nullptr);
      if (!status.ok()) {
        EXPECT_FALSE(reason.empty()) << c.type;
      }
    }
  }
}

TEST(Codec, NullOrEmptyBuffer_DecodeFailed) {
  std::string reason;
  auto result = DecodeTransitionBatch(nullptr, 0, kRun, kDims, &reason);
  EXPECT_EQ(result.status().code(), StatusCode::kDataLoss);
  EXPECT_EQ(reason, "decode_failed");
  result = DecodeTransitionBatch(nullptr, 10, kRun, kDims, &reason);
  EXPECT_EQ(reason, "decode_failed");
}

TEST(Codec, ReasonMayBeNull) {
  const std::vector<uint8_t> good = Encode(MakeBatch());
  EXPECT_TRUE(DecodeTransitionBatch(good.data(), good.size(), kRun, kDims, nullptr).ok());
  EXPECT_FALSE(DecodeTransitionBatch(good.data(), 3, kRun, kDims, nullptr).ok());
}

// ---- helpers

TEST(Crc32, KnownVectors) {
  const char* check = "123456789";
  EXPECT_EQ(Crc32(reinterpret_cast<const uint8_t*>(check), 9), 0xCBF43926u);
  EXPECT_EQ(Crc32(nullptr, 0), 0u);
  const char* fox = "The quick brown fox jumps over the lazy dog";
  EXPECT_EQ(Crc32(reinterpret_cast<const uint8_t*>(fox), std::strlen(fox)), 0x414FA339u);
}

TEST(StampHeader, SetsEveryHeaderField) {
  lcmt_robot_estop m;
  const int64_t before = WallClockMicros();
  StampHeader(Identity{"run-9", "me"}, &m);
  EXPECT_GE(m.utime, before);
  EXPECT_LE(m.utime, WallClockMicros());
  EXPECT_GT(m.utime, int64_t{1600000000} * 1000000);  // a wall clock in us, not a monotonic one
  EXPECT_EQ(m.schema_version, kSchemaVersion);
  EXPECT_EQ(m.run_id, "run-9");
  EXPECT_EQ(m.sender, "me");
}

}  // namespace
}  // namespace tdm::wire
