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
  // The rlkit pos+vel ant's error as the paper's Fig. 2e plots it (docs/reference.md §1.8):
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

// The pusher's two-stage goal heuristic (paper appendix; docs/reference.md §1.7): while the hand
// is farther than `threshold` from the object, aim hand and object at the object's current
// position; then aim the hand at the object and the object at the task's target.
struct StageGoalSpec {
  bool enabled = false;
  std::vector<int> hand_dims;    // goal dims of the hand position (e.g. hand xy)
  std::vector<int> object_dims;  // goal dims of the object position, same size
  double threshold = 0.1;        // [goal units] hand-object distance that ends stage 1
};

// A dense shaped reward some baseline envs had in place of the task metric: the one the paper's
// DDPG and model-based pusher curves were run on (docs/reference.md §5.5, last point). With
// d_h = |hand - object| and d_o = |object - goal|,
//   r = -d_h + (d_h <= threshold ? bonus - d_o : 0).
// A task fact, like the metric: the dense baselines learn on it (DDPG) and plan on it
// (model-based); evaluation still reports the metric.
struct ShapedReward {
  bool enabled = false;
  std::vector<int> hand_indices;  // observation dims of the hand (e.g. hand xy)
  std::vector<int> object_dims;   // goal dims of the object, same size: G(s) against g
  double threshold = 0.1;         // [goal units] d_h within which the bonus is paid
  double bonus = 2.0;
};

struct EnvSpec {
  std::string name;         // task name, e.g. "reacher7dof"
  int observation_dim = 0;  // size of s (never includes the goal)
  int action_dim = 0;       // size of a; actions are normalised to [-1, 1]
  int horizon = 0;          // episode length in env steps (time limit)
  double control_dt_s = 0;  // seconds of simulated time per env step
  GoalSpec goal;
  StageGoalSpec stages;        // pusher-like tasks only
  ShapedReward shaped_reward;  // a baseline env's own reward, if the task has one
  // What the simulator compiled, as a hash (MujocoEnv: FNV-1a 64 of the compiled model's MJB
  // bytes, "mjb-fnv1a64:<16 hex>"), so a run cannot resume on a changed model unnoticed; ""
  // for envs without one.
  std::string model_fingerprint;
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

// What is wrong with `shaped` against the goal space and the observation size it indexes (dims
// out of range, sizes, values), one message per problem naming the field; empty when it is
// disabled or sound. For a whole spec: ShapedRewardProblems(spec.shaped_reward, spec.goal,
// spec.observation_dim).
std::vector<std::string> ShapedRewardProblems(const ShapedReward& shaped, const GoalSpec& goal, int observation_dim);

// The shaped reward of observation `observation` (any indexable vector, full observation) for
// `goal` (goal space). Requires spec.shaped_reward.enabled and its dims valid for the spec.
template <typename Observation, typename Goal>
double ShapedRewardOf(const EnvSpec& spec, const Observation& observation, const Goal& goal) {
  const ShapedReward& shaped = spec.shaped_reward;
  double hand2 = 0.0, object2 = 0.0;
  for (size_t i = 0; i < shaped.object_dims.size(); ++i) {
    const int d = shaped.object_dims[i];
    const double object = static_cast<double>(observation[spec.goal.indices[d]]);
    const double h = static_cast<double>(observation[shaped.hand_indices[i]]) - object;
    const double o = object - static_cast<double>(goal[d]);
    hand2 += h * h;
    object2 += o * o;
  }
  const double hand_gap = std::sqrt(hand2);
  return -hand_gap + (hand_gap <= shaped.threshold ? shaped.bonus - std::sqrt(object2) : 0.0);
}

// Whether the stage heuristic's first stage is over for goal-space features `achieved`: the
// hand is within `stages.threshold` of the object.
bool StageOneEnded(const StageGoalSpec& stages, const Eigen::VectorXd& achieved);

}  // namespace tdm::common
