#include "learner/run/eval_controller.h"

namespace tdm::learner {

Result<planner::DynamicsModel> PlannerDynamics(const common::EnvSpec& spec, const DynamicsLearner& dynamics) {
  if (!dynamics.has_stats()) return FailedPreconditionError("the dynamics model has no normalisation yet");
  const DynamicsStats& s = dynamics.stats();
  return planner::DynamicsModel::Create(spec, dynamics.network(), planner::Normalizer{s.obs_mean, s.obs_std},
                                        planner::Normalizer{s.action_mean, s.action_std},
                                        planner::Normalizer{s.delta_mean, s.delta_std}, dynamics.updates());
}

Result<std::unique_ptr<EvalController>> EvalController::Create(const common::ExperimentConfig& config,
                                                               const common::EnvSpec& spec) {
  auto eval = std::make_unique<EvalController>();
  eval->control_ = config.eval_control;
  eval->episodes_ = config.eval.episodes;
  eval->tau_max_ = common::RolloutTauMax(config, config.eval_control);
  eval->tau_lag_ = config.eval.tau_one_step_lag;
  if (config.eval_control.mode != common::PlanMode::kDirect) {
    TDM_ASSIGN_OR_RETURN(eval->planner_, planner::Planner::CreateForRun(spec, config, config.seed + 29));
  }
  return eval;
}

Result<actor::EvalResult> EvalController::Evaluate(const RunLearner& trained, actor::Policy* policy, actor::Env& env,
                                                   common::Rng& rng) {
  TDM_RETURN_IF_ERROR(trained.InstallInto(policy, planner_.get()));
  if (!planner_) return actor::Evaluate(env, *policy, episodes_, tau_max_, rng, nullptr, tau_lag_);
  if (controller_) past_fallbacks_ += controller_->fallbacks();
  controller_ = std::make_unique<planner::PlanningController>(
      planner_.get(), planner::PlanningControllerOptionsFromConfig(control_), policy);
  return actor::Evaluate(env, *controller_, episodes_, tau_max_, rng, nullptr, tau_lag_);
}

int64_t EvalController::fallbacks() const { return past_fallbacks_ + (controller_ ? controller_->fallbacks() : 0); }

}  // namespace tdm::learner
