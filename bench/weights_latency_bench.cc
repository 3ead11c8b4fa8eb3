// Policy weights from a learner-like publisher to an actor-side receiver: the latency from
// publishing a version to having it applied, for the reacher policy
// (obs 17 + goal 17 + 1 -> 300 -> 300 -> 7: 103,207 floats, 412,828 bytes, 7 chunks).
//
//   tdm_weights_latency_bench [--url udpm://239.255.76.67:7668?ttl=0] [--versions 250]
//                             [--hz 10] [--receivers assembler,actor,memq]
//                             [--config deploy/configs/reacher7dof.pbtxt] [--key FILE]
// Prints one line per receiver: p50 / p99 / max latency [ms] and versions applied vs
// published.
//
// Latency of a version = (wall clock when the receiver has applied it) - (utime of its
// chunk 0). ChunkWeights stamps utime as it cuts the chunks, so the latency covers cutting,
// CRC and encoding (as LearnerNode::PublishWeights does them), the publish of all 7
// chunks, the transport, decoding, reassembly + CRC check and Policy::SetParams. Both
// processes run on this host, so their wall clocks are the same clock.
// Receivers:
//   assembler  a second process: LcmBus + DecodeWeightsChunk + WeightsAssembler +
//              Policy::SetParams, pumping the bus with HandleFor(5 ms) and nothing else to do.
//   actor      a second process running the real ActorNode on reacher7dof with the
//              tdm-actor main loop (HandleFor, then Tick: up to 25 env steps); the publisher
//              also sends TDM_CONTROL at 20 Hz with an unlimited step budget, so the actor
//              steps all the time and a version that completes during a Tick waits for the
//              next HandleFor, as in a run. The version counts as applied when the loop
//              sees policy_version() change right after HandleFor returns. Also reports
//              the actor's env steps/s under this load.
//   memq       one process, LcmBus("memq://"): publish, then HandleFor until applied. The
//              same work without a network or a second process: the CPU cost floor.

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "actor/mujoco/mujoco_env.h"
#include "actor/mujoco/tasks.h"
#include "actor/node/actor_node.h"
#include "actor/policy.h"
#include "bench_flags.h"
#include "child_process.h"
#include "common/drop_counters.h"
#include "common/log.h"
#include "common/mlp.h"
#include "common/proto/config_io.h"
#include "common/rng.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/lcm_bus.h"
#include "lcmtypes/weights.h"
#include "signed_bus.h"

namespace {

using tdm::lcmt_learner_control;
using tdm::lcmt_weights_chunk;
using tdm::bench::ChildProcess;
namespace wire = tdm::wire;
namespace common = tdm::common;

constexpr double kControlPeriodS = 0.05;  // LearnerNodeOptions::control_period_s
constexpr double kReannounceS = 1.0;      // LearnerNodeOptions::weights_reannounce_s

double NowS() { return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count(); }

struct Flags {
  std::string key;  // --key FILE: every message signed and checked (lcmtypes/auth_bus.h)
  std::string role = "main";
  std::string url = "udpm://239.255.76.67:7668?ttl=0";
  std::string run_id = "weights-bench";
  std::string config = std::string(TDM_SOURCE_DIR) + "/deploy/configs/reacher7dof.pbtxt";
  std::vector<std::string> receivers = {"assembler", "actor", "memq"};
  int versions = 250;
  double hz = 10;
  bool control = false;  // publisher: also send TDM_CONTROL (actor receiver)
};

// Parses the command line into `f`; returns -1 to go on, else the exit code.
int ParseFlags(int argc, char** argv, Flags* f) {
  const Flags d;
  auto parsed = tdm::bench::BenchFlags::Parse(
      argc, argv, "tdm_weights_latency_bench",
      "Weights broadcast latency: from the learner's publish to a receiver holding the new policy.",
      {{"--role", "main (the benchmark) or publisher (the child it starts)", d.role},
       {"--url", "the LCM the processes share", d.url},
       {"--run-id", "the run id of the broadcast", d.run_id},
       {"--config", "the experiment config whose networks are broadcast", d.config},
       {"--versions", "weight versions to publish", std::to_string(d.versions)},
       {"--hz", "versions per second", "10"},
       {"--control", "publisher: 1 to also send TDM_CONTROL (for the actor receiver), else 0", "0"},
       {"--key", "sign and check every message with this key file; - or empty: plain LCM", ""},
       {"--receivers", "receivers to measure, comma-separated: assembler, actor, memq", "assembler,actor,memq"}});
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const tdm::bench::BenchFlags& flags = std::get<tdm::bench::BenchFlags>(parsed);
  f->role = flags.Choice("--role", {"main", "publisher"});
  f->url = flags.Text("--url");
  f->run_id = flags.Text("--run-id");
  f->config = flags.Text("--config");
  f->versions = static_cast<int>(flags.Int("--versions", 1, 1000000));
  f->hz = flags.Number("--hz", 0.01, 10000);
  f->control = flags.Int("--control", 0, 1) == 1;
  f->key = flags.Text("--key");
  f->receivers = flags.ChoiceList("--receivers", {"assembler", "actor", "memq"});
  return -1;
}

common::ExperimentConfig LoadConfig(const Flags& f) {
  auto config = common::LoadConfigFile(f.config, {}, tdm::actor::TaskNames());
  if (!config.ok()) {
    std::fprintf(stderr, "%s\n", config.status().ToString().c_str());
    std::exit(2);
  }
  return *config;
}

// the actor's policy network (ActorNode's PolicyNetwork), rlkit-initialised
common::Mlp PolicyNetwork(const common::EnvSpec& spec, const common::ExperimentConfig& config) {
  common::Mlp net(common::MlpShape{spec.observation_dim + spec.goal_dim() + 1, config.policy.hidden, spec.action_dim,
                                   config.policy.activation, common::OutputActivation::kTanh});
  common::Rng rng(config.seed);
  net.InitRlkit(rng);
  return net;
}

common::EnvSpec TaskSpec(const common::ExperimentConfig& config) {
  auto env = tdm::actor::MakeTask(config.task);
  if (!env.ok()) {
    std::fprintf(stderr, "%s\n", env.status().ToString().c_str());
    std::exit(2);
  }
  return (*env)->spec();
}

// LearnerNode::PublishWeights(new_version = true): cut, encode, keep, publish
std::vector<std::vector<uint8_t>> EncodeVersion(int64_t version, common::Mlp* net, const wire::Identity& identity,
                                                int64_t incarnation) {
  net->params()[0] += 1e-6f;  // every version a different payload (and CRC)
  std::vector<std::vector<uint8_t>> cache;
  for (const auto& chunk : wire::ChunkWeights("policy", version, net->params(), identity, incarnation)) {
    cache.push_back(wire::Encode(chunk));
  }
  return cache;
}

struct Latencies {
  std::vector<double> ms;  // per applied version
  int64_t published = 0, applied = 0, drops = 0, duplicates = 0;
  double env_steps_per_s = 0;
  std::string drop_summary;
};

// ---- publisher process ----

int RunPublisher(const Flags& f) {
  const common::ExperimentConfig config = LoadConfig(f);
  common::Mlp net = PolicyNetwork(TaskSpec(config), config);
  common::DropCounters drops;
  auto bus = wire::LcmBus::Create(f.url, &drops);
  if (!bus.ok()) {
    std::fprintf(stderr, "%s\n", bus.status().ToString().c_str());
    return 1;
  }
  std::unique_ptr<wire::AuthBus> auth = tdm::bench::SignedBus(f.key, bus->get(), "learner", &drops);
  common::Bus* wire_bus = auth ? static_cast<common::Bus*>(auth.get()) : bus->get();
  const wire::Identity identity{f.run_id, "learner"};
  const int64_t incarnation = wire::WallClockMicros();
  tdm::bench::TellParent("ready");
  if (!tdm::bench::ReadStdinLine().has_value()) return 0;

  std::vector<std::vector<uint8_t>> cache;
  int64_t version = 0;
  double last_announce = -1e9, last_control = -1e9;
  auto publish_control = [&] {
    lcmt_learner_control control;
    wire::StampHeader(identity, &control);
    control.step_budget = int64_t{1} << 60;  // never limits the actor
    control.env_steps_received = 0;
    control.updates = version;
    control.weights_version = version;
    control.stop = false;
    control.num_actors = 0;
    control.num_resend = 0;
    (void)wire_bus->Publish(wire::kControlChannel, wire::Encode(control));
  };
  const double start = NowS();
  for (int v = 1; v <= f.versions;) {
    const double due = start + (v - 1) / f.hz;
    const double now = NowS();
    if (f.control && now - last_control >= kControlPeriodS) {
      publish_control();
      last_control = now;
    }
    if (now >= due) {
      version = v++;
      cache = EncodeVersion(version, &net, identity, incarnation);
      for (const auto& bytes : cache) (void)wire_bus->Publish(wire::kWeightsChannel, bytes);
      last_announce = NowS();
      continue;
    }
    if (!cache.empty() && now - last_announce >= kReannounceS) {
      for (const auto& bytes : cache) (void)wire_bus->Publish(wire::kWeightsChannel, bytes);
      last_announce = now;
    }
    std::this_thread::sleep_for(std::chrono::duration<double>(std::min(due - now, 0.005)));
  }
  tdm::bench::TellParent("done published=" + std::to_string(f.versions));
  // keep the control flowing (the actor keeps stepping) until the parent closes stdin
  while (!tdm::bench::StdinClosed()) {
    if (f.control) publish_control();
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return 0;
}

// ---- receivers ----

// chunk-0 utimes by version, filled by a TDM_WEIGHTS handler
class Utimes {
 public:
  explicit Utimes(std::string run_id) : run_id_(std::move(run_id)) {}
  std::optional<lcmt_weights_chunk> Record(const uint8_t* data, size_t size) {
    std::string reason;
    auto chunk = wire::DecodeWeightsChunk(data, size, run_id_, &reason);
    if (!chunk.ok()) return std::nullopt;
    if (chunk->chunk_index == 0 && utime_.count(chunk->version) == 0) utime_[chunk->version] = chunk->utime;
    return std::move(chunk).value();
  }
  // ms from chunk 0 of `version` to now; -1 if chunk 0 was never seen
  double LatencyMs(int64_t version) const {
    auto it = utime_.find(version);
    return it == utime_.end() ? -1.0 : (wire::WallClockMicros() - it->second) * 1e-3;
  }

 private:
  std::string run_id_;
  std::map<int64_t, int64_t> utime_;
};

// bare receiver: decode, assemble, SetParams; records each applied version's latency
struct AssemblerReceiver {
  AssemblerReceiver(const common::EnvSpec& spec, const common::ExperimentConfig& config, const std::string& run_id)
      : utimes(run_id),
        policy(spec, PolicyNetwork(spec, config)),
        assembler("policy", policy.network().num_params(), &drops, wire::kWeightsChannel) {}
  void OnChunk(const uint8_t* data, size_t size) {
    auto chunk = utimes.Record(data, size);
    if (!chunk) {
      drops.Count(wire::kWeightsChannel, "decode", "");
      return;
    }
    auto assembled = assembler.Add(*chunk);
    if (!assembled) return;
    if (!policy.SetParams(assembled->params, assembled->version).ok()) {
      drops.Count(wire::kWeightsChannel, "rejected_params", "");
      return;
    }
    const double ms = utimes.LatencyMs(assembled->version);
    if (ms >= 0) result.ms.push_back(ms);
    ++result.applied;
  }
  Utimes utimes;
  common::DropCounters drops;
  tdm::actor::Policy policy;
  wire::WeightsAssembler assembler;
  Latencies result;
};

Latencies RunOverUdpm(const Flags& f, const common::ExperimentConfig& config, bool actor) {
  const common::EnvSpec spec = TaskSpec(config);
  const std::string run_id = f.run_id + "-" + std::to_string(getpid()) + (actor ? "-actor" : "-assembler");
  common::DropCounters bus_drops;
  auto bus = wire::LcmBus::Create(f.url, &bus_drops);
  if (!bus.ok()) {
    std::fprintf(stderr, "%s\n", bus.status().ToString().c_str());
    std::exit(1);
  }
  std::unique_ptr<wire::AuthBus> auth = tdm::bench::SignedBus(f.key, bus->get(), "actor-0", &bus_drops);
  common::Bus* net = auth ? static_cast<common::Bus*>(auth.get()) : bus->get();
  Latencies result;
  std::unique_ptr<AssemblerReceiver> bare;
  std::unique_ptr<tdm::actor::ActorNode> node;
  Utimes utimes(run_id);
  common::Subscription weights_subscription;
  if (actor) {
    tdm::actor::ActorNodeOptions options;
    options.actor_id = 0;
    options.run_id = run_id;
    options.seed = 1;
    auto env = tdm::actor::MakeTask(config.task);
    auto created = tdm::actor::ActorNode::Create(config, options, std::move(env).value(), net);
    if (!created.ok()) {
      std::fprintf(stderr, "%s\n", created.status().ToString().c_str());
      std::exit(1);
    }
    node = std::move(created).value();
    auto subscribed = net->Subscribe(wire::kWeightsChannel,
                                     [&](std::string_view, const uint8_t* d, size_t n) { (void)utimes.Record(d, n); });
    if (subscribed.ok()) weights_subscription = std::move(subscribed).value();
  } else {
    bare = std::make_unique<AssemblerReceiver>(spec, config, run_id);
    auto subscribed = net->Subscribe(wire::kWeightsChannel,
                                     [&](std::string_view, const uint8_t* d, size_t n) { bare->OnChunk(d, n); });
    if (subscribed.ok()) weights_subscription = std::move(subscribed).value();
  }

  auto child = ChildProcess::Spawn({"--role", "publisher", "--url", f.url, "--run-id", run_id, "--config", f.config,
                                    "--versions", std::to_string(f.versions), "--hz", std::to_string(f.hz), "--control",
                                    actor ? "1" : "0", "--key", f.key.empty() ? "-" : f.key});
  auto ready = child->WaitLine(30.0);
  if (!ready || *ready != "ready") {
    std::fprintf(stderr, "publisher did not start\n");
    std::exit(1);
  }
  child->WriteLine("go");
  double done_at = -1, steps_start_s = -1;
  int64_t steps_start = 0, last_version = 0;
  for (;;) {
    if (actor) {
      // the tdm-actor main loop
      (void)net->HandleFor(std::chrono::milliseconds(node->waiting() ? 5 : 0));
      if (node->policy_version() != last_version) {
        last_version = node->policy_version();
        const double ms = utimes.LatencyMs(last_version);
        if (ms >= 0) result.ms.push_back(ms);
        ++result.applied;
        if (steps_start_s < 0) {
          steps_start_s = NowS();
          steps_start = node->counters().env_steps;
        }
      }
      if (!node->Tick().ok()) {
        std::fprintf(stderr, "actor Tick failed\n");
        std::exit(1);
      }
    } else {
      (void)net->HandleFor(std::chrono::milliseconds(5));
    }
    for (const std::string& line : child->ReadLines()) {
      if (line.rfind("done", 0) == 0) {
        result.published = std::atoll(line.c_str() + std::string("done published=").size());
        done_at = NowS();
      }
    }
    if (done_at >= 0 && NowS() - done_at > 1.0) break;  // 1 s for the last version to land
  }
  child->CloseStdin();
  child->Wait();
  if (actor) {
    result.env_steps_per_s = (node->counters().env_steps - steps_start) / std::max(1e-9, NowS() - steps_start_s);
    result.drops = node->drops().Total();
    result.drop_summary = node->drops().Summary();
  } else {
    result.ms = bare->result.ms;
    result.applied = bare->result.applied;
    result.drops = bare->drops.Total();
    result.drop_summary = bare->drops.Summary();
    result.duplicates = bare->assembler.duplicates();
  }
  return result;
}

Latencies RunOverMemq(const Flags& f, const common::ExperimentConfig& config) {
  const common::EnvSpec spec = TaskSpec(config);
  common::DropCounters bus_drops;
  auto bus = wire::LcmBus::Create("memq://", &bus_drops);
  if (!bus.ok()) std::exit(1);
  AssemblerReceiver receiver(spec, config, f.run_id);
  auto weights_subscription = (*bus)->Subscribe(
      wire::kWeightsChannel, [&](std::string_view, const uint8_t* d, size_t n) { receiver.OnChunk(d, n); });
  common::Mlp net = PolicyNetwork(spec, config);
  const wire::Identity identity{f.run_id, "learner"};
  const int64_t incarnation = wire::WallClockMicros();
  const double start = NowS();
  for (int v = 1; v <= f.versions; ++v) {
    std::this_thread::sleep_for(std::chrono::duration<double>(std::max(0.0, start + (v - 1) / f.hz - NowS())));
    for (const auto& bytes : EncodeVersion(v, &net, identity, incarnation)) {
      (void)(*bus)->Publish(wire::kWeightsChannel, bytes);
    }
    while (receiver.policy.version() != v) {
      auto handled = (*bus)->HandleFor(std::chrono::milliseconds(0));
      if (!handled.ok() || *handled == 0) break;
    }
  }
  Latencies result = receiver.result;
  result.published = f.versions;
  result.drops = receiver.drops.Total();
  result.drop_summary = receiver.drops.Summary();
  result.duplicates = receiver.assembler.duplicates();
  return result;
}

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  return v[i];
}

int RunMain(const Flags& f) {
  const common::ExperimentConfig config = LoadConfig(f);
  {
    common::Mlp net = PolicyNetwork(TaskSpec(config), config);
    const auto chunks = wire::ChunkWeights("policy", 1, net.params(), {"x", "learner"}, 0);
    std::printf(
        "# tdm_weights_latency_bench: policy %lld floats (%lld bytes) in %zu chunks, %d versions at %.1f Hz, "
        "%s\n",
        static_cast<long long>(net.num_params()), static_cast<long long>(4 * net.num_params()), chunks.size(),
        f.versions, f.hz, f.url.c_str());
  }
  for (const std::string& receiver : f.receivers) {
    Latencies r;
    if (receiver == "memq") {
      r = RunOverMemq(f, config);
    } else if (receiver == "assembler" || receiver == "actor") {
      r = RunOverUdpm(f, config, receiver == "actor");
    } else {
      std::fprintf(stderr, "unknown receiver %s (expected assembler, actor, memq)\n", receiver.c_str());
      return 2;
    }
    std::printf(
        "receiver=%s p50_ms=%.3f p99_ms=%.3f max_ms=%.3f | applied=%lld published=%lld measured=%zu "
        "drops=%lld duplicates=%lld",
        receiver.c_str(), Percentile(r.ms, 0.5), Percentile(r.ms, 0.99),
        r.ms.empty() ? 0.0 : *std::max_element(r.ms.begin(), r.ms.end()), static_cast<long long>(r.applied),
        static_cast<long long>(r.published), r.ms.size(), static_cast<long long>(r.drops),
        static_cast<long long>(r.duplicates));
    if (receiver == "actor") std::printf(" actor_env_steps_per_s=%.0f", r.env_steps_per_s);
    if (!r.drop_summary.empty()) std::printf(" drop_reasons=%s", r.drop_summary.c_str());
    std::printf("\n");
    std::fflush(stdout);
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Flags flags;
  if (const int code = ParseFlags(argc, argv, &flags); code >= 0) return code;
  tdm::common::InitLogging();  // TDM_LOG_LEVEL (the learner and actor nodes log at info)
  tdm::actor::InstallMujocoLogHandlers();
  if (flags.role == "publisher") return RunPublisher(flags);
  return RunMain(flags);
}
