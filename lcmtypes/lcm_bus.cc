#include "lcmtypes/lcm_bus.h"

#include <lcm/lcm.h>
#include <malloc.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <climits>
#include <cstdlib>
#include <deque>
#include <exception>
#include <functional>
#include <map>
#include <mutex>
#include <shared_mutex>
#include <unordered_set>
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

// LCM 1.3.1 keeps an entry (the name and a handler list, about 100 bytes) for every channel name
// it ever receives, subscribed or not, and never forgets one (lcm.c, lcm_get_handlers): 6.6
// million random names in 60 s took a node to 673 MB. The bus therefore watches the names LCM
// hears through a sentinel subscription (every name but tdm's fixed channels, whose big
// messages it would otherwise reassemble) and renews its lcm_t, which drops the cache, once
// kRenewAfterNewNames names it had not seen before have arrived since the last renewal, or
// kRenewAfterNamesPerWindow of them within one kNameWindow. The sentinel holds few messages
// (kSentinelCapacity), so between two HandleFor calls it may see only a sample of a fast
// flood; the window rule bounds the cache by the flood's rate times kNameWindow all the same.
// A network's honest channels are few and are learned once (kMaxKnownNames).
constexpr size_t kRenewAfterNewNames = 4096;
constexpr size_t kRenewAfterNamesPerWindow = 128;
constexpr std::chrono::seconds kNameWindow{2};
constexpr int kSentinelCapacity = 16;
constexpr size_t kMaxKnownNames = 4096;
// tdm's channels with a fixed name, which the sentinel leaves out (a run's prefix is not
// known here; prefixed names are watched like any other, at the cost of reassembling them),
// and LCM's own self test, which every udpm lcm_t sends when it starts receiving.
constexpr const char* kFixedChannels[] = {kTransitionsChannel, kWeightsChannel,    kControlChannel,
                                          kPlanRequestChannel, kPlanReplyChannel,  kRobotCommandChannel,
                                          kRobotStatusChannel, kRobotEstopChannel, "LCM_SELF_TEST"};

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

}  // namespace

// A trie of names, for the regex of every name except them.
struct NameTrie {
  bool terminal = false;
  std::map<char, NameTrie> children;
};

// ERE (LCM anchors it) for the complement of the trie's names below `node`: what continues a
// prefix that is not itself a name. `node` has children, or is terminal (a leaf).
static std::string ComplementBelow(const NameTrie& node) {
  if (node.children.empty()) return ".+";  // past a leaf: any non-empty continuation
  std::string excluded;
  for (const auto& [c, child] : node.children) excluded += c;
  std::string regex = "([^" + excluded + "].*";
  for (const auto& [c, child] : node.children) {
    regex += '|';
    if (!IsChannelWordChar(c)) regex += '\\';
    regex += c;
    // the name may end at `child` unless `child` is itself one of the names
    regex += "(" + ComplementBelow(child) + (child.terminal ? ")" : ")?");
  }
  return regex + ")";
}

std::string RegexOfEveryNameBut(const std::vector<std::string>& names) {
  NameTrie root;
  for (const std::string& name : names) {
    TDM_CHECK(!name.empty(), "RegexOfEveryNameBut: an empty name");
    NameTrie* node = &root;
    for (char c : name) {
      TDM_CHECK(IsChannelWordChar(c), "RegexOfEveryNameBut: '{}' holds '{}', expected [A-Za-z0-9_]", name, c);
      node = &node->children[c];
    }
    node->terminal = true;
  }
  if (root.children.empty()) return ".+";
  return ComplementBelow(root);
}

namespace {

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
  std::string regex;                               // what LCM was given, kept to subscribe again on a renewed lcm_t
  int capacity = 0;                                // LCM's queue for it [messages]
  lcm_subscription_t* lcm_subscription = nullptr;  // on the current lcm_t
  std::atomic<bool> cancelled{false};              // its Subscription is gone: queued copies are dropped
  common::Bus::Handler handler;
  common::DropCounters* drops = nullptr;
  PendingQueue* queue = nullptr;
};

// The names the sentinel subscription saw (HandleFor's thread only; hashes, so a long name
// costs no more than a short one).
struct NameWatch {
  std::unordered_set<uint64_t> known;  // names seen before, kept across renewals
  size_t new_since_renewal = 0;
  size_t new_in_window = 0;
  std::chrono::steady_clock::time_point window_start = std::chrono::steady_clock::now();
  int64_t renewals = 0;
};

void NoteChannelName(const lcm_recv_buf_t*, const char* channel, void* user) {
  auto* watch = static_cast<NameWatch*>(user);
  try {
    const uint64_t hash = std::hash<std::string_view>{}(std::string_view(channel));
    if (watch->known.count(hash) != 0) return;
    if (watch->known.size() < kMaxKnownNames) watch->known.insert(hash);
    ++watch->new_since_renewal;
    ++watch->new_in_window;
  } catch (...) {
    // nothing may escape into LCM's C code (an insert that cannot allocate is skipped)
  }
}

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
  if (context->cancelled.load(std::memory_order_acquire)) return;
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
  bool watch_names = false;  // not for memq://, which hears only its own process
  NameWatch names;
  std::shared_mutex lcm_mutex;  // Publish and Subscribe share it; a renewal replaces lcm under it
  LcmPtr lcm;

  // Moves one message from LCM into the queue (lcm_handle_timeout: >0 one, 0 none within
  // wait_ms, <0 error). One LCM message queues a copy per matching subscription; the first is
  // marked, so HandleFor counts messages, not copies.
  int Take(int wait_ms) {
    const size_t before = queue.messages.size();
    const int got = lcm_handle_timeout(lcm.get(), wait_ms);
    if (queue.messages.size() > before) queue.messages[before].first = true;
    return got;
  }
  // Subscribes `context` on `target` with its regex and capacity; false if LCM refuses.
  static bool SubscribeOn(lcm_t* target, SubscriptionContext* context) {
    lcm_subscription_t* subscription = lcm_subscribe(target, context->regex.c_str(), &EnqueueRaw, context);
    if (subscription == nullptr) return false;
    if (lcm_subscription_set_queue_capacity(subscription, context->capacity) != 0) {
      lcm_unsubscribe(target, subscription);
      return false;
    }
    context->lcm_subscription = subscription;
    return true;
  }
  // What a Subscription's Cancel does: LCM stops calling the context at once; the context itself
  // goes once no queued message points to it (ForgetCancelled, on the HandleFor thread).
  void Cancel(SubscriptionContext* context) {
    std::lock_guard<std::mutex> lock(mutex);
    if (context->cancelled.exchange(true)) return;
    std::shared_lock<std::shared_mutex> shared(lcm_mutex);
    if (context->lcm_subscription != nullptr) lcm_unsubscribe(lcm.get(), context->lcm_subscription);
    context->lcm_subscription = nullptr;
  }
  void ForgetCancelled() {
    if (!queue.messages.empty()) return;
    std::lock_guard<std::mutex> lock(mutex);
    subscriptions.erase(
        std::remove_if(subscriptions.begin(), subscriptions.end(),
                       [](const std::unique_ptr<SubscriptionContext>& c) { return c->cancelled.load(); }),
        subscriptions.end());
  }
  bool WatchOn(lcm_t* target) {
    static const std::string regex = [] {
      std::vector<std::string> fixed(std::begin(kFixedChannels), std::end(kFixedChannels));
      return RegexOfEveryNameBut(fixed);
    }();
    lcm_subscription_t* subscription = lcm_subscribe(target, regex.c_str(), &NoteChannelName, &names);
    return subscription != nullptr && lcm_subscription_set_queue_capacity(subscription, kSentinelCapacity) == 0;
  }
  // A fresh lcm_t with every subscription (and the sentinel) in place of the old one, whose
  // name cache goes with it. Messages LCM received since the last drain are lost with it, as
  // are datagrams that arrive while the sockets change over (a fraction of a millisecond).
  void Renew(size_t new_names) {
    std::lock_guard<std::mutex> lock(mutex);
    LcmPtr fresh(lcm_create(url.c_str()));
    // the sentinel last: a message queued for it alone would take the queue slot of the next
    // subscription that matches it (LCM counts queued messages per subscription, not per message)
    bool ok = fresh != nullptr;
    for (size_t i = 0; ok && i < subscriptions.size(); ++i) {
      if (!subscriptions[i]->cancelled.load()) ok = SubscribeOn(fresh.get(), subscriptions[i].get());
    }
    ok = ok && WatchOn(fresh.get());
    if (!ok) {  // keep the old one: a cache that grows beats a bus that is gone
      drops->Count(common::DropCounters::kOtherChannels, "lcm_renew_failed",
                   "lcm_create or lcm_subscribe failed on '" + url + "' while renewing LCM's channel-name cache");
      return;
    }
    {
      std::unique_lock<std::shared_mutex> exclusive(lcm_mutex);
      lcm.swap(fresh);
    }
    fresh.reset();   // lcm_destroy: joins the old receive thread, frees the old cache
    malloc_trim(0);  // and gives the cache's pages back to the OS
    ++names.renewals;
    drops->Count(common::DropCounters::kOtherChannels, "channel_name_flood",
                 std::to_string(new_names) +
                     " channel names not seen before arrived since the last renewal (expected " + "fewer than " +
                     std::to_string(kRenewAfterNewNames) + ", and fewer than " +
                     std::to_string(kRenewAfterNamesPerWindow) + " in " + std::to_string(kNameWindow.count()) +
                     " s): LCM's cache of names renewed");
  }
  // after a drain: renew when the names say so
  void MaybeRenew() {
    if (!watch_names) return;
    const auto now = std::chrono::steady_clock::now();
    const bool window_over = now - names.window_start >= kNameWindow;
    const size_t in_window = names.new_in_window;
    if (window_over) {
      names.window_start = now;
      names.new_in_window = 0;
    }
    if (names.new_since_renewal >= kRenewAfterNewNames || (window_over && in_window >= kRenewAfterNamesPerWindow)) {
      const size_t count = names.new_since_renewal;
      names.new_since_renewal = 0;
      names.new_in_window = 0;
      Renew(count);
    }
  }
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
  auto impl = std::make_shared<Impl>();
  impl->url = resolved;
  impl->drops = drops;
  impl->watch_names = !StartsWith(resolved, "memq://");
  if (impl->watch_names && !impl->WatchOn(lcm.get())) {
    return InternalError("LcmBus::Create: LCM refused the channel-name sentinel subscription on '" + resolved + "'");
  }
  impl->lcm = std::move(lcm);
  return std::unique_ptr<LcmBus>(new LcmBus(std::move(impl)));
}

LcmBus::LcmBus(std::shared_ptr<Impl> impl) : impl_(std::move(impl)) {}

LcmBus::~LcmBus() = default;

const std::string& LcmBus::url() const { return impl_->url; }

Status LcmBus::Publish(std::string_view channel, const std::vector<uint8_t>& bytes) {
  TDM_RETURN_IF_ERROR(CheckChannel(channel, "LcmBus::Publish"));
  const std::string name(channel);
  if (bytes.size() > static_cast<size_t>(LCM_MAX_MESSAGE_SIZE)) {
    return InvalidArgumentError("LcmBus::Publish(channel=" + name + "): message of " + std::to_string(bytes.size()) +
                                " bytes, expected at most " + std::to_string(LCM_MAX_MESSAGE_SIZE));
  }
  std::shared_lock<std::shared_mutex> shared(impl_->lcm_mutex);
  const int rc = lcm_publish(impl_->lcm.get(), name.c_str(), bytes.data(), static_cast<unsigned int>(bytes.size()));
  if (rc != 0) {
    return UnavailableError("LcmBus::Publish(channel=" + name + ", " + std::to_string(bytes.size()) + " bytes) on '" +
                            impl_->url + "' failed: lcm_publish returned " + std::to_string(rc));
  }
  return OkStatus();
}

Result<common::Subscription> LcmBus::Subscribe(std::string_view channel, Handler handler) {
  TDM_RETURN_IF_ERROR(CheckChannel(channel, "LcmBus::Subscribe"));
  return SubscribeMatching(channel, ExactChannelRegex(channel), std::move(handler));
}

Result<common::Subscription> LcmBus::SubscribePrefix(std::string_view prefix, Handler handler) {
  TDM_RETURN_IF_ERROR(CheckChannel(prefix, "LcmBus::SubscribePrefix"));
  return SubscribeMatching(prefix, ExactChannelRegex(prefix) + ".*", std::move(handler));
}

Result<common::Subscription> LcmBus::SubscribeRegex(const std::string& regex, Handler handler) {
  if (regex.empty() || regex.size() > 256)
    return InvalidArgumentError("LcmBus::SubscribeRegex: a regex of " + std::to_string(regex.size()) +
                                " characters (expected 1..256)");
  return SubscribeMatching(regex, regex, std::move(handler), /*capacity=*/1024);
}

Result<common::Subscription> LcmBus::SubscribeMatching(std::string_view channel, const std::string& regex,
                                                       Handler handler, int capacity_override) {
  if (!handler) return InvalidArgumentError("LcmBus::Subscribe(channel=" + std::string(channel) + "): empty handler");
  auto context = std::make_unique<SubscriptionContext>();
  context->channel = std::string(channel);
  context->regex = regex;
  context->handler = std::move(handler);
  context->drops = impl_->drops;
  context->queue = &impl_->queue;
  // LCM's default of 30 queued messages per subscription drops honest bursts; unlimited lets
  // a flood take the memory
  // in messages: for tdm's channels as many of the channel's largest as kQueueBytes holds, within
  // [16, 16384] (LCM keeps each until HandleFor moves it: a flood of big datagrams between two
  // calls must not pile up); other channels, whose sizes are not known here, 16384
  const std::optional<size_t> largest = KnownMaxMessageBytes(channel);
  context->capacity = capacity_override > 0 ? capacity_override
                      : largest ? static_cast<int>(std::clamp<size_t>(kQueueBytes / *largest, 16, kQueueCapacity))
                                : kQueueCapacity;

  std::lock_guard<std::mutex> lock(impl_->mutex);
  std::shared_lock<std::shared_mutex> shared(impl_->lcm_mutex);
  if (!Impl::SubscribeOn(impl_->lcm.get(), context.get())) {
    return InvalidArgumentError("LcmBus::Subscribe(channel=" + context->channel +
                                "): lcm_subscribe failed for regex '" + regex + "' with a queue of " +
                                std::to_string(context->capacity) + " (not a regex LCM can compile?)");
  }
  SubscriptionContext* raw = context.get();
  impl_->subscriptions.push_back(std::move(context));
  std::weak_ptr<Impl> weak = impl_;
  return common::Subscription([weak, raw] {
    if (std::shared_ptr<Impl> impl = weak.lock()) impl->Cancel(raw);
  });
}

int64_t LcmBus::renewals() const { return impl_->names.renewals; }

Result<int> LcmBus::HandleFor(std::chrono::milliseconds timeout) {
  const int timeout_ms = static_cast<int>(std::clamp<int64_t>(timeout.count(), 0, INT_MAX));
  PendingQueue& queue = impl_->queue;
  // 1. move what LCM holds into the queue: lcm_handle_timeout dispatches (queues) at most one
  // message per call, >0 one, 0 timed out (with timeout 0: nothing pending), <0 error. Wait
  // only when nothing is queued already.
  auto take = [this](int wait_ms) { return impl_->Take(wait_ms); };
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
  impl_->MaybeRenew();  // LCM's queue is empty now, or as good as: the moment to change it
  // 2. hand the queue to the handlers, oldest first
  int handled = 0;
  while (!queue.messages.empty() && (handled < kMaxMessagesPerHandle || !queue.messages.front().first)) {
    PendingQueue::Message message = std::move(queue.messages.front());
    queue.messages.pop_front();
    queue.bytes -= message.bytes.size();
    handled += message.first ? 1 : 0;
    Dispatch(message);
  }
  impl_->ForgetCancelled();
  return handled;
}

}  // namespace tdm::wire
