#include "learner/rate_limiter.h"

#include <gtest/gtest.h>

namespace tdm::learner {
namespace {

RateLimiterOptions Options(int updates_per_env_step, int64_t step_slack, int64_t env_steps, int64_t min_replay_size) {
  RateLimiterOptions options;
  options.updates_per_env_step = updates_per_env_step;
  options.step_slack = step_slack;
  options.env_steps = env_steps;
  options.min_replay_size = min_replay_size;
  return options;
}

// I = 5, slack 25, a 1000-step run, updates from 100 stored transitions on
RateLimiter Limiter() {
  auto limiter = RateLimiter::Create(Options(5, 25, 1000, 100));
  EXPECT_TRUE(limiter.ok()) << limiter.status().ToString();
  return *limiter;
}

TEST(RateLimiter, WarmUpFillsTheReplayWithoutUpdates) {
  RateLimiter limiter = Limiter();
  // nothing stored: the actors may take one slack's worth of steps, and no update is due
  EXPECT_FALSE(limiter.trainable());
  EXPECT_EQ(limiter.StepBudget(0), 25);
  EXPECT_EQ(limiter.TargetUpdates(), 0);
  // 75 stored: still under the 100 the first batch needs; the budget follows the data
  limiter.OnStored(75, 75);
  EXPECT_EQ(limiter.StepBudget(0), 100);
  EXPECT_EQ(limiter.TargetUpdates(), 0);
}

TEST(RateLimiter, UpdatesFollowStoredStepsAtTheRatio) {
  RateLimiter limiter = Limiter();
  // the replay reaches 100 at 100 stored steps: the warm-up ends there, owing nothing
  limiter.OnStored(100, 100);
  EXPECT_TRUE(limiter.trainable());
  EXPECT_EQ(limiter.TargetUpdates(), 0);
  // 20 more steps stored: 5 updates each are due
  limiter.OnStored(120, 120);
  EXPECT_EQ(limiter.TargetUpdates(), 100);
  // an evaluation point at 110 steps needs only the updates for the data up to it
  EXPECT_EQ(limiter.UpdatesDueAt(110), 50);
  EXPECT_EQ(limiter.UpdatesDueAt(50), 0);
}

TEST(RateLimiter, ActorsRunAtMostTheSlackAheadOfTheUpdates) {
  RateLimiter limiter = Limiter();
  limiter.OnStored(100, 100);
  limiter.OnStored(300, 300);  // the actors were fast: 1000 updates are owed
  // with no update done the actors may not go past the warm-up plus the slack
  EXPECT_EQ(limiter.StepBudget(0), 125);
  // each 5 updates buy one step; a partial step buys nothing
  EXPECT_EQ(limiter.StepBudget(4), 125);
  EXPECT_EQ(limiter.StepBudget(5), 126);
  EXPECT_EQ(limiter.StepBudget(1000), 325);
  // 10 steps of an episode still arriving (its last batch lost, say) are room, not debt:
  // the actor may start its next episode, whose first batch shows the learner the gap
  EXPECT_EQ(limiter.StepBudget(0, 10), 135);
}

TEST(RateLimiter, TheBudgetNeverPassesTheRun) {
  RateLimiter limiter = Limiter();
  limiter.OnStored(100, 100);
  limiter.OnStored(990, 990);
  EXPECT_EQ(limiter.StepBudget(1'000'000), 1000);
  // steps held in episodes that may never end (a key holder's) do not use the run up: the
  // actors' accounting counts them, so the cap moves with them
  EXPECT_EQ(limiter.StepBudget(1'000'000, 300), 1300);
  EXPECT_FALSE(limiter.Finished(1'000'000));  // the run's steps are not all stored yet
  limiter.OnStored(1010, 1010);               // episodes started under the budget finish past it
  EXPECT_EQ(limiter.TargetUpdates(), 5 * 910);
  EXPECT_FALSE(limiter.Finished(5 * 910 - 1));
  EXPECT_TRUE(limiter.Finished(5 * 910));
}

TEST(RateLimiter, StepsThatWereNotStoredBuyNothing) {
  RateLimiter limiter = Limiter();
  limiter.OnStored(100, 100);
  // 20 steps of an episode arrive (held), then it is thrown away (cut by an actor restart):
  // while held they made room; once gone the budget is where it was, nothing is owed for
  // them, and the actors may take those steps again
  EXPECT_EQ(limiter.StepBudget(0, 20), 145);
  EXPECT_EQ(limiter.StepBudget(0, 0), 125);
  EXPECT_EQ(limiter.TargetUpdates(), 0);
  EXPECT_FALSE(limiter.Finished(0));
}

TEST(RateLimiter, AResumedRunOwesNothingForItsRestoredData) {
  RateLimiter limiter = Limiter();
  // 600 steps and 2500 updates before the restart, the snapshot restored 600 transitions
  limiter.Resume(600, 2500, 600);
  EXPECT_TRUE(limiter.trainable());
  EXPECT_EQ(limiter.TargetUpdates(), 2500);
  EXPECT_EQ(limiter.StepBudget(2500), 625);
  limiter.OnStored(610, 610);
  EXPECT_EQ(limiter.TargetUpdates(), 2550);
  // without a snapshot the replay is empty: a new warm-up, and the old updates still count
  RateLimiter cold = Limiter();
  cold.Resume(600, 2500, 0);
  EXPECT_FALSE(cold.trainable());
  EXPECT_EQ(cold.TargetUpdates(), 2500);
  EXPECT_EQ(cold.StepBudget(2500), 625);
  cold.OnStored(700, 100);
  EXPECT_TRUE(cold.trainable());
  cold.OnStored(710, 110);
  EXPECT_EQ(cold.TargetUpdates(), 2550);
}

TEST(RateLimiter, OptionsOutOfRangeAreNamed) {
  auto message = [](const RateLimiterOptions& options) { return RateLimiter::Create(options).status().message(); };
  EXPECT_NE(message(Options(0, 25, 1000, 100)).find("updates_per_env_step: 0 (expected >= 1)"), std::string::npos);
  EXPECT_NE(message(Options(5, -1, 1000, 100)).find("step_slack: -1"), std::string::npos);
  EXPECT_NE(message(Options(5, 25, 0, 100)).find("run.env_steps: 0"), std::string::npos);
  EXPECT_NE(message(Options(5, 25, 1000, 0)).find("min_replay_size: 0"), std::string::npos);
  EXPECT_TRUE(RateLimiter::Create(Options(5, 0, 1000, 100)).ok());
}

}  // namespace
}  // namespace tdm::learner
