#pragma once
// EstopLatch: the e-stop state that the hardware bridge and the robot driver each keep.
// Stopping is always honoured, releasing has to be earned:
//   - an engage is acted on whatever its age or order, as long as its origin is authentic (a
//     replayed stop is a nuisance, never a hazard);
//   - a release is acted on only when it is fresh (the bus's clock and replay checks passed)
//     and stamped after the engage it releases and after this node started; one that is not is
//     refused, saying why, and the latch stays engaged;
//   - a node starts engaged (a restarted driver never comes up released).
// Times are the messages' own utime fields, which the bus's tag covers. An engage stamped in
// the future counts as stamped at most kMaxFutureUs ahead of this node's clock, so no message
// can hold the latch against every later release.

#include <cstdint>
#include <string>

#include "tdm/lcmt_robot_estop.hpp"

namespace tdm::actor {

class EstopLatch {
 public:
  // Engaged (or not), as of `start_us` (this node's clock at start): releases stamped before it
  // are refused either way (one meant for the node this one replaces).
  EstopLatch(int64_t start_us, bool engaged)
      : engaged_(engaged),
        engaged_since_us_(start_us),
        reason_(engaged ? "engaged at start: no release heard yet" : "") {}

  enum class Outcome { kEngaged, kAlreadyEngaged, kReleased, kAlreadyReleased, kRefused };
  // Applies a decoded message. `fresh`/`stale_why` as the bus said (Bus::SubscribeAuthentic);
  // `now_us` this node's clock. On kRefused, `why` says why.
  Outcome Apply(const lcmt_robot_estop& message, bool fresh, const std::string& stale_why, int64_t now_us,
                std::string* why);

  bool engaged() const { return engaged_; }
  const std::string& reason() const { return reason_; }
  int64_t engaged_since_us() const { return engaged_since_us_; }

 private:
  bool engaged_;
  int64_t engaged_since_us_;  // the newest engage's utime (clamped), or the start
  std::string reason_;
};

}  // namespace tdm::actor
