#pragma once
// Message authentication on the wire (MAVLink 2 signing, taken further).
//
// Every message an AuthBus publishes is the LCM encoding of the message followed by a trailer
//   [sender][signature 64 B, TDM_* channels only][incarnation i64][seq u64][timestamp_us i64]
//   [sender length u8][role u8][version u8 = 2]["TDMA"][tag 16 B]
// (integers big-endian, as LCM's). The tag is HMAC-SHA256 (libsodium), truncated to 128 bits, over
//   channel length || channel || the LCM encoding || the trailer up to the tag
// under the key of the channel: the wire key for the TDM_* channels, the robot key for the
// robot channels (a name containing "ROBOT_"). LCM decoders read their fields and stop, so
// lcm-spy and lcm-logger see the messages unchanged; only the key holders can make a tag.
//
// Roles (docs/design.md §4). On the TDM_* channels the tag only says "someone of this run":
// each message is also signed (Ed25519ph) by the sender's role, learner, actor or planner, over
// the same bytes as the tag minus the signature. A role may publish only on its channels
// (RoleMayPublish): actors transitions, plan requests and their stats; planners plan replies and
// their stats; the learner everything. The run key (32 bytes) is the learner's: the wire key
// and every role's signing key are derived from it (crypto_kdf). A role key file
// (DeriveRoleKey, `tdm-keygen --role`) holds the wire key, one role's signing seed and every
// role's public key: an actor host with it can feed transitions but cannot sign weights or
// control, so it cannot steer other actors or the arms.
//
// A subscriber's handler is called with the LCM encoding alone (the trailer stripped) and
// only for messages that pass, in this order, each failure a drop counted on the channel:
//   oversize         larger than any honest message on the channel (channels.h MaxMessageBytes)
//   auth_missing     no trailer, or a malformed one
//   auth_no_key      this node holds no key for the channel (it cannot check it)
//   auth_bad_tag     the tag does not match (forged, corrupted, or another run's key)
//   auth_wrong_role  a TDM_* message whose role may not publish on the channel (an actor's weights)
//   auth_bad_signature  its role's signature does not verify (a role key holder posing as another)
//   auth_clock_skew  the timestamp is more than max_skew_s from this node's clock (an old
//                    message replayed late, or a sender whose clock is off: the detail says which way)
//   auth_clock_skew  (also) the sender's incarnation (its start time) is ahead of this node's
//                    clock by more than max_skew_s
//   auth_implausible_seq  a seq above one per microsecond since the sender's incarnation
//   auth_replay      the (role, sender, incarnation, seq) was seen already, or is older than the
//                    replay window of that incarnation and not stamped later than every message
//                    accepted from it (a seq below the window with a later timestamp re-anchors
//                    the window: a forged seq far ahead silences the real sender at most until
//                    its clock passes the forgery's timestamp, within max_skew_s)
// so no message that fails can change any state. Each (role, sender, incarnation) has its own
// window: a restart is a new one, and no message, however forged, can make the receiver refuse
// another incarnation's messages (a message older than max_skew_s is refused by its timestamp,
// so old incarnations need no ordering). The state is bounded (max_senders windows, least
// recently used forgotten first) and only ever created by a message that passed every check.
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
#include "common/status.h"

namespace tdm::wire {

inline constexpr size_t kKeyBytes = 32;
inline constexpr size_t kAuthTagBytes = 16;
inline constexpr size_t kSignatureBytes = 64;

struct AuthKey {
  std::array<uint8_t, kKeyBytes> bytes{};
  std::string path;  // where it was read from ("" for a key made in memory)
};

// Who signs a TDM_* message. kNone: the robot channels (robot key only, no signature).
enum class Role : uint8_t { kNone = 0, kLearner = 1, kActor = 2, kPlanner = 3 };
inline constexpr int kNumRoles = 3;  // learner, actor, planner
std::string_view RoleName(Role role);
// "learner", "actor", "planner": the role, or nullopt.
std::optional<Role> RoleFromName(std::string_view name);
// Whether `role` may publish on `channel` (a TDM_* channel, with any run prefix): the learner on
// every one; actors on TDM_TRANSITIONS, TDM_PLAN_REQUEST and stats; planners on TDM_PLAN_REPLY
// and stats. A channel the table does not name is the learner's.
bool RoleMayPublish(Role role, std::string_view channel);

// What a role's host holds instead of the run key (a role key file, kRoleKeyFileBytes):
// "TDMROLE1", the role, the wire key, the role's Ed25519 seed, the three roles' public keys.
inline constexpr size_t kRoleKeyFileBytes = 8 + 1 + 32 + 32 + 3 * 32;
struct RoleKey {
  Role role = Role::kNone;
  std::array<uint8_t, kKeyBytes> wire{};
  std::array<uint8_t, kKeyBytes> seed{};
  std::array<std::array<uint8_t, kKeyBytes>, kNumRoles> public_keys{};  // learner, actor, planner
  std::string path;
};
// The wire key of a run key (what every role's tag is made with).
AuthKey WireKeyOf(const AuthKey& run_key);
// `role`'s key file content, derived from the run key (deterministic: the same run key gives
// the same role keys). `role` must not be kNone.
RoleKey DeriveRoleKey(const AuthKey& run_key, Role role);
// Writes a new role key file (mode 0600, never over an existing file; as WriteNewKeyFile).
Status WriteRoleKeyFile(const std::string& path, const RoleKey& key);

// Reads a key file: exactly 32 bytes, a regular file not readable or writable by group or
// others (mode 0600 or stricter). InvalidArgument naming the path and what is wrong.
Result<AuthKey> ReadKeyFile(const std::string& path);
// Reads a --key file: a run key (32 bytes) or a role key file (kRoleKeyFileBytes, "TDMROLE1").
// Same file checks as ReadKeyFile; InvalidArgument naming the path and what is wrong.
struct NodeKey {
  std::optional<AuthKey> run_key;
  std::optional<RoleKey> role_key;
};
Result<NodeKey> ReadNodeKeyFile(const std::string& path);
// Writes 32 random bytes (libsodium) to a new file `path` with mode 0600; if it
// is there (FailedPrecondition: an existing key is never overwritten), Unavailable if it cannot be written.
Status WriteNewKeyFile(const std::string& path);
// A random key in memory (in-process runs over memq://).
AuthKey RandomKey();

// True for the robot channels (their names contain "ROBOT_"): they take the robot key.
bool IsRobotChannel(std::string_view channel);

struct AuthOptions {
  std::optional<AuthKey> run_key;    // TDM_* channels, any role (the learner's key)
  std::optional<RoleKey> role_key;   // TDM_* channels, role_key->role only (instead of run_key)
  Role role = Role::kLearner;        // what this node signs as (role_key's role when given)
  std::optional<AuthKey> robot_key;  // robot channels
  bool insecure = false;             // no keys at all, said so in every stats message
  double max_skew_s = 10.0;          // timestamps further than this from our clock are refused
  int replay_window = 1024;          // seqs this far below a sender's newest are still accepted once
  size_t max_senders = 1024;         // sender states kept
};

class AuthBus final : public common::Bus {
 public:
  // `inner` and `drops` must outlive the bus. `sender` names this node in every trailer
  // (at most 64 bytes); its incarnation is the wall clock at construction [us].
  AuthBus(common::Bus* inner, AuthOptions options, std::string sender, common::DropCounters* drops);
  ~AuthBus() override;  // wipes the signing key

  Status Publish(std::string_view channel, const std::vector<uint8_t>& bytes) override;
  Result<common::Subscription> Subscribe(std::string_view channel, Handler handler) override;
  Result<common::Subscription> SubscribePrefix(std::string_view prefix, Handler handler) override;
  // Every message with a good tag reaches `handler`, stale or replayed ones too (fresh = false,
  // with the reason); bad tags are dropped and counted as in Subscribe.
  Result<common::Subscription> SubscribeAuthentic(std::string_view channel, AuthenticHandler handler) override;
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
    Role role = Role::kNone;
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
  struct SenderState {  // one per (role, sender, incarnation)
    uint64_t newest_seq = 0;
    int64_t newest_timestamp_us = 0;  // the latest timestamp accepted
    std::vector<bool> seen;           // seen[newest - s] for s in (newest - window, newest]
    uint64_t last_used = 0;
  };
  // The HMAC key of the channel: the wire key (TDM_*) or the robot key; nullptr if none here.
  const AuthKey* KeyFor(std::string_view channel) const;
  // Subscribe and SubscribeAuthentic with keys: the key check, one inner subscription per
  // channel, one kind of subscription per channel.
  Result<common::Subscription> SubscribeChecked(std::string_view channel, bool authentic, AuthenticHandler handler);
  // Counts and returns true for a datagram larger than the channel allows (channels.h
  // MaxMessageBytes): checked first, so a flood of big datagrams costs no hashing.
  bool Oversize(std::string_view channel, size_t size);

  common::Bus* inner_;
  AuthOptions options_;
  std::string sender_;
  common::DropCounters* drops_;
  // from run_key or role_key: the TDM_* channels' HMAC key, this node's signing key, the
  // roles' public keys (index role - 1)
  std::optional<AuthKey> wire_key_;
  std::array<uint8_t, 64> secret_key_{};
  std::array<std::array<uint8_t, kKeyBytes>, kNumRoles> public_keys_{};
  int64_t incarnation_ = 0;
  std::atomic<uint64_t> next_seq_{1};
  std::mutex mutex_;  // guards senders_ (handlers of several subscriptions)
  std::map<std::string, SenderState, std::less<>> senders_;
  uint64_t uses_ = 0;
  // the handlers of each channel, behind one inner subscription; `authentic`: stale messages
  // reach them too (SubscribeAuthentic), else they are drops. The last handler's Subscription
  // going cancels the inner one. Shared with the Subscriptions (weakly), so one may outlive
  // the bus.
  struct ChannelSubscription {
    bool authentic = false;
    // by id; replaced whole under Channels::mutex (copy on write), so a message takes the
    // current set with one shared_ptr copy and no handler is freed while it is being called
    using Handlers = std::map<uint64_t, std::shared_ptr<AuthenticHandler>>;
    std::shared_ptr<const Handlers> handlers = std::make_shared<const Handlers>();
    common::Subscription inner;
  };
  struct Channels {
    std::mutex mutex;
    std::map<std::string, std::shared_ptr<ChannelSubscription>, std::less<>> by_name;
    uint64_t next_id = 0;
  };
  std::shared_ptr<Channels> channels_ = std::make_shared<Channels>();
};

}  // namespace tdm::wire
