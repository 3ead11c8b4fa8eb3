#pragma once
// Subscribe<Msg>: a subscription that hands its handler decoded, checked messages only
// (Drake's typed LCM subscribe, with the codec's checks). The decoder is one of codec.h's
// Decode* functions bound to this node's run id (and sizes); a message it refuses never
// reaches the handler and is a drop counted on the channel under the decoder's reason
// (run_id, decode_failed, dims, non_finite, ...), with its message as the detail.
//
//   TDM_ASSIGN_OR_RETURN(control_subscription_, wire::Subscribe<lcmt_learner_control>(
//       bus, channel, &drops_,
//       [run_id](const uint8_t* d, size_t n, std::string* why) { return DecodeLearnerControl(d, n, run_id, why); },
//       [this](lcmt_learner_control control) { OnControl(control); }));
//
// SubscribePrefix does the same for every channel under a prefix (drops counted on the channel
// the message came on; the handler is told that channel), and SubscribeAuthentic for a
// channel whose handler also needs the bus's freshness verdict (Bus::SubscribeAuthentic: the
// e-stop, whose engage is obeyed even when late).
//
// The Subscription each returns ends it: a node keeps its subscriptions as members, declared
// last so they go first. Threading: as the bus (handlers on the HandleFor thread).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <utility>

#include "common/bus.h"
#include "common/drop_counters.h"
#include "common/status.h"

namespace tdm::wire {

template <typename Msg>
using MessageDecoder = std::function<Result<Msg>(const uint8_t* data, size_t size, std::string* reason)>;

namespace typed_internal {

// The decoded message, or nothing with the refusal counted on `channel` under the decoder's reason.
template <typename Msg>
std::optional<Msg> DecodeOrCount(const MessageDecoder<Msg>& decode, std::string_view channel,
                                 common::DropCounters* drops, const uint8_t* data, size_t size) {
  std::string reason;
  Result<Msg> message = decode(data, size, &reason);
  if (!message.ok()) {
    drops->Count(std::string(channel), reason.empty() ? "decode_failed" : reason, message.status().message());
    return std::nullopt;
  }
  return std::move(message).value();
}

inline Status Required(const char* what, const std::string& channel, bool present) {
  if (present) return OkStatus();
  return InvalidArgumentError(std::string("wire::") + what + "(" + channel +
                              "): bus, drops, decoder and handler are required");
}

}  // namespace typed_internal

template <typename Msg>
Result<common::Subscription> Subscribe(common::Bus* bus, const std::string& channel, common::DropCounters* drops,
                                       MessageDecoder<Msg> decode, std::function<void(Msg)> handle) {
  TDM_RETURN_IF_ERROR(typed_internal::Required("Subscribe", channel, bus && drops && decode && handle));
  return bus->Subscribe(channel, [channel, drops, decode = std::move(decode), handle = std::move(handle)](
                                     std::string_view, const uint8_t* data, size_t size) {
    std::optional<Msg> message = typed_internal::DecodeOrCount(decode, channel, drops, data, size);
    if (message) handle(std::move(*message));
  });
}

template <typename Msg>
Result<common::Subscription> SubscribePrefix(common::Bus* bus, const std::string& prefix, common::DropCounters* drops,
                                             MessageDecoder<Msg> decode,
                                             std::function<void(std::string_view channel, Msg)> handle) {
  TDM_RETURN_IF_ERROR(typed_internal::Required("SubscribePrefix", prefix, bus && drops && decode && handle));
  return bus->SubscribePrefix(prefix, [drops, decode = std::move(decode), handle = std::move(handle)](
                                          std::string_view channel, const uint8_t* data, size_t size) {
    std::optional<Msg> message = typed_internal::DecodeOrCount(decode, channel, drops, data, size);
    if (message) handle(channel, std::move(*message));
  });
}

template <typename Msg>
Result<common::Subscription> SubscribeAuthentic(
    common::Bus* bus, const std::string& channel, common::DropCounters* drops, MessageDecoder<Msg> decode,
    std::function<void(Msg, bool fresh, const std::string& stale_why)> handle) {
  TDM_RETURN_IF_ERROR(typed_internal::Required("SubscribeAuthentic", channel, bus && drops && decode && handle));
  return bus->SubscribeAuthentic(
      channel, [channel, drops, decode = std::move(decode), handle = std::move(handle)](
                   std::string_view, const uint8_t* data, size_t size, bool fresh, const std::string& stale_why) {
        std::optional<Msg> message = typed_internal::DecodeOrCount(decode, channel, drops, data, size);
        if (message) handle(std::move(*message), fresh, stale_why);
      });
}

}  // namespace tdm::wire
