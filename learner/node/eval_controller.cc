#include "learner/node/eval_controller.h"

namespace tdm::learner {

Result<std::unique_ptr<EvalController>> EvalController::Create(const common::ExperimentConfig& config,
                                                               const common::EnvSpec& spec) {
  auto eval = std::make_unique<EvalController>();
  eval->control_ = config.eval_control;
  if (config.eval_control.mode != common::PlanMode::kDirect) {
    TDM_ASSIGN_OR_RETURN(eval->planner_,
                         planner::Planner::Create(spec, planner::CriticScalingFromConfig(config, spec),
                                                  planner::PlannerOptionsFromConfig(config.planner, config.seed + 29)));
  }
  return eval;
}

Result<common::Controller*> EvalController::Prepare(const TdmLearner& learner, actor::Policy* policy) {
  const int64_t version = learner.counters().updates;
  TDM_RETURN_IF_ERROR(policy->SetParams(learner.policy().params(), version));
  if (!planner_) return static_cast<common::Controller*>(policy);
  TDM_RETURN_IF_ERROR(planner_->SetTdmNetworks(learner.policy(), learner.critic(), version));
  if (controller_) past_fallbacks_ += controller_->fallbacks();
  planner::PlanningControllerOptions options;
  options.mode = control_.mode;
  options.use_cem = control_.use_cem;
  options.num_candidates = control_.num_candidates;
  options.segment_steps = control_.segment_steps;
  controller_ = std::make_unique<planner::PlanningController>(planner_.get(), options, policy);
  return static_cast<common::Controller*>(controller_.get());
}

int64_t EvalController::fallbacks() const {
  return past_fallbacks_ + (controller_ ? controller_->fallbacks() : 0);
}

}  // namespace tdm::learner
