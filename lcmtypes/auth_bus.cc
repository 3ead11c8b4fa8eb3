#include "lcmtypes/auth_bus.h"

#include <sodium.h>

#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <utility>

#include <fmt/format.h>

#include "common/check.h"
#include "lcmtypes/auth_internal.h"
#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"

namespace tdm::wire {
namespace {
constexpr uint8_t kVersion = 2;
constexpr char kMagic[4] = {'T', 'D', 'M', 'A'};
constexpr size_t kMaxSender = 64;
// the fixed part after the sender (and signature): incarnation, seq, timestamp, sender length,
// role, version, magic
constexpr size_t kFixedBytes = 8 + 8 + 8 + 1 + 1 + 1 + 4;
constexpr size_t kRoleOffset = 25, kVersionOffset = 26, kMagicOffset = 27;

int64_t WallMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void PutU64(uint64_t v, uint8_t* out) {
  for (int i = 7; i >= 0; --i, v >>= 8) out[i] = static_cast<uint8_t>(v & 0xff);
}
uint64_t GetU64(const uint8_t* in) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v = (v << 8) | in[i];
  return v;
}

// HMAC-SHA256(key, len(channel) || channel || data[0, n)), truncated to kAuthTagBytes
std::array<uint8_t, kAuthTagBytes> Tag(const AuthKey& key, std::string_view channel, const uint8_t* data, size_t n) {
  crypto_auth_hmacsha256_state state;
  crypto_auth_hmacsha256_init(&state, key.bytes.data(), key.bytes.size());
  const uint8_t length = static_cast<uint8_t>(channel.size());
  crypto_auth_hmacsha256_update(&state, &length, 1);
  crypto_auth_hmacsha256_update(&state, reinterpret_cast<const uint8_t*>(channel.data()), channel.size());
  crypto_auth_hmacsha256_update(&state, data, n);
  uint8_t full[crypto_auth_hmacsha256_BYTES];
  crypto_auth_hmacsha256_final(&state, full);
  std::array<uint8_t, kAuthTagBytes> tag{};
  std::memcpy(tag.data(), full, kAuthTagBytes);
  sodium_memzero(full, sizeof(full));
  return tag;
}

// Ed25519ph state over len(channel) || channel || a || b, what SignParts and VerifyParts sign
crypto_sign_state SignatureState(std::string_view channel, const uint8_t* a, size_t na, const uint8_t* b, size_t nb) {
  crypto_sign_state state;
  crypto_sign_init(&state);
  const uint8_t length = static_cast<uint8_t>(channel.size());
  crypto_sign_update(&state, &length, 1);
  crypto_sign_update(&state, reinterpret_cast<const uint8_t*>(channel.data()), channel.size());
  crypto_sign_update(&state, a, na);
  crypto_sign_update(&state, b, nb);
  return state;
}

void SignParts(const std::array<uint8_t, 64>& secret_key, std::string_view channel, const uint8_t* a, size_t na,
               const uint8_t* b, size_t nb, uint8_t* signature) {
  crypto_sign_state state = SignatureState(channel, a, na, b, nb);
  crypto_sign_final_create(&state, signature, nullptr, secret_key.data());
}

bool VerifyParts(const std::array<uint8_t, kKeyBytes>& public_key, std::string_view channel, const uint8_t* a,
                 size_t na, const uint8_t* b, size_t nb, const uint8_t* signature) {
  crypto_sign_state state = SignatureState(channel, a, na, b, nb);
  return crypto_sign_final_verify(&state, signature, public_key.data()) == 0;
}

}  // namespace

using auth_internal::KeypairOf;
using auth_internal::SodiumReady;

// ---- the bus

AuthBus::AuthBus(common::Bus* inner, AuthOptions options, std::string sender, common::DropCounters* drops)
    : inner_(inner), options_(std::move(options)), sender_(std::move(sender)), drops_(drops) {
  TDM_CHECK(inner_ != nullptr && drops_ != nullptr, "AuthBus: inner bus and drops are required");
  TDM_CHECK(!sender_.empty() && sender_.size() <= kMaxSender, "AuthBus: sender '{}' must be 1..{} bytes", sender_,
            kMaxSender);
  TDM_CHECK(SodiumReady(), "libsodium failed to initialise");
  TDM_CHECK(options_.replay_window >= 1 && options_.max_senders >= 1 && options_.max_skew_s > 0,
            "AuthBus: replay_window, max_senders and max_skew_s must be positive");
  TDM_CHECK(!(options_.run_key && options_.role_key), "AuthBus: a run key or a role key, not both");
  TDM_CHECK(!options_.role_key || options_.role_key->role == options_.role,
            "AuthBus {}: a {} key file cannot sign as {}", sender_, RoleName(options_.role_key->role),
            RoleName(options_.role));
  TDM_CHECK(options_.role != Role::kNone, "AuthBus {}: a node signs as a role", sender_);
  if (options_.run_key) {
    const RoleKey derived = DeriveRoleKey(*options_.run_key, options_.role);
    wire_key_ = AuthKey{derived.wire, ""};
    public_keys_ = derived.public_keys;
    std::array<uint8_t, kKeyBytes> pk{};
    KeypairOf(derived.seed, &pk, &secret_key_);
  } else if (options_.role_key) {
    wire_key_ = AuthKey{options_.role_key->wire, ""};
    public_keys_ = options_.role_key->public_keys;
    std::array<uint8_t, kKeyBytes> pk{};
    KeypairOf(options_.role_key->seed, &pk, &secret_key_);
  }
  incarnation_ = WallMicros();
}

AuthBus::~AuthBus() {
  sodium_memzero(secret_key_.data(), secret_key_.size());
  if (wire_key_) sodium_memzero(wire_key_->bytes.data(), wire_key_->bytes.size());
}

const AuthKey* AuthBus::KeyFor(std::string_view channel) const {
  const std::optional<AuthKey>& key = IsRobotChannel(channel) ? options_.robot_key : wire_key_;
  return key ? &*key : nullptr;
}

Result<std::vector<uint8_t>> AuthBus::Seal(std::string_view channel, const std::vector<uint8_t>& body) {
  const AuthKey* key = KeyFor(channel);
  if (key == nullptr) {
    return FailedPreconditionError(fmt::format("AuthBus {}: no {} key to sign channel {}", sender_,
                                               IsRobotChannel(channel) ? "robot" : "run", channel));
  }
  if (channel.size() > 255) return InvalidArgumentError(fmt::format("channel name of {} bytes", channel.size()));
  const bool robot = IsRobotChannel(channel);
  if (!robot && !RoleMayPublish(options_.role, channel)) {
    return FailedPreconditionError(
        fmt::format("AuthBus {}: the {} role may not publish on {}", sender_, RoleName(options_.role), channel));
  }
  std::vector<uint8_t> out;
  out.reserve(body.size() + sender_.size() + kSignatureBytes + kFixedBytes + kAuthTagBytes);
  out = body;
  out.insert(out.end(), sender_.begin(), sender_.end());
  const size_t signature_at = out.size();
  if (!robot) out.resize(out.size() + kSignatureBytes);
  uint8_t fixed[kFixedBytes];
  PutU64(static_cast<uint64_t>(incarnation_), fixed);
  PutU64(next_seq_.fetch_add(1), fixed + 8);
  PutU64(static_cast<uint64_t>(WallMicros()), fixed + 16);
  fixed[24] = static_cast<uint8_t>(sender_.size());
  fixed[kRoleOffset] = static_cast<uint8_t>(robot ? Role::kNone : options_.role);
  fixed[kVersionOffset] = kVersion;
  std::memcpy(fixed + kMagicOffset, kMagic, 4);
  out.insert(out.end(), fixed, fixed + kFixedBytes);
  // the role's signature over everything the tag covers but the signature itself
  if (!robot) {
    SignParts(secret_key_, channel, out.data(), signature_at, fixed, kFixedBytes, out.data() + signature_at);
  }
  const auto tag = Tag(*key, channel, out.data(), out.size());
  out.insert(out.end(), tag.begin(), tag.end());
  return out;
}

Result<AuthBus::Trailer> AuthBus::CheckTag(std::string_view channel, const uint8_t* data, size_t size,
                                           std::string* reason) const {
  *reason = "auth_missing";
  if (size < kFixedBytes + kAuthTagBytes) {
    return DataLossError(fmt::format("{} bytes, expected an LCM message and a {}+ byte auth trailer", size,
                                     kFixedBytes + kAuthTagBytes));
  }
  const uint8_t* fixed = data + size - kAuthTagBytes - kFixedBytes;
  if (std::memcmp(fixed + kMagicOffset, kMagic, 4) != 0) {
    return DataLossError("no auth trailer (expected one: is the sender running without --key, or not tdm?)");
  }
  if (fixed[kVersionOffset] != kVersion) {
    return DataLossError(fmt::format("auth trailer version {} (expected {}: a tdm of another version)",
                                     fixed[kVersionOffset], kVersion));
  }
  const bool robot = IsRobotChannel(channel);
  const uint8_t role = fixed[kRoleOffset];
  const size_t signature_size = robot ? 0 : kSignatureBytes;
  if (robot ? role != 0 : (role < 1 || role > kNumRoles)) {
    return DataLossError(fmt::format("auth trailer role {} (expected {} on this channel)", static_cast<int>(role),
                                     robot ? "0, none" : "1..3"));
  }
  const size_t sender_size = fixed[24];
  if (sender_size == 0 || sender_size > kMaxSender ||
      size < kFixedBytes + kAuthTagBytes + sender_size + signature_size) {
    return DataLossError(fmt::format("auth trailer sender length {} (expected 1..{})", sender_size, kMaxSender));
  }
  const size_t signed_size = size - kAuthTagBytes;
  const size_t body_size = signed_size - kFixedBytes - signature_size - sender_size;
  const AuthKey* key = KeyFor(channel);
  if (key == nullptr) {
    *reason = "auth_no_key";
    return FailedPreconditionError(
        fmt::format("no {} key here to check channel {}", IsRobotChannel(channel) ? "robot" : "run", channel));
  }
  const auto tag = Tag(*key, channel, data, signed_size);
  if (sodium_memcmp(tag.data(), data + signed_size, kAuthTagBytes) != 0) {
    *reason = "auth_bad_tag";
    return InvalidArgumentError("the tag does not match (a forged or corrupted message, or another run's key)");
  }
  // from a holder of this run's wire key; on the TDM_* channels, from a role allowed here?
  if (!robot) {
    const Role sender_role = static_cast<Role>(role);
    if (!RoleMayPublish(sender_role, channel)) {
      *reason = "auth_wrong_role";
      return FailedPreconditionError(fmt::format("signed as {}, a role that may not publish on {} (expected {})",
                                                 RoleName(sender_role), channel,
                                                 RoleMayPublish(Role::kActor, channel)     ? "an actor or the learner"
                                                 : RoleMayPublish(Role::kPlanner, channel) ? "a planner or the learner"
                                                                                           : "the learner"));
    }
    const uint8_t* signature = data + body_size + sender_size;
    if (!VerifyParts(public_keys_[role - 1], channel, data, body_size + sender_size, fixed, kFixedBytes, signature)) {
      *reason = "auth_bad_signature";
      return InvalidArgumentError(
          fmt::format("the {} signature does not verify (a key holder of another role posing "
                      "as {}, or a corrupted message)",
                      RoleName(sender_role), RoleName(sender_role)));
    }
  }
  // authentic from here on: what follows may be trusted as the sender's own words
  Trailer trailer;
  trailer.role = static_cast<Role>(role);
  trailer.sender.assign(reinterpret_cast<const char*>(data + body_size), sender_size);
  trailer.incarnation = static_cast<int64_t>(GetU64(fixed));
  trailer.seq = GetU64(fixed + 8);
  trailer.timestamp_us = static_cast<int64_t>(GetU64(fixed + 16));
  trailer.body_size = body_size;
  *reason = "";
  return trailer;
}

Status AuthBus::CheckFresh(const Trailer& trailer, std::string* reason) {
  const std::string& sender = trailer.sender;
  const int64_t now = WallMicros();
  const int64_t max_skew_us = static_cast<int64_t>(options_.max_skew_s * 1e6);
  const double skew_s = static_cast<double>(trailer.timestamp_us - now) * 1e-6;
  if (std::abs(skew_s) > options_.max_skew_s) {
    *reason = "auth_clock_skew";
    return FailedPreconditionError(fmt::format(
        "{}: timestamp {:.1f} s {} this node's clock (expected within {:.0f} s: a late replay, or a clock to fix "
        "with NTP)",
        sender, std::abs(skew_s), skew_s > 0 ? "ahead of" : "behind", options_.max_skew_s));
  }
  // a sender's start time and sequence number are bounded by this node's clock: one message
  // claiming a start in the future (or a seq no sender could have reached) would otherwise
  // make every later message of the real sender look like a replay
  if (trailer.incarnation > now + max_skew_us) {
    *reason = "auth_clock_skew";
    return FailedPreconditionError(fmt::format(
        "{}: incarnation (start time) {} is {:.1f} s ahead of this node's clock (expected at most {:.0f} s)", sender,
        trailer.incarnation, (trailer.incarnation - now) * 1e-6, options_.max_skew_s));
  }
  const uint64_t max_seq = static_cast<uint64_t>(std::max<int64_t>(1, now + max_skew_us - trailer.incarnation));
  if (trailer.seq > max_seq) {
    *reason = "auth_implausible_seq";
    return FailedPreconditionError(fmt::format(
        "{}: seq {} (expected at most {}: one message per microsecond since its start)", sender, trailer.seq, max_seq));
  }
  const uint64_t seq = trailer.seq;
  // one window per (role, sender, incarnation): a restart is a new window, and an old
  // incarnation's messages are bounded by their timestamps, so nothing needs their order
  std::string key(1, static_cast<char>(trailer.role));
  key += sender;
  key.push_back('\0');
  uint8_t incarnation[8];
  PutU64(static_cast<uint64_t>(trailer.incarnation), incarnation);
  key.append(reinterpret_cast<const char*>(incarnation), 8);
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = senders_.find(key);
  if (it == senders_.end()) {
    if (senders_.size() >= options_.max_senders) {
      auto oldest = senders_.begin();
      for (auto s = senders_.begin(); s != senders_.end(); ++s) {
        if (s->second.last_used < oldest->second.last_used) oldest = s;
      }
      senders_.erase(oldest);
    }
    it = senders_.emplace(std::move(key), SenderState{}).first;
    it->second.newest_seq = seq;
    it->second.newest_timestamp_us = trailer.timestamp_us;
    it->second.seen.assign(options_.replay_window, false);
    it->second.seen[0] = true;
    it->second.last_used = ++uses_;
    *reason = "";
    return OkStatus();
  }
  SenderState& state = it->second;
  if (seq > state.newest_seq) {
    const uint64_t shift = seq - state.newest_seq;
    const size_t window = state.seen.size();
    if (shift >= window) {
      state.seen.assign(window, false);
    } else {
      for (size_t i = window - 1; i >= shift; --i) state.seen[i] = state.seen[i - shift];
      for (size_t i = 0; i < shift; ++i) state.seen[i] = false;
    }
    state.seen[0] = true;
    state.newest_seq = seq;
  } else if (state.newest_seq - seq >= state.seen.size() && trailer.timestamp_us > state.newest_timestamp_us) {
    // below the window but stamped after everything accepted: the sender is behind a seq it
    // never sent (a key holder's forgery far ahead); follow it from here, every earlier seq
    // counting as seen (a replay of one stays refused)
    state.seen.assign(state.seen.size(), true);
    state.newest_seq = seq;
  } else {
    const uint64_t age = state.newest_seq - seq;
    if (age >= state.seen.size() || state.seen[age]) {
      *reason = "auth_replay";
      return FailedPreconditionError(fmt::format(
          "{}: seq {} {} (newest {})", sender, seq,
          age >= state.seen.size() ? "is older than the replay window" : "was seen already", state.newest_seq));
    }
    state.seen[age] = true;
  }
  state.newest_timestamp_us = std::max(state.newest_timestamp_us, trailer.timestamp_us);
  state.last_used = ++uses_;
  *reason = "";
  return OkStatus();
}

Result<size_t> AuthBus::Verify(std::string_view channel, const uint8_t* data, size_t size, std::string* reason) {
  TDM_ASSIGN_OR_RETURN(Trailer trailer, CheckTag(channel, data, size, reason));
  TDM_RETURN_IF_ERROR(CheckFresh(trailer, reason));
  return trailer.body_size;
}

bool AuthBus::Oversize(std::string_view channel, size_t size) {
  const size_t limit = MaxMessageBytes(channel);
  if (size <= limit) return false;
  drops_->Count(
      std::string(channel), "oversize",
      fmt::format("{} bytes, expected at most {} on this channel (dropped before authentication)", size, limit));
  return true;
}

Status AuthBus::Publish(std::string_view channel, const std::vector<uint8_t>& bytes) {
  if (options_.insecure) {
    // every stats message of an insecure node says so (counter "insecure" = 1); stats go on
    // [prefix]TDM_STATS_<node> (channels.h StatsChannel)
    if (channel.find(kStatsChannel) != std::string_view::npos) {
      lcmt_node_stats message;
      if (message.decode(bytes.data(), 0, static_cast<int>(bytes.size())) == static_cast<int>(bytes.size())) {
        message.counter_name.push_back("insecure");
        message.counter_value.push_back(1.0);
        message.num_counters = static_cast<int32_t>(message.counter_name.size());
        return inner_->Publish(channel, Encode(message));
      }
    }
    return inner_->Publish(channel, bytes);
  }
  TDM_ASSIGN_OR_RETURN(std::vector<uint8_t> sealed, Seal(channel, bytes));
  return inner_->Publish(channel, sealed);
}

std::optional<size_t> AuthBus::VerifiedBody(std::string_view channel, const uint8_t* data, size_t size) {
  if (Oversize(channel, size)) return std::nullopt;
  std::string reason;
  Result<size_t> body = Verify(channel, data, size, &reason);
  if (body.ok()) return *body;
  drops_->Count(std::string(channel), reason, body.status().message());
  return std::nullopt;
}

Result<common::Subscription> AuthBus::Subscribe(std::string_view channel, Handler handler) {
  if (options_.insecure) return inner_->Subscribe(channel, std::move(handler));
  return SubscribeChecked(channel, /*authentic=*/false,
                          [handler = std::move(handler)](std::string_view name, const uint8_t* data, size_t size, bool,
                                                         const std::string&) { handler(name, data, size); });
}

Result<common::Subscription> AuthBus::SubscribeAuthentic(std::string_view channel, AuthenticHandler handler) {
  if (options_.insecure) return common::Bus::SubscribeAuthentic(channel, std::move(handler));
  return SubscribeChecked(channel, /*authentic=*/true, std::move(handler));
}

Result<common::Subscription> AuthBus::SubscribeChecked(std::string_view channel, bool authentic,
                                                       AuthenticHandler handler) {
  if (KeyFor(channel) == nullptr) {
    return FailedPreconditionError(fmt::format("AuthBus {}: no {} key to check channel {} (expected {})", sender_,
                                               IsRobotChannel(channel) ? "robot" : "run", channel,
                                               IsRobotChannel(channel) ? "--robot-key FILE" : "--key FILE"));
  }
  if (!handler) return InvalidArgumentError(fmt::format("AuthBus {}: empty handler for {}", sender_, channel));
  // one inner subscription per channel: each message is verified once (a second check of the
  // same bytes would be a replay) and then handed to every handler of the channel
  std::lock_guard<std::mutex> lock(channels_->mutex);
  const uint64_t id = channels_->next_id++;
  std::weak_ptr<Channels> weak_channels = channels_;
  const std::string name(channel);
  std::function<void()> cancel([weak_channels, name, id] {
    std::shared_ptr<Channels> channels = weak_channels.lock();
    if (!channels) return;
    std::shared_ptr<ChannelSubscription> gone;  // cancelled outside the lock
    {
      std::lock_guard<std::mutex> lock(channels->mutex);
      auto it = channels->by_name.find(name);
      if (it == channels->by_name.end()) return;
      auto handlers = std::make_shared<ChannelSubscription::Handlers>(*it->second->handlers);
      handlers->erase(id);
      it->second->handlers = std::move(handlers);
      if (it->second->handlers->empty()) {
        gone = it->second;
        channels->by_name.erase(it);
      }
    }
    if (gone) gone->inner.Cancel();
  });
  auto it = channels_->by_name.find(channel);
  if (it != channels_->by_name.end()) {
    if (it->second->authentic != authentic) {
      return FailedPreconditionError(fmt::format("AuthBus {}: channel {} already has {} subscription", sender_, channel,
                                                 authentic ? "a fresh-only" : "an authentic-message"));
    }
    auto handlers = std::make_shared<ChannelSubscription::Handlers>(*it->second->handlers);
    handlers->emplace(id, std::make_shared<AuthenticHandler>(std::move(handler)));
    it->second->handlers = std::move(handlers);
    return common::Subscription(std::move(cancel));
  }
  auto subscription = std::make_shared<ChannelSubscription>();
  subscription->authentic = authentic;
  subscription->handlers = std::make_shared<const ChannelSubscription::Handlers>(
      ChannelSubscription::Handlers{{id, std::make_shared<AuthenticHandler>(std::move(handler))}});
  std::weak_ptr<ChannelSubscription> weak = subscription;
  Result<common::Subscription> inner =
      inner_->Subscribe(channel, [this, weak, weak_channels](std::string_view name, const uint8_t* data, size_t size) {
        std::shared_ptr<ChannelSubscription> subscription = weak.lock();
        std::shared_ptr<Channels> channels = weak_channels.lock();
        if (!subscription || !channels) return;  // cancelled
        if (Oversize(name, size)) return;
        std::string reason;
        Result<Trailer> trailer = CheckTag(name, data, size, &reason);
        if (!trailer.ok()) {
          drops_->Count(std::string(name), reason, trailer.status().message());
          return;
        }
        const Status fresh = CheckFresh(*trailer, &reason);
        if (!fresh.ok() && !subscription->authentic) {
          drops_->Count(std::string(name), reason, fresh.message());
          return;
        }
        // an authentic subscription gets it whatever its age or order, told whether it was fresh
        const std::string why = fresh.ok() ? std::string() : reason + ": " + std::string(fresh.message());
        std::shared_ptr<const ChannelSubscription::Handlers> handlers;
        {
          std::lock_guard<std::mutex> lock(channels->mutex);
          handlers = subscription->handlers;
        }
        for (const auto& [id, h] : *handlers) (*h)(name, data, trailer->body_size, fresh.ok(), why);
      });
  if (!inner.ok()) return inner.status();
  subscription->inner = std::move(inner).value();
  channels_->by_name.emplace(std::string(channel), subscription);
  return common::Subscription(std::move(cancel));
}

Result<common::Subscription> AuthBus::SubscribePrefix(std::string_view prefix, Handler handler) {
  if (options_.insecure) return inner_->SubscribePrefix(prefix, std::move(handler));
  if (!handler) return InvalidArgumentError(fmt::format("AuthBus {}: empty handler for prefix {}", sender_, prefix));
  // each message is checked under the key of its own channel (a prefix may span run and robot
  // channels); one without a key here is auth_no_key
  return inner_->SubscribePrefix(
      prefix, [this, handler = std::move(handler)](std::string_view name, const uint8_t* data, size_t size) {
        const std::optional<size_t> body = VerifiedBody(name, data, size);
        if (body) handler(name, data, *body);
      });
}

}  // namespace tdm::wire
