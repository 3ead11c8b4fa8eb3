#pragma once
// What a node main opens to talk: the LCM bus at a URL, wrapped in the AuthBus that signs and
// checks every message (lcmtypes/auth_bus.h). The node code sees only `bus()`.
//   auto opened = OpenNodeBus(url, auth, "actor-2", &drops);
//   ActorNode::Create(config, options, env, opened->bus());

#include <memory>
#include <string>

#include "common/drop_counters.h"
#include "common/status.h"
#include "lcmtypes/auth_bus.h"
#include "lcmtypes/lcm_bus.h"

namespace tdm::wire {

struct NodeBus {
  std::unique_ptr<LcmBus> lcm;
  std::unique_ptr<AuthBus> auth;
  common::Bus* bus() const { return auth.get(); }
};

// Opens `url` (errors as LcmBus::Create) and wraps it for `sender`; says once in the log when
// the bus is insecure.
// What a node that has heard no `peers` (e.g. "learner", "actors") logs: the URL it listens on
// and what to check (run id, key, ttl, route, firewall, tcpq://).
std::string NoPeerHint(const std::string& peers, const std::string& url, const std::string& run_id);

Result<NodeBus> OpenNodeBus(const std::string& url, const AuthOptions& auth, const std::string& sender,
                            common::DropCounters* drops);

}  // namespace tdm::wire
