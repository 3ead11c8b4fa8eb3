#pragma once
// Planner: model-predictive control over the learned TDM networks (paper §3-4), one plan per
// call. Modes:
//   direct         eq. 9: a = pi(s, g, T - 1) with the task goal as given (all dims).
//   goal_sampling  eq. 8: N candidate goals share the task goal's fixed dims and draw the free
//                  dims uniformly from the task's box; a_i = pi(s, g_i, T - 1), the reached
//                  state p_i from f (TdmEvaluator), score r_c(p_i); act with the best a_i.
//   multi_step     eq. 7 by shooting through the TDM as a K-step model: M = ceil(T / K) subgoals
//                  g_1..g_M (the last shares the task goal's fixed dims; intermediate ones draw
//                  every dim: free dims from the task box, fixed dims from the box spanning the
//                  current and target values, widened by `intermediate_margin`); segment i
//                  starts from the state the TDM predicts for segment i - 1 and runs
//                  pi/f with tau = (its length) - 1; score r_c(p_M) minus the feasibility
//                  penalty below. With K >= T it is goal_sampling.
// constraint_weight (lambda, default 0 = the paper's eq. 8 exactly) adds the constraint of
// eq. 6/7, Q(s_i, a_i, g_i, tau) = 0, as a penalty: score -= lambda * |p_i - g_i| summed over the
// intermediate subgoals (all dims) and the final (sub)goal's free dims -- "prefer goals the TDM
// believes it reaches", which keeps the argmax off goals the networks never saw (reacher: joint
// angles inconsistent with the target xyz).
//   model_based    the baseline MPC (eq. 1): N action sequences of H steps, i.i.d. uniform in
//                  [-1, 1], rolled through a DynamicsModel; cost = sum over steps of the
//                  weighted squared error on the fixed goal dims (on a task with a shaped
//                  reward, common::ShapedReward: minus that reward); act with the first action
//                  of the cheapest (N = 512, H = 15 as the reference).
//   pusher_stages  the appendix's pusher heuristic (StageGoalSpec) picks the goal, then direct;
//                  `stage_hand_lead` > 0 leads stage 2's hand goal toward the object's target.
// use_cem refines goal_sampling, multi_step and model_based with cross-entropy rounds
// (planner/cem.h) after the uniform round.
// r_c on the terminal state = -common::MetricDistance(p, goal) (the task metric), the
// reported score of every mode. Planning states with a partial goal space (goal indices do not
// cover the observation) take the non-goal dims from the current state.
// A deadline stops the sampling between blocks; the result then holds the best plan so far
// and deadline_exceeded is set.
// Not thread-safe: one owner thread plans (with threads = 2 the evaluator uses a second core).

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include <Eigen/Core>

#include "common/config.h"
#include "common/env_spec.h"
#include "common/mlp.h"
#include "common/plan_mode.h"
#include "common/rng.h"
#include "common/status.h"
#include "planner/cem.h"
#include "planner/dynamics_model.h"
#include "planner/sample_rng.h"
#include "planner/tdm_evaluator.h"

namespace tdm::planner {

using PlanMode = common::PlanMode;  // common/config.h, so configs can name modes

// "direct", "goal_sampling", "multi_step", "model_based", "pusher_stages" (common/plan_mode.h).
using common::PlanModeName;
// InvalidArgument listing the names for anything else.
Result<PlanMode> ParsePlanMode(const std::string& name);

// The planner's settings: the run's planner block itself (common/config.h: threads, precision,
// N, the CEM rounds, K, the margin, lambda, the model-based N and H), checked by the same
// ranges as a config file (common/config_checks.h), and what only code sets.
struct PlannerOptions {
  common::PlannerConfig config;
  uint64_t seed = 0;
  int block = 256;               // candidates per cache block
  int max_horizon = 10000;       // requests above are rejected
  int max_candidates = 1 << 20;  // requests above are rejected (the wire limit)
  // Make the request's goal as given (all dims, free ones too) candidate 0 of goal_sampling and
  // multi_step (with straight-line subgoals), so a plan can always pick what direct would aim
  // at. Off = eq. 8's purely uniform candidates.
  bool seed_with_request_goal = true;
  // Diagnostics: keep the last round's final goals and scores in PlanResult (goal_sampling,
  // multi_step). Off in service use.
  bool keep_candidates = false;
};

// InvalidArgument listing every problem: the config block's ranges, the code-set fields, and
// BF16 on a CPU without its kernel.
Status ValidatePlannerOptions(const PlannerOptions& options);

// How the run's critic output maps back to states (reward scale, goal weights, structure).
CriticScaling CriticScalingFromConfig(const common::ExperimentConfig& config, const common::EnvSpec& spec);

struct PlanRequest {
  PlanMode mode = PlanMode::kDirect;
  Eigen::VectorXd state;   // observation
  Eigen::VectorXd goal;    // task goal in goal space (free dims ignored except by direct)
  int horizon = 1;         // T [env steps]; networks see tau = T - 1
  int num_candidates = 0;  // 0 = the planner's default for the mode
  bool use_cem = false;
  int segment_steps = 0;  // multi_step K; 0 = the planner's default
  std::optional<Clock::time_point> deadline;
};

struct PlanResult {
  Eigen::VectorXd action;          // in [-1, 1]
  Eigen::VectorXd predicted_goal;  // predicted goal-space state at the end of the plan (no state
                                   // for a NORM critic: only its action is used, in process)
  Eigen::VectorXd plan_goal;       // the goal pi acted toward (chosen candidate / first subgoal)
  double score = 0;                // r_c(predicted_goal)
  int64_t weights_version = 0;
  int64_t evaluated = 0;           // candidates (or sequences) scored, over all rounds
  int rounds = 0;                  // sampling rounds run (1 + CEM rounds)
  bool deadline_exceeded = false;  // stopped early or finished late: best so far
  double compute_ms = 0;
  // With keep_candidates: the last round's final (sub)goals (goal_dim x N) and their scores.
  Eigen::MatrixXf candidate_goals;
  Eigen::VectorXf candidate_scores;
};

class Planner {
 public:
  static Result<std::unique_ptr<Planner>> Create(const common::EnvSpec& spec, const CriticScaling& scaling,
                                                 const PlannerOptions& options);
  // A planner for a run: the run's critic scaling and planner settings, drawing from `seed`.
  static Result<std::unique_ptr<Planner>> CreateForRun(const common::EnvSpec& spec,
                                                       const common::ExperimentConfig& config, uint64_t seed);

  // Installs copies of the TDM networks. InvalidArgument if shapes do not fit the spec or a
  // parameter is not finite (the old networks stay).
  Status SetTdmNetworks(const common::Mlp& policy, const common::Mlp& critic, int64_t version);
  // Replaces the parameters of installed networks (sizes must match). Same errors.
  Status SetTdmParams(const Eigen::VectorXf& policy, const Eigen::VectorXf& critic, int64_t version);
  void SetDynamics(DynamicsModel model) { dynamics_ = std::move(model); }
  bool has_tdm() const { return policy_ != nullptr; }
  bool has_dynamics() const { return dynamics_.has_value(); }
  int64_t tdm_version() const { return tdm_version_; }

  // InvalidArgument naming the field, value and expectation for a malformed request;
  // FailedPrecondition when the mode's networks have not arrived yet.
  Status CheckRequest(const PlanRequest& request) const;
  // Plans. Errors as CheckRequest.
  Result<PlanResult> Plan(const PlanRequest& request);

  const common::EnvSpec& spec() const { return spec_; }
  const PlannerOptions& options() const { return options_; }
  // The sampling stream (candidates, CEM, model-based sequences), so a resumed run plans as
  // the uninterrupted one would. RestoreRngState: InvalidArgument if `state` does not parse.
  std::string SaveRngState() const { return rng_.SaveState(); }
  Status RestoreRngState(const std::string& state) { return rng_.RestoreState(state); }

 private:
  Planner(const common::EnvSpec& spec, const CriticScaling& scaling, const PlannerOptions& options);
  void PlanDirect(const PlanRequest& request, const Eigen::VectorXf& goal, PlanResult* result);
  void PlanSubgoals(const PlanRequest& request, int segment_steps, PlanResult* result);
  void PlanModelBased(const PlanRequest& request, PlanResult* result);
  Eigen::VectorXf StageGoal(const Eigen::VectorXd& state, const Eigen::VectorXd& goal) const;
  // r_c per column of predicted goal-space states.
  void TerminalReward(const Eigen::MatrixXf& predicted, const Eigen::VectorXf& goal, Eigen::VectorXf* scores) const;
  // model_based on a task with a shaped reward: cost += -r(state, goal) per column of `states`.
  void AddShapedCost(const Eigen::MatrixXf& states, const Eigen::VectorXf& goal, Eigen::VectorXf* cost) const;

  common::EnvSpec spec_;
  PlannerOptions options_;
  common::CriticStructure structure_;  // NORM: f predicts no state, so only direct modes
  TdmEvaluator evaluator_;             // the candidate batches
  TdmEvaluator single_;                // one candidate (direct, pusher_stages)
  SampleRng rng_;
  std::unique_ptr<common::Mlp> policy_, critic_;
  int64_t tdm_version_ = 0;
  std::optional<DynamicsModel> dynamics_;
  std::vector<int> fixed_dims_;  // goal dims not in free_dims
  struct Scratch {
    CemWorkspace cem;
    Eigen::MatrixXf goals, states, actions, first_actions, first_goals, predicted, next;
    Eigen::VectorXf penalty, terminal;
    std::vector<char> done, all_done;
    DynamicsModel::Scratch dynamics;
  } scratch_;
};

}  // namespace tdm::planner
