// tdm-monitor: prints every TDM_STATS_<node> of a running run in the terminal, one line per node,
// refreshed every second.
//   tdm-monitor [--lcm-url URL] [--run-id ID] [--channel-prefix P] [--key FILE] [--once]
// --run-id filters to one run (default: every run on the bus); --once prints one table
// after the first second and exits (for scripts and tests). With --key only stats signed
// with that run key are shown (marked "verified"); without it every stats message is shown
// as the sender said it, unverified (anyone on the network could have sent it).

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>

#include "common/drop_counters.h"
#include "common/proto/cli.h"
#include "lcmtypes/auth_bus.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/lcm_bus.h"
#include "lcmtypes/typed_subscribe.h"

int main(int argc, char** argv) {
  const char* env_url = std::getenv("LCM_DEFAULT_URL");
  auto parsed = tdm::common::ParseFlags(
      argc, argv, "tdm-monitor", "The TDM_STATS_<node> of the nodes on an LCM bus, one line per node, every second.",
      {{"--lcm-url", "LCM provider URL", env_url ? env_url : "udpm://239.255.76.67:7667?ttl=0"},
       {"--run-id", "show only this run's nodes", ""},
       {"--channel-prefix", "the run's channel prefix", ""},
       {"--key", "run key or any role's key file: check every message's signature (without: unchecked)", ""},
       {"--once", "print one table and exit", "", true}});
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const std::map<std::string, std::string>& flags = std::get<std::map<std::string, std::string>>(parsed);
  const std::string url = flags.at("--lcm-url"), run_id = flags.at("--run-id"), prefix = flags.at("--channel-prefix"),
                    key_path = flags.at("--key");
  const bool once = flags.at("--once") == "true";
  tdm::wire::AuthOptions auth;
  if (key_path.empty()) {
    auth.insecure = true;
  } else {
    auto key = tdm::wire::ReadNodeKeyFile(key_path);  // the run key or any role's key file
    if (!key.ok()) {
      std::fprintf(stderr, "tdm-monitor: %s\n", key.status().ToString().c_str());
      return 2;
    }
    auth.run_key = key->run_key;
    auth.role_key = key->role_key;
    if (key->role_key) auth.role = key->role_key->role;
  }
  tdm::common::DropCounters drops;
  auto bus = tdm::wire::LcmBus::Create(url, &drops);
  if (!bus.ok()) {
    std::fprintf(stderr, "tdm-monitor: %s\n", bus.status().ToString().c_str());
    return 1;
  }
  tdm::wire::AuthBus verified(bus->get(), auth, "tdm-monitor", &drops);
  std::map<std::string, tdm::lcmt_node_stats> latest;
  tdm::common::DropCounters malformed;  // stats messages that do not decode, or fail their checks
  auto stats_subscription = tdm::wire::SubscribePrefix<tdm::lcmt_node_stats>(
      &verified, prefix + tdm::wire::kStatsChannel, &malformed,
      [&run_id](const uint8_t* d, size_t n, std::string* why) -> tdm::Result<tdm::lcmt_node_stats> {
        // the run id is checked only when one was asked for; unverified, the LCM message is
        // what its decoder reads (a signed message's trailer follows it)
        tdm::lcmt_node_stats peek;
        const int used = peek.decode(d, 0, static_cast<int>(n));
        if (used < 0) {
          *why = "decode_failed";
          return tdm::InvalidArgumentError("lcmt_node_stats: does not decode");
        }
        return tdm::wire::DecodeNodeStats(d, static_cast<size_t>(used), run_id.empty() ? peek.run_id : run_id, why);
      },
      [&latest](std::string_view, tdm::lcmt_node_stats stats) {
        latest[stats.run_id + "/" + stats.sender] = std::move(stats);
      });
  if (!stats_subscription.ok()) {
    std::fprintf(stderr, "tdm-monitor: %s\n", stats_subscription.status().ToString().c_str());
    return 1;
  }
  auto last = std::chrono::steady_clock::now();
  for (;;) {
    (void)(*bus)->HandleFor(std::chrono::milliseconds(100));
    if (std::chrono::steady_clock::now() - last < std::chrono::seconds(1)) continue;
    last = std::chrono::steady_clock::now();
    std::printf("%-24s %-8s %10s %10s %9s %9s %8s %9s %7s %s\n", "run/node", "role", "env_steps", "updates", "upd/s",
                "steps/s", "replay", "eval_dist", "w_ver", "drops, counters");
    for (const auto& [key, s] : latest) {
      std::string dropped;
      for (int i = 0; i < s.num_drops; ++i) {
        dropped += s.drop_channel[i] + "/" + s.drop_reason[i] + "=" + std::to_string(s.drop_count[i]) + " ";
      }
      for (int i = 0; i < s.num_counters; ++i) {
        char value[32];
        std::snprintf(value, sizeof(value), "%g", s.counter_value[i]);
        dropped += s.counter_name[i] + "=" + value + " ";
      }
      const std::string eval = s.eval_final_distance < 0 ? "-" : std::to_string(s.eval_final_distance).substr(0, 6);
      std::printf("%-24s %-8s %10lld %10lld %9.1f %9.1f %8lld %9s %7lld %s\n", key.c_str(), s.role.c_str(),
                  static_cast<long long>(s.env_steps), static_cast<long long>(s.updates), s.updates_per_s,
                  s.env_steps_per_s, static_cast<long long>(s.replay_size), eval.c_str(),
                  static_cast<long long>(s.weights_version), dropped.empty() ? "none" : dropped.c_str());
    }
    if (latest.empty()) std::printf("(no TDM_STATS_* on %s yet)\n", url.c_str());
    std::printf("(%s)\n", key_path.empty() ? "unverified: give --key to show only stats signed with the run key"
                                           : ("verified with " + key_path + "; " + std::to_string(drops.Total()) +
                                              " unsigned or forged stats dropped")
                                                 .c_str());
    if (malformed.Total() > 0)
      std::printf("(%lld malformed stats messages ignored)\n", static_cast<long long>(malformed.Total()));
    std::printf("\n");
    std::fflush(stdout);
    if (once) return latest.empty() ? 1 : 0;
  }
}
