// tdm-actor: one actor process of a distributed run (see actor/node/actor_node.h).
//   tdm-actor --config FILE --actor-id 2 --key FILE|--insecure [--robot-key FILE] [--lcm-url URL] [--run-id ID]
//             [--set ...]
// With robot.use_bridge the env is the hardware bridge (actor/hardware) on its own LCM
// instance (robot.lcm_url, else the same URL) and the robot prefix (--robot-prefix overrides).
// An actor waits for its learner, warning every 30 s, and exits 1 once none has been heard for
// --learner-timeout-s (at the start, or after the learner went quiet): one started after its
// run ended, or whose learner died, does not wait for ever.
// Exit codes: 0 the learner ended the run, 130/143 SIGINT/SIGTERM, 1 runtime failure (no learner
// included), 2 bad config.

#include <chrono>
#include <cstdlib>
#include <memory>

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "actor/hardware/hardware_bridge_env.h"
#include "actor/mujoco/mujoco_env.h"
#include "actor/mujoco/tasks.h"
#include "actor/node/actor_node.h"
#include "common/log.h"
#include "common/proto/cli.h"
#include "common/proto/config_io.h"
#include "common/stop_signal.h"
#include "lcmtypes/auth_flags.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/node_bus.h"
#include "lcmtypes/typed_subscribe.h"

int main(int argc, char** argv) {
  auto parsed = tdm::common::ParseCommandLine(
      argc, argv, "tdm-actor", "One actor: steps a MuJoCo task and streams transitions to tdm-learner over LCM.",
      tdm::wire::WithAuthFlags(
          {{"--actor-id", "this actor's id, unique in the run", "0"},
           {"--lcm-url", "LCM provider URL (default: $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)", ""},
           {"--run-id", "run id on the wire (default: run.name)", ""},
           {"--channel-prefix", "prefix for every channel name", ""},
           {"--seed", "rollout seed (default: derived from seed and actor id)", ""},
           {"--learner-timeout-s",
            "exit 1 when no learner has been heard for this long, at the start or after it went quiet "
            "(0: wait for ever)",
            "600"},
           {"--robot-prefix", "robot channel prefix with robot.use_bridge (default: robot.channel_prefix)", ""}},
          /*robot_key_flag=*/true),
      tdm::actor::TaskNames());
  if (std::holds_alternative<int>(parsed)) return std::get<int>(parsed);
  auto& cli = std::get<tdm::common::CliResult>(parsed);
  tdm::common::InstallStopSignalHandlers();
  tdm::actor::InstallMujocoLogHandlers();

  tdm::actor::ActorNodeOptions options;
  auto actor_id = tdm::common::FlagIntegerIn(cli.flags, "--actor-id", 0, 9999);
  auto seed = cli.flags["--seed"].empty() ? tdm::Result<uint64_t>(0) : tdm::common::FlagUnsigned(cli.flags, "--seed");
  auto learner_timeout_s = tdm::common::FlagNumberIn(cli.flags, "--learner-timeout-s", 0, 1e7);
  for (const tdm::Status& bad : {actor_id.status(), seed.status(), learner_timeout_s.status()}) {
    if (bad.ok()) continue;
    tdm::common::Logger("tdm-actor")->error("{}", bad.message());
    return tdm::common::kConfigErrorExitCode;
  }
  options.actor_id = static_cast<int>(*actor_id);
  options.run_id = cli.flags["--run-id"].empty() ? cli.config.run.name : cli.flags["--run-id"];
  options.channel_prefix = cli.flags["--channel-prefix"];
  options.seed = cli.flags["--seed"].empty() ? tdm::actor::ActorSeed(cli.config.seed, options.actor_id) : *seed;
  auto log = tdm::common::Logger("actor-" + std::to_string(options.actor_id));

  auto auth = tdm::wire::AuthOptionsFromFlags(cli.flags, "tdm-actor", tdm::wire::Role::kActor, /*need_run_key=*/true,
                                              /*need_robot_key=*/cli.config.robot.use_bridge);
  if (!auth.ok()) {
    log->error("{}", auth.status().ToString());
    return tdm::common::kConfigErrorExitCode;
  }
  tdm::common::DropCounters bus_drops;
  const std::string sender = "actor-" + std::to_string(options.actor_id);
  auto bus = tdm::wire::OpenNodeBus(cli.flags["--lcm-url"], *auth, sender, &bus_drops);
  if (!bus.ok()) {
    log->error("{}", bus.status().ToString());
    return 1;
  }
  // an actor id already in use is refused, naming the other process: its stats say who it is
  {
    std::string other;
    tdm::common::DropCounters ignored;  // others' malformed stats are not this check's business
    auto subscribed = tdm::wire::SubscribePrefix<tdm::lcmt_node_stats>(
        bus->bus(), options.channel_prefix + tdm::wire::kStatsChannel, &ignored,
        [run_id = options.run_id](const uint8_t* d, size_t n, std::string* why) {
          return tdm::wire::DecodeNodeStats(d, n, run_id, why);
        },
        [&other, sender](std::string_view, tdm::lcmt_node_stats stats) {
          if (stats.sender == sender && stats.role == "actor") {
            other = fmt::format("{} (up {:.0f} s, {} env steps)", stats.sender, stats.uptime_s, stats.env_steps);
          }
        });
    const auto until = std::chrono::steady_clock::now() + std::chrono::milliseconds(1500);
    while (subscribed.ok() && other.empty() && std::chrono::steady_clock::now() < until &&
           !tdm::common::StopRequested()) {
      (void)bus->bus()->HandleFor(std::chrono::milliseconds(50));
    }
    if (subscribed.ok()) subscribed->Cancel();  // the check is over
    if (!other.empty()) {
      log->error(
          "--actor-id {}: in use in run {} by another running process, {}: its data and ours would overwrite "
          "each other. Pick an unused --actor-id.",
          options.actor_id, options.run_id, other);
      return tdm::common::kConfigErrorExitCode;
    }
  }
  std::unique_ptr<tdm::actor::Env> env;
  tdm::wire::NodeBus robot_bus;  // the bridge's own LCM instance
  if (cli.config.robot.use_bridge) {
    if (!cli.flags["--robot-prefix"].empty()) cli.config.robot.channel_prefix = cli.flags["--robot-prefix"];
    const std::string robot_url = cli.config.robot.lcm_url.empty() ? cli.flags["--lcm-url"] : cli.config.robot.lcm_url;
    const std::string bridge_name = "bridge-" + std::to_string(options.actor_id);
    auto opened = tdm::wire::OpenNodeBus(robot_url, *auth, bridge_name, &bus_drops);
    if (!opened.ok()) {
      log->error("robot bus: {}", opened.status().ToString());
      return 1;
    }
    robot_bus = std::move(opened).value();
    auto bridge = tdm::actor::HardwareBridgeEnv::Create(cli.config, options.run_id, bridge_name, robot_bus.bus());
    if (!bridge.ok()) {
      log->error("{}", bridge.status().ToString());
      return tdm::common::kConfigErrorExitCode;
    }
    env = std::move(bridge).value();
  } else {
    auto mujoco = tdm::actor::MakeTask(cli.config.task);
    if (!mujoco.ok()) {
      log->error("{}", mujoco.status().ToString());
      return tdm::common::kConfigErrorExitCode;
    }
    env = std::move(mujoco).value();
  }
  auto node = tdm::actor::ActorNode::Create(cli.config, options, std::move(env), bus->bus());
  if (!node.ok()) {
    log->error("{}", node.status().ToString());
    return tdm::common::kConfigErrorExitCode;
  }
  bus->auth->CountDropsInto((*node)->mutable_drops());
  if (robot_bus.auth) robot_bus.auth->CountDropsInto((*node)->mutable_drops());
  double next_warning_s = 5;  // of learner quiet: 5 s, then every 30 s
  while (!tdm::common::StopRequested() && !(*node)->stopped()) {
    const double quiet_s = (*node)->learner_quiet_s();
    if (quiet_s < next_warning_s - 30) next_warning_s = 5;  // heard again
    if (*learner_timeout_s > 0 && quiet_s >= *learner_timeout_s) {
      log->error(
          "actor {}: no learner heard for {:.0f} s (--learner-timeout-s {}): {}. It exits; start it with the "
          "learner, or with --learner-timeout-s 0 to wait for ever.",
          options.actor_id, quiet_s, *learner_timeout_s,
          (*node)->heard_learner() ? "the learner went quiet (ended, crashed or cut off)"
                                   : "none was heard since the start (its run may be over)");
      return 1;
    }
    if (quiet_s >= next_warning_s) {
      next_warning_s = quiet_s + 30;
      if ((*node)->heard_learner()) {
        log->warn("actor {}: the learner has been quiet for {:.0f} s; waiting (exit after {:.0f} s)", options.actor_id,
                  quiet_s, *learner_timeout_s);
      } else {
        log->warn("actor {}: {}", options.actor_id, tdm::wire::NoPeerHint("learner", bus->lcm->url(), options.run_id));
      }
    }
    auto handled = bus->bus()->HandleFor(std::chrono::milliseconds((*node)->waiting() ? 5 : 0));
    if (!handled.ok() && !tdm::common::StopRequested()) log->error("{}", handled.status().ToString());
    const tdm::Status status = (*node)->Tick();
    if (!status.ok()) {
      log->error("actor failed: {}", status.ToString());
      return 1;
    }
  }
  log->info("actor {} exits: {} env steps, {} episodes, {} batches sent, {} re-sent, {} weights applied (last v{})",
            options.actor_id, (*node)->counters().env_steps, (*node)->counters().episodes,
            (*node)->counters().batches_sent, (*node)->counters().batches_resent, (*node)->counters().weights_applied,
            (*node)->policy_version());
  if (const auto* remote = (*node)->remote_planner()) {
    const auto& c = remote->counters();
    log->info("actor {} planner: {} planned steps, fallbacks {} (timeout {}, status {}, skipped {}), {} late replies",
              options.actor_id, c.plans, c.fallbacks(), c.fallback_timeout, c.fallback_status, c.fallback_skipped,
              c.late_replies);
  }
  if (cli.config.robot.use_bridge) {
    for (const auto& [name, value] : (*node)->env_counters())
      log->info("actor {} {}: {}", options.actor_id, name, value);
  }
  return tdm::common::StopExitCode();  // 0 unless a signal stopped it
}
