#include "learner/tdm_targets.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace tdm::learner {

using common::CriticStructure;

TdmLabel ComputeTdmLabel(const Eigen::VectorXd& next_achieved_goal, const Eigen::VectorXd& goal, int tau,
                         bool terminated, const Eigen::VectorXd& weights, double reward_scale,
                         CriticStructure structure) {
  TdmLabel label;
  label.done = tau == 0 || terminated;
  Eigen::VectorXd per_dim = Eigen::VectorXd::Zero(goal.size());
  if (label.done) per_dim = -reward_scale * weights.cwiseProduct((next_achieved_goal - goal).cwiseAbs());
  if (structure != CriticStructure::kScalar) {
    label.reward = per_dim;
  } else {
    label.reward = Eigen::VectorXd::Constant(1, per_dim.sum());
  }
  return label;
}

void ComputeTdmLabels(const Batch& batch, const Eigen::VectorXf& weights, float reward_scale, CriticStructure structure,
                      Eigen::MatrixXf* reward, Eigen::VectorXf* done) {
  const int b = batch.size();
  *done = ((batch.tau.array() == 0.0f) || (batch.terminated.array() != 0.0f)).cast<float>();
  const int rows = TdmRows(structure, static_cast<int>(weights.size()));
  reward->resize(rows, b);
  for (int c = 0; c < b; ++c) {
    const float scale = -reward_scale * (*done)[c];
    if (structure != CriticStructure::kScalar) {
      reward->col(c) = scale * weights.cwiseProduct((batch.next_achieved_goal.col(c) - batch.goal.col(c)).cwiseAbs());
    } else {
      (*reward)(0, c) = scale * weights.dot((batch.next_achieved_goal.col(c) - batch.goal.col(c)).cwiseAbs());
    }
  }
}

float BaselineRewardOf(const Eigen::VectorXf& next_observation, const Eigen::VectorXf& next_achieved_goal,
                       const Eigen::VectorXf& goal, const common::EnvSpec& spec, const BaselineReward& reward) {
  if (PaysShapedReward(reward, spec))
    return reward.scale * static_cast<float>(common::ShapedRewardOf(spec, next_observation, goal));
  const float distance = static_cast<float>(common::MetricDistance(spec.goal, next_achieved_goal, goal));
  if (reward.sparse) return distance <= reward.threshold ? 0.0f : -reward.scale;
  return -reward.scale * distance;
}

BaselineReward BaselineRewardFor(const common::ExperimentConfig& config) {
  BaselineReward reward;
  reward.sparse = common::HasSparseReward(config.algorithm);
  reward.threshold = static_cast<float>(config.optim.sparse_reward_threshold);
  reward.scale = static_cast<float>(config.optim.reward_scale);
  return reward;
}

double LargestReturn(const common::ExperimentConfig& config, const common::EnvSpec& spec) {
  // TDM's labels are never positive, and a model-based run has no critic; of the baselines'
  // rewards only the shaped one can be: -d_h + bonus - d_o at d_h = d_o = 0
  const bool baseline = !common::IsTdm(config.algorithm) && config.algorithm != common::Algorithm::kModelBased;
  const bool shaped = baseline && PaysShapedReward(BaselineRewardFor(config), spec);
  const double best_step = shaped ? config.optim.reward_scale * std::max(0.0, spec.shaped_reward.bonus) : 0.0;
  if (best_step == 0.0) return 0.0;
  if (config.optim.discount >= 1.0) return std::numeric_limits<double>::infinity();
  return best_step / (1.0 - config.optim.discount);
}

void ComputeBaselineLabels(const Batch& batch, const common::EnvSpec& spec, const BaselineReward& reward,
                           Eigen::MatrixXf* rewards, Eigen::VectorXf* done) {
  const int b = batch.size();
  *done = (batch.terminated.array() != 0.0f).cast<float>();
  rewards->resize(1, b);
  for (int c = 0; c < b; ++c) {
    (*rewards)(0, c) = BaselineRewardOf(batch.next_observation.col(c), batch.next_achieved_goal.col(c),
                                        batch.goal.col(c), spec, reward);
  }
}

void TdTargets(const Eigen::MatrixXf& reward, const Eigen::VectorXf& done, const Eigen::MatrixXf& next_q, float gamma,
               Eigen::MatrixXf* y) {
  const Eigen::RowVectorXf keep = (gamma * (1.0f - done.array())).matrix().transpose();
  *y = reward + (next_q.array().rowwise() * keep.array()).matrix();
}

int TdmRows(CriticStructure structure, int goal_dim) { return structure == CriticStructure::kScalar ? 1 : goal_dim; }

void TdmResidualSign(const Eigen::MatrixXf& f, const Eigen::MatrixXf& goal, CriticStructure structure,
                     Eigen::MatrixXf* sign) {
  if (structure == CriticStructure::kNorm) {
    *sign = f.array().sign().matrix();
  } else {
    *sign = (f - goal).array().sign().matrix();
  }
}

void TdmQ(const Eigen::MatrixXf& f, const Eigen::MatrixXf& goal, CriticStructure structure, Eigen::MatrixXf* q) {
  switch (structure) {
    case CriticStructure::kVectorized: *q = -(f - goal).cwiseAbs(); break;
    case CriticStructure::kScalar: *q = -(f - goal).cwiseAbs().colwise().sum(); break;
    case CriticStructure::kNorm: *q = -f.cwiseAbs(); break;
  }
}

}  // namespace tdm::learner
