#pragma once
// RunLearner: what a training run trains, behind one small interface, so that the run (and
// tdm-train and the learner node above it) never asks which algorithm it holds.
//  - TdmRunLearner: the TDM networks (and the DDPG / HER baselines, which share its update);
//  - ModelRunLearner: the model-based baseline's dynamics model (its TdmLearner idles).
// Both take the run's sampled batches; they differ in what an update is, what fixes their
// normalisation, and what their networks are to a planner and on the wire.
// Not thread-safe: the run's thread owns it.

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "actor/env.h"
#include "actor/policy.h"
#include "common/config.h"
#include "common/status.h"
#include "learner/batch.h"
#include "learner/dynamics_learner.h"
#include "learner/relabel.h"
#include "learner/run/progress.h"
#include "learner/tdm_learner.h"
#include "planner/planner.h"

namespace tdm::learner {

// One network as it goes on the wire: its name there ("policy", "critic", "dynamics") and its
// packed parameters.
using WireNetwork = std::pair<std::string, Eigen::VectorXf>;

// The transitions a normalisation is computed from, one column each.
struct NormalizationData {
  Eigen::MatrixXf observations, actions, next_observations;
};

class RunLearner {
 public:
  virtual ~RunLearner() = default;

  // The random-action episodes whose transitions fix this learner's normalisation before any
  // update (0 = none is needed).
  virtual int normalization_episodes() const = 0;
  // Computes and sets the normalisation from `data` (at least one transition).
  virtual Status Normalize(const NormalizationData& data) = 0;
  // What the normalisation is of, in log lines ("input", "dynamics model").
  virtual const char* normalization_name() const = 0;
  // It has its normalisation, or needs none.
  virtual bool normalized() const = 0;
  // Whether it can be updated, evaluated and published (a model waits for its normalisation).
  virtual bool ready() const = 0;

  // One gradient step on `batch` (sampled with `provenance` from a replay that had `inserted`
  // transitions inserted); its losses and health go into `averages`.
  virtual void Update(const Batch& batch, const std::vector<GoalProvenance>& provenance, int64_t inserted,
                      UpdateAverages* averages) = 0;
  virtual int64_t updates() const = 0;    // gradient steps so far
  virtual int64_t nonfinite() const = 0;  // of them, refused as non-finite
  // What the loss it reports is the loss of, in progress lines ("critic", "model").
  virtual const char* loss_name() const = 0;

  // Its current networks into an in-process consumer: the acting `policy` (may be null) and a
  // `planner` (may be null) that plans through them.
  virtual Status InstallInto(actor::Policy* policy, planner::Planner* planner) const = 0;
  // Its current networks as the learner node publishes them (empty while not ready()).
  virtual Result<std::vector<WireNetwork>> WireNetworks() const = 0;
};

// The TDM (DDPG, HER) networks of `tdm`. Its input normalisation (optim.input_normalization_episodes)
// also needs goals: as many as transitions, drawn from `goal_env` (may be null when the config
// asks for none) on a stream of its own of the seed.
std::unique_ptr<RunLearner> MakeTdmRunLearner(const common::ExperimentConfig& config, TdmLearner* tdm,
                                              const actor::Env* goal_env);

// The dynamics model of `dynamics` (normalised from optim.dynamics_normalization_episodes).
std::unique_ptr<RunLearner> MakeModelRunLearner(const common::ExperimentConfig& config, const common::EnvSpec& spec,
                                                DynamicsLearner* dynamics);

}  // namespace tdm::learner
