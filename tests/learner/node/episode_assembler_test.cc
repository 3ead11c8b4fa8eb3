#include "learner/node/episode_assembler.h"

#include <gtest/gtest.h>

#include "../test_util.h"

namespace tdm::learner {
namespace {

constexpr char kChannel[] = "TDM_TRANSITIONS";
constexpr int64_t kLearner = 1000;  // the learner's incarnation; actors below it were running before

// SmallSpec with a 4-step horizon and bounds of 10 on every observation dim.
common::EnvSpec Spec() {
  common::EnvSpec spec = testing::SmallSpec();
  spec.horizon = 4;
  spec.observation_bound = {10, 10, 10};
  return spec;
}

// Steps [first, first + n) of `episode` of actor `actor`, the last one ending the episode when
// `ends`; observation s_t = (t, t, t).
lcmt_transition_batch Batch(int actor, int64_t incarnation, int64_t seq, int64_t episode, int first, int n, bool ends) {
  lcmt_transition_batch b{};
  b.actor_id = actor;
  b.incarnation = incarnation;
  b.seq = seq;
  b.num_transitions = n;
  for (int i = 0; i < n; ++i) {
    const float t = static_cast<float>(first + i);
    b.episode_id.push_back(episode);
    b.step_index.push_back(first + i);
    b.observation.push_back({t, t, t});
    b.next_observation.push_back({t + 1, t + 1, t + 1});
    b.action.push_back({0.5f, -0.5f});
    b.rollout_goal.push_back({1.0f, 2.0f});
    b.terminated.push_back(0);
    b.truncated.push_back(ends && i == n - 1);
    b.truncation_reason.push_back(ends && i == n - 1 ? "time_limit" : "");
  }
  return b;
}

class EpisodeAssemblerTest : public ::testing::Test {
 protected:
  EpisodeAssembler Make(EpisodeAssemblerOptions options = {}) {
    options.learner_incarnation = kLearner;
    if (!options.wall_clock_us) options.wall_clock_us = [] { return int64_t{1'000'000'000}; };
    return EpisodeAssembler(Spec(), options, &drops_, kChannel);
  }
  int64_t Drops(const char* reason) const { return drops_.Get(kChannel, reason); }
  common::DropCounters drops_;
};

TEST_F(EpisodeAssemblerTest, AnEpisodeInTwoBatchesComesOutWhole) {
  EpisodeAssembler assembler = Make();
  EXPECT_TRUE(assembler.Add(Batch(0, 2000, 0, 7, 0, 2, false), 0.0).empty());
  EXPECT_EQ(assembler.held_steps(), 2);
  auto episodes = assembler.Add(Batch(0, 2000, 1, 7, 2, 2, true), 0.1);
  ASSERT_EQ(episodes.size(), 1u);
  const common::Episode& e = episodes[0];
  EXPECT_EQ(e.id, 7);
  EXPECT_EQ(e.length(), 4);
  EXPECT_EQ(e.observations(0, 3), 3.0);
  EXPECT_EQ(e.observations(0, 4), 4.0);  // s_T is the last next_observation
  EXPECT_EQ(e.goal[1], 2.0);
  EXPECT_TRUE(e.truncated);
  EXPECT_EQ(assembler.held_steps(), 0);
  EXPECT_EQ(assembler.counters().steps_received, 4);
  EXPECT_EQ(drops_.Total(), 0) << drops_.Summary();
}

TEST_F(EpisodeAssemblerTest, AGapWaitsIsAskedForAndClosesInOrder) {
  EpisodeAssembler assembler = Make();
  // seq 0 of a new actor (started after the learner) is lost; seq 1 waits behind it
  EXPECT_TRUE(assembler.Add(Batch(0, 2000, 1, 1, 0, 4, true), 0.0).empty());
  auto ranges = assembler.ResendRanges(0.0);
  ASSERT_EQ(ranges.size(), 1u);
  EXPECT_EQ(ranges[0].first_seq, 0);
  EXPECT_EQ(ranges[0].last_seq, 0);
  // asked again only after resend_after_s
  EXPECT_TRUE(assembler.ResendRanges(0.1).empty());
  EXPECT_EQ(assembler.ResendRanges(0.3).size(), 1u);
  // the resent batch arrives: both episodes come out, oldest first
  lcmt_transition_batch resent = Batch(0, 2000, 0, 0, 0, 4, true);
  resent.resend = 1;
  auto episodes = assembler.Add(resent, 0.4);
  ASSERT_EQ(episodes.size(), 2u);
  EXPECT_EQ(episodes[0].id, 0);
  EXPECT_EQ(episodes[1].id, 1);
  EXPECT_EQ(assembler.counters().batches_recovered, 1);
  EXPECT_TRUE(assembler.ResendRanges(1.0).empty());
  EXPECT_EQ(assembler.pending_bytes(), 0u);
}

TEST_F(EpisodeAssemblerTest, AGapThatNeverClosesIsCountedLostAndTheRestGoesOn) {
  EpisodeAssembler assembler = Make();
  EXPECT_TRUE(assembler.Add(Batch(0, 2000, 0, 0, 0, 2, false), 0.0).empty());
  EXPECT_TRUE(assembler.Add(Batch(0, 2000, 2, 1, 0, 4, true), 0.0).empty());  // seq 1 lost
  EXPECT_TRUE(assembler.CheckGaps(4.9).empty());
  auto episodes = assembler.CheckGaps(5.1);
  ASSERT_EQ(episodes.size(), 1u);
  EXPECT_EQ(episodes[0].id, 1);
  EXPECT_EQ(assembler.counters().batches_lost, 1);
  EXPECT_EQ(Drops("unrecovered_batch"), 1);
  EXPECT_EQ(Drops("episode_lost_in_gap"), 1);  // episode 0's first half cannot be finished
  EXPECT_EQ(assembler.counters().transitions_dropped, 2);
}

TEST_F(EpisodeAssemblerTest, ARestartedActorsUnfinishedEpisodeIsDiscarded) {
  EpisodeAssembler assembler = Make();
  EXPECT_TRUE(assembler.Add(Batch(0, 2000, 0, 0, 0, 3, false), 0.0).empty());
  // the same actor id, a newer process: its episode 0 is a different one
  auto episodes = assembler.Add(Batch(0, 3000, 0, 0, 0, 4, true), 0.1);
  ASSERT_EQ(episodes.size(), 1u);
  EXPECT_EQ(Drops("actor_restart"), 1);
  EXPECT_EQ(assembler.counters().actor_restarts, 1);
  EXPECT_EQ(assembler.held_steps(), 0) << "the old process's unfinished episode is gone";
  // once the old process has been quiet for idle_expire_s its stream goes, and anything it
  // sends after that is stale
  EXPECT_TRUE(assembler.CheckGaps(31.0).empty());
  EXPECT_EQ(assembler.counters().streams_expired, 1);
  EXPECT_TRUE(assembler.Add(Batch(0, 2000, 1, 1, 0, 4, true), 32.0).empty());
  EXPECT_EQ(Drops("stale_incarnation"), 1);
  EXPECT_EQ(assembler.Add(Batch(0, 3000, 1, 1, 0, 4, true), 33.0).size(), 1u);
}

// A key holder claiming a newer incarnation of a live actor (a plausible one: now) used to make
// every real batch of that actor stale until it restarted. Now the live actor loses the episode
// it was in the middle of and goes on; the impostor gets a stream of its own.
TEST_F(EpisodeAssemblerTest, AnImpostorsNewerIncarnationCostsALiveActorOneEpisode) {
  EpisodeAssembler assembler = Make();
  EXPECT_EQ(assembler.Add(Batch(0, 2000, 0, 0, 0, 4, true), 0.0).size(), 1u);
  EXPECT_TRUE(assembler.Add(Batch(0, 2000, 1, 1, 0, 2, false), 0.1).empty());  // mid-episode
  EXPECT_EQ(assembler.Add(Batch(0, 5000, 0, 0, 0, 4, true), 0.2).size(), 1u);  // the impostor
  EXPECT_EQ(Drops("actor_restart"), 1);
  // the real actor's episode 1 was cut; it finishes (counted) and episode 2 is stored
  EXPECT_TRUE(assembler.Add(Batch(0, 2000, 2, 1, 2, 2, true), 0.3).empty());
  EXPECT_EQ(assembler.Add(Batch(0, 2000, 3, 2, 0, 4, true), 0.4).size(), 1u);
  EXPECT_EQ(Drops("stale_incarnation"), 0);
  // both are listed in the control message, so each process finds its own acknowledgements
  const auto states = assembler.Streams();
  ASSERT_EQ(states.size(), 2u);
  EXPECT_EQ(states[0].incarnation, 2000);
  EXPECT_EQ(states[0].next_seq, 4);
  EXPECT_EQ(states[1].incarnation, 5000);
}

TEST_F(EpisodeAssemblerTest, AnActorRunningBeforeTheLearnerIsJoinedWhereItIs) {
  EpisodeAssembler assembler = Make();
  // incarnation 500 < the learner's 1000: the learner restarted; seq 40 is no gap
  EXPECT_EQ(assembler.Add(Batch(0, 500, 40, 9, 0, 4, true), 0.0).size(), 1u);
  EXPECT_TRUE(assembler.ResendRanges(1.0).empty());
}

// A batch that claims a process started in the future, or a seq further ahead than any real
// actor can be, would latch the stream (every real batch after it stale, or a duplicate once
// the gap is given up). Both are refused before they change anything.
TEST_F(EpisodeAssemblerTest, FutureIncarnationsAndSeqJumpsDoNotLatch) {
  EpisodeAssembler assembler = Make();
  EXPECT_EQ(assembler.Add(Batch(0, 2000, 0, 0, 0, 4, true), 0.0).size(), 1u);
  // the clock reads 1e9 us: an incarnation an hour ahead is from no process running now
  EXPECT_TRUE(assembler.Add(Batch(0, 1'000'000'000 + 3'600'000'000LL, 0, 0, 0, 4, true), 0.1).empty());
  EXPECT_EQ(Drops("implausible_incarnation"), 1);
  EXPECT_EQ(assembler.counters().actor_restarts, 0);
  // seq 5000 while 1 is next: far past what pending can hold
  EXPECT_TRUE(assembler.Add(Batch(0, 2000, 5000, 9, 0, 4, true), 0.2).empty());
  EXPECT_EQ(Drops("seq_jump"), 1);
  EXPECT_TRUE(assembler.ResendRanges(1.0).empty()) << "nothing waits behind a gap";
  EXPECT_TRUE(assembler.CheckGaps(100.0).empty());
  // the real actor goes on as if nothing had come
  EXPECT_EQ(assembler.Add(Batch(0, 2000, 1, 1, 0, 4, true), 0.3).size(), 1u);
  EXPECT_EQ(Drops("duplicate") + Drops("stale_incarnation"), 0);
}

TEST_F(EpisodeAssemblerTest, AnEpisodePastTheHorizonIsCut) {
  EpisodeAssembler assembler = Make();
  // 6 steps of one episode under a 4-step horizon, never ending
  EXPECT_TRUE(assembler.Add(Batch(0, 2000, 0, 0, 0, 6, false), 0.0).empty());
  EXPECT_EQ(Drops("episode_too_long"), 1);
  EXPECT_LE(assembler.held_steps(), 4);
}

TEST_F(EpisodeAssemblerTest, AnObservationOutOfItsBoundRefusesTheWholeEpisode) {
  EpisodeAssembler assembler = Make();
  lcmt_transition_batch b = Batch(0, 2000, 0, 0, 0, 4, true);
  b.observation[2][1] = 1e30f;  // finite, and far past the bound of 10
  EXPECT_TRUE(assembler.Add(b, 0.0).empty());
  EXPECT_EQ(Drops("out_of_bounds"), 1);
  EXPECT_EQ(assembler.counters().transitions_dropped, 4);
  // a goal beyond its observation dim's bound likewise
  lcmt_transition_batch g = Batch(0, 2000, 1, 1, 0, 4, true);
  g.rollout_goal[0][0] = -11.0f;
  EXPECT_TRUE(assembler.Add(g, 0.1).empty());
  EXPECT_EQ(Drops("out_of_bounds"), 2);
  // the next good episode is stored as ever
  EXPECT_EQ(assembler.Add(Batch(0, 2000, 2, 2, 0, 4, true), 0.2).size(), 1u);
  EXPECT_EQ(assembler.counters().steps_received, 12);
  EXPECT_EQ(assembler.counters().transitions_dropped, 8);
}

TEST_F(EpisodeAssemblerTest, AMarginWidensTheBounds) {
  EpisodeAssemblerOptions options;
  options.bound_margin = 2.0;
  EpisodeAssembler assembler = Make(options);
  lcmt_transition_batch b = Batch(0, 2000, 0, 0, 0, 4, true);
  b.observation[0][0] = 19.0f;
  EXPECT_EQ(assembler.Add(b, 0.0).size(), 1u);
}

TEST_F(EpisodeAssemblerTest, StreamsAreCappedAndAnIdleOneMakesRoom) {
  EpisodeAssemblerOptions options;
  options.max_streams = 2;
  options.idle_expire_s = 30.0;
  EpisodeAssembler assembler = Make(options);
  EXPECT_EQ(assembler.Add(Batch(0, 2000, 0, 0, 0, 4, true), 0.0).size(), 1u);
  EXPECT_EQ(assembler.Add(Batch(1, 2000, 0, 0, 0, 4, true), 10.0).size(), 1u);
  // a third actor while both are recent: refused, counted
  EXPECT_TRUE(assembler.Add(Batch(2, 2000, 0, 0, 0, 4, true), 20.0).empty());
  EXPECT_EQ(Drops("too_many_actors"), 1);
  // once actor 0 has been quiet for 30 s it gives its place
  EXPECT_EQ(assembler.Add(Batch(2, 2000, 0, 0, 0, 4, true), 31.0).size(), 1u);
  EXPECT_EQ(assembler.counters().streams_expired, 1);
  EXPECT_EQ(assembler.num_streams(), 2u);
}

TEST_F(EpisodeAssemblerTest, PendingIsBoundedInBatchesAndBytes) {
  EpisodeAssemblerOptions options;
  options.max_pending_batches = 3;
  EpisodeAssembler by_count = Make(options);
  // seqs more than 3 ahead cannot wait at all (seq_jump): pending holds at most 3
  for (int seq = 1; seq <= 5; ++seq) by_count.Add(Batch(0, 2000, seq, seq, 0, 4, true), 0.0);
  EXPECT_EQ(Drops("seq_jump"), 2);
  // closing the gap drains what waited
  EXPECT_EQ(by_count.Add(Batch(0, 2000, 0, 0, 0, 4, true), 0.1).size(), 4u);

  EpisodeAssemblerOptions tight;
  tight.max_pending_bytes = 2 * BatchBytes(Batch(0, 2000, 1, 1, 0, 4, true)) + 1;
  EpisodeAssembler by_bytes = Make(tight);
  for (int seq = 1; seq <= 4; ++seq) by_bytes.Add(Batch(1, 2000, seq, seq, 0, 4, true), 0.0);
  EXPECT_EQ(Drops("pending_overflow"), 2);
  EXPECT_LE(by_bytes.pending_bytes(), tight.max_pending_bytes);
}

TEST_F(EpisodeAssemblerTest, EveryTransitionIsStoredOrCounted) {
  EpisodeAssembler assembler = Make();
  int64_t stored = 0;
  auto add = [&](lcmt_transition_batch b, double now) {
    for (const auto& e : assembler.Add(std::move(b), now)) stored += e.length();
  };
  add(Batch(0, 2000, 0, 0, 0, 4, true), 0.0);   // whole
  add(Batch(0, 2000, 1, 1, 1, 3, true), 0.0);   // starts at step 1: refused
  add(Batch(0, 2000, 2, 2, 0, 2, false), 0.0);  // half, then cut by the next episode
  add(Batch(0, 2000, 3, 3, 0, 4, true), 0.0);
  lcmt_transition_batch skip = Batch(0, 2000, 4, 4, 0, 3, true);
  skip.step_index[1] = 2;  // out of order
  add(skip, 0.0);
  EXPECT_EQ(assembler.counters().steps_received,
            stored + assembler.counters().transitions_dropped + assembler.held_steps());
  EXPECT_EQ(stored, 8);
  EXPECT_GT(Drops("episode_start_missing"), 0);
  EXPECT_EQ(Drops("episode_incomplete"), 1);
  EXPECT_EQ(Drops("episode_out_of_order"), 1);
}

}  // namespace
}  // namespace tdm::learner
