#include "learner/relabel.h"

#include <algorithm>
#include <map>
#include <set>
#include <vector>

#include <gtest/gtest.h>

#include "test_util.h"

namespace tdm::learner {
namespace {

using testing::CountingEpisode;
using testing::SmallSpec;

TEST(Relabel, FutureGoalIndexCoversExactlyTheFuture) {
  common::Rng rng(1);
  const int length = 6;
  for (int t = 0; t < length; ++t) {
    std::map<int, int> seen;
    for (int i = 0; i < 2000; ++i) seen[SampleFutureGoalIndex(t, length, rng)]++;
    EXPECT_EQ(seen.begin()->first, t + 1) << "t=" << t;    // s_{t+1} can be picked
    EXPECT_EQ(seen.rbegin()->first, length) << "t=" << t;  // ... up to the last state
    EXPECT_EQ(static_cast<int>(seen.size()), length - t);  // and nothing else
  }
}

TEST(Relabel, EpisodeOfLengthOneAlwaysPicksItsOnlyNextState) {
  common::Rng rng(2);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(SampleFutureGoalIndex(0, 1, rng), 1);
}

TEST(Relabel, StoredGoalsAreAFixedDistinctSetOfTheFuture) {
  const int length = 100, stored = 4;
  for (int64_t global : {0, 7, 12345, 987654321}) {
    for (int t = 0; t < length; ++t) {
      const int m = std::min(stored, length - t);
      std::set<int> set;
      for (int which = 0; which < m; ++which) {
        const int k = StoredFutureGoalIndex(global, t, length, stored, which);
        EXPECT_GE(k, t + 1);
        EXPECT_LE(k, length);
        set.insert(k);
        // the same transition always has the same goals
        EXPECT_EQ(StoredFutureGoalIndex(global, t, length, stored, which), k);
      }
      EXPECT_EQ(static_cast<int>(set.size()), m) << "distinct, and all futures when fewer than 4 remain";
    }
  }
  // near the end: the last transition keeps its one future, the one before both of its two
  EXPECT_EQ(StoredFutureGoalIndex(3, length - 1, length, stored, 0), length);
  std::set<int> last_two{StoredFutureGoalIndex(3, length - 2, length, stored, 0),
                         StoredFutureGoalIndex(3, length - 2, length, stored, 1)};
  EXPECT_EQ(last_two, (std::set<int>{length - 1, length}));
}

TEST(Relabel, StoredGoalSetsAreUniformOverTheFuture) {
  // over many transitions (global indices), each future offset is stored equally often
  const int length = 20, t = 4, stored = 4, futures = length - t;
  std::vector<int> counts(futures, 0);
  const int n = 40000;
  for (int64_t global = 0; global < n; ++global) {
    for (int which = 0; which < stored; ++which)
      counts[StoredFutureGoalIndex(global, t, length, stored, which) - t - 1]++;
  }
  for (int c : counts) EXPECT_NEAR(c, n * stored / futures, 0.04 * n * stored / futures);  // 4% tolerance
  // and a transition's set is not the same for all transitions
  std::set<std::vector<int>> sets;
  for (int64_t global = 0; global < 50; ++global) {
    std::vector<int> set;
    for (int which = 0; which < stored; ++which) set.push_back(StoredFutureGoalIndex(global, t, length, stored, which));
    std::sort(set.begin(), set.end());
    sets.insert(set);
  }
  EXPECT_GT(sets.size(), 40u);
}

TEST(Relabel, TauIsUniformOverZeroToTauMax) {
  common::Rng rng(3);
  std::vector<int> counts(6, 0);
  const int n = 60000;
  for (int i = 0; i < n; ++i) counts[SampleTau(5, rng)]++;
  for (int c : counts) EXPECT_NEAR(c, n / 6, 0.05 * n / 6);  // fixed seed, 5% tolerance
}

class RelabelBatch : public ::testing::Test {
 protected:
  RelabelBatch() : spec_(SmallSpec()), replay_(spec_, 100) {
    // 7 episodes of varied lengths, 140 transitions into a ring of 100: the oldest are overwritten
    int64_t id = 0;
    for (int length : {30, 1, 17, 25, 9, 40, 18}) {
      EXPECT_TRUE(replay_.AddEpisode(CountingEpisode(spec_, id, length, 1000.0 * (id + 1))).ok());
      ++id;
    }
  }
  common::EnvSpec spec_;
  ReplayBuffer replay_;
};

TEST_F(RelabelBatch, FutureGoalsComeFromTheSameEpisodeAndNeverThePast) {
  common::RelabelConfig config;  // future, 25% rollout, tau_max 15
  common::Rng rng(4);
  Batch batch;
  std::vector<GoalProvenance> provenance;
  EXPECT_EQ(replay_.size(), 100);
  int future_rows = 0;
  for (int round = 0; round < 200; ++round) {
    ASSERT_TRUE(SampleBatch(replay_, config, 128, rng, &batch, &provenance).ok());
    for (int row = 0; row < 128; ++row) {
      const GoalProvenance& p = provenance[row];
      ASSERT_GE(p.transition, replay_.oldest());
      ASSERT_LT(p.transition, replay_.total_inserted());
      if (p.goal_source < 0) continue;
      ++future_rows;
      EXPECT_GE(p.goal_source, p.transition);  // s_{t+1} at the earliest
      EXPECT_LE(p.goal_source, replay_.episode_end(p.transition));
      EXPECT_EQ(replay_.episode_start(p.goal_source), replay_.episode_start(p.transition));
      // the value itself: counting episodes make s_k = base + k, so the goal is after s_t
      EXPECT_GT(batch.goal(0, row), batch.observation(0, row));
      EXPECT_LE(batch.goal(0, row) - batch.observation(0, row), 40.0f);
    }
  }
  EXPECT_EQ(future_rows, 200 * 96);
}

TEST_F(RelabelBatch, QuarterOfRowsKeepTheRolloutGoal) {
  common::RelabelConfig config;
  common::Rng rng(5);
  Batch batch;
  int rollout = 0, total = 0;
  for (int round = 0; round < 50; ++round) {
    ASSERT_TRUE(SampleBatch(replay_, config, 128, rng, &batch).ok());
    for (int row = 0; row < 128; ++row, ++total) {
      // rollout goals are negative in counting episodes, achieved states positive
      if (batch.goal(0, row) < 0) ++rollout;
    }
  }
  EXPECT_NEAR(static_cast<double>(rollout) / total, 0.25, 0.01);  // fixed seed, 1% tolerance
}

TEST_F(RelabelBatch, BufferStrategyDrawsAnyStoredState) {
  common::RelabelConfig config;
  config.strategy = common::GoalStrategy::kBuffer;
  common::Rng rng(6);
  Batch batch;
  std::vector<GoalProvenance> provenance;
  int past = 0;
  for (int round = 0; round < 20; ++round) {
    ASSERT_TRUE(SampleBatch(replay_, config, 128, rng, &batch, &provenance).ok());
    for (const auto& p : provenance) {
      if (p.goal_source < 0) continue;
      EXPECT_GE(p.goal_source, replay_.oldest());
      if (p.goal_source < p.transition) ++past;
    }
  }
  EXPECT_GT(past, 0);  // unlike the future strategy, the past is allowed here
}

TEST_F(RelabelBatch, StoredStrategyDrawsOnlyEachTransitionsFewFutureGoals) {
  common::RelabelConfig config;
  config.strategy = common::GoalStrategy::kStored;
  config.stored_goals = 4;
  common::Rng rng(8);
  Batch batch;
  std::vector<GoalProvenance> provenance;
  std::map<int64_t, std::set<int64_t>> goals_of;  // transition -> the goal sources seen
  for (int round = 0; round < 400; ++round) {
    ASSERT_TRUE(SampleBatch(replay_, config, 128, rng, &batch, &provenance).ok());
    for (int row = 0; row < 128; ++row) {
      const GoalProvenance& p = provenance[row];
      if (p.goal_source < 0) continue;
      EXPECT_GE(p.goal_source, p.transition);  // s_{t+1} at the earliest
      EXPECT_LE(p.goal_source, replay_.episode_end(p.transition));
      EXPECT_EQ(batch.goal.col(row), replay_.next_achieved_goal(p.goal_source));
      goals_of[p.transition].insert(p.goal_source);
    }
  }
  int full = 0;
  for (const auto& [t, sources] : goals_of) {
    const int64_t futures = replay_.episode_end(t) - t + 1;
    EXPECT_LE(static_cast<int64_t>(sources.size()), std::min<int64_t>(4, futures)) << "transition " << t;
    full += static_cast<int64_t>(sources.size()) == std::min<int64_t>(4, futures);
  }
  // ~384 draws of each of the 100 transitions: every one shows its whole set
  EXPECT_EQ(full, static_cast<int>(goals_of.size()));
  EXPECT_EQ(goals_of.size(), 100u);
}

TEST_F(RelabelBatch, BatchCarriesTheTransitionItNames) {
  common::RelabelConfig config;
  config.tau_max = 3;
  common::Rng rng(7);
  Batch batch;
  std::vector<GoalProvenance> provenance;
  ASSERT_TRUE(SampleBatch(replay_, config, 64, rng, &batch, &provenance).ok());
  for (int row = 0; row < 64; ++row) {
    const int64_t t = provenance[row].transition;
    EXPECT_EQ(batch.observation.col(row), replay_.observation(t));
    EXPECT_EQ(batch.next_observation(0, row), batch.observation(0, row) + 1.0f);
    EXPECT_GE(batch.tau[row], 0.0f);
    EXPECT_LE(batch.tau[row], 3.0f);
  }
}

TEST(Relabel, EmptyBufferIsAFailedPrecondition) {
  const auto spec = SmallSpec();
  ReplayBuffer replay(spec, 10);
  common::Rng rng(0);
  Batch batch;
  EXPECT_EQ(SampleBatch(replay, common::RelabelConfig{}, 8, rng, &batch).code(), StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace tdm::learner
