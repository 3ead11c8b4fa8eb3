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

#include "common/proto/cli.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/node_bus.h"

int main(int argc, char** argv) {
  std::vector<std::string> words;
  auto parsed = tdm::common::ParseFlags(
      argc, argv, "tdm-estop",
      "Engages or releases a robot's e-stop (<prefix>ROBOT_ESTOP); the bridge and the driver both obey it.",
      {{"--run-id", "the run's id (required)", ""},
       {"--robot-prefix", "the robot's channel prefix, e.g. ARM0_", ""},
       {"--lcm-url", "LCM provider URL (default: $LCM_DEFAULT_URL, else udpm://239.255.76.67:7667?ttl=0)", ""},
       {"--reason", "said in the e-stop message and the nodes' logs", "operator"},
       {"--robot-key", "robot key file signing the e-stop", ""},
       {"--insecure", "send it unsigned (robots that check signatures ignore it)", "", true}},
      &words, "engage|release");
  if (const int* code = std::get_if<int>(&parsed)) return *code;
  const std::map<std::string, std::string>& given = std::get<std::map<std::string, std::string>>(parsed);
  const std::string run_id = given.at("--run-id"), prefix = given.at("--robot-prefix"), url = given.at("--lcm-url"),
                    reason = given.at("--reason"), robot_key = given.at("--robot-key");
  const std::string action = words.size() == 1 ? words[0] : "";
  if ((action != "engage" && action != "release") || run_id.empty()) {
    std::fprintf(stderr, "tdm-estop: expected one of engage or release and --run-id ID (see --help)\n");
    return 2;
  }
  std::map<std::string, std::string> flags = {{"--robot-key", robot_key}};
  if (given.at("--insecure") == "true") flags["--insecure"] = "true";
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
