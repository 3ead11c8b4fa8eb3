// tdm_robot_loop_bench: the hardware bridge's control loop against a real-time tdm-robot-sim
// process (bench/run_robot_loop_bench.sh starts both). The bridge runs reacher7dof episodes
// with the reacher policy network (2x300 ReLU, random weights: inference cost is what
// matters) over LCM udpm, for --seconds, and prints:
//  - period: time between consecutive Step returns (the control period as the loop sees it),
//    and its deviation from 1/rate (jitter), p50/p99/max;
//  - react: status received -> command sent, i.e. policy inference + encode + publish;
//  - missed ticks (statuses that went by without our newest command), per control step;
//  - the bridge's counters.
//   tdm_robot_loop_bench --lcm-url URL --rate-hz 100 --seconds 60

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "actor/hardware/hardware_bridge_env.h"
#include "actor/mujoco/tasks.h"
#include "actor/policy.h"
#include "bench/bench_flags.h"
#include "bench/bench_util.h"
#include "common/log.h"
#include "common/proto/config_io.h"
#include "common/tdm_networks.h"
#include "lcmtypes/lcm_bus.h"

namespace {
using Clock = std::chrono::steady_clock;
double Ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }
}  // namespace

int main(int argc, char** argv) {
  auto parsed = tdm::bench::BenchFlags::Parse(
      argc, argv, "tdm_robot_loop_bench",
      "The hardware bridge's control loop against tdm-robot-sim at a real-time rate: cycle latencies and misses.",
      {{"--lcm-url", "the LCM the bridge and the simulated robot share", "udpm://239.255.76.67:7698?ttl=0"},
       {"--rate-hz", "the robot's control rate [Hz]", "100"},
       {"--seconds", "how long to run [s]", "60"}});
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const tdm::bench::BenchFlags& flags = std::get<tdm::bench::BenchFlags>(parsed);
  const std::string url = flags.Text("--lcm-url");
  const double rate_hz = flags.Number("--rate-hz", 1, 10000);
  const double seconds = flags.Number("--seconds", 0.1, 86400);
  tdm::common::InitLogging("warn");
  auto config = tdm::common::LoadConfigFile(std::string(TDM_SOURCE_DIR) + "/deploy/configs/reacher7dof.pbtxt",
                                            {"robot.use_bridge=true", "robot.sim_rate_hz=" + std::to_string(rate_hz),
                                             "robot.status_timeout_ms=100", "run.name=robot-loop"},
                                            tdm::actor::TaskNames());
  if (!config.ok()) {
    std::fprintf(stderr, "%s\n", config.status().ToString().c_str());
    return 2;
  }
  tdm::common::DropCounters drops;
  auto bus = tdm::wire::LcmBus::Create(url, &drops);
  if (!bus.ok()) {
    std::fprintf(stderr, "%s\n", bus.status().ToString().c_str());
    return 1;
  }
  auto env = tdm::actor::HardwareBridgeEnv::Create(*config, "robot-loop", "bridge-0", bus->get());
  if (!env.ok()) {
    std::fprintf(stderr, "%s\n", env.status().ToString().c_str());
    return 2;
  }
  tdm::actor::HardwareBridgeEnv& bridge = **env;
  tdm::common::Mlp network(tdm::common::TdmPolicyShape(bridge.spec(), config->policy));
  tdm::common::Rng rng(1);
  network.InitRlkit(rng);
  tdm::actor::Policy policy(bridge.spec(), network);
  bridge.SetWeightsInfo(tdm::actor::WeightsInfo{0, 0, 0});

  std::vector<double> period_ms, jitter_ms, react_ms;
  const double nominal_ms = 1000.0 / rate_hz;
  int64_t steps = 0, episodes = 0, truncations = 0;
  const auto end = Clock::now() + std::chrono::duration<double>(seconds);
  while (Clock::now() < end) {
    auto obs = bridge.Reset(0);
    if (!obs.ok()) {
      std::fprintf(stderr, "reset: %s\n", obs.status().ToString().c_str());
      continue;
    }
    const Eigen::VectorXd goal = bridge.SampleGoal(rng);
    bridge.SetGoal(goal);
    Eigen::VectorXd observation = *obs;
    auto last_return = Clock::now();
    bool first = true;
    int tau = config->relabel.tau_max;
    for (;;) {
      const auto t0 = Clock::now();
      const Eigen::VectorXd action = policy.Act(observation, goal, tau);
      react_ms.push_back(Ms(Clock::now() - t0));
      auto step = bridge.Step(action);
      const auto now = Clock::now();
      if (!step.ok()) {
        std::fprintf(stderr, "step: %s\n", step.status().ToString().c_str());
        break;
      }
      if (!first) {
        period_ms.push_back(Ms(now - last_return));
        jitter_ms.push_back(std::abs(Ms(now - last_return) - nominal_ms));
      }
      first = false;
      last_return = now;
      ++steps;
      observation = step->observation;
      tau = tau <= 0 ? config->relabel.tau_max : tau - 1;
      if (step->truncated) {
        if (step->truncation_reason != "time_limit") ++truncations;
        break;
      }
    }
    ++episodes;
  }
  using tdm::bench::Percentile;
  const auto& c = bridge.counters();
  std::printf(
      "robot loop at %.0f Hz for %.0f s: %ld control steps in %ld episodes (%ld truncated), %ld reset commands\n",
      rate_hz, seconds, static_cast<long>(steps), static_cast<long>(episodes), static_cast<long>(truncations),
      static_cast<long>(c.commands_sent - steps));
  std::printf("period ms: p50 %.3f p99 %.3f max %.3f (nominal %.3f)\n", Percentile(period_ms, 0.5),
              Percentile(period_ms, 0.99), Percentile(period_ms, 1.0), nominal_ms);
  std::printf("jitter ms: p50 %.3f p99 %.3f max %.3f\n", Percentile(jitter_ms, 0.5), Percentile(jitter_ms, 0.99),
              Percentile(jitter_ms, 1.0));
  std::printf("react ms (policy + send): p50 %.3f p99 %.3f max %.3f\n", Percentile(react_ms, 0.5),
              Percentile(react_ms, 0.99), Percentile(react_ms, 1.0));
  std::printf("missed ticks %ld of %ld commands (%.4f%%); status timeouts %ld; expired %ld; drops %s\n",
              static_cast<long>(c.missed_ticks), static_cast<long>(c.commands_sent),
              c.commands_sent ? 100.0 * c.missed_ticks / c.commands_sent : 0.0, static_cast<long>(c.status_timeouts),
              static_cast<long>(c.expired_truncations),
              bridge.drops().Summary().empty() ? "none" : bridge.drops().Summary().c_str());
  return 0;
}
