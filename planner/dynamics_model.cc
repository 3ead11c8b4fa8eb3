#include "planner/dynamics_model.h"

#include <fmt/format.h>

#include "common/check.h"

namespace tdm::planner {

namespace {

Status CheckNormalizer(const char* name, const Normalizer& n, int dim) {
  if (n.mean.size() != dim || n.stddev.size() != dim) {
    return InvalidArgumentError(fmt::format("dynamics model: {} normaliser has sizes {}/{}, expected {}", name,
                                            n.mean.size(), n.stddev.size(), dim));
  }
  for (int i = 0; i < dim; ++i) {
    if (!std::isfinite(n.mean[i]) || !std::isfinite(n.stddev[i]) || !(n.stddev[i] > 0)) {
      return InvalidArgumentError(fmt::format("dynamics model: {} normaliser dim {} is mean {} std {}, expected finite "
                                              "with std > 0", name, i, n.mean[i], n.stddev[i]));
    }
  }
  return OkStatus();
}

}  // namespace

Result<DynamicsModel> DynamicsModel::Create(const common::EnvSpec& spec, common::Mlp net, Normalizer obs,
                                            Normalizer action, Normalizer delta, int64_t version) {
  const int o = spec.observation_dim, a = spec.action_dim;
  if (net.shape().input_dim != o + a || net.shape().output_dim != o ||
      net.shape().output_activation != common::OutputActivation::kLinear) {
    return InvalidArgumentError(fmt::format("dynamics model: network {} -> {}, expected {} -> {} with a linear output",
                                            net.shape().input_dim, net.shape().output_dim, o + a, o));
  }
  TDM_RETURN_IF_ERROR(CheckNormalizer("obs", obs, o));
  TDM_RETURN_IF_ERROR(CheckNormalizer("action", action, a));
  TDM_RETURN_IF_ERROR(CheckNormalizer("delta", delta, o));
  return DynamicsModel(std::move(net), std::move(obs), std::move(action), std::move(delta), version);
}

void DynamicsModel::Predict(const Eigen::MatrixXf& states, const Eigen::MatrixXf& actions, Eigen::MatrixXf* next,
                            Scratch* scratch) const {
  const int o = static_cast<int>(obs_.mean.size()), a = static_cast<int>(action_.mean.size());
  const int n = static_cast<int>(states.cols());
  TDM_CHECK(states.rows() == o && actions.rows() == a && actions.cols() == n,
            "DynamicsModel::Predict: states {}x{} actions {}x{}, expected {}xN and {}xN", states.rows(), states.cols(),
            actions.rows(), actions.cols(), o, a);
  scratch->input.resize(o + a, n);
  scratch->input.topRows(o) = (states.colwise() - obs_.mean).array().colwise() / obs_.stddev.array();
  scratch->input.bottomRows(a) = (actions.colwise() - action_.mean).array().colwise() / action_.stddev.array();
  common::Forward(net_, scratch->input, &scratch->workspace);
  *next = states + ((scratch->workspace.output().array().colwise() * delta_.stddev.array()).colwise() +
                    delta_.mean.array()).matrix();
}

}  // namespace tdm::planner
