#pragma once
// A trained run folder, loaded once the same way by everything that uses one: tdm-eval, the
// Python package (tdm.load_run) and tools. The folder holds config.pbtxt (the resolved config
// the run was trained with) and checkpoint.pb (learner_node / tdm-train write both).

#include <memory>
#include <string>

#include "actor/env.h"
#include "common/config.h"
#include "common/status.h"
#include "learner/dynamics_learner.h"
#include "learner/run/checkpoint_io.h"
#include "learner/tdm_learner.h"

namespace tdm::apps {

struct TrainedRun {
  common::ExperimentConfig config;
  std::unique_ptr<actor::Env> env;                     // the run's task (its spec; evaluation)
  std::unique_ptr<learner::TdmLearner> learner;        // policy and critic as checkpointed
  std::unique_ptr<learner::DynamicsLearner> dynamics;  // a model-based run's dynamics model, else null
  learner::CheckpointExtras extras;                    // env steps, episodes, the config text, ...
};

// Loads `dir`/config.pbtxt (parsed and validated as every config), makes the task and fresh
// networks of the config's shapes, and reads `dir`/checkpoint.pb into them (its checksum and
// finiteness checks included). NotFound or InvalidArgument naming the file and the problem.
Result<TrainedRun> LoadTrainedRun(const std::string& dir);

}  // namespace tdm::apps
