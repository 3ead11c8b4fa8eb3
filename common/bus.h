#pragma once
// Bus: publish/subscribe of raw message bytes on named channels, with no transport types
// in sight (Drake's DrakeLcmInterface). LcmBus (lcmtypes/lcm_bus.h) is the real one;
// InMemoryBus serves unit tests of node logic.
//
// Threading: Publish may be called from any thread. Handlers run only on the thread that
// calls HandleFor(), one at a time; they must not throw.
// Every Subscribe returns a Subscription: destroying it (or Cancel) unsubscribes, and from then
// on the handler is not called again (cancelled on the HandleFor thread; from another thread a
// call already in progress finishes). A Subscription may outlive its bus (it then does nothing).

#include <chrono>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <vector>

#include "common/status.h"

namespace tdm::common {

// The handle of one subscription (move-only).
class Subscription {
 public:
  Subscription() = default;
  explicit Subscription(std::function<void()> cancel) : cancel_(std::move(cancel)) {}
  Subscription(Subscription&& other) noexcept : cancel_(std::move(other.cancel_)) { other.cancel_ = nullptr; }
  Subscription& operator=(Subscription&& other) noexcept {
    if (this != &other) {
      Cancel();
      cancel_ = std::move(other.cancel_);
      other.cancel_ = nullptr;
    }
    return *this;
  }
  Subscription(const Subscription&) = delete;
  Subscription& operator=(const Subscription&) = delete;
  ~Subscription() { Cancel(); }
  // Unsubscribes (once; later calls do nothing).
  void Cancel() {
    if (!cancel_) return;
    std::function<void()> cancel = std::move(cancel_);
    cancel_ = nullptr;
    cancel();
  }
  bool active() const { return static_cast<bool>(cancel_); }

 private:
  std::function<void()> cancel_;
};

// Keeps a successful subscription in `into` (a node's list of them); the error otherwise.
inline Status Keep(Result<Subscription> subscription, std::vector<Subscription>* into) {
  if (!subscription.ok()) return subscription.status();
  into->push_back(std::move(subscription).value());
  return OkStatus();
}

class Bus {
 public:
  using Handler = std::function<void(std::string_view channel, const uint8_t* data, size_t size)>;
  virtual ~Bus() = default;

  // Sends `bytes` on `channel`. Unavailable if the transport refused it.
  virtual Status Publish(std::string_view channel, const std::vector<uint8_t>& bytes) = 0;
  // Registers `handler` for every message on exactly `channel`, until the Subscription goes.
  virtual Result<Subscription> Subscribe(std::string_view channel, Handler handler) = 0;
  // Registers `handler` for every message on a channel that starts with `prefix` (e.g. every
  // node's TDM_STATS_<node>). A channel should not be matched by two subscriptions of one
  // node. FailedPrecondition on buses that cannot match by prefix.
  virtual Result<Subscription> SubscribePrefix(std::string_view prefix, Handler handler) {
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
  virtual Result<Subscription> SubscribeAuthentic(std::string_view channel, AuthenticHandler handler) {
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
  Result<Subscription> Subscribe(std::string_view channel, Handler handler) override;
  Result<Subscription> SubscribePrefix(std::string_view prefix, Handler handler) override;
  Result<int> HandleFor(std::chrono::milliseconds timeout) override;

 private:
  struct Entry {
    std::string channel;
    bool prefix = false;
    std::shared_ptr<Handler> handler;  // shared: a handler cancelled while HandleFor calls it lives on until it returns
  };
  struct State {
    std::mutex mutex;
    std::map<uint64_t, Entry> entries;  // by subscription id, guarded by mutex
    uint64_t next_id = 0;
  };
  Result<Subscription> Add(std::string_view channel, bool prefix, Handler handler);
  std::deque<std::pair<std::string, std::vector<uint8_t>>> queue_;  // guarded by state_->mutex
  std::shared_ptr<State> state_ = std::make_shared<State>();
};

}  // namespace tdm::common
