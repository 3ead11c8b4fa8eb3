#pragma once
// EvalController: what evaluation acts with, per eval_control in the run config -- the
// policy itself (DIRECT, eq. 9) or an in-process planner (eq. 8, eq. 7, ...) over the
// learner's current networks, falling back to the policy when a plan fails. Shared by
// tdm-train and the learner node, so every run can evaluate any plan mode.
// Not thread-safe: the evaluating thread owns it.

#include <memory>

#include "actor/env.h"
#include "actor/policy.h"
#include "actor/rollout.h"
#include "common/config.h"
#include "common/controller.h"
#include "common/env_spec.h"
#include "common/status.h"
#include "learner/dynamics_learner.h"
#include "learner/run/run_learner.h"
#include "planner/planner.h"
#include "planner/planning_controller.h"

namespace tdm::learner {

// The model-based baseline's trained model (net + fixed normalisation) as the planner's
// model_based DynamicsModel. Requires dynamics.has_stats().
Result<planner::DynamicsModel> PlannerDynamics(const common::EnvSpec& spec, const DynamicsLearner& dynamics);

class EvalController {
 public:
  // InvalidArgument if the planner cannot be built for the task.
  static Result<std::unique_ptr<EvalController>> Create(const common::ExperimentConfig& config,
                                                        const common::EnvSpec& spec);

  // Installs what is trained (its networks into `policy` and the planner, or its model into
  // the planner: RunLearner::InstallInto) and runs the run's noise-free evaluation episodes
  // (eval.episodes, tau cycling from eval_control.rollout_tau_max) on `env` with the configured
  // action source, seeds from `rng`.
  Result<actor::EvalResult> Evaluate(const RunLearner& trained, actor::Policy* policy, actor::Env& env,
                                     common::Rng& rng);

  // Plans that failed and fell back to the policy, over all evaluations.
  int64_t fallbacks() const;
  // The evaluation planner (null with eval_control DIRECT), e.g. to install a dynamics model.
  planner::Planner* planner() { return planner_.get(); }

 private:
  common::ControlConfig control_;
  int episodes_ = 0, tau_max_ = 0;
  bool tau_lag_ = false;  // eval.tau_one_step_lag
  std::unique_ptr<planner::Planner> planner_;
  std::unique_ptr<planner::PlanningController> controller_;
  int64_t past_fallbacks_ = 0;
};

}  // namespace tdm::learner
