// tdm-planner: the MPC planner service of a distributed run (see planner/node/planner_node.h).
//   tdm-planner --config FILE --key FILE|--insecure [--planner-id 0] [--lcm-url URL] [--run-id ID] [--set ...]
// Exit codes: 0 on SIGINT/SIGTERM, 1 runtime failure, 2 bad config.

#include <cstdlib>

#include <spdlog/spdlog.h>

#include "actor/mujoco/mujoco_env.h"
#include "actor/mujoco/tasks.h"
#include "common/log.h"
#include "common/proto/cli.h"
#include "common/proto/config_io.h"
#include "common/stop_signal.h"
#include "lcmtypes/auth_flags.h"
#include "lcmtypes/node_bus.h"
#include "planner/node/planner_node.h"

int main(int argc, char** argv) {
  auto parsed = tdm::common::ParseCommandLine(
      argc, argv, "tdm-planner",
      "The MPC planner service: answers TDM_PLAN_REQUEST with eq. 8 / eq. 7 / model-based plans over the learner's "
      "newest weights.",
      tdm::wire::WithAuthFlags(
          {{"--planner-id", "this planner's id (sender planner-<id>)", "0"},
           {"--lcm-url", "LCM provider URL (default: $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)", ""},
           {"--run-id", "run id on the wire (default: run.name)", ""},
           {"--channel-prefix", "prefix for every channel name", ""}},
          /*robot_key_flag=*/false),
      tdm::actor::TaskNames());
  if (std::holds_alternative<int>(parsed)) return std::get<int>(parsed);
  auto& cli = std::get<tdm::common::CliResult>(parsed);
  tdm::common::InstallStopSignalHandlers();
  tdm::actor::InstallMujocoLogHandlers();

  tdm::planner::PlannerNodeOptions options;
  auto planner_id = tdm::common::FlagIntegerIn(cli.flags, "--planner-id", 0, 1023);
  if (!planner_id.ok()) {
    tdm::common::Logger("tdm-planner")->error("{}", planner_id.status().message());
    return tdm::common::kConfigErrorExitCode;
  }
  options.planner_id = static_cast<int>(*planner_id);
  options.run_id = cli.flags["--run-id"].empty() ? cli.config.run.name : cli.flags["--run-id"];
  options.channel_prefix = cli.flags["--channel-prefix"];
  auto log = tdm::common::Logger("planner-" + std::to_string(options.planner_id));

  auto auth = tdm::wire::AuthOptionsFromFlags(cli.flags, "tdm-planner", tdm::wire::Role::kPlanner,
                                              /*need_run_key=*/true, /*need_robot_key=*/false);
  if (!auth.ok()) {
    log->error("{}", auth.status().ToString());
    return tdm::common::kConfigErrorExitCode;
  }
  tdm::common::DropCounters bus_drops;
  auto bus = tdm::wire::OpenNodeBus(cli.flags["--lcm-url"], *auth, "planner-" + std::to_string(options.planner_id),
                                    &bus_drops);
  if (!bus.ok()) {
    log->error("{}", bus.status().ToString());
    return 1;
  }
  // the task's spec (dims, free goal dims and their box, metric) comes from its definition
  auto env = tdm::actor::MakeTask(cli.config.task);
  if (!env.ok()) {
    log->error("{}", env.status().ToString());
    return tdm::common::kConfigErrorExitCode;
  }
  auto node = tdm::planner::PlannerNode::Create(cli.config, (*env)->spec(), options, bus->bus());
  if (!node.ok()) {
    log->error("{}", node.status().ToString());
    return tdm::common::kConfigErrorExitCode;
  }
  bus->auth->CountDropsInto((*node)->mutable_drops());
  while (!tdm::common::StopRequested()) {
    auto handled = bus->bus()->HandleFor(std::chrono::milliseconds(5));
    if (!handled.ok() && !tdm::common::StopRequested()) log->error("{}", handled.status().ToString());
    (*node)->Tick();
  }
  const auto& c = (*node)->counters();
  log->info("planner exits: {} requests; replies ok {}, deadline {}, invalid {}, not ready {}, partial {}", c.requests,
            c.replies_ok, c.replies_deadline, c.replies_invalid, c.replies_not_ready, c.replies_partial);
  return tdm::common::StopExitCode();  // 0 unless a signal stopped it
}
