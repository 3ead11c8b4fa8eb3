#pragma once
// DynamicsLearner: the model-based baseline's training (Nagabandi et al. 2017; paper appendix
// A; docs/reference.md §1.9). An MLP over the normalised [s; a] predicts the normalised state change
// d = (s' - s - delta_mean) ./ delta_std; the loss is the mean squared error over dims and the
// batch; Adam. The normalisation (per-dim mean and std of s, a and s' - s) comes from the
// first episodes of random actions (20 in the paper) and is then fixed.
// The trained net plus the statistics make a planner::DynamicsModel for the planner's
// model_based mode (the trainer builds it; this library stays planner-free).
// Not thread-safe: one owner thread.

#include <memory>

#include <Eigen/Core>

#include "common/adam.h"
#include "common/config.h"
#include "common/env_spec.h"
#include "common/mlp.h"
#include "common/rng.h"
#include "common/status.h"
#include "learner/batch.h"

namespace tdm::learner {

struct DynamicsStats {
  Eigen::VectorXf obs_mean, obs_std;        // of s
  Eigen::VectorXf action_mean, action_std;  // of a
  Eigen::VectorXf delta_mean, delta_std;    // of s' - s
};

// Per-dim statistics of transitions given as columns. A std below 1e-6 (a dim that never
// moved) becomes 1, so it is not divided by zero. InvalidArgument for no columns or
// mismatched column counts.
Result<DynamicsStats> ComputeDynamicsStats(const Eigen::MatrixXf& obs, const Eigen::MatrixXf& action,
                                           const Eigen::MatrixXf& next_obs);

class DynamicsLearner {
 public:
  // The network: [s; a] -> delta (obs_dim), hidden config.critic.hidden with ReLU, linear
  // output; Adam at optim.critic_lr. InvalidArgument for non-positive dims or widths.
  static Result<std::unique_ptr<DynamicsLearner>> Create(const common::EnvSpec& spec,
                                                         const common::ExperimentConfig& config, common::Rng& init_rng);

  // Fixes the normalisation (before the first Update). Sizes must match the spec (TDM_CHECK).
  void SetStats(const DynamicsStats& stats);
  bool has_stats() const { return has_stats_; }

  // One Adam step on `batch` (observation, action, next_observation are read). Returns the
  // loss; a non-finite loss or gradient skips the step (counted).
  double Update(const Batch& batch);

  // Predicted s' for states and actions given as columns (for tests and diagnostics).
  Eigen::MatrixXf Predict(const Eigen::MatrixXf& obs, const Eigen::MatrixXf& action);

  const common::Mlp& network() const { return net_; }
  const common::Adam& optimizer() const { return adam_; }
  const DynamicsStats& stats() const { return stats_; }
  int64_t updates() const { return updates_; }
  int64_t nonfinite() const { return nonfinite_; }

  // For checkpoints: the network, Adam state and counters, restored as they were saved.
  common::Mlp& mutable_network() { return net_; }
  common::Adam& mutable_optimizer() { return adam_; }
  void set_counters(int64_t updates, int64_t nonfinite) {
    updates_ = updates;
    nonfinite_ = nonfinite;
  }

 private:
  DynamicsLearner(const common::EnvSpec& spec, const common::ExperimentConfig& config);
  void FillInput(const Eigen::MatrixXf& obs, const Eigen::MatrixXf& action);

  common::EnvSpec spec_;
  common::Mlp net_;
  common::Adam adam_;
  DynamicsStats stats_;
  bool has_stats_ = false;
  int64_t updates_ = 0, nonfinite_ = 0;
  Eigen::MatrixXf input_, target_, dloss_;
  Eigen::VectorXf grad_;
  common::MlpWorkspace ws_;
};

}  // namespace tdm::learner
