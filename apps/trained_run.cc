#include "apps/trained_run.h"

#include <spdlog/spdlog.h>

#include "actor/mujoco/mujoco_env.h"
#include "actor/mujoco/tasks.h"
#include "common/log.h"
#include "common/proto/config_io.h"
#include "common/rng.h"

namespace tdm::apps {

Result<TrainedRun> LoadTrainedRun(const std::string& dir) {
  actor::InstallMujocoLogHandlers();
  TrainedRun run;
  TDM_ASSIGN_OR_RETURN(run.config, common::LoadConfigFile(dir + "/config.pbtxt", {}, actor::TaskNames()));
  TDM_ASSIGN_OR_RETURN(run.env, actor::MakeTask(run.config.task));
  const common::EnvSpec& spec = run.env->spec();
  common::Rng init(0);  // overwritten by the checkpoint
  TDM_ASSIGN_OR_RETURN(run.learner, learner::TdmLearner::Create(spec, run.config, init));
  if (run.config.algorithm == common::Algorithm::kModelBased) {
    TDM_ASSIGN_OR_RETURN(run.dynamics, learner::DynamicsLearner::Create(spec, run.config, init));
  }
  const std::string checkpoint = dir + "/checkpoint.pb";
  TDM_RETURN_IF_ERROR(ReadCheckpoint(checkpoint, run.learner.get(), &run.extras, run.dynamics.get()));
  // evaluating a policy on a model it did not train on is allowed (that may be the point), but said
  if (Status same = learner::CheckResumeModel(checkpoint, run.extras.model_fingerprint, spec); !same.ok()) {
    common::Logger("trained_run")->warn("{}: {}", dir, same.message());
  }
  return run;
}

}  // namespace tdm::apps
