#pragma once
// TDM labels and TD targets (paper eq. 4-6 and appendix A.4; docs/reference.md §1.2-1.3).
//
// For a relabelled sample (s, a, s', g, tau): done = (tau == 0) || terminated;
// reward = done ? -scale * w .* |G(s') - g| : 0, per goal dim (vectorized) or summed
// (scalar); target y = reward + (1 - done) * gamma * Q'(s', pi'(s', g, tau - 1), g, tau - 1).
// The critic is Q = -|f(s, a, g, tau) - g| per dim (vectorized), -sum_j |f_j - g_j| (scalar),
// or -|f| per dim (norm: the authors' plotted cheetah critic, docs/fidelity.md §3).

#include <vector>

#include <Eigen/Core>

#include "common/config.h"
#include "common/env_spec.h"
#include "learner/batch.h"

namespace tdm::learner {

struct TdmLabel {
  Eigen::VectorXd reward;  // goal_dim entries (vectorized, norm) or 1 (scalar)
  bool done = false;       // no bootstrap past this sample
};

// The label of one sample; the reference formula the batched code is tested against.
TdmLabel ComputeTdmLabel(const Eigen::VectorXd& next_achieved_goal, const Eigen::VectorXd& goal, int tau,
                         bool terminated, const Eigen::VectorXd& weights, double reward_scale,
                         common::CriticStructure structure);

// Batched labels: `reward` (goal_dim x B, or 1 x B scalar) and `done` (B, 0 or 1).
void ComputeTdmLabels(const Batch& batch, const Eigen::VectorXf& weights, float reward_scale,
                      common::CriticStructure structure, Eigen::MatrixXf* reward, Eigen::VectorXf* done);

// A baseline's label (DDPG, DDPG-sparse, HER): done only at a true terminal; reward on the task
// metric d = common::MetricDistance(spec.goal, G(s'), g) (its metric dims and weights, in float):
// dense -scale * d, or sparse -scale unless d <= threshold (then 0). On a task with a shaped
// reward (spec.shaped_reward) the dense reward is scale * common::ShapedRewardOf(spec, s', g)
// instead. One row (scalar critic).
struct BaselineReward {
  bool sparse = false;
  float threshold = 0.05f;
  float scale = 1.0f;
};
// The baseline reward `config` asks for: sparse for HER and DDPG-sparse, its threshold and scale.
BaselineReward BaselineRewardFor(const common::ExperimentConfig& config);
// Whether `reward` is the task's shaped reward on `spec` rather than the metric's.
inline bool PaysShapedReward(const BaselineReward& reward, const common::EnvSpec& spec) {
  return !reward.sparse && spec.shaped_reward.enabled;
}
float BaselineRewardOf(const Eigen::VectorXf& next_observation, const Eigen::VectorXf& next_achieved_goal,
                       const Eigen::VectorXf& goal, const common::EnvSpec& spec, const BaselineReward& reward);
void ComputeBaselineLabels(const Batch& batch, const common::EnvSpec& spec, const BaselineReward& reward,
                           Eigen::MatrixXf* rewards, Eigen::VectorXf* done);

// The largest return any state, action and goal can have under `config`'s rewards on `spec`
// [critic output units]: the ceiling a sound critic's Q stays under. 0 where no reward is
// positive (TDM's labels, the baselines' minus-distance and sparse rewards); where a shaped
// reward pays a bonus, the bonus at every step, scale * bonus / (1 - discount), or +infinity at
// discount 1. A batch Q mean above it means the critic is diverging (docs/learning_health.md §12).
double LargestReturn(const common::ExperimentConfig& config, const common::EnvSpec& spec);

// y = reward + (1 - done) * gamma * next_q, `done` broadcast over the rows.
void TdTargets(const Eigen::MatrixXf& reward, const Eigen::VectorXf& done, const Eigen::MatrixXf& next_q, float gamma,
               Eigen::MatrixXf* y);

// Rows of Q and of the reward: 1 for a scalar critic, goal_dim otherwise.
int TdmRows(common::CriticStructure structure, int goal_dim);

// The sign of what Q is minus the absolute value of, per goal dim (goal_dim x B): sign(f - g),
// or sign(f) for NORM. Q's gradient in f is minus it. Writes into `sign` (resized), so a caller's
// buffer is reused.
void TdmResidualSign(const Eigen::MatrixXf& f, const Eigen::MatrixXf& goal, common::CriticStructure structure,
                     Eigen::MatrixXf* sign);

// Q from the critic's output f (goal_dim x B): -|f - g| (goal_dim x B), -sum_j |f_j - g_j|
// (1 x B), or -|f| (goal_dim x B).
void TdmQ(const Eigen::MatrixXf& f, const Eigen::MatrixXf& goal, common::CriticStructure structure, Eigen::MatrixXf* q);

}  // namespace tdm::learner
