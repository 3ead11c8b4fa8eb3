#pragma once
// LineEnv: a 1-D test Env, s' = s + 0.1 * a, goal = s, that can be told to fail a step
// the way MuJoCo does (truncated with a sim reason) or to end in a true terminal.

#include "actor/env.h"

namespace tdm::actor::testing {

class LineEnv : public Env {
 public:
  explicit LineEnv(int horizon = 5) {
    spec_.name = "line";
    spec_.observation_dim = 1;
    spec_.action_dim = 1;
    spec_.horizon = horizon;
    spec_.goal.indices = {0};
    spec_.goal.weights = {1.0};
    spec_.goal.metric_dims = {0};
  }
  const common::EnvSpec& spec() const override { return spec_; }
  Result<Eigen::VectorXd> Reset(uint64_t) override {
    steps_ = 0;
    state_ = Eigen::VectorXd::Zero(1);
    return state_;
  }
  Result<StepResult> Step(const Eigen::VectorXd& action) override {
    if (action.size() != 1) return InvalidArgumentError("LineEnv: action size");
    ++steps_;
    StepResult r;
    if (steps_ == fail_at_step) {
      r.observation = Eigen::VectorXd::Zero(1);  // what a simulator reset would show
      r.truncated = true;
      r.truncation_reason = "sim_bad_qacc";
      return r;
    }
    state_[0] += 0.1 * action[0];
    r.observation = state_;
    if (steps_ == terminal_at_step) {
      r.terminated = true;
    } else if (steps_ >= spec_.horizon) {
      r.truncated = true;
      r.truncation_reason = "time_limit";
    }
    return r;
  }
  Eigen::VectorXd SampleGoal(common::Rng& rng) const override {
    return Eigen::VectorXd::Constant(1, rng.Uniform(0.5, 1.0));
  }

  int fail_at_step = -1;
  int terminal_at_step = -1;

 private:
  common::EnvSpec spec_;
  Eigen::VectorXd state_ = Eigen::VectorXd::Zero(1);
  int steps_ = 0;
};

}  // namespace tdm::actor::testing
