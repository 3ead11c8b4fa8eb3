// tdm-learner: the learner process of a distributed run (see learner/node/learner_node.h).
//   tdm-learner --config FILE --key FILE|--insecure [--lcm-url URL] [--run-id ID] [--resume] [--set ...]
// Writes runs/<run.name>/ (progress.csv, config.pbtxt, checkpoint.pb).
// Exit codes: 0 budget reached (or SIGINT/SIGTERM after a checkpoint), 1 runtime failure, 2 bad config.

#include <cstdlib>
#include <filesystem>
#include <thread>

#include <spdlog/spdlog.h>

#include "actor/mujoco/mujoco_env.h"
#include "actor/mujoco/tasks.h"
#include "common/log.h"
#include "common/proto/cli.h"
#include "common/proto/config_io.h"
#include "common/stop_signal.h"
#include "lcmtypes/auth_flags.h"
#include "lcmtypes/node_bus.h"
#include "learner/node/learner_node.h"

int main(int argc, char** argv) {
  auto parsed = tdm::common::ParseCommandLine(
      argc, argv, "tdm-learner", "The learner: replay, relabelled TDM updates, weights out to actors over LCM.",
      tdm::wire::WithAuthFlags(
          {{"--lcm-url", "LCM provider URL (default: $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)", ""},
           {"--run-id", "run id on the wire (default: run.name)", ""},
           {"--channel-prefix", "prefix for every channel name", ""},
           {"--resume", "continue from runs/<name>/checkpoint.pb", "", true},
           {"--overwrite", "a new run even where the run folder holds one: move that folder aside to <folder>.<n>", "",
            true}},
          /*robot_key_flag=*/false),
      tdm::actor::TaskNames());
  if (std::holds_alternative<int>(parsed)) return std::get<int>(parsed);
  auto& cli = std::get<tdm::common::CliResult>(parsed);
  tdm::common::InstallStopSignalHandlers();
  tdm::actor::InstallMujocoLogHandlers();
  auto log = tdm::common::Logger("learner");

  tdm::learner::LearnerNodeOptions options;
  options.run_id = cli.flags["--run-id"].empty() ? cli.config.run.name : cli.flags["--run-id"];
  options.channel_prefix = cli.flags["--channel-prefix"];
  options.run_dir = (std::filesystem::path(cli.config.run.output_dir) / cli.config.run.name).string();
  options.config_text = cli.config_text;
  options.resume = cli.flags["--resume"] == "true";
  options.overwrite = cli.flags["--overwrite"] == "true";
  if (options.resume && options.overwrite) {
    log->error("--resume and --overwrite exclude each other");
    return tdm::common::kConfigErrorExitCode;
  }

  auto auth = tdm::wire::AuthOptionsFromFlags(cli.flags, "tdm-learner", tdm::wire::Role::kLearner,
                                              /*need_run_key=*/true, /*need_robot_key=*/false);
  if (!auth.ok()) {
    log->error("{}", auth.status().ToString());
    return tdm::common::kConfigErrorExitCode;
  }
  tdm::common::DropCounters bus_drops;
  auto bus = tdm::wire::OpenNodeBus(cli.flags["--lcm-url"], *auth, "learner", &bus_drops);
  if (!bus.ok()) {
    log->error("{}", bus.status().ToString());
    return 1;
  }
  auto spec_env = tdm::actor::MakeTask(cli.config.task);
  auto eval_env = tdm::actor::MakeTask(cli.config.task);
  if (!spec_env.ok() || !eval_env.ok()) {
    log->error("{}", (spec_env.ok() ? eval_env.status() : spec_env.status()).ToString());
    return tdm::common::kConfigErrorExitCode;
  }
  auto node = tdm::learner::LearnerNode::Create(cli.config, (*spec_env)->spec(), options, std::move(eval_env).value(),
                                                bus->bus());
  if (!node.ok()) {
    log->error("{}", node.status().ToString());
    return tdm::common::ExitCodeForOpenFailure(node.status());
  }
  bus->auth->CountDropsInto((*node)->mutable_drops());
  int after_done = 0;
  const auto started = std::chrono::steady_clock::now();
  bool warned_no_actor = false;
  while (!tdm::common::StopRequested() && after_done < 20) {
    auto handled = bus->bus()->HandleFor(std::chrono::milliseconds((*node)->busy() ? 0 : 1));
    if (!handled.ok() && !tdm::common::StopRequested()) log->error("{}", handled.status().ToString());
    if (!warned_no_actor && (*node)->actors_heard() == 0 &&
        std::chrono::steady_clock::now() - started > std::chrono::seconds(5)) {
      warned_no_actor = true;
      log->warn("learner: {}", tdm::wire::NoPeerHint("actors", bus->lcm->url(), options.run_id));
    }
    const tdm::Status status = (*node)->Tick();
    if (!status.ok()) {
      log->error("learner failed: {}", status.ToString());
      return 1;
    }
    if ((*node)->done()) {
      ++after_done;  // keep announcing stop for a moment so every actor hears it
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
  }
  if (tdm::common::StopRequested() && !(*node)->done()) {
    const tdm::Status saved = (*node)->WriteCheckpointNow();
    if (saved.ok())
      log->info("interrupted: checkpoint written to {}/checkpoint.pb", options.run_dir);
    else
      log->error("interrupted: checkpoint failed: {}", saved.ToString());
  }
  return tdm::common::StopExitCode();  // 0 unless a signal stopped it
}
