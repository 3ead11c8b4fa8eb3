#include "learner/run/replay_snapshot.h"

#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include <gtest/gtest.h>

#include "../test_util.h"
#include "lcmtypes/codec.h"

namespace tdm::learner {
namespace {

using testing::CountingEpisode;
using testing::SmallSpec;

class ReplaySnapshot : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = (std::filesystem::temp_directory_path() / ("tdm_replay_" + std::to_string(::getpid()))).string();
  }
  void TearDown() override { std::filesystem::remove(path_); }
  std::string path_;
};

TEST_F(ReplaySnapshot, RoundTripKeepsTransitionsEpisodeBoundsAndTheRing) {
  const auto spec = SmallSpec();
  ReplayBuffer a(spec, 50);
  for (int i = 0; i < 6; ++i) ASSERT_TRUE(a.AddEpisode(CountingEpisode(spec, i, 12, 100.0 * i, i == 3)).ok());
  ASSERT_EQ(a.size(), 50);  // 72 inserted into 50: the ring wrapped
  ASSERT_TRUE(WriteReplaySnapshot(path_, a).ok());
  EXPECT_FALSE(std::filesystem::exists(path_ + ".tmp"));

  ReplayBuffer b(spec, 50);
  ASSERT_TRUE(ReadReplaySnapshot(path_, &b).ok());
  EXPECT_EQ(b.size(), a.size());
  EXPECT_EQ(b.total_inserted(), a.total_inserted());
  EXPECT_EQ(b.episodes_inserted(), a.episodes_inserted());
  for (int64_t g = a.oldest(); g < a.total_inserted(); ++g) {
    EXPECT_EQ(b.observation(g), a.observation(g));
    EXPECT_EQ(b.next_achieved_goal(g), a.next_achieved_goal(g));
    EXPECT_EQ(b.rollout_goal(g), a.rollout_goal(g));
    EXPECT_EQ(b.terminated(g), a.terminated(g));
    EXPECT_EQ(b.episode_start(g), a.episode_start(g));
    EXPECT_EQ(b.episode_end(g), a.episode_end(g));
  }
  // and it keeps working as a ring afterwards
  ASSERT_TRUE(b.AddEpisode(CountingEpisode(spec, 7, 5, 900.0)).ok());
  EXPECT_EQ(b.total_inserted(), 77);
}

TEST_F(ReplaySnapshot, CorruptedTruncatedOrMismatchedFilesAreRefusedAndChangeNothing) {
  const auto spec = SmallSpec();
  ReplayBuffer a(spec, 50);
  ASSERT_TRUE(a.AddEpisode(CountingEpisode(spec, 0, 10, 1.0)).ok());
  ASSERT_TRUE(WriteReplaySnapshot(path_, a).ok());
  std::string bytes;
  {
    std::ifstream in(path_, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  }
  ReplayBuffer b(spec, 50);
  ASSERT_TRUE(b.AddEpisode(CountingEpisode(spec, 0, 3, 5.0)).ok());

  std::string flipped = bytes;
  flipped[100] ^= 0x20;
  std::ofstream(path_, std::ios::binary | std::ios::trunc) << flipped;
  EXPECT_EQ(ReadReplaySnapshot(path_, &b).code(), StatusCode::kDataLoss);
  std::ofstream(path_, std::ios::binary | std::ios::trunc) << bytes.substr(0, bytes.size() / 2);
  EXPECT_EQ(ReadReplaySnapshot(path_, &b).code(), StatusCode::kDataLoss);
  EXPECT_EQ(b.size(), 3);  // unchanged

  std::ofstream(path_, std::ios::binary | std::ios::trunc) << bytes;
  common::EnvSpec other = spec;
  other.observation_dim = 4;
  other.goal.indices = {0, 3};
  ReplayBuffer c(other, 50);
  Status s = ReadReplaySnapshot(path_, &c);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("obs 3"), std::string::npos) << s.message();
  ReplayBuffer small(spec, 5);
  EXPECT_EQ(ReadReplaySnapshot(path_, &small).code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(ReadReplaySnapshot(path_ + ".missing", &b).code(), StatusCode::kNotFound);

  // a NaN written with a valid checksum (a crafted file, or a buggy writer): refused as the
  // replay itself refuses one, naming the transition, and nothing changes
  const float first = a.observation(0)[0];
  const size_t at = bytes.find(std::string(reinterpret_cast<const char*>(&first), sizeof first), 8);
  ASSERT_NE(at, std::string::npos);
  std::string poisoned = bytes;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  poisoned.replace(at, sizeof nan, reinterpret_cast<const char*>(&nan), sizeof nan);
  const uint32_t crc = wire::Crc32(reinterpret_cast<const uint8_t*>(poisoned.data()), poisoned.size() - 4);
  poisoned.replace(poisoned.size() - 4, 4, reinterpret_cast<const char*>(&crc), 4);
  std::ofstream(path_, std::ios::binary | std::ios::trunc) << poisoned;
  s = ReadReplaySnapshot(path_, &b);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument) << s.ToString();
  EXPECT_NE(s.message().find("transition 0 observation: a non-finite value"), std::string::npos) << s.message();
  EXPECT_EQ(b.size(), 3);
}

}  // namespace
}  // namespace tdm::learner
