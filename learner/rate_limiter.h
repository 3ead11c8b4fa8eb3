#pragma once
// RateLimiter: how many updates are due and how far the actors may step, from counts alone
// (Reverb's SampleToInsertRatio, for one learner and a fixed ratio I).
//
//  - Updates: I per env step stored since the replay first held a batch. The steps stored
//    before that point are the warm-up; they get no updates of their own, as in tdm-train.
//  - Budget: the run-wide env steps the actors may have taken. It is the steps the updates
//    done so far have paid for plus `step_slack`, never more than the run's budget, plus
//    those of episodes still arriving (held). Actors stop starting episodes at
//    it, so they run at most step_slack (and the episodes already started) ahead of the
//    learner, whatever the machine's load. Held steps are in it so that an episode whose
//    last batch was lost does not stall its actor: the actor's next batch shows the gap.
//  - Only stored steps count. Steps that arrived but were thrown away (an episode cut by a
//    restart, a gap, a bound) buy nothing: the actors are given room to replace them, and
//    the run ends with run.env_steps steps in the replay.
//
// No clock, no bus, no replay: the learner node feeds it counts, tests narrate it directly.

#include <cstdint>

#include "common/status.h"

namespace tdm::learner {

struct RateLimiterOptions {
  int updates_per_env_step = 1;  // I >= 1
  int64_t step_slack = 1;        // [env steps] >= 0; actors' lead over the updates
  int64_t env_steps = 1;         // [env steps] the run's budget, >= 1
  int64_t min_replay_size = 1;   // [transitions] the replay must hold this many before updates start
};

class RateLimiter {
 public:
  // InvalidArgument naming the option when one is out of range.
  static Result<RateLimiter> Create(const RateLimiterOptions& options);

  // A resumed run: `stored_steps` env steps were stored and `updates` updates done before;
  // those updates paid for those steps. With `replay_size` >= min_replay_size (a restored
  // snapshot) updates go on at once; otherwise the warm-up starts again.
  void Resume(int64_t stored_steps, int64_t updates, int64_t replay_size);

  // Steps were stored: the run has `stored_steps` in all and the replay holds `replay_size`.
  void OnStored(int64_t stored_steps, int64_t replay_size);

  // Whether the warm-up is over (updates are due from now on).
  bool trainable() const { return trainable_at_steps_ >= 0; }
  int64_t stored_steps() const { return stored_steps_; }

  // The updates that should be done by now.
  int64_t TargetUpdates() const { return UpdatesDueAt(stored_steps_); }
  // The updates due for the data up to `steps` stored steps (an evaluation point).
  int64_t UpdatesDueAt(int64_t steps) const;
  // The run-wide env steps actors may have taken, given `updates` done so far and
  // `held_steps` of episodes still arriving (not stored, not thrown away).
  int64_t StepBudget(int64_t updates, int64_t held_steps = 0) const;
  // The run's budget is stored and every update due for it done.
  bool Finished(int64_t updates) const;

 private:
  explicit RateLimiter(const RateLimiterOptions& options) : options_(options) {}

  RateLimiterOptions options_;
  int64_t stored_steps_ = 0;
  int64_t trainable_at_steps_ = -1;  // stored steps when the replay first held min_replay_size
  int64_t updates_offset_ = 0;       // updates done at that point (those of a resumed run)
};

}  // namespace tdm::learner
