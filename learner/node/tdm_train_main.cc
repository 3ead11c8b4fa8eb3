// tdm-train: deterministic single-process TDM training on a MuJoCo task.
//
//   tdm-train --config deploy/configs/reacher7dof.pbtxt [--set field.path=value ...]
//             [--resume] [--log-level info]
// --resume continues the run in run.output_dir/run.name from its last checkpoint, to this
// config's run.env_steps (a larger budget extends a finished run).
// Exit codes: 0 done, 1 runtime failure, 2 bad config or command line.

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include <spdlog/spdlog.h>

#include "actor/mujoco/mujoco_env.h"
#include "actor/mujoco/tasks.h"
#include "common/log.h"
#include "common/proto/config_io.h"
#include "learner/node/trainer.h"

namespace {

constexpr const char* kUsage =
    "usage: tdm-train --config FILE [--set field.path=value]... [--resume] [--log-level LEVEL]\n"
    "  --config FILE      experiment config, protobuf text format (deploy/configs/*.pbtxt)\n"
    "  --set PATH=VALUE   override one field, e.g. --set run.env_steps=2000 --set optim.loss=MSE\n"
    "  --resume           continue the run folder's run from its last checkpoint (checkpoint.pb,\n"
    "                     replay.<n>.snapshot, progress.csv) up to run.env_steps\n"
    "  --log-level LEVEL  trace, debug, info (default; or $TDM_LOG_LEVEL), warn, error\n";

int Fail(int code, const std::string& message) {
  tdm::common::Logger("tdm-train")->error("{}", message);
  return code;
}

}  // namespace

int main(int argc, char** argv) {
  std::string config_path, log_level;
  std::vector<std::string> overrides;
  bool resume = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    const bool has_value = i + 1 < argc;
    if (arg == "--version") {
      std::printf("tdm-train %s\n", TDM_VERSION);
      return 0;
    }
    if (arg == "--help" || arg == "-h") {
      std::fputs(kUsage, stdout);
      return 0;
    } else if (arg == "--config" && has_value) {
      config_path = argv[++i];
    } else if (arg == "--set" && has_value) {
      overrides.emplace_back(argv[++i]);
    } else if (arg == "--resume") {
      resume = true;
    } else if (arg == "--log-level" && has_value) {
      log_level = argv[++i];
    } else {
      std::fprintf(stderr, "tdm-train: unknown or incomplete argument '%s'\n%s", arg.c_str(), kUsage);
      return tdm::common::kConfigErrorExitCode;
    }
  }
  if (!tdm::common::InitLogging(log_level)) {
    std::fprintf(stderr, "tdm-train: --log-level '%s' is not a level (expected trace..critical, off)\n",
                 log_level.c_str());
    return tdm::common::kConfigErrorExitCode;
  }
  if (config_path.empty()) {
    std::fprintf(stderr, "tdm-train: --config is required\n%s", kUsage);
    return tdm::common::kConfigErrorExitCode;
  }
  tdm::actor::InstallMujocoLogHandlers();

  auto config = tdm::common::LoadConfigFile(config_path, overrides, tdm::actor::TaskNames());
  if (!config.ok()) return Fail(tdm::common::kConfigErrorExitCode, config.status().ToString());

  auto env = tdm::actor::MakeTask(config->task.name, config->task.horizon);
  if (!env.ok()) return Fail(tdm::common::kConfigErrorExitCode, env.status().ToString());
  auto eval_env = tdm::actor::MakeTask(config->task.name, config->task.horizon);
  if (!eval_env.ok()) return Fail(tdm::common::kConfigErrorExitCode, eval_env.status().ToString());

  auto trainer = tdm::learner::Trainer::Create(*config, tdm::common::ToText(*config), std::move(env).value(),
                                               std::move(eval_env).value());
  if (!trainer.ok()) return Fail(tdm::common::kConfigErrorExitCode, trainer.status().ToString());
  const tdm::Status status = (*trainer)->Run(resume);
  if (!status.ok()) return Fail(1, "training failed: " + status.ToString());
  return 0;
}
