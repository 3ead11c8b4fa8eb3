#pragma once
// PlanningController: a common::Controller that acts through an in-process Planner in a
// chosen mode (evaluation of eq. 8 / eq. 7 / model-based MPC beside eq. 9). tau from the
// rollout becomes the plan horizon tau + 1, so `direct` acts exactly as the policy. When a
// plan fails (no networks yet, a deadline, a bad state) it acts with `fallback` (the
// in-process policy) and counts it.
// Not thread-safe: one owner thread; the planner and fallback must outlive it.

#include <cstdint>
#include <string>

#include "common/config.h"
#include "common/controller.h"
#include "planner/planner.h"

namespace tdm::planner {

struct PlanningControllerOptions {
  PlanMode mode = PlanMode::kDirect;
  bool use_cem = false;
  int num_candidates = 0;  // 0 = the planner's default
  int segment_steps = 0;   // multi_step K; 0 = the planner's default
  double budget_ms = 0;    // per-plan deadline; 0 = none
};

// The options a run's control config (control or eval_control) asks for; no deadline.
PlanningControllerOptions PlanningControllerOptionsFromConfig(const common::ControlConfig& control);

class PlanningController final : public common::Controller {
 public:
  PlanningController(Planner* planner, const PlanningControllerOptions& options, common::Controller* fallback);

  Eigen::VectorXd Act(const Eigen::VectorXd& observation, const Eigen::VectorXd& goal, int tau) override;
  int64_t version() const override;

  int64_t plans() const { return plans_; }
  int64_t fallbacks() const { return fallbacks_; }
  const std::string& last_error() const { return last_error_; }
  double total_plan_ms() const { return total_plan_ms_; }

 private:
  Planner* planner_;
  PlanningControllerOptions options_;
  common::Controller* fallback_;
  int64_t plans_ = 0, fallbacks_ = 0;
  double total_plan_ms_ = 0;
  std::string last_error_;
};

}  // namespace tdm::planner
