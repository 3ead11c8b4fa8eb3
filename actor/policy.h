#pragma once
// Policy: in-process inference of the TDM policy a = pi(s, g, tau) (eq. 9), one sample at
// a time, for actors and evaluation. Holds its own copy of the network so the learner
// can keep training while an actor acts; SetParams installs new weights.
// Not thread-safe: one owner thread.

#include <cstdint>

#include <Eigen/Core>

#include "common/controller.h"
#include "common/env_spec.h"
#include "common/mlp.h"
#include "common/status.h"

namespace tdm::actor {

class Policy final : public common::Controller {
 public:
  // `network` must take [s; g; tau] (obs_dim + goal_dim + 1) and output action_dim.
  Policy(const common::EnvSpec& spec, common::Mlp network);

  // Installs new parameters. InvalidArgument if the size differs or a value is not finite
  // (the old parameters stay).
  Status SetParams(const Eigen::VectorXf& params, int64_t version);

  // The deterministic action in [-1, 1] for (s, g, tau). Requires matching sizes.
  Eigen::VectorXd Act(const Eigen::VectorXd& observation, const Eigen::VectorXd& goal, int tau) override;

  int64_t version() const override { return version_; }

  // A trial forward pass of `params` (this network's shape) on probe inputs: zero, +1 and -1
  // observations and goals at tau 0 and tau_max. InvalidArgument naming the first non-finite
  // action, the sizes as SetParams. Weights are adopted only after this passes.
  Status TrialForward(const Eigen::VectorXf& params, int tau_max) const;
  const common::Mlp& network() const { return network_; }

 private:
  common::EnvSpec spec_;
  common::Mlp network_;
  common::MlpWorkspace workspace_;
  Eigen::MatrixXf input_;
  int64_t version_ = 0;
};

}  // namespace tdm::actor
