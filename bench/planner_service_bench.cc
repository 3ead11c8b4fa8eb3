// Round-trip plan latency through the tdm-planner node under concurrent clients: the planner
// runs in a child process (PlannerNode over its own LcmBus), the clients are threads of this
// process with one LcmBus each, all on udpm loopback. Each client is closed-loop (one request
// in flight, the next sent when the reply lands), as an actor in planner mode is.
// This process also plays the learner: it publishes random reacher-shaped policy and critic
// weights once. Requests: goal_sampling, 10,000 candidates, horizon 16, no deadline.
//
//   tdm_planner_service_bench [--url udpm://239.255.76.67:7669?ttl=0] [--clients 1,4] [--seconds 8]
//                             [--threads 2]
// Prints one line per client count: requests/s, round trip p50/p99, planner compute p50.

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "bench/child_process.h"
#include "bench_flags.h"
#include "bench_util.h"
#include "common/rng.h"
#include "common/stop_signal.h"
#include "common/tdm_networks.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/lcm_bus.h"
#include "lcmtypes/weights.h"
#include "planner/node/planner_node.h"

namespace {

using Clock = std::chrono::steady_clock;

tdm::common::ExperimentConfig Config(int threads) {
  tdm::common::ExperimentConfig config;
  config.planner.threads = threads;
  config.planner.num_candidates = 10000;
  return config;
}

int RunPlanner(const std::string& url, int threads) {
  tdm::common::InstallStopSignalHandlers();
  tdm::common::DropCounters drops;
  auto bus = tdm::wire::LcmBus::Create(url, &drops);
  if (!bus.ok()) return 1;
  tdm::planner::PlannerNodeOptions options;
  options.run_id = "bench";
  auto node = tdm::planner::PlannerNode::Create(Config(threads), tdm::bench::ReacherPlannerSpec(), options, bus->get());
  if (!node.ok()) {
    std::fprintf(stderr, "%s\n", node.status().ToString().c_str());
    return 1;
  }
  std::printf("ready\n");
  std::fflush(stdout);
  // runs until the parent closes our stdin (or kills us)
  std::thread watch([] {
    char c;
    while (std::fread(&c, 1, 1, stdin) == 1) {
    }
    std::exit(0);
  });
  watch.detach();
  for (;;) {
    (void)(*bus)->HandleFor(std::chrono::milliseconds(5));
    (*node)->Tick();
  }
}

}  // namespace

int main(int argc, char** argv) {
  auto parsed = tdm::bench::BenchFlags::Parse(
      argc, argv, "tdm_planner_service_bench",
      "Plans per second and latency through the planner service over LCM, for N clients.",
      {{"--url", "the LCM the clients and the planner share", "udpm://239.255.76.67:7669?ttl=0"},
       {"--role", "empty: the benchmark; planner: the child process it starts", ""},
       {"--seconds", "timed run per client count [s]", "8"},
       {"--threads", "planner threads (1, 2)", "2"},
       {"--clients", "client counts to measure, comma-separated", "1,4"}});
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const tdm::bench::BenchFlags& flags = std::get<tdm::bench::BenchFlags>(parsed);
  const std::string url = flags.Text("--url"), role = flags.Choice("--role", {"", "planner"});
  const double seconds = flags.Number("--seconds", 0.1, 3600);
  const int threads = static_cast<int>(flags.Int("--threads", 1, 2));
  const std::vector<int> client_counts = flags.IntList("--clients", 1, 64);
  if (role == "planner") return RunPlanner(url, threads);

  auto planner =
      tdm::bench::ChildProcess::Spawn({"--role", "planner", "--url", url, "--threads", std::to_string(threads)});
  if (planner->WaitLine(10) != std::optional<std::string>("ready")) {
    std::fprintf(stderr, "planner child did not start\n");
    return 1;
  }
  const tdm::common::EnvSpec spec = tdm::bench::ReacherPlannerSpec();
  const tdm::common::ExperimentConfig config = Config(threads);
  tdm::common::DropCounters drops;
  auto learner_bus = tdm::wire::LcmBus::Create(url, &drops);
  if (!learner_bus.ok()) return 1;
  tdm::common::Mlp policy(tdm::common::TdmPolicyShape(spec, config.policy));
  tdm::common::Mlp critic(tdm::common::TdmCriticShape(spec, config.critic));
  tdm::common::Rng rng(0);
  policy.InitRlkit(rng);
  critic.InitRlkit(rng);
  const tdm::wire::Identity learner{"bench", "learner"};

  for (int clients : client_counts) {
    std::atomic<bool> stop{false};
    std::vector<std::vector<double>> round_trip(clients), compute(clients);
    std::vector<int64_t> errors(clients, 0);
    std::vector<std::thread> pool;
    std::atomic<int> ready{0};
    for (int c = 0; c < clients; ++c) {
      pool.emplace_back([&, c] {
        tdm::common::DropCounters client_drops;
        auto bus = tdm::wire::LcmBus::Create(url, &client_drops);
        if (!bus.ok()) return;
        const tdm::wire::Identity me{"bench", "actor-" + std::to_string(c)};
        int64_t waiting = -1;
        bool got = false;
        auto replies =
            (*bus)->Subscribe(tdm::wire::kPlanReplyChannel, [&](std::string_view, const uint8_t* d, size_t n) {
              auto reply = tdm::wire::DecodePlanReply(d, n, "bench", tdm::wire::Dims{17, 7, 17}, nullptr);
              if (!reply.ok() || reply->requester != me.sender || reply->request_id != waiting) return;
              if (reply->status == 0) {
                compute[c].push_back(reply->compute_ms);
              } else {
                ++errors[c];
              }
              got = true;
            });
        ready.fetch_add(1);
        tdm::common::Rng r(c + 1);
        for (int64_t id = 1; !stop.load(); ++id) {
          tdm::lcmt_plan_request m;
          tdm::wire::StampHeader(me, &m);
          m.planner = "";
          m.request_id = id;
          m.mode = "goal_sampling";
          m.horizon = 16;
          m.num_candidates = 0;
          m.segment_steps = 0;
          m.use_cem = false;
          m.best_effort = false;
          m.deadline_utime = 0;
          m.obs_dim = 17;
          m.goal_dim = 17;
          for (int i = 0; i < 17; ++i) {
            m.state.push_back(static_cast<float>(r.Uniform(-0.5, 0.5)));
            m.goal.push_back(static_cast<float>(r.Uniform(-0.5, 0.5)));
          }
          waiting = id;
          got = false;
          const auto start = Clock::now();
          (void)(*bus)->Publish(tdm::wire::kPlanRequestChannel, tdm::wire::Encode(m));
          while (!got && !stop.load()) (void)(*bus)->HandleFor(std::chrono::milliseconds(2));
          if (got) round_trip[c].push_back(std::chrono::duration<double, std::milli>(Clock::now() - start).count());
        }
      });
    }
    while (ready.load() < clients) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    // weights until the planner has them (it answers status 3 before), then measure
    for (const auto& chunk : tdm::wire::ChunkWeights("policy", 1, policy.params(), learner, 1)) {
      (void)(*learner_bus)->Publish(tdm::wire::kWeightsChannel, tdm::wire::Encode(chunk));
    }
    for (const auto& chunk : tdm::wire::ChunkWeights("critic", 1, critic.params(), learner, 1)) {
      (void)(*learner_bus)->Publish(tdm::wire::kWeightsChannel, tdm::wire::Encode(chunk));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    for (int c = 0; c < clients; ++c) {
      round_trip[c].clear();
      compute[c].clear();
      errors[c] = 0;
    }
    const auto t0 = Clock::now();
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    stop.store(true);
    for (auto& t : pool) t.join();
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    std::vector<double> rt, cm;
    int64_t err = 0;
    for (int c = 0; c < clients; ++c) {
      rt.insert(rt.end(), round_trip[c].begin(), round_trip[c].end());
      cm.insert(cm.end(), compute[c].begin(), compute[c].end());
      err += errors[c];
    }
    std::printf(
        "planner_service clients=%d planner_threads=%d candidates=10000 requests/s=%.1f round_trip_ms p50=%.2f "
        "p99=%.2f compute_ms p50=%.2f p99=%.2f errors=%lld replies=%zu\n",
        clients, threads, static_cast<double>(rt.size()) / elapsed, tdm::bench::Percentile(rt, 0.5),
        tdm::bench::Percentile(rt, 0.99), tdm::bench::Percentile(cm, 0.5), tdm::bench::Percentile(cm, 0.99),
        static_cast<long long>(err), rt.size());
    std::fflush(stdout);
  }
  planner->CloseStdin();
  planner->Wait();
  return 0;
}
