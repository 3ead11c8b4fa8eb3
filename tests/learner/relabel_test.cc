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

// Transition `global`'s stored future indices under `run_seed`, sorted.
std::vector<int> StoredSet(uint64_t run_seed, int64_t global, int t, int length, int stored) {
  std::vector<int> set;
  for (int which = 0; which < StoredGoalCount(t, length, stored); ++which)
    set.push_back(StoredFutureGoalIndex(run_seed, global, t, length, stored, which));
  std::sort(set.begin(), set.end());
  return set;
}

TEST(Relabel, StoredGoalsAreADistinctSetOfTheFuture) {
  const int length = 100, stored = 4;
  for (int64_t global : {0, 7, 12345, 987654321}) {
    for (int t = 0; t < length; ++t) {
      const std::vector<int> set = StoredSet(1, global, t, length, stored);
      const int m = std::min(stored, length - t);
      ASSERT_EQ(static_cast<int>(set.size()), m);
      EXPECT_GE(set.front(), t + 1) << "s_{t+1} at the earliest";
      EXPECT_LE(set.back(), length) << "the episode's last state at the latest";
      EXPECT_EQ(std::set<int>(set.begin(), set.end()).size(), set.size()) << "distinct";
    }
  }
  // near the end a transition keeps all of its futures: the last one its one, the one before both
  EXPECT_EQ(StoredSet(1, 3, length - 1, length, stored), (std::vector<int>{length}));
  EXPECT_EQ(StoredSet(1, 3, length - 2, length, stored), (std::vector<int>{length - 1, length}));
  EXPECT_EQ(StoredSet(1, 3, length - 4, length, stored),
            (std::vector<int>{length - 3, length - 2, length - 1, length}));
}

TEST(Relabel, StoredGoalSetsAreUniformOverTheFuture) {
  // over many transitions (global indices), every future offset and every pair of offsets is
  // stored equally often: Floyd's sampling gives every 4-subset the same chance
  const int length = 20, t = 4, stored = 4, futures = length - t;
  std::vector<int> counts(futures, 0);
  std::vector<std::vector<int>> pairs(futures, std::vector<int>(futures, 0));
  const int n = 40000;
  for (int64_t global = 0; global < n; ++global) {
    const std::vector<int> set = StoredSet(9, global, t, length, stored);
    for (size_t a = 0; a < set.size(); ++a) {
      counts[set[a] - t - 1]++;
      for (size_t b = a + 1; b < set.size(); ++b) pairs[set[a] - t - 1][set[b] - t - 1]++;
    }
  }
  for (int c : counts) EXPECT_NEAR(c, n * stored / futures, 0.04 * n * stored / futures);  // 4% tolerance
  const double per_pair = n * 6.0 / (futures * (futures - 1) / 2.0);                       // C(4,2) pairs of C(16,2)
  for (int a = 0; a < futures; ++a)
    for (int b = a + 1; b < futures; ++b) EXPECT_NEAR(pairs[a][b], per_pair, 0.12 * per_pair) << a << "," << b;
}

TEST(Relabel, StoredGoalSetsDifferBetweenTransitionsAndBetweenRunSeeds) {
  const int length = 50, t = 10, stored = 4;
  std::set<std::vector<int>> across_transitions;
  int same_across_seeds = 0;
  for (int64_t global = 0; global < 100; ++global) {
    across_transitions.insert(StoredSet(1, global, t, length, stored));
    same_across_seeds += StoredSet(1, global, t, length, stored) == StoredSet(2, global, t, length, stored);
  }
  EXPECT_GT(across_transitions.size(), 95u);
  EXPECT_LT(same_across_seeds, 3) << "another seed draws other sets (C(40,4) = 91390 of them)";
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
    ASSERT_TRUE(SampleBatch(replay_, config, 0, 128, rng, &batch, &provenance).ok());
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

// relabel.tau_from_goal_offset: a future-goal row may take its goal's own offset from s' as its
// tau (capped at tau_max), so the goal is where the episode was tau steps on; rollout rows, and
// the other future rows, keep tau ~ U{0..tau_max}. 0 leaves every draw as it was.
TEST_F(RelabelBatch, TauFromTheGoalsOffsetOnTheShareAsked) {
  common::RelabelConfig config;  // future, 25% rollout
  config.tau_max = 10;
  for (const double share : {1.0, 0.5}) {
    SCOPED_TRACE(share);
    config.tau_from_goal_offset = share;
    common::Rng rng(8);
    Batch batch;
    std::vector<GoalProvenance> provenance;
    int future = 0, matched = 0, capped = 0;
    for (int round = 0; round < 100; ++round) {
      ASSERT_TRUE(SampleBatch(replay_, config, 0, 128, rng, &batch, &provenance).ok());
      for (int row = 0; row < 128; ++row) {
        const GoalProvenance& p = provenance[row];
        const int tau = static_cast<int>(batch.tau[row]);
        ASSERT_GE(tau, 0);
        ASSERT_LE(tau, config.tau_max);
        if (p.goal_source < 0) continue;
        ++future;
        const int64_t offset = p.goal_source - p.transition;
        if (tau == std::min<int64_t>(config.tau_max, offset)) ++matched;
        if (offset > config.tau_max) capped += tau == config.tau_max;
      }
    }
    ASSERT_EQ(future, 100 * 96);
    if (share == 1.0) {
      EXPECT_EQ(matched, future);
      EXPECT_GT(capped, 0);  // goals further than tau_max stay at tau_max
    } else {
      // half take the offset; the other half match it by chance 1 time in 11
      const double expected = future * (0.5 + 0.5 / 11.0);
      EXPECT_NEAR(matched, expected, 0.05 * expected);  // fixed seed, 5% tolerance
    }
  }
  // 0 draws exactly what the paper's sampling draws
  config.tau_from_goal_offset = 0.0;
  common::RelabelConfig plain;
  plain.tau_max = 10;
  common::Rng a(3), b(3);
  Batch with_field, without;
  ASSERT_TRUE(SampleBatch(replay_, config, 0, 128, a, &with_field).ok());
  ASSERT_TRUE(SampleBatch(replay_, plain, 0, 128, b, &without).ok());
  EXPECT_EQ(with_field.tau, without.tau);
  EXPECT_EQ(with_field.goal, without.goal);
}

TEST_F(RelabelBatch, QuarterOfRowsKeepTheRolloutGoal) {
  common::RelabelConfig config;
  common::Rng rng(5);
  Batch batch;
  int rollout = 0, total = 0;
  for (int round = 0; round < 50; ++round) {
    ASSERT_TRUE(SampleBatch(replay_, config, 0, 128, rng, &batch).ok());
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
    ASSERT_TRUE(SampleBatch(replay_, config, 0, 128, rng, &batch, &provenance).ok());
    for (const auto& p : provenance) {
      if (p.goal_source < 0) continue;
      EXPECT_GE(p.goal_source, replay_.oldest());
      if (p.goal_source < p.transition) ++past;
    }
  }
  EXPECT_GT(past, 0);  // unlike the future strategy, the past is allowed here
}

TEST_F(RelabelBatch, StoredStrategyDrawsOnlyEachTransitionsFewFutureGoals) {
  constexpr uint64_t kRunSeed = 77;
  common::RelabelConfig config;
  config.strategy = common::GoalStrategy::kStored;
  config.stored_goals = 4;
  common::Rng rng(8);
  Batch batch;
  std::vector<GoalProvenance> provenance;
  std::map<int64_t, std::set<int64_t>> goals_of;  // transition -> the goal sources seen
  for (int round = 0; round < 400; ++round) {
    ASSERT_TRUE(SampleBatch(replay_, config, kRunSeed, 128, rng, &batch, &provenance).ok());
    for (int row = 0; row < 128; ++row) {
      const GoalProvenance& p = provenance[row];
      if (p.goal_source < 0) continue;
      EXPECT_GE(p.goal_source, p.transition);  // s_{t+1} at the earliest
      EXPECT_LE(p.goal_source, replay_.episode_end(p.transition));
      EXPECT_EQ(batch.goal.col(row), replay_.next_achieved_goal(p.goal_source));
      // the goal is one of the transition's stored set: s_k, the next observation of k - 1
      const int64_t start = replay_.episode_start(p.transition);
      const int length = static_cast<int>(replay_.episode_end(p.transition) - start + 1);
      const std::vector<int> set = StoredSet(kRunSeed, p.transition, static_cast<int>(p.transition - start), length, 4);
      EXPECT_NE(std::find(set.begin(), set.end(), static_cast<int>(p.goal_source - start + 1)), set.end())
          << "transition " << p.transition << " drew goal source " << p.goal_source;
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

TEST_F(RelabelBatch, StoredStrategyRefusesAStoredGoalsOutOfRange) {
  common::RelabelConfig config;
  config.strategy = common::GoalStrategy::kStored;
  config.stored_goals = 0;  // a config that skipped validation
  common::Rng rng(8);
  Batch batch;
  const Status status = SampleBatch(replay_, config, 1, 16, rng, &batch);
  EXPECT_EQ(status.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(status.message().find("relabel.stored_goals 0 (expected in [1, 64])"), std::string::npos)
      << status.ToString();
}

TEST_F(RelabelBatch, BatchCarriesTheTransitionItNames) {
  common::RelabelConfig config;
  config.tau_max = 3;
  common::Rng rng(7);
  Batch batch;
  std::vector<GoalProvenance> provenance;
  ASSERT_TRUE(SampleBatch(replay_, config, 0, 64, rng, &batch, &provenance).ok());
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
  EXPECT_EQ(SampleBatch(replay, common::RelabelConfig{}, 0, 8, rng, &batch).code(), StatusCode::kFailedPrecondition);
}

}  // namespace
}  // namespace tdm::learner
