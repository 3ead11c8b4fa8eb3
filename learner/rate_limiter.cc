#include "learner/rate_limiter.h"

#include <algorithm>

#include <fmt/format.h>

namespace tdm::learner {

Result<RateLimiter> RateLimiter::Create(const RateLimiterOptions& options) {
  if (options.updates_per_env_step < 1) {
    return InvalidArgumentError(fmt::format("updates_per_env_step: {} (expected >= 1)", options.updates_per_env_step));
  }
  if (options.step_slack < 0) {
    return InvalidArgumentError(fmt::format("step_slack: {} (expected >= 0)", options.step_slack));
  }
  if (options.env_steps < 1) {
    return InvalidArgumentError(fmt::format("run.env_steps: {} (expected >= 1)", options.env_steps));
  }
  if (options.min_replay_size < 1) {
    return InvalidArgumentError(fmt::format("min_replay_size: {} (expected >= 1)", options.min_replay_size));
  }
  return RateLimiter(options);
}

void RateLimiter::Resume(int64_t stored_steps, int64_t updates, int64_t replay_size) {
  stored_steps_ = stored_steps;
  updates_offset_ = updates;
  trainable_at_steps_ = replay_size >= options_.min_replay_size ? stored_steps : -1;
}

void RateLimiter::OnStored(int64_t stored_steps, int64_t replay_size) {
  stored_steps_ = stored_steps;
  if (trainable_at_steps_ < 0 && replay_size >= options_.min_replay_size) trainable_at_steps_ = stored_steps;
}

int64_t RateLimiter::UpdatesDueAt(int64_t steps) const {
  if (trainable_at_steps_ < 0) return updates_offset_;
  const int64_t paid = std::max<int64_t>(0, std::min(steps, stored_steps_) - trainable_at_steps_);
  return updates_offset_ + options_.updates_per_env_step * paid;
}

int64_t RateLimiter::StepBudget(int64_t updates, int64_t held_steps) const {
  // held steps are on top of the run's cap too: they may still be thrown away, and the run
  // needs run.env_steps stored (episodes that never end, a key holder's say, cannot use it up)
  const int64_t held = std::max<int64_t>(0, held_steps);
  // during the warm-up nothing is updated: the actors may fill the replay at their pace
  if (trainable_at_steps_ < 0) return std::min(options_.env_steps, stored_steps_ + options_.step_slack) + held;
  const int64_t consumed = std::max<int64_t>(0, updates - updates_offset_) / options_.updates_per_env_step;
  return std::min(options_.env_steps, trainable_at_steps_ + consumed + options_.step_slack) + held;
}

bool RateLimiter::Finished(int64_t updates) const {
  return stored_steps_ >= options_.env_steps && updates >= TargetUpdates();
}

}  // namespace tdm::learner
