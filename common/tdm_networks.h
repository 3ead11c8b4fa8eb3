#pragma once
// The networks' shapes (the TDM's two and the model-based baseline's), shared by the learner that trains them and the
// actors and planner that run them:
//   policy pi: [s; g; tau] (obs + goal + 1) -> a (action_dim, tanh)
//   critic f:  [s; a; g; tau] (obs + action + goal + 1) -> f (goal_dim, linear); Q = -|f - g|
// Pure.

#include "common/config.h"
#include "common/env_spec.h"
#include "common/mlp.h"

namespace tdm::common {

inline MlpShape TdmPolicyShape(const EnvSpec& spec, const NetworkConfig& net) {
  return MlpShape{spec.observation_dim + spec.goal_dim() + 1,
                  net.hidden,
                  spec.action_dim,
                  net.activation,
                  OutputActivation::kTanh,
                  net.layer_norm};
}

inline MlpShape TdmCriticShape(const EnvSpec& spec, const NetworkConfig& net) {
  return MlpShape{spec.observation_dim + spec.action_dim + spec.goal_dim() + 1,
                  net.hidden,
                  spec.goal_dim(),
                  net.activation,
                  OutputActivation::kLinear,
                  net.layer_norm};
}

// The model-based baseline's dynamics MLP: [s; a] -> the normalised state change, the critic
// block's widths, ReLU, linear output (paper appendix A).
inline MlpShape DynamicsShape(const EnvSpec& spec, const NetworkConfig& net) {
  return MlpShape{spec.observation_dim + spec.action_dim, net.hidden, spec.observation_dim, Activation::kRelu,
                  OutputActivation::kLinear};
}

// The critic a run trains: the TDM's f, or a baseline's scalar Q(s, a, g) (same inputs, the tau
// input held at 0; one linear output).
inline MlpShape CriticShape(const EnvSpec& spec, const ExperimentConfig& config) {
  MlpShape shape = TdmCriticShape(spec, config.critic);
  if (!IsTdm(config.algorithm)) shape.output_dim = 1;
  return shape;
}

}  // namespace tdm::common
