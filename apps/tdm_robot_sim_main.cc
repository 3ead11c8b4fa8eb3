// tdm-robot-sim: a MuJoCo stand-in for a robot driver, speaking the robot protocol
// (actor/hardware/robot_sim.h): lock-step for fast training (robot.sim_rate_hz 0), or a
// fixed-rate real-time control loop (e.g. --set robot.sim_rate_hz=100).
//   tdm-robot-sim --config FILE --robot-key FILE [--key FILE] | --insecure [--robot-prefix ARM0_] [--lcm-url URL]
//                 [--run-id ID] [--duration-s S]
// With the run key (or --insecure) it publishes its stats (role robot-sim: ticks, tick lateness p50/p99, overruns,
// command latency) on TDM_STATS_<sender> at 1 Hz and logs a summary at exit. Exit codes: 0 on SIGINT/SIGTERM or after
// --duration-s, 1 runtime failure, 2 bad config.

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <thread>
#include <vector>

#include <spdlog/spdlog.h>

#include "actor/hardware/robot_sim.h"
#include "actor/mujoco/mujoco_env.h"
#include "actor/mujoco/tasks.h"
#include "common/log.h"
#include "common/percentile.h"
#include "common/proto/cli.h"
#include "common/proto/config_io.h"
#include "common/stop_signal.h"
#include "lcmtypes/auth_flags.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/node_bus.h"

namespace {

using Clock = std::chrono::steady_clock;
using tdm::common::Percentile;

struct LoopStats {
  std::vector<double> lateness_us;  // tick start after its scheduled time
  int64_t overruns = 0;             // ticks skipped because one started a period or more late
};

void PublishStats(const tdm::actor::RobotSim& sim, const LoopStats& loop, const tdm::wire::Identity& identity,
                  double uptime_s, const std::string& channel, tdm::common::Bus* bus) {
  tdm::lcmt_node_stats stats;
  tdm::wire::StampHeader(identity, &stats);
  stats.role = "robot-sim";
  stats.uptime_s = uptime_s;
  stats.env_steps = sim.counters().ticks;
  stats.updates = 0;
  stats.updates_per_s = 0;
  stats.env_steps_per_s = uptime_s > 0 ? sim.counters().ticks / uptime_s : 0;
  stats.replay_size = 0;
  stats.episodes = 0;
  stats.critic_loss = 0;
  stats.policy_loss = 0;
  stats.eval_final_distance = -1;
  stats.weights_version = 0;
  stats.weights_lag = 0;
  const auto& c = sim.counters();
  const std::vector<double> latency(sim.command_latencies_us().begin(), sim.command_latencies_us().end());
  tdm::wire::SetStatsTables(sim.drops(),
                            {{"ticks", static_cast<double>(c.ticks)},
                             {"commands_applied", static_cast<double>(c.commands_applied)},
                             {"commands_expired", static_cast<double>(c.commands_expired)},
                             {"commands_refused", static_cast<double>(c.commands_refused)},
                             {"torque_clamps", static_cast<double>(c.torque_clamps)},
                             {"joint_limit_clamps", static_cast<double>(c.joint_limit_clamps)},
                             {"estops", static_cast<double>(c.estops)},
                             {"sim_faults", static_cast<double>(c.sim_faults)},
                             {"tick_lateness_p50_us", Percentile(loop.lateness_us, 0.5)},
                             {"tick_lateness_p99_us", Percentile(loop.lateness_us, 0.99)},
                             {"tick_overruns", static_cast<double>(loop.overruns)},
                             {"command_latency_p50_us", Percentile(latency, 0.5)},
                             {"command_latency_p99_us", Percentile(latency, 0.99)}},
                            &stats);
  (void)bus->Publish(channel, tdm::wire::Encode(stats));
}

}  // namespace

int main(int argc, char** argv) {
  auto parsed = tdm::common::ParseCommandLine(
      argc, argv, "tdm-robot-sim",
      "A MuJoCo stand-in robot driver on <prefix>ROBOT_COMMAND / ROBOT_STATUS / ROBOT_ESTOP (lock-step or real time).",
      tdm::wire::WithAuthFlags(
          {{"--robot-prefix", "robot channel prefix (default: robot.channel_prefix)", ""},
           {"--lcm-url",
            "LCM URL (default: robot.lcm_url, else $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)", ""},
           {"--run-id", "run id on the wire (default: run.name)", ""},
           {"--sender", "name on the wire", "robot-sim"},
           {"--duration-s", "exit after this many seconds (0 = run until stopped)", "0"}},
          /*robot_key_flag=*/true),
      tdm::actor::TaskNames());
  if (std::holds_alternative<int>(parsed)) return std::get<int>(parsed);
  auto& cli = std::get<tdm::common::CliResult>(parsed);
  tdm::common::InstallStopSignalHandlers();
  tdm::actor::InstallMujocoLogHandlers();
  auto log = tdm::common::Logger(cli.flags["--sender"]);

  const tdm::common::RobotConfig& robot = cli.config.robot;
  const std::string run_id = cli.flags["--run-id"].empty() ? cli.config.run.name : cli.flags["--run-id"];
  tdm::actor::RobotSimOptions options = tdm::actor::RobotSimOptionsFromConfig(robot, run_id);
  options.sender = cli.flags["--sender"];
  if (!cli.flags["--robot-prefix"].empty()) options.channel_prefix = cli.flags["--robot-prefix"];
  auto duration = tdm::common::FlagNumberIn(cli.flags, "--duration-s", 0, 1e9);
  if (!duration.ok()) {
    log->error("{}", duration.status().message());
    return tdm::common::kConfigErrorExitCode;
  }
  const double duration_s = *duration;

  // the robot key for the robot channels; the run key, when given, for its stats on TDM_STATS_<sender>
  auto auth =
      tdm::wire::AuthOptionsFromFlags(cli.flags, "tdm-robot-sim", tdm::wire::Role::kActor, /*need_run_key=*/false,
                                      /*need_robot_key=*/true);
  if (!auth.ok()) {
    log->error("{}", auth.status().ToString());
    return tdm::common::kConfigErrorExitCode;
  }
  const bool stats = auth->insecure || auth->run_key.has_value();
  tdm::common::DropCounters bus_drops;
  const std::string url = !cli.flags["--lcm-url"].empty() ? cli.flags["--lcm-url"] : robot.lcm_url;
  auto bus = tdm::wire::OpenNodeBus(url, *auth, options.sender, &bus_drops);
  if (!bus.ok()) {
    log->error("{}", bus.status().ToString());
    return 1;
  }
  auto task = tdm::actor::TaskDefinition(cli.config.task.name);
  if (!task.ok()) {
    log->error("{}", task.status().ToString());
    return tdm::common::kConfigErrorExitCode;
  }
  auto sim = tdm::actor::RobotSim::Create(std::move(task).value(), options, bus->bus());
  if (!sim.ok()) {
    log->error("{}", sim.status().ToString());
    return tdm::common::kConfigErrorExitCode;
  }
  tdm::actor::RobotSim& s = **sim;
  bus->auth->CountDropsInto(s.mutable_drops());
  const tdm::wire::Identity identity{run_id, options.sender};
  const std::string stats_channel = tdm::wire::StatsChannel(options.sender);  // its own, as every node's
  LoopStats loop;
  loop.lateness_us.reserve(1 << 20);
  const auto start = Clock::now();
  auto last_stats = start;
  auto elapsed_s = [&start] { return std::chrono::duration<double>(Clock::now() - start).count(); };
  auto drain = [&] {
    for (;;) {
      auto handled = bus->bus()->HandleFor(std::chrono::milliseconds(0));
      if (!handled.ok() && !tdm::common::StopRequested()) log->error("{}", handled.status().ToString());
      if (!handled.ok() || *handled == 0) break;
    }
  };

  s.Start();
  const auto period = std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s.period_s()));
  auto next = Clock::now();
  while (!tdm::common::StopRequested() && (duration_s <= 0 || elapsed_s() < duration_s)) {
    if (s.lock_step()) {
      auto handled = bus->bus()->HandleFor(std::chrono::milliseconds(10));
      if (!handled.ok() && !tdm::common::StopRequested()) log->error("{}", handled.status().ToString());
      s.Tick();  // a heartbeat when no command came for a while
    } else {
      // real time: take commands until just before the tick, sleep to it, tick
      next += period;
      while (Clock::now() + std::chrono::microseconds(1500) < next) {
        auto handled = bus->bus()->HandleFor(std::chrono::milliseconds(1));
        if (!handled.ok() && !tdm::common::StopRequested()) log->error("{}", handled.status().ToString());
      }
      std::this_thread::sleep_until(next);
      drain();
      const auto now = Clock::now();
      const double late_us = std::chrono::duration<double, std::micro>(now - next).count();
      if (loop.lateness_us.size() < loop.lateness_us.capacity()) loop.lateness_us.push_back(late_us);
      if (now - next >= period) {
        loop.overruns += (now - next) / period;
        next = now;  // resynchronise rather than burst
      }
      s.Tick();
    }
    if (stats && Clock::now() - last_stats >= std::chrono::seconds(1)) {
      PublishStats(s, loop, identity, elapsed_s(), stats_channel, bus->bus());
      last_stats = Clock::now();
    }
  }
  const auto& c = s.counters();
  const std::vector<double> latency(s.command_latencies_us().begin(), s.command_latencies_us().end());
  log->info(
      "{} exits after {:.1f} s: {} ticks, {} statuses, {} commands applied, {} expired ticks, {} refused; "
      "tick lateness p50 {:.0f} us p99 {:.0f} us max {:.0f} us, {} overruns; command latency p50 {:.0f} us p99 "
      "{:.0f} us; drops: {}",
      options.sender, elapsed_s(), c.ticks, c.statuses, c.commands_applied, c.commands_expired, c.commands_refused,
      Percentile(loop.lateness_us, 0.5), Percentile(loop.lateness_us, 0.99), Percentile(loop.lateness_us, 1.0),
      loop.overruns, Percentile(latency, 0.5), Percentile(latency, 0.99),
      s.drops().Summary().empty() ? "none" : s.drops().Summary());
  return tdm::common::StopExitCode();  // 0 unless a signal stopped it
}
