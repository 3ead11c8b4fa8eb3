#pragma once
// DynamicsModel: the model-based baseline's learned dynamics (Nagabandi et al. 2017;
// docs/reference.md §1.9): an MLP over the normalised [s; a] that predicts the normalised state
// change, so
//   s' = s + delta_mean + delta_std .* net([(s - obs_mean) ./ obs_std; (a - act_mean) ./ act_std]).
// The statistics come from random-policy rollouts and the network is trained online by the
// experiments' model-based learner; this header is the interface the planner's `model_based`
// mode (random shooting, eq. 1 with 512 sequences x 15 steps) plans through.
// Predict is const and allocation-free once `scratch` is sized, so one model may serve several
// threads, each with its own scratch.

#include <cstdint>

#include <Eigen/Core>

#include "common/env_spec.h"
#include "common/mlp.h"
#include "common/status.h"

namespace tdm::planner {

struct Normalizer {
  Eigen::VectorXf mean;    // per dim
  Eigen::VectorXf stddev;  // per dim, > 0
  static Normalizer Identity(int dim) { return {Eigen::VectorXf::Zero(dim), Eigen::VectorXf::Ones(dim)}; }
};

class DynamicsModel {
 public:
  // InvalidArgument (naming the part) unless net is (obs + action) -> obs with a linear output
  // and every normaliser has the right size, finite values and positive stddev.
  static Result<DynamicsModel> Create(const common::EnvSpec& spec, common::Mlp net, Normalizer obs, Normalizer action,
                                      Normalizer delta, int64_t version = 0);

  struct Scratch {
    Eigen::MatrixXf input;
    common::MlpWorkspace workspace;
  };
  // next (obs x N) for states (obs x N) and actions (action x N).
  void Predict(const Eigen::MatrixXf& states, const Eigen::MatrixXf& actions, Eigen::MatrixXf* next,
               Scratch* scratch) const;

  const common::Mlp& network() const { return net_; }
  common::Mlp& mutable_network() { return net_; }
  const Normalizer& obs_normalizer() const { return obs_; }
  const Normalizer& action_normalizer() const { return action_; }
  const Normalizer& delta_normalizer() const { return delta_; }
  int64_t version() const { return version_; }

 private:
  DynamicsModel(common::Mlp net, Normalizer obs, Normalizer action, Normalizer delta, int64_t version)
      : net_(std::move(net)),
        obs_(std::move(obs)),
        action_(std::move(action)),
        delta_(std::move(delta)),
        version_(version) {}
  common::Mlp net_;
  Normalizer obs_, action_, delta_;
  int64_t version_;
};

// The model as one vector, for the weights channel (network "dynamics"): the network's
// parameters, then the obs, action and delta normalisers, each mean then stddev.
Eigen::VectorXf PackDynamics(const DynamicsModel& model);
// The packed size for a network of `shape` on `spec`.
int64_t PackedDynamicsSize(const common::EnvSpec& spec, const common::MlpShape& shape);
// The model back from PackDynamics's vector; InvalidArgument (naming the part) for a wrong
// size, a non-finite value or a non-positive stddev, with nothing built.
Result<DynamicsModel> UnpackDynamics(const common::EnvSpec& spec, const common::MlpShape& shape,
                                     const Eigen::VectorXf& packed, int64_t version);

}  // namespace tdm::planner
