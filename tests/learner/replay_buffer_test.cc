#include "learner/replay_buffer.h"

#include <cmath>

#include <gtest/gtest.h>

#include "test_util.h"

namespace tdm::learner {
namespace {

using testing::CountingEpisode;
using testing::SmallSpec;

TEST(ReplayBuffer, StoresTransitionsWithEpisodeBounds) {
  const auto spec = SmallSpec();
  ReplayBuffer replay(spec, 10);
  ASSERT_TRUE(replay.AddEpisode(CountingEpisode(spec, 0, 4, 0.0)).ok());
  ASSERT_TRUE(replay.AddEpisode(CountingEpisode(spec, 1, 3, 100.0, /*terminated=*/true)).ok());
  EXPECT_EQ(replay.size(), 7);
  EXPECT_EQ(replay.episode_start(2), 0);
  EXPECT_EQ(replay.episode_end(2), 3);
  EXPECT_EQ(replay.episode_start(5), 4);
  EXPECT_EQ(replay.episode_end(5), 6);
  // s' of transition t is s_{t+1}; G(s') picks obs dims {0, 2}
  EXPECT_EQ(replay.next_observation(1)[0], 2.0f);
  EXPECT_EQ(replay.next_achieved_goal(5)[1], 102.0f);
  // only the last transition of a terminated episode is terminal; a truncated one has none
  for (int64_t g = 0; g < 7; ++g) EXPECT_EQ(replay.terminated(g), g == 6) << g;
}

TEST(ReplayBuffer, RingOverwritesTheOldestFirst) {
  const auto spec = SmallSpec();
  ReplayBuffer replay(spec, 10);
  for (int i = 0; i < 4; ++i) ASSERT_TRUE(replay.AddEpisode(CountingEpisode(spec, i, 4, 10.0 * i)).ok());
  EXPECT_EQ(replay.size(), 10);
  EXPECT_EQ(replay.total_inserted(), 16);
  EXPECT_EQ(replay.oldest(), 6);
  EXPECT_EQ(replay.observation(15)[0], 33.0f);  // episode 3, t = 3
}

TEST(ReplayBuffer, RejectsBadEpisodesAndStoresNothing) {
  const auto spec = SmallSpec();
  ReplayBuffer replay(spec, 10);
  auto bad_dim = CountingEpisode(spec, 0, 3, 0.0);
  bad_dim.observations.conservativeResize(4, Eigen::NoChange);
  Status s = replay.AddEpisode(bad_dim);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("observations are 4x4, expected 3x4"), std::string::npos) << s.message();

  auto nan = CountingEpisode(spec, 1, 3, 0.0);
  nan.actions(1, 2) = std::nan("");
  EXPECT_NE(replay.AddEpisode(nan).message().find("non-finite"), std::string::npos);

  EXPECT_FALSE(replay.AddEpisode(CountingEpisode(spec, 2, 0, 0.0)).ok());   // empty
  EXPECT_FALSE(replay.AddEpisode(CountingEpisode(spec, 3, 11, 0.0)).ok());  // longer than capacity
  auto bad_goal = CountingEpisode(spec, 4, 2, 0.0);
  bad_goal.goal.resize(5);
  EXPECT_NE(replay.AddEpisode(bad_goal).message().find("goal_dim is 5, expected 2"), std::string::npos);
  EXPECT_EQ(replay.size(), 0);
  EXPECT_EQ(replay.total_inserted(), 0);
}

}  // namespace
}  // namespace tdm::learner
