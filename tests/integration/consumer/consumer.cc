// Talks to a tdm run the way a user's own tool would: a signed in-process bus, a control
// message encoded, sent, received and decoded with tdm's codec. Prints "consumer ok" and
// exits 0 when every step worked.
#include <chrono>
#include <cstdio>
#include <memory>

#include "common/bus.h"
#include "common/drop_counters.h"
#include "lcmtypes/auth_bus.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/lcm_bus.h"

int main() {
  tdm::common::DropCounters drops;
  auto lcm = tdm::wire::LcmBus::Create("memq://", &drops);
  if (!lcm.ok()) return std::printf("LcmBus: %s\n", lcm.status().ToString().c_str()), 1;
  tdm::wire::AuthOptions auth;
  auth.run_key = tdm::wire::RandomKey();
  auto bus = std::make_unique<tdm::wire::AuthBus>(lcm->get(), auth, "consumer", &drops);
  long long budget = -1;
  auto subscribed = bus->Subscribe("TDM_CONTROL", [&](std::string_view, const uint8_t* d, size_t n) {
    std::string reason;
    auto control = tdm::wire::DecodeLearnerControl(d, n, "my-run", &reason);
    if (control.ok()) budget = control->step_budget;
  });
  if (!subscribed.ok()) return 1;
  tdm::lcmt_learner_control control{};
  tdm::wire::StampHeader(tdm::wire::Identity{"my-run", "learner"}, &control);
  control.step_budget = 1234;
  if (!bus->Publish("TDM_CONTROL", tdm::wire::Encode(control)).ok()) return 1;
  for (int i = 0; i < 10 && budget < 0; ++i) (void)bus->HandleFor(std::chrono::milliseconds(10));
  if (budget != 1234) return std::printf("got budget %lld, expected 1234 (%s)\n", budget, drops.Summary().c_str()), 1;
  std::printf("consumer ok\n");
  return 0;
}
