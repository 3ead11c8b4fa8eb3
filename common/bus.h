#pragma once
// Bus: publish/subscribe of raw message bytes on named channels, with no transport types
// in sight (Drake's DrakeLcmInterface). LcmBus (lcmtypes/lcm_bus.h) is the real one;
// InMemoryBus serves unit tests of node logic.
//
// Threading: Publish may be called from any thread. Handlers run only on the thread that
// calls HandleFor(), one at a time; they must not throw.

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace tdm::common {

class Bus {
 public:
  using Handler = std::function<void(std::string_view channel, const uint8_t* data, size_t size)>;
  virtual ~Bus() = default;

  // Sends `bytes` on `channel`. Unavailable if the transport refused it.
  virtual Status Publish(std::string_view channel, const std::vector<uint8_t>& bytes) = 0;
  // Registers `handler` for every message on exactly `channel`.
  virtual Status Subscribe(std::string_view channel, Handler handler) = 0;
  // Registers `handler` for every message on a channel that starts with `prefix` (e.g. every
  // node's TDM_STATS_<node>). A channel should not be matched by two subscriptions of one
  // node. FailedPrecondition on buses that cannot match by prefix.
  virtual Status SubscribePrefix(std::string_view prefix, Handler handler) {
    (void)handler;
    return FailedPreconditionError("this bus cannot subscribe by prefix (" + std::string(prefix) + ")");
  }
  // For messages that must be acted on even when late or repeated (an e-stop engage): the
  // handler gets every message whose origin the bus can vouch for, with `fresh` false when it
  // failed the freshness checks (too old, from the future, a replay) and `stale_why` saying
  // which. A bus without authentication vouches for nothing and calls every message fresh.
  // One channel takes either Subscribe or SubscribeAuthentic on a bus, not both.
  using AuthenticHandler = std::function<void(std::string_view channel, const uint8_t* data, size_t size, bool fresh,
                                              const std::string& stale_why)>;
  virtual Status SubscribeAuthentic(std::string_view channel, AuthenticHandler handler) {
    return Subscribe(channel, [handler = std::move(handler)](std::string_view name, const uint8_t* data, size_t size) {
      static const std::string kNone;
      handler(name, data, size, /*fresh=*/true, kNone);
    });
  }
  // Dispatches pending messages to handlers, waiting up to `timeout` for the first one.
  // Returns how many messages were handled (0 on timeout).
  virtual Result<int> HandleFor(std::chrono::milliseconds timeout) = 0;
};

// A loopback bus in process memory: Publish queues, HandleFor delivers in order. Thread-safe.
class InMemoryBus : public Bus {
 public:
  Status Publish(std::string_view channel, const std::vector<uint8_t>& bytes) override;
  Status Subscribe(std::string_view channel, Handler handler) override;
  Status SubscribePrefix(std::string_view prefix, Handler handler) override;
  Result<int> HandleFor(std::chrono::milliseconds timeout) override;

 private:
  std::mutex mutex_;
  std::vector<std::pair<std::string, Handler>> prefix_handlers_;    // guarded by mutex_
  std::deque<std::pair<std::string, std::vector<uint8_t>>> queue_;  // guarded by mutex_
  std::multimap<std::string, Handler, std::less<>> handlers_;       // guarded by mutex_
};

}  // namespace tdm::common
