#pragma once
// Subscribe<Msg>: a subscription that hands its handler decoded, checked messages only
// (Drake's typed LCM subscribe, with the codec's checks). The decoder is one of codec.h's
// Decode* functions bound to this node's run id (and sizes); a message it refuses never
// reaches the handler and is a drop counted on the channel under the decoder's reason
// (run_id, decode_failed, dims, non_finite, ...), with its message as the detail.
//
//   TDM_RETURN_IF_ERROR(wire::Subscribe<lcmt_learner_control>(
//       bus, channel, &drops_,
//       [run_id](const uint8_t* d, size_t n, std::string* why) { return DecodeLearnerControl(d, n, run_id, why); },
//       [self](lcmt_learner_control control) { self->OnControl(control); }, alive));
//
// `alive`: the handler is no longer called once it expires (a node destroyed before its bus,
// which has no unsubscribe). Threading: as the bus (handlers on the HandleFor thread).

#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <utility>

#include "common/bus.h"
#include "common/drop_counters.h"
#include "common/status.h"

namespace tdm::wire {

template <typename Msg>
using MessageDecoder = std::function<Result<Msg>(const uint8_t* data, size_t size, std::string* reason)>;

template <typename Msg>
Status Subscribe(common::Bus* bus, const std::string& channel, common::DropCounters* drops, MessageDecoder<Msg> decode,
                 std::function<void(Msg)> handle, std::weak_ptr<int> alive) {
  if (bus == nullptr || drops == nullptr || !decode || !handle) {
    return InvalidArgumentError("wire::Subscribe(" + channel + "): bus, drops, decoder and handler are required");
  }
  return bus->Subscribe(channel, [channel, drops, decode = std::move(decode), handle = std::move(handle),
                                  alive = std::move(alive)](std::string_view, const uint8_t* data, size_t size) {
    if (alive.expired()) return;
    std::string reason;
    Result<Msg> message = decode(data, size, &reason);
    if (!message.ok()) {
      drops->Count(channel, reason.empty() ? "decode_failed" : reason, message.status().message());
      return;
    }
    handle(std::move(message).value());
  });
}

}  // namespace tdm::wire
