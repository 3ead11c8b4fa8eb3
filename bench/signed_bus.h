#pragma once
// For the transport benches: an AuthBus over `inner` when the bench runs signed (a key file
// path; "" or "-" = plain), so a run measures what message authentication costs.

#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>

#include "lcmtypes/auth_bus.h"

namespace tdm::bench {

inline std::unique_ptr<wire::AuthBus> SignedBus(const std::string& key_path, common::Bus* inner,
                                                const std::string& sender, common::DropCounters* drops) {
  if (key_path.empty() || key_path == "-") return nullptr;
  auto key = wire::ReadKeyFile(key_path);
  if (!key.ok()) {
    std::fprintf(stderr, "%s\n", key.status().ToString().c_str());
    std::exit(2);
  }
  wire::AuthOptions options;
  options.run_key = *key;
  return std::make_unique<wire::AuthBus>(inner, options, sender, drops);
}

}  // namespace tdm::bench
