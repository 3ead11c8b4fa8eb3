// tdm-estop: engages or releases the e-stop of a robot (<prefix>ROBOT_ESTOP), for an
// operator's terminal or a watchdog script. Both the bridge and the driver obey it.
//   tdm-estop engage|release --run-id ID --robot-key FILE|--insecure [--robot-prefix ARM0_] [--lcm-url URL]
//             [--reason TEXT] [--wait-s S]
// The message is signed with the robot key, so only a holder of it can engage or release.
// --wait-s S: say it again every 0.25 s (each time newly stamped) until a status of the robot on
// <prefix>ROBOT_STATUS shows it (mode estopped after an engage, any other mode after a
// release), for at most S seconds. A driver that starts comes up engaged, and a release stamped
// before it started is refused, so a launch script releases a new driver this way.
// Exit codes: 0 sent (and seen, with --wait-s), 1 transport failure, 2 bad arguments, 3 not
// seen within --wait-s.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <map>
#include <string>

#include "common/proto/cli.h"
#include "lcmtypes/auth_flags.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/node_bus.h"
#include "lcmtypes/typed_subscribe.h"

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
       {"--wait-s", "repeat until the robot's status shows it, at most this long [s] (0: send and exit)", "0"},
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
  auto auth = tdm::wire::AuthOptionsFromFlags(flags, "tdm-estop", tdm::wire::Role::kLearner, /*need_run_key=*/false,
                                              /*need_robot_key=*/true);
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
  char* end = nullptr;
  const double wait_s = std::strtod(given.at("--wait-s").c_str(), &end);
  if (end == given.at("--wait-s").c_str() || *end != '\0' || !(wait_s >= 0 && wait_s <= 3600)) {
    std::fprintf(stderr, "tdm-estop: --wait-s %s (expected seconds in [0, 3600])\n", given.at("--wait-s").c_str());
    return 2;
  }
  const bool engage = action == "engage";
  bool seen = false;
  tdm::common::Subscription statuses;
  tdm::common::DropCounters refused;  // statuses that do not decode or fail their checks
  if (wait_s > 0) {
    auto subscribed = tdm::wire::Subscribe<tdm::lcmt_robot_status>(
        bus->bus(), prefix + tdm::wire::kRobotStatusChannel, &refused,
        [&run_id](const uint8_t* d, size_t n, std::string* why) -> tdm::Result<tdm::lcmt_robot_status> {
          // the joint count is the robot's, which tdm-estop is not told: the status's own
          tdm::lcmt_robot_status peek;
          if (peek.decode(d, 0, static_cast<int>(n)) < 0) {
            *why = "decode_failed";
            return tdm::InvalidArgumentError("lcmt_robot_status: does not decode");
          }
          return tdm::wire::DecodeRobotStatus(d, n, run_id, peek.num_joints, why);
        },
        [&seen, engage](tdm::lcmt_robot_status status) {
          if ((status.mode == 3 /* robot::kEstopped */) == engage) seen = true;
        });
    if (!subscribed.ok()) {
      std::fprintf(stderr, "tdm-estop: %s\n", subscribed.status().ToString().c_str());
      return 1;
    }
    statuses = std::move(subscribed).value();
  }
  const std::string channel = prefix + tdm::wire::kRobotEstopChannel;
  auto send = [&]() {
    tdm::lcmt_robot_estop estop;
    tdm::wire::StampHeader(tdm::wire::Identity{run_id, "tdm-estop"}, &estop);
    estop.engaged = engage;
    estop.reason = reason;
    // udpm may drop one datagram: say it three times (idempotent)
    for (int k = 0; k < 3; ++k) {
      const tdm::Status sent = bus->bus()->Publish(channel, tdm::wire::Encode(estop));
      if (!sent.ok()) return sent;
    }
    return tdm::OkStatus();
  };
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
  for (;;) {
    const tdm::Status sent = send();
    if (!sent.ok()) {
      std::fprintf(stderr, "tdm-estop: %s\n", sent.ToString().c_str());
      return 1;
    }
    if (wait_s <= 0) break;
    const auto next = std::chrono::steady_clock::now() + std::chrono::milliseconds(250);
    while (!seen && std::chrono::steady_clock::now() < next) (void)bus->bus()->HandleFor(std::chrono::milliseconds(20));
    if (seen) break;
    if (std::chrono::steady_clock::now() >= deadline) {
      std::fprintf(stderr, "tdm-estop: no status on %sROBOT_STATUS showed the %s within %.1f s (is the driver up?)\n",
                   prefix.c_str(), engage ? "engage" : "release", wait_s);
      return 3;
    }
  }
  std::printf("tdm-estop: %s sent on %s (run %s)%s\n", engage ? "engage" : "release", channel.c_str(), run_id.c_str(),
              seen ? "; the robot's status shows it" : "");
  return 0;
}
