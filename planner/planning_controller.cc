#include "planner/planning_controller.h"

#include <chrono>

namespace tdm::planner {

PlanningControllerOptions PlanningControllerOptionsFromConfig(const common::ControlConfig& control) {
  PlanningControllerOptions options;
  options.mode = control.mode;
  options.use_cem = control.use_cem;
  options.num_candidates = control.num_candidates;
  options.segment_steps = control.segment_steps;
  return options;
}

PlanningController::PlanningController(Planner* planner, const PlanningControllerOptions& options,
                                       common::Controller* fallback)
    : planner_(planner), options_(options), fallback_(fallback) {}

Eigen::VectorXd PlanningController::Act(const Eigen::VectorXd& observation, const Eigen::VectorXd& goal, int tau) {
  PlanRequest request;
  request.mode = options_.mode;
  request.state = observation;
  request.goal = goal;
  request.horizon = tau + 1;
  request.num_candidates = options_.num_candidates;
  request.use_cem = options_.use_cem;
  request.segment_steps = options_.segment_steps;
  if (options_.budget_ms > 0) {
    request.deadline = Clock::now() + std::chrono::microseconds(static_cast<int64_t>(options_.budget_ms * 1000));
  }
  Result<PlanResult> plan = planner_->Plan(request);
  if (plan.ok()) {
    ++plans_;
    total_plan_ms_ += plan->compute_ms;
    return plan->action;
  }
  ++fallbacks_;
  last_error_ = plan.status().message();
  return fallback_->Act(observation, goal, tau);
}

int64_t PlanningController::version() const {
  return options_.mode == PlanMode::kModelBased || !planner_->has_tdm() ? fallback_->version()
                                                                        : planner_->tdm_version();
}

}  // namespace tdm::planner
