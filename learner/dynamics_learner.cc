#include "learner/dynamics_learner.h"

#include <cmath>

#include <fmt/format.h>

#include "common/check.h"
#include "common/elementwise.h"
#include "common/tdm_networks.h"

namespace tdm::learner {
namespace {

constexpr float kMinStd = 1e-6f;

void MeanStd(const Eigen::MatrixXf& x, Eigen::VectorXf* mean, Eigen::VectorXf* std) {
  *mean = x.rowwise().mean();
  *std = ((x.colwise() - *mean).array().square().rowwise().mean()).sqrt().matrix();
  for (Eigen::Index i = 0; i < std->size(); ++i) {
    if (!((*std)[i] >= kMinStd)) (*std)[i] = 1.0f;
  }
}

}  // namespace

Result<DynamicsStats> ComputeDynamicsStats(const Eigen::MatrixXf& obs, const Eigen::MatrixXf& action,
                                           const Eigen::MatrixXf& next_obs) {
  if (obs.cols() == 0 || obs.cols() != action.cols() || obs.cols() != next_obs.cols() ||
      obs.rows() != next_obs.rows()) {
    return InvalidArgumentError(
        fmt::format("ComputeDynamicsStats: {} states, {} actions, {} next states (expected "
                    "the same number > 0)",
                    obs.cols(), action.cols(), next_obs.cols()));
  }
  DynamicsStats stats;
  MeanStd(obs, &stats.obs_mean, &stats.obs_std);
  MeanStd(action, &stats.action_mean, &stats.action_std);
  MeanStd(next_obs - obs, &stats.delta_mean, &stats.delta_std);
  return stats;
}

DynamicsLearner::DynamicsLearner(const common::EnvSpec& spec, const common::ExperimentConfig& config)
    : spec_(spec),
      net_(common::DynamicsShape(spec, config.critic)),
      adam_(net_.num_params(), common::AdamConfig{config.optim.critic_lr, config.optim.adam_beta1,
                                                  config.optim.adam_beta2, config.optim.adam_eps}) {}

Result<std::unique_ptr<DynamicsLearner>> DynamicsLearner::Create(const common::EnvSpec& spec,
                                                                 const common::ExperimentConfig& config,
                                                                 common::Rng& init_rng) {
  if (spec.observation_dim <= 0 || spec.action_dim <= 0) {
    return InvalidArgumentError(
        fmt::format("DynamicsLearner: obs {} / action {} dims (expected > 0)", spec.observation_dim, spec.action_dim));
  }
  for (int w : config.critic.hidden) {
    if (w <= 0) return InvalidArgumentError(fmt::format("DynamicsLearner: hidden width {} (expected > 0)", w));
  }
  if (!common::HiddenBiasInitOk(config.critic.hidden_bias_init)) {
    return InvalidArgumentError(fmt::format("DynamicsLearner: critic.hidden_bias_init {} (expected in [-1, 1])",
                                            config.critic.hidden_bias_init));
  }
  std::unique_ptr<DynamicsLearner> learner(new DynamicsLearner(spec, config));
  learner->net_.InitRlkit(init_rng, common::Mlp::kRlkitLastInit, static_cast<float>(config.critic.hidden_bias_init));
  return learner;
}

void DynamicsLearner::SetStats(const DynamicsStats& stats) {
  const int o = spec_.observation_dim, a = spec_.action_dim;
  TDM_CHECK(stats.obs_mean.size() == o && stats.obs_std.size() == o && stats.action_mean.size() == a &&
                stats.action_std.size() == a && stats.delta_mean.size() == o && stats.delta_std.size() == o,
            "DynamicsLearner::SetStats: sizes do not match obs {} / action {}", o, a);
  stats_ = stats;
  has_stats_ = true;
}

void DynamicsLearner::FillInput(const Eigen::MatrixXf& obs, const Eigen::MatrixXf& action) {
  const int o = spec_.observation_dim;
  input_.resize(o + spec_.action_dim, obs.cols());
  input_.topRows(o) = ((obs.colwise() - stats_.obs_mean).array().colwise() / stats_.obs_std.array()).matrix();
  input_.bottomRows(spec_.action_dim) =
      ((action.colwise() - stats_.action_mean).array().colwise() / stats_.action_std.array()).matrix();
}

double DynamicsLearner::Update(const Batch& batch) {
  TDM_CHECK(has_stats_, "DynamicsLearner::Update before SetStats");
  FillInput(batch.observation, batch.action);
  common::Forward(net_, input_, &ws_);
  target_ = (((batch.next_observation - batch.observation).colwise() - stats_.delta_mean).array().colwise() /
             stats_.delta_std.array())
                .matrix();
  const Eigen::MatrixXf& pred = ws_.output();
  const float n = static_cast<float>(pred.size());
  dloss_ = 2.0f * (pred - target_) / n;
  const double loss = (pred - target_).squaredNorm() / n;
  common::Backward(net_, input_, &ws_, dloss_, common::OutputGradient::kPostActivation, &grad_);
  ++updates_;
  if (!std::isfinite(loss) || !common::Elementwise().all_finite(grad_.data(), grad_.size())) {
    ++nonfinite_;
    return loss;
  }
  adam_.Step(&net_.params(), grad_);
  return loss;
}

Eigen::MatrixXf DynamicsLearner::Predict(const Eigen::MatrixXf& obs, const Eigen::MatrixXf& action) {
  FillInput(obs, action);
  common::Forward(net_, input_, &ws_);
  return obs +
         ((ws_.output().array().colwise() * stats_.delta_std.array()).colwise() + stats_.delta_mean.array()).matrix();
}

}  // namespace tdm::learner
