// tdm-estop: engages or releases the e-stop of a robot (<prefix>ROBOT_ESTOP), for an
// operator's terminal or a watchdog script. Both the bridge and the driver obey it.
//   tdm-estop engage|release --run-id ID --robot-key FILE|--insecure [--robot-prefix ARM0_] [--lcm-url URL]
//             [--reason TEXT]
// The message is signed with the robot key, so only a holder of it can engage or release.
// Exit codes: 0 sent, 1 transport failure, 2 bad arguments.

#include <cstdio>
#include <cstring>
#include <map>
#include <string>

#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/node_bus.h"

namespace {

constexpr const char* kUsage =
    "usage: tdm-estop engage|release --run-id ID --robot-key FILE|--insecure [--robot-prefix ARM0_] [--lcm-url URL] "
    "[--reason TEXT]\n";

}  // namespace

int main(int argc, char** argv) {
  std::string action, run_id, prefix, url, reason = "operator", robot_key;
  bool insecure = false;
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    auto value = [&](std::string* out) {
      if (i + 1 >= argc) return false;
      *out = argv[++i];
      return true;
    };
    bool ok = true;
    if (arg == "--version") {
      std::printf("tdm-estop %s\n", TDM_VERSION);
      return 0;
    }
    if (arg == "--help" || arg == "-h") {
      std::printf(
          "tdm-estop: engages or releases a robot's e-stop (<prefix>ROBOT_ESTOP); the bridge and the driver "
          "both obey it.\n%s",
          kUsage);
      return 0;
    }
    if (arg == "engage" || arg == "release") {
      action = arg;
    } else if (arg == "--run-id") {
      ok = value(&run_id);
    } else if (arg == "--robot-prefix") {
      ok = value(&prefix);
    } else if (arg == "--lcm-url") {
      ok = value(&url);
    } else if (arg == "--reason") {
      ok = value(&reason);
    } else if (arg == "--robot-key") {
      ok = value(&robot_key);
    } else if (arg == "--insecure") {
      insecure = true;
    } else {
      ok = false;
    }
    if (!ok) {
      std::fprintf(stderr, "tdm-estop: bad argument '%s'\n", arg.c_str());
      action.clear();
      break;
    }
  }
  if (action.empty() || run_id.empty()) {
    std::fprintf(stderr, "%s", kUsage);
    return 2;
  }
  std::map<std::string, std::string> flags = {{"--robot-key", robot_key}};
  if (insecure) flags["--insecure"] = "true";
  auto auth = tdm::wire::AuthOptionsFromFlags(flags, "tdm-estop", /*need_run_key=*/false, /*need_robot_key=*/true);
  if (!auth.ok()) {
    std::fprintf(stderr, "tdm-estop: %s\n", auth.status().ToString().c_str());
    return 2;
  }
  tdm::common::DropCounters drops;
  auto bus = tdm::wire::OpenNodeBus(url, *auth, "tdm-estop", &drops);
  if (!bus.ok()) {
    std::fprintf(stderr, "tdm-estop: %s\n", bus.status().ToString().c_str());
    return 1;
  }
  tdm::lcmt_robot_estop estop;
  tdm::wire::StampHeader(tdm::wire::Identity{run_id, "tdm-estop"}, &estop);
  estop.engaged = action == "engage";
  estop.reason = reason;
  const std::string channel = prefix + tdm::wire::kRobotEstopChannel;
  // udpm may drop one datagram: say it three times (idempotent)
  for (int k = 0; k < 3; ++k) {
    const tdm::Status sent = bus->bus()->Publish(channel, tdm::wire::Encode(estop));
    if (!sent.ok()) {
      std::fprintf(stderr, "tdm-estop: %s\n", sent.ToString().c_str());
      return 1;
    }
  }
  std::printf("tdm-estop: %s sent on %s (run %s)\n", estop.engaged ? "engage" : "release", channel.c_str(),
              run_id.c_str());
  return 0;
}
