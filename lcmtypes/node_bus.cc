#include "lcmtypes/node_bus.h"

#include <spdlog/spdlog.h>

#include "common/log.h"

namespace tdm::wire {

Result<NodeBus> OpenNodeBus(const std::string& url, const AuthOptions& auth, const std::string& sender,
                            common::DropCounters* drops) {
  NodeBus out;
  TDM_ASSIGN_OR_RETURN(out.lcm, LcmBus::Create(url, drops));
  out.auth = std::make_unique<AuthBus>(out.lcm.get(), auth, sender, drops);
  if (auth.insecure) {
    common::Logger(sender)->warn("{}: --insecure: messages on {} are neither signed nor checked; anyone on the "
                                 "network can stop, steer or feed this run",
                                 sender, out.lcm->url());
  }
  return out;
}

}  // namespace tdm::wire
