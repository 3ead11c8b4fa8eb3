#pragma once
// EnvSpec: what the learner, actor and planner need to know about a task, with no
// simulator types. Goals live in a goal space G(s) that selects `goal.indices` of the
// observation (rlkit convert_obs_to_goals); every task in the paper is of this form.

#include <string>
#include <vector>

#include <Eigen/Core>

namespace tdm::common {

struct GoalSpec {
  std::vector<int> indices;     // observation dims a goal constrains, in goal order
  std::vector<double> weights;  // per goal dim weight w in the TDM reward (same size)
  // Goal dims the planner may choose freely (eq. 8); the rest are fixed by the task goal.
  std::vector<int> free_dims;   // indices into the goal vector
  // The box the planner samples free dims from: free_low[i] <= g[free_dims[i]] <= free_high[i]
  // (same size as free_dims; units of the goal dim).
  std::vector<double> free_low, free_high;
  // Goal dims on which the task metric ("final distance") is measured.
  std::vector<int> metric_dims;  // indices into the goal vector
  // The metric is sqrt(sum_i m_i (a_i - g_i)^2) over metric_dims with m_i = weights[i] when
  // true (ant_pos_vel's weighted error), plain Euclidean (m_i = 1) when false.
  bool metric_weighted = false;

  double MetricWeight(int goal_dim) const { return metric_weighted ? weights[goal_dim] : 1.0; }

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
  std::string name;          // task name, e.g. "reacher7dof"
  int observation_dim = 0;   // size of s (never includes the goal)
  int action_dim = 0;        // size of a; actions are normalised to [-1, 1]
  int horizon = 0;           // episode length in env steps (time limit)
  double control_dt_s = 0;   // seconds of simulated time per env step
  GoalSpec goal;
  StageGoalSpec stages;      // pusher-like tasks only

  int goal_dim() const { return goal.dim(); }
};

// G(s): the goal-space features of one observation. Pure. Requires indices < s.size().
template <typename Vector>
Eigen::VectorXd GoalOfObservation(const GoalSpec& spec, const Vector& observation) {
  Eigen::VectorXd g(spec.dim());
  for (int i = 0; i < spec.dim(); ++i) g[i] = observation[spec.indices[i]];
  return g;
}

// The task metric: Euclidean distance between `achieved` and `goal` over metric_dims.
double MetricDistance(const GoalSpec& spec, const Eigen::VectorXd& achieved, const Eigen::VectorXd& goal);

// Whether the stage heuristic's first stage is over for goal-space features `achieved`: the
// hand is within `stages.threshold` of the object.
bool StageOneEnded(const StageGoalSpec& stages, const Eigen::VectorXd& achieved);

}  // namespace tdm::common
