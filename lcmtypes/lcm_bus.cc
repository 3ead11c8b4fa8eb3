#include "lcmtypes/lcm_bus.h"

#include <lcm/lcm.h>
#include <malloc.h>

#include <algorithm>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <deque>
#include <exception>
#include <mutex>
#include <utility>
#include <vector>

#include "common/check.h"
#include "lcmtypes/channels.h"

namespace tdm::wire {
namespace {

// LCM 1.3.1's default when neither a URL nor LCM_DEFAULT_URL is given
constexpr const char* kLcmDefaultUrl = "udpm://239.255.76.67:7667?ttl=0";
// HandleFor stops draining after this many messages, so a flood (or a handler that publishes
// to its own channel) cannot keep one call going and the node's own work still gets its turn
constexpr int kMaxMessagesPerHandle = 4096;
// messages waiting per subscription in LCM at most; beyond it LCM drops the newest. Far above any
// honest burst (a weights version is < 100 chunks, actors send a batch per episode). Channels of
// big messages get fewer (SubscribeMatching), so each holds at most about kQueueBytes.
constexpr int kQueueCapacity = 16384;
// bytes of messages taken from LCM and not yet handled, per bus. LCM keeps up to 2000 received
// messages of any size (each a heap buffer): 1 MB datagrams took a node to gigabytes. HandleFor
// therefore first moves everything LCM holds into its own queue (a copy, far faster than any
// network) and drops past this many bytes, then hands the queue to the handlers.
constexpr size_t kQueueBytes = size_t{64} << 20;
// LCM messages moved into the queue per HandleFor, at most
constexpr int kMaxDrainPerHandle = 4 * kMaxMessagesPerHandle;

struct LcmDeleter {
  void operator()(lcm_t* lcm) const {
    if (lcm != nullptr) lcm_destroy(lcm);
  }
};
using LcmPtr = std::unique_ptr<lcm_t, LcmDeleter>;

bool StartsWith(const std::string& s, const char* prefix) { return s.rfind(prefix, 0) == 0; }

// a channel name is printable ASCII without spaces, 1..LCM_MAX_CHANNEL_NAME_LENGTH long
Status CheckChannel(std::string_view channel, const char* where) {
  if (channel.empty() || channel.size() > LCM_MAX_CHANNEL_NAME_LENGTH) {
    return InvalidArgumentError(std::string(where) + ": channel '" + std::string(channel.substr(0, 80)) +
                                "' has length " + std::to_string(channel.size()) + ", expected 1.." +
                                std::to_string(LCM_MAX_CHANNEL_NAME_LENGTH));
  }
  for (char c : channel) {
    const unsigned char u = static_cast<unsigned char>(c);
    if (u <= 0x20 || u >= 0x7f) {
      return InvalidArgumentError(std::string(where) + ": channel '" + std::string(channel) + "' has a byte " +
                                  std::to_string(u) + ", expected printable ASCII without spaces");
    }
  }
  return OkStatus();
}

// LCM treats a subscription's channel as a regex (anchored ^...$ by LCM itself); escape
// every non-word character so the name matches only itself
std::string ExactChannelRegex(std::string_view channel) {
  std::string regex;
  for (char c : channel) {
    if (!IsChannelWordChar(c)) regex += '\\';
    regex += c;
  }
  return regex;
}

struct SubscriptionContext;

// Messages moved out of LCM, waiting for their handlers (HandleFor's thread only).
struct PendingQueue {
  struct Message {
    SubscriptionContext* context;
    std::string channel;
    std::vector<uint8_t> bytes;
    bool first = false;  // the first subscription's copy of one LCM message (what HandleFor counts)
  };
  std::deque<Message> messages;
  size_t bytes = 0;
};

struct SubscriptionContext {
  std::string channel;
  common::Bus::Handler handler;
  common::DropCounters* drops = nullptr;
  PendingQueue* queue = nullptr;
};

void CountException(SubscriptionContext* context, size_t size, const std::string& what) {
  try {
    context->drops->Count(context->channel, "handler_exception",
                          "handler threw on a " + std::to_string(size) + "-byte message: " + what);
  } catch (...) {
    // nothing may escape into LCM's C code
  }
}

// called by LCM (C) for every message on the subscribed channel: queued for HandleFor, or
// dropped and counted when the queue holds kQueueBytes already
void EnqueueRaw(const lcm_recv_buf_t* rbuf, const char* channel, void* user) {
  auto* context = static_cast<SubscriptionContext*>(user);
  const size_t size = rbuf->data_size;
  PendingQueue* queue = context->queue;
  try {
    if (queue->bytes + size > kQueueBytes) {
      context->drops->Count(channel, "queue_full",
                            std::to_string(size) + " bytes with " + std::to_string(queue->bytes) +
                                " waiting (expected at most " + std::to_string(kQueueBytes) + " bytes waiting)");
      return;
    }
    const auto* data = static_cast<const uint8_t*>(rbuf->data);
    queue->messages.push_back({context, channel, std::vector<uint8_t>(data, data + size)});
    queue->bytes += size;
  } catch (const std::exception& e) {
    CountException(context, size, e.what());
  } catch (...) {
    CountException(context, size, "an exception not derived from std::exception");
  }
}

void Dispatch(const PendingQueue::Message& message) {
  SubscriptionContext* context = message.context;
  const size_t size = message.bytes.size();
  try {
    context->handler(std::string_view(message.channel), message.bytes.data(), size);
  } catch (const std::exception& e) {
    CountException(context, size, e.what());
  } catch (...) {
    CountException(context, size, "an exception not derived from std::exception");
  }
}

}  // namespace

struct LcmBus::Impl {
  std::string url;
  common::DropCounters* drops = nullptr;
  std::mutex mutex;                                                 // guards subscriptions
  std::vector<std::unique_ptr<SubscriptionContext>> subscriptions;  // outlive lcm (declared first)
  PendingQueue queue;
  LcmPtr lcm;
};

std::string WithReceiveBuffer(const std::string& url, int bytes) {
  if (!StartsWith(url, "udpm://") || url.find("recv_buf_size=") != std::string::npos) return url;
  std::string out = url;
  if (out.find('?') == std::string::npos) {
    out += '?';
  } else if (out.back() != '?' && out.back() != '&') {
    out += '&';
  }
  return out + "recv_buf_size=" + std::to_string(bytes);
}

Result<std::unique_ptr<LcmBus>> LcmBus::Create(const std::string& url, common::DropCounters* drops) {
  TDM_CHECK(drops != nullptr, "LcmBus::Create({}): drops must not be null", url);
  // Message buffers of 32 kB and more are mapped and unmapped one by one, in this process. glibc
  // otherwise raises its mmap threshold after the first big free and keeps freed buffers in the
  // heaps of LCM's receive thread and ours: a flood of 60 kB datagrams left an actor at 500 MB
  // that it never gave back. A node's other allocations are far smaller, or made once.
  static const bool heap_bounded = mallopt(M_MMAP_THRESHOLD, 32 * 1024) == 1;
  (void)heap_bounded;
  // the URL LCM would pick, made explicit so url() tells the truth and udpm gets a buffer
  std::string resolved = url;
  if (resolved.empty()) {
    const char* env = std::getenv("LCM_DEFAULT_URL");
    resolved = (env != nullptr && env[0] != '\0') ? env : kLcmDefaultUrl;
  }
  resolved = WithReceiveBuffer(resolved);

  LcmPtr lcm(lcm_create(resolved.c_str()));
  if (lcm == nullptr) {
    std::string message = "LcmBus::Create: cannot open LCM URL '" + resolved + "' (LCM printed why on stderr)";
    if (StartsWith(resolved, "udpm://") || StartsWith(resolved, "mpudpm://")) {
      message +=
          "; udpm needs a multicast route: on a host with only loopback run "
          "`sudo ip route add 224.0.0.0/4 dev lo`, "
          "or use memq:// for a single process";
    } else {
      message += "; expected a URL such as udpm://239.255.76.67:7667?ttl=0 or memq://";
    }
    return UnavailableError(message);
  }
  auto impl = std::make_unique<Impl>();
  impl->url = resolved;
  impl->drops = drops;
  impl->lcm = std::move(lcm);
  return std::unique_ptr<LcmBus>(new LcmBus(std::move(impl)));
}

LcmBus::LcmBus(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}

LcmBus::~LcmBus() = default;

const std::string& LcmBus::url() const { return impl_->url; }

Status LcmBus::Publish(std::string_view channel, const std::vector<uint8_t>& bytes) {
  TDM_RETURN_IF_ERROR(CheckChannel(channel, "LcmBus::Publish"));
  const std::string name(channel);
  if (bytes.size() > static_cast<size_t>(LCM_MAX_MESSAGE_SIZE)) {
    return InvalidArgumentError("LcmBus::Publish(channel=" + name + "): message of " + std::to_string(bytes.size()) +
                                " bytes, expected at most " + std::to_string(LCM_MAX_MESSAGE_SIZE));
  }
  const int rc = lcm_publish(impl_->lcm.get(), name.c_str(), bytes.data(), static_cast<unsigned int>(bytes.size()));
  if (rc != 0) {
    return UnavailableError("LcmBus::Publish(channel=" + name + ", " + std::to_string(bytes.size()) + " bytes) on '" +
                            impl_->url + "' failed: lcm_publish returned " + std::to_string(rc));
  }
  return OkStatus();
}

Status LcmBus::Subscribe(std::string_view channel, Handler handler) {
  TDM_RETURN_IF_ERROR(CheckChannel(channel, "LcmBus::Subscribe"));
  return SubscribeMatching(channel, ExactChannelRegex(channel), std::move(handler));
}

Status LcmBus::SubscribePrefix(std::string_view prefix, Handler handler) {
  TDM_RETURN_IF_ERROR(CheckChannel(prefix, "LcmBus::SubscribePrefix"));
  return SubscribeMatching(prefix, ExactChannelRegex(prefix) + ".*", std::move(handler));
}

Status LcmBus::SubscribeRegex(const std::string& regex, Handler handler) {
  if (regex.empty() || regex.size() > 256)
    return InvalidArgumentError("LcmBus::SubscribeRegex: a regex of " + std::to_string(regex.size()) +
                                " characters (expected 1..256)");
  return SubscribeMatching(regex, regex, std::move(handler), /*capacity=*/1024);
}

Status LcmBus::SubscribeMatching(std::string_view channel, const std::string& regex, Handler handler,
                                 int capacity_override) {
  if (!handler) return InvalidArgumentError("LcmBus::Subscribe(channel=" + std::string(channel) + "): empty handler");
  auto context = std::make_unique<SubscriptionContext>();
  context->channel = std::string(channel);
  context->handler = std::move(handler);
  context->drops = impl_->drops;
  context->queue = &impl_->queue;

  std::lock_guard<std::mutex> lock(impl_->mutex);
  lcm_subscription_t* subscription = lcm_subscribe(impl_->lcm.get(), regex.c_str(), &EnqueueRaw, context.get());
  if (subscription == nullptr) {
    return InvalidArgumentError("LcmBus::Subscribe(channel=" + context->channel +
                                "): lcm_subscribe failed for regex '" + regex + "' (not a regex LCM can compile?)");
  }
  // LCM's default of 30 queued messages per subscription drops honest bursts; unlimited lets
  // a flood take the memory
  // in messages: for tdm's channels as many of the channel's largest as kQueueBytes holds, within
  // [16, 16384] (LCM keeps each until HandleFor moves it: a flood of big datagrams between two
  // calls must not pile up); other channels, whose sizes are not known here, 16384
  const std::optional<size_t> largest = KnownMaxMessageBytes(channel);
  const int capacity = capacity_override > 0 ? capacity_override
                       : largest ? static_cast<int>(std::clamp<size_t>(kQueueBytes / *largest, 16, kQueueCapacity))
                                 : kQueueCapacity;
  if (lcm_subscription_set_queue_capacity(subscription, capacity) != 0) {
    lcm_unsubscribe(impl_->lcm.get(), subscription);
    return InternalError("LcmBus::Subscribe(channel=" + context->channel + "): lcm_subscription_set_queue_capacity(" +
                         std::to_string(capacity) + ") failed");
  }
  impl_->subscriptions.push_back(std::move(context));
  return OkStatus();
}

Result<int> LcmBus::HandleFor(std::chrono::milliseconds timeout) {
  const int timeout_ms = static_cast<int>(std::clamp<int64_t>(timeout.count(), 0, INT_MAX));
  lcm_t* lcm = impl_->lcm.get();
  PendingQueue& queue = impl_->queue;
  // 1. move what LCM holds into the queue: lcm_handle_timeout dispatches (queues) at most one
  // message per call, >0 one, 0 timed out (with timeout 0: nothing pending), <0 error. Wait
  // only when nothing is queued already.
  // one LCM message queues a copy per matching subscription; the first is marked
  auto take = [&](int wait_ms) {
    const size_t before = queue.messages.size();
    const int got = lcm_handle_timeout(lcm, wait_ms);
    if (queue.messages.size() > before) queue.messages[before].first = true;
    return got;
  };
  errno = 0;
  int rc = take(queue.messages.empty() ? timeout_ms : 0);
  // a signal (SIGINT, SIGTERM: the node is asked to stop) interrupts LCM's wait: nothing was
  // handled, and the caller sees its stop flag next
  if (rc < 0 && errno == EINTR) rc = 0;
  if (rc < 0 && queue.messages.empty()) {
    return UnavailableError("LcmBus::HandleFor on '" + impl_->url + "': lcm_handle_timeout returned " +
                            std::to_string(rc));
  }
  // (an error after some messages arrived is left for the next call to report)
  for (int drained = 0; rc > 0 && drained < kMaxDrainPerHandle; ++drained) rc = take(0);
  // 2. hand the queue to the handlers, oldest first
  int handled = 0;
  while (!queue.messages.empty() && (handled < kMaxMessagesPerHandle || !queue.messages.front().first)) {
    PendingQueue::Message message = std::move(queue.messages.front());
    queue.messages.pop_front();
    queue.bytes -= message.bytes.size();
    handled += message.first ? 1 : 0;
    Dispatch(message);
  }
  return handled;
}

}  // namespace tdm::wire
