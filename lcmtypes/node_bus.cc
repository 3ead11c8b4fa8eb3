#include "lcmtypes/node_bus.h"

#include <fmt/format.h>
#include <spdlog/spdlog.h>

#include "common/log.h"

namespace tdm::wire {

std::string NoPeerHint(const std::string& peers, const std::string& url, const std::string& run_id) {
  return fmt::format(
      "no {} heard in 5 s on {} (run {}). Check: they run with the same --run-id, --key and URL; "
      "across hosts the URL needs ttl=1 or more (ttl=0 stays on this host) and a multicast route (ip "
      "route get 239.255.76.67), and the firewall must pass UDP to the port; on Wi-Fi or routed networks "
      "use tcpq:// through lcm's TCP service instead",
      peers, url, run_id);
}

Result<NodeBus> OpenNodeBus(const std::string& url, const AuthOptions& auth, const std::string& sender,
                            common::DropCounters* drops) {
  NodeBus out;
  TDM_ASSIGN_OR_RETURN(out.lcm, LcmBus::Create(url, drops));
  out.auth = std::make_unique<AuthBus>(out.lcm.get(), auth, sender, drops);
  if (auth.insecure) {
    common::Logger(sender)->warn(
        "{}: --insecure: messages on {} are neither signed nor checked; anyone on the "
        "network can stop, steer or feed this run",
        sender, out.lcm->url());
  }
  return out;
}

}  // namespace tdm::wire
