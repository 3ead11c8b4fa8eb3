// tdm-train: deterministic single-process TDM training on a MuJoCo task.
//
//   tdm-train --config deploy/configs/reacher7dof.pbtxt [--set field.path=value ...]
//             [--resume | --overwrite] [--log-level info]
// --resume continues the run in run.output_dir/run.name from its last checkpoint, to this
// config's run.env_steps (a larger budget extends a finished run). A folder that holds a run
// is refused without --resume; --overwrite moves it aside to <folder>.<n> first.
// SIGINT or SIGTERM: a checkpoint is written between two env steps and it exits 130 / 143;
// --resume continues from there.
// Exit codes: 0 done, 1 runtime failure, 2 bad config or command line (or a run folder that
// does not fit it: a run without --resume, a --resume whose config or task model differs from
// the checkpoint's), 130 / 143 stopped by SIGINT / SIGTERM.

#include <string>
#include <variant>

#include <spdlog/spdlog.h>

#include "actor/mujoco/mujoco_env.h"
#include "actor/mujoco/tasks.h"
#include "apps/trainer.h"
#include "common/log.h"
#include "common/proto/cli.h"
#include "common/proto/config_io.h"
#include "common/stop_signal.h"

namespace {

int Fail(int code, const std::string& message) {
  tdm::common::Logger("tdm-train")->error("{}", message);
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  auto parsed = tdm::common::ParseCommandLine(
      argc, argv, "tdm-train", "Deterministic single-process training on a MuJoCo task.",
      {{"--resume",
        "continue the run folder's run from its last checkpoint (checkpoint.pb, replay.<n>.snapshot, "
        "progress.csv) up to run.env_steps",
        "", true},
       {"--overwrite", "a new run even where the run folder holds one: move that folder aside to <folder>.<n>", "",
        true}},
      tdm::actor::TaskNames());
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const tdm::common::CliResult& cli = std::get<tdm::common::CliResult>(parsed);
  const tdm::common::ExperimentConfig& config = cli.config;
  const bool resume = cli.flags.at("--resume") == "true";
  const bool overwrite = cli.flags.at("--overwrite") == "true";
  if (resume && overwrite)
    return Fail(tdm::common::kConfigErrorExitCode, "--resume and --overwrite exclude each other");
  tdm::actor::InstallMujocoLogHandlers();
  tdm::common::InstallStopSignalHandlers();

  auto env = tdm::actor::MakeTask(config.task);
  if (!env.ok()) return Fail(tdm::common::kConfigErrorExitCode, env.status().ToString());
  auto eval_env = tdm::actor::MakeTask(config.task);
  if (!eval_env.ok()) return Fail(tdm::common::kConfigErrorExitCode, eval_env.status().ToString());

  auto trainer =
      tdm::apps::Trainer::Create(config, cli.config_text, std::move(env).value(), std::move(eval_env).value());
  if (!trainer.ok()) return Fail(tdm::common::kConfigErrorExitCode, trainer.status().ToString());
  (*trainer)->set_stop([] { return tdm::common::StopRequested(); });
  const tdm::Status status = (*trainer)->Run(resume, overwrite);
  if ((*trainer)->refused()) return Fail(tdm::common::ExitCodeForOpenFailure(status), status.message());
  if (!status.ok()) return Fail(1, "training failed: " + status.ToString());
  return (*trainer)->interrupted() ? tdm::common::StopExitCode() : 0;
}
