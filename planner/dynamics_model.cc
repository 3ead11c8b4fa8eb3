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
      return InvalidArgumentError(
          fmt::format("dynamics model: {} normaliser dim {} is mean {} std {}, expected finite "
                      "with std > 0",
                      name, i, n.mean[i], n.stddev[i]));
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
  *next =
      states + ((scratch->workspace.output().array().colwise() * delta_.stddev.array()).colwise() + delta_.mean.array())
                   .matrix();
}

Eigen::VectorXf PackDynamics(const DynamicsModel& model) {
  const Eigen::VectorXf& params = model.network().params();
  const Normalizer* parts[] = {&model.obs_normalizer(), &model.action_normalizer(), &model.delta_normalizer()};
  int64_t size = params.size();
  for (const Normalizer* n : parts) size += n->mean.size() + n->stddev.size();
  Eigen::VectorXf packed(size);
  int64_t at = 0;
  const auto put = [&](const Eigen::VectorXf& v) {
    packed.segment(at, v.size()) = v;
    at += v.size();
  };
  put(params);
  for (const Normalizer* n : parts) {
    put(n->mean);
    put(n->stddev);
  }
  return packed;
}

int64_t PackedDynamicsSize(const common::EnvSpec& spec, const common::MlpShape& shape) {
  return common::Mlp(shape).num_params() + 4 * int64_t{spec.observation_dim} + 2 * int64_t{spec.action_dim};
}

Result<DynamicsModel> UnpackDynamics(const common::EnvSpec& spec, const common::MlpShape& shape,
                                     const Eigen::VectorXf& packed, int64_t version) {
  const int64_t expected = PackedDynamicsSize(spec, shape);
  if (packed.size() != expected) {
    return InvalidArgumentError(fmt::format("dynamics model: {} packed values, expected {} (network and normalisers)",
                                            packed.size(), expected));
  }
  if (!packed.allFinite()) return InvalidArgumentError("dynamics model: a packed value is not finite");
  common::Mlp net(shape);
  int64_t at = 0;
  const auto take = [&](int64_t n) {
    Eigen::VectorXf v = packed.segment(at, n);
    at += n;
    return v;
  };
  net.params() = take(net.num_params());
  const int o = spec.observation_dim, a = spec.action_dim;
  Normalizer obs{take(o), take(o)};
  Normalizer action{take(a), take(a)};
  Normalizer delta{take(o), take(o)};
  return DynamicsModel::Create(spec, std::move(net), std::move(obs), std::move(action), std::move(delta), version);
}

}  // namespace tdm::planner
