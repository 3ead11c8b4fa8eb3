#pragma once
// Message authentication on the wire (MAVLink 2 signing, taken further).
//
// Every message an AuthBus publishes is the LCM encoding of the message followed by a trailer
//   [sender][incarnation i64][seq u64][timestamp_us i64][sender length u8][version u8]["TDMA"][tag 16 B]
// (integers big-endian, as LCM's). The tag is HMAC-SHA256 (libsodium), truncated to 128 bits, over
//   channel length || channel || the LCM encoding || the trailer up to the tag
// under the key of the channel: the run key for the TDM_* channels, the robot key for the
// robot channels (a name containing "ROBOT_"). LCM decoders read their fields and stop, so
// lcm-spy and lcm-logger see the messages unchanged; only the key holders can make a tag.
//
// A subscriber's handler is called with the LCM encoding alone (the trailer stripped) and
// only for messages that pass, in this order, each failure a drop counted on the channel:
//   oversize         larger than any honest message on the channel (channels.h MaxMessageBytes)
//   auth_missing     no trailer, or a malformed one
//   auth_no_key      this node holds no key for the channel (it cannot check it)
//   auth_bad_tag     the tag does not match (forged, corrupted, or another run's key)
//   auth_clock_skew  the timestamp is more than max_skew_s from this node's clock (an old
//                    message replayed late, or a sender whose clock is off: the detail says which way)
//   auth_clock_skew  (also) the sender's incarnation (its start time) is ahead of this node's
//                    clock by more than max_skew_s
//   auth_implausible_seq  a seq above one per microsecond since the sender's incarnation
//   auth_replay      the (sender, incarnation, seq) was seen already, is older than the replay
//                    window, or the incarnation is older than the newest one of that sender
// so no message that fails can change any state. The per-sender state is bounded
// (max_senders, oldest forgotten first) and only ever created by a message with a good tag.
// A newer incarnation of a sender (a restart) is followed only from such a message.
//
// Without keys (--insecure) the bus passes messages through both ways and stamps nothing.
// Threading: as the inner bus (Publish from any thread; handlers on the HandleFor thread).

#include <array>
#include <atomic>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "common/bus.h"
#include "common/drop_counters.h"
#include "common/proto/cli.h"
#include "common/status.h"

namespace tdm::wire {

inline constexpr size_t kKeyBytes = 32;
inline constexpr size_t kAuthTagBytes = 16;

struct AuthKey {
  std::array<uint8_t, kKeyBytes> bytes{};
  std::string path;  // where it was read from ("" for a key made in memory)
};

// Reads a key file: exactly 32 bytes, a regular file not readable or writable by group or
// others (mode 0600 or stricter). InvalidArgument naming the path and what is wrong.
Result<AuthKey> ReadKeyFile(const std::string& path);
// Writes 32 random bytes (libsodium) to a new file `path` with mode 0600; if it
// is there (FailedPrecondition: an existing key is never overwritten), Unavailable if it cannot be written.
Status WriteNewKeyFile(const std::string& path);
// A random key in memory (in-process runs over memq://).
AuthKey RandomKey();

// True for the robot channels (their names contain "ROBOT_"): they take the robot key.
bool IsRobotChannel(std::string_view channel);

struct AuthOptions {
  std::optional<AuthKey> run_key;    // TDM_* channels
  std::optional<AuthKey> robot_key;  // robot channels
  bool insecure = false;             // no keys at all, said so in every stats message
  double max_skew_s = 10.0;          // timestamps further than this from our clock are refused
  int replay_window = 1024;          // seqs this far below a sender's newest are still accepted once
  size_t max_senders = 1024;         // sender states kept
};

// The flags every node takes for this: --key FILE, --robot-key FILE, --insecure.
std::vector<common::CliFlag> AuthCliFlags(bool robot_key_flag);
// `flags` followed by AuthCliFlags(robot_key_flag).
std::vector<common::CliFlag> WithAuthFlags(std::vector<common::CliFlag> flags, bool robot_key_flag);
// AuthOptions from those flags. InvalidArgument (exit 2) when a key the node needs is missing
// and --insecure is not given (`role` names the binary in the message), when --insecure is
// given with a key, or when a key file is bad. `need_run_key`: the node talks on TDM_*
// channels; `need_robot_key`: on robot channels.
Result<AuthOptions> AuthOptionsFromFlags(const std::map<std::string, std::string>& flags, const std::string& role,
                                         bool need_run_key, bool need_robot_key);

class AuthBus final : public common::Bus {
 public:
  // `inner` and `drops` must outlive the bus. `sender` names this node in every trailer
  // (at most 64 bytes); its incarnation is the wall clock at construction [us].
  AuthBus(common::Bus* inner, AuthOptions options, std::string sender, common::DropCounters* drops);

  Status Publish(std::string_view channel, const std::vector<uint8_t>& bytes) override;
  Status Subscribe(std::string_view channel, Handler handler) override;
  Status SubscribePrefix(std::string_view prefix, Handler handler) override;
  // Every message with a good tag reaches `handler`, stale or replayed ones too (fresh = false,
  // with the reason); bad tags are dropped and counted as in Subscribe.
  Status SubscribeAuthentic(std::string_view channel, AuthenticHandler handler) override;
  Result<int> HandleFor(std::chrono::milliseconds timeout) override { return inner_->HandleFor(timeout); }

  // Counts drops into `drops` from now on (a node's own counters, so its stats show them).
  // Call before the bus is pumped; `drops` must outlive the bus.
  void CountDropsInto(common::DropCounters* drops) { drops_ = drops; }

  bool insecure() const { return options_.insecure; }
  int64_t incarnation() const { return incarnation_; }
  const std::string& sender() const { return sender_; }

  // Appends the trailer for `channel` to `body` (what Publish sends). FailedPrecondition when
  // there is no key for the channel. For tests and tools that publish on another bus.
  Result<std::vector<uint8_t>> Seal(std::string_view channel, const std::vector<uint8_t>& body);
  // Checks a received message; on success returns the length of its LCM encoding (the trailer
  // starts there). On failure `reason` gets the drop key and the Status says why.
  Result<size_t> Verify(std::string_view channel, const uint8_t* data, size_t size, std::string* reason);
  // The verified body's length, or nullopt with the drop counted under its reason.
  std::optional<size_t> VerifiedBody(std::string_view channel, const uint8_t* data, size_t size);

 private:
  struct Trailer {
    std::string sender;
    int64_t incarnation = 0;
    uint64_t seq = 0;
    int64_t timestamp_us = 0;
    size_t body_size = 0;
  };
  // The tag alone: auth_missing, auth_no_key, auth_bad_tag.
  Result<Trailer> CheckTag(std::string_view channel, const uint8_t* data, size_t size, std::string* reason) const;
  // Freshness of an authentic trailer: auth_clock_skew, auth_implausible_seq, auth_replay.
  // Records it as seen when it passes.
  Status CheckFresh(const Trailer& trailer, std::string* reason);
  struct SenderState {
    int64_t incarnation = 0;
    uint64_t newest_seq = 0;
    std::vector<bool> seen;  // seen[newest - s] for s in (newest - window, newest]
    uint64_t last_used = 0;
  };
  const AuthKey* KeyFor(std::string_view channel) const;
  // Subscribe and SubscribeAuthentic with keys: the key check, one inner subscription per
  // channel, one kind of subscription per channel.
  Status SubscribeChecked(std::string_view channel, bool authentic, AuthenticHandler handler);
  // Counts and returns true for a datagram larger than the channel allows (channels.h
  // MaxMessageBytes): checked first, so a flood of big datagrams costs no hashing.
  bool Oversize(std::string_view channel, size_t size);

  common::Bus* inner_;
  AuthOptions options_;
  std::string sender_;
  common::DropCounters* drops_;
  int64_t incarnation_ = 0;
  std::atomic<uint64_t> next_seq_{1};
  std::mutex mutex_;  // guards senders_ (handlers of several subscriptions)
  std::map<std::string, SenderState, std::less<>> senders_;
  uint64_t uses_ = 0;
  // the handlers of each channel, behind one inner subscription (Subscribe's thread only);
  // `authentic`: stale messages reach them too (SubscribeAuthentic), else they are drops
  struct ChannelSubscription {
    bool authentic = false;
    std::vector<AuthenticHandler> handlers;
  };
  std::map<std::string, std::shared_ptr<ChannelSubscription>, std::less<>> subscriptions_;
};

}  // namespace tdm::wire
