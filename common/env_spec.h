#pragma once
// EnvSpec: what the learner, actor and planner need to know about a task, with no
// simulator types. Goals live in a goal space G(s) that selects `goal.indices` of the
// observation (rlkit convert_obs_to_goals); every task in the paper is of this form.

#include <cmath>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace tdm::common {

// How the task metric combines the goal-space error e = achieved - goal over metric_dims.
enum class MetricKind {
  kEuclidean,  // ||e||
  kWeighted,   // sqrt(sum_i w_i e_i^2), w = the goal weights
  // The rlkit pos+vel ant's error as the paper's Fig. 2e plots it (REFERENCE.md section 1.8):
  // the env's error is w_a ||e[:k]|| + w_b ||e[k:]|| (k = metric_split, w_a and w_b the weights
  // of the first dim of each part; for the ant k = 3, so x velocity counts with the position,
  // an rlkit quirk), and the plotted "Final Weighted Error" is half of it (its logging
  // concatenated the two parts' per-path lists before averaging).
  kSplitWeighted,
};

struct GoalSpec {
  std::vector<int> indices;     // observation dims a goal constrains, in goal order
  std::vector<double> weights;  // per goal dim weight w in the TDM reward (same size)
  // Goal dims the planner may choose freely (eq. 8); the rest are fixed by the task goal.
  std::vector<int> free_dims;  // indices into the goal vector
  // The box the planner samples free dims from: free_low[i] <= g[free_dims[i]] <= free_high[i]
  // (same size as free_dims; units of the goal dim).
  std::vector<double> free_low, free_high;
  // Goal dims on which the task metric ("final distance") is measured, and how.
  std::vector<int> metric_dims;  // indices into the goal vector
  MetricKind metric = MetricKind::kEuclidean;
  int metric_split = 0;  // kSplitWeighted: how many metric dims form the first part

  int dim() const { return static_cast<int>(indices.size()); }
};

// The pusher's two-stage goal heuristic (paper appendix; REFERENCE.md §1.7): while the hand
// is farther than `threshold` from the object, aim hand and object at the object's current
// position; then aim the hand at the object and the object at the task's target.
struct StageGoalSpec {
  bool enabled = false;
  std::vector<int> hand_dims;    // goal dims of the hand position (e.g. hand xy)
  std::vector<int> object_dims;  // goal dims of the object position, same size
  double threshold = 0.1;        // [goal units] hand-object distance that ends stage 1
};

struct EnvSpec {
  std::string name;         // task name, e.g. "reacher7dof"
  int observation_dim = 0;  // size of s (never includes the goal)
  int action_dim = 0;       // size of a; actions are normalised to [-1, 1]
  int horizon = 0;          // episode length in env steps (time limit)
  double control_dt_s = 0;  // seconds of simulated time per env step
  GoalSpec goal;
  StageGoalSpec stages;  // pusher-like tasks only
  // What the physics can give: |s_d| <= observation_bound[d] in every state a rollout can
  // reach (generous: a joint velocity bound is far above any seen). The learner refuses
  // data outside them (a goal dim is bounded as its observation dim). Empty: no bounds.
  std::vector<double> observation_bound;

  int goal_dim() const { return goal.dim(); }
};

// G(s): the goal-space features of one observation. Pure. Requires indices < s.size().
template <typename Vector>
Eigen::VectorXd GoalOfObservation(const GoalSpec& spec, const Vector& observation) {
  Eigen::VectorXd g(spec.dim());
  for (int i = 0; i < spec.dim(); ++i) g[i] = observation[spec.indices[i]];
  return g;
}

// kSplitWeighted's env error, w_a ||e[:k]|| + w_b ||e[k:]|| (see MetricKind), for any
// indexable vectors (Eigen columns included). Requires metric == kSplitWeighted.
template <typename Achieved, typename Goal>
double SplitWeightedError(const GoalSpec& spec, const Achieved& achieved, const Goal& goal) {
  const int k = spec.metric_split, n = static_cast<int>(spec.metric_dims.size());
  double head = 0.0, tail = 0.0;
  for (int i = 0; i < n; ++i) {
    const int d = spec.metric_dims[i];
    const double e = static_cast<double>(achieved[d]) - static_cast<double>(goal[d]);
    (i < k ? head : tail) += e * e;
  }
  return spec.weights[spec.metric_dims[0]] * std::sqrt(head) + spec.weights[spec.metric_dims[k]] * std::sqrt(tail);
}

// The task metric between `achieved` and `goal` (any indexable vectors), per spec.metric.
// The one definition: evaluation, the planner's terminal score and the baselines' rewards.
template <typename Achieved, typename Goal>
double MetricDistance(const GoalSpec& spec, const Achieved& achieved, const Goal& goal) {
  if (spec.metric == MetricKind::kSplitWeighted) return 0.5 * SplitWeightedError(spec, achieved, goal);
  double sum = 0.0;
  for (int d : spec.metric_dims) {
    const double e = static_cast<double>(achieved[d]) - static_cast<double>(goal[d]);
    sum += (spec.metric == MetricKind::kWeighted ? spec.weights[d] : 1.0) * e * e;
  }
  return std::sqrt(sum);
}

// Whether the stage heuristic's first stage is over for goal-space features `achieved`: the
// hand is within `stages.threshold` of the object.
bool StageOneEnded(const StageGoalSpec& stages, const Eigen::VectorXd& achieved);

}  // namespace tdm::common
