#include "actor/policy.h"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "common/check.h"
#include "common/elementwise.h"

namespace tdm::actor {

Policy::Policy(const common::EnvSpec& spec, common::Mlp network) : spec_(spec), network_(std::move(network)) {
  TDM_CHECK(network_.shape().input_dim == spec.observation_dim + spec.goal_dim() + 1 &&
                network_.shape().output_dim == spec.action_dim,
            "Policy: network {} -> {} does not fit obs {} goal {} action {}", network_.shape().input_dim,
            network_.shape().output_dim, spec.observation_dim, spec.goal_dim(), spec.action_dim);
  input_.resize(network_.shape().input_dim, 1);
}

Status Policy::SetParams(const Eigen::VectorXf& params, int64_t version) {
  if (params.size() != network_.num_params()) {
    return InvalidArgumentError(
        fmt::format("Policy::SetParams: {} parameters, expected {}", params.size(), network_.num_params()));
  }
  if (!common::Elementwise().all_finite(params.data(), params.size()))
    return InvalidArgumentError("Policy::SetParams: non-finite parameter");
  network_.params() = params;
  version_ = version;
  return OkStatus();
}

Status Policy::TrialForward(const Eigen::VectorXf& params, int tau_max) const {
  Policy trial(spec_, network_);
  TDM_RETURN_IF_ERROR(trial.SetParams(params, 0));
  const int o = spec_.observation_dim, g = spec_.goal_dim();
  for (double level : {0.0, 1.0, -1.0}) {
    for (int tau : {0, std::max(0, tau_max)}) {
      const Eigen::VectorXd action =
          trial.Act(Eigen::VectorXd::Constant(o, level), Eigen::VectorXd::Constant(g, level), tau);
      for (Eigen::Index i = 0; i < action.size(); ++i) {
        if (!std::isfinite(action[i])) {
          return InvalidArgumentError(
              fmt::format("trial forward pass (inputs {}, tau {}): action[{}] is {}, expected "
                          "a finite value",
                          level, tau, i, action[i]));
        }
      }
    }
  }
  return OkStatus();
}

Eigen::VectorXd Policy::Act(const Eigen::VectorXd& observation, const Eigen::VectorXd& goal, int tau) {
  TDM_CHECK(observation.size() == spec_.observation_dim && goal.size() == spec_.goal_dim(),
            "Policy::Act: obs {} goal {} expected {} {}", observation.size(), goal.size(), spec_.observation_dim,
            spec_.goal_dim());
  const int o = spec_.observation_dim, g = spec_.goal_dim();
  input_.col(0).head(o) = observation.cast<float>();
  input_.col(0).segment(o, g) = goal.cast<float>();
  input_(o + g, 0) = static_cast<float>(tau);
  common::Forward(network_, input_, &workspace_);
  return workspace_.output().col(0).cast<double>();
}

}  // namespace tdm::actor
