// AuthBus over a real LCM bus (memq://): what passes, what is dropped and under which reason,
// tried the way an attacker on the multicast group would (no key, a wrong key, replays, a
// message moved to another channel, one flipped bit), and the key files.
#include "lcmtypes/auth_bus.h"
#include "lcmtypes/auth_flags.h"

#include <sodium.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "lcmtypes/channels.h"
#include "lcmtypes/codec.h"
#include "lcmtypes/lcm_bus.h"

namespace tdm::wire {
namespace {

namespace fs = std::filesystem;

constexpr const char* kChannel = "TDM_CONTROL";

// What an insider holding the key can send: a trailer with any incarnation, seq and timestamp
// (the layout of auth_bus.h, written out here independently of AuthBus::Seal). On a TDM_*
// channel `key` is the run key: the tag is made with its wire key and the message signed as
// `role` (whose seed the run key gives); `sign_as`, when set, signs with another role's seed
// (a role key holder posing as the learner). On a robot channel `key` is the robot key.
std::vector<uint8_t> SealAs(const AuthKey& key, const std::string& channel, std::vector<uint8_t> body,
                            const std::string& sender, int64_t incarnation, uint64_t seq, int64_t timestamp_us,
                            Role role = Role::kLearner, std::optional<Role> sign_as = std::nullopt) {
  const bool robot = IsRobotChannel(channel);
  std::vector<uint8_t> fixed;
  auto put = [&fixed](uint64_t v) {
    for (int i = 7; i >= 0; --i) fixed.push_back(static_cast<uint8_t>(v >> (8 * i)));
  };
  put(static_cast<uint64_t>(incarnation));
  put(seq);
  put(static_cast<uint64_t>(timestamp_us));
  fixed.push_back(static_cast<uint8_t>(sender.size()));
  fixed.push_back(robot ? 0 : static_cast<uint8_t>(role));
  fixed.push_back(2);
  for (char c : std::string("TDMA")) fixed.push_back(static_cast<uint8_t>(c));
  body.insert(body.end(), sender.begin(), sender.end());
  const uint8_t length = static_cast<uint8_t>(channel.size());
  if (!robot) {
    const RoleKey signer = DeriveRoleKey(key, sign_as.value_or(role));
    uint8_t pk[crypto_sign_PUBLICKEYBYTES], sk[crypto_sign_SECRETKEYBYTES];
    crypto_sign_seed_keypair(pk, sk, signer.seed.data());
    crypto_sign_state state;
    crypto_sign_init(&state);
    crypto_sign_update(&state, &length, 1);
    crypto_sign_update(&state, reinterpret_cast<const uint8_t*>(channel.data()), channel.size());
    crypto_sign_update(&state, body.data(), body.size());
    crypto_sign_update(&state, fixed.data(), fixed.size());
    uint8_t signature[crypto_sign_BYTES];
    crypto_sign_final_create(&state, signature, nullptr, sk);
    body.insert(body.end(), signature, signature + crypto_sign_BYTES);
  }
  body.insert(body.end(), fixed.begin(), fixed.end());
  const AuthKey tag_key = robot ? key : WireKeyOf(key);
  crypto_auth_hmacsha256_state state;
  crypto_auth_hmacsha256_init(&state, tag_key.bytes.data(), tag_key.bytes.size());
  crypto_auth_hmacsha256_update(&state, &length, 1);
  crypto_auth_hmacsha256_update(&state, reinterpret_cast<const uint8_t*>(channel.data()), channel.size());
  crypto_auth_hmacsha256_update(&state, body.data(), body.size());
  uint8_t full[crypto_auth_hmacsha256_BYTES];
  crypto_auth_hmacsha256_final(&state, full);
  body.insert(body.end(), full, full + kAuthTagBytes);
  return body;
}

int64_t NowMicros() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

class AuthBusTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto bus = LcmBus::Create("memq://", &lcm_drops_);
    ASSERT_TRUE(bus.ok()) << bus.status().ToString();
    lcm_ = std::move(bus).value();
    run_key_ = RandomKey();
    robot_key_ = RandomKey();
  }

  AuthOptions Keys(bool robot = false) const {
    AuthOptions o;
    o.run_key = run_key_;
    if (robot) o.robot_key = robot_key_;
    return o;
  }

  // a receiver on `channel` that keeps every body it is handed
  void Listen(AuthBus& bus, const std::string& channel) {
    ASSERT_TRUE(common::Keep(bus.Subscribe(channel, [this](std::string_view, const uint8_t* d,
                                                           size_t n) { received_.emplace_back(d, d + n); }),
                             &subs_)
                    .ok());
  }
  void Pump() {
    for (int i = 0; i < 5; ++i) ASSERT_TRUE(lcm_->HandleFor(std::chrono::milliseconds(1)).ok());
  }

  std::vector<uint8_t> ControlBytes(int64_t budget) const {
    lcmt_learner_control control{};
    StampHeader(Identity{"run", "learner"}, &control);
    control.step_budget = budget;
    return Encode(control);
  }

  common::DropCounters lcm_drops_, drops_;
  std::unique_ptr<LcmBus> lcm_;
  AuthKey run_key_, robot_key_;
  std::vector<std::vector<uint8_t>> received_;
  std::vector<common::Subscription> subs_;  // the test's subscriptions, kept to its end
};

TEST_F(AuthBusTest, AnAuthenticMessageArrivesAsItsPlainLcmEncoding) {
  AuthBus sender(lcm_.get(), Keys(), "learner", &drops_);
  AuthBus receiver(lcm_.get(), Keys(), "actor-0", &drops_);
  Listen(receiver, kChannel);
  const std::vector<uint8_t> body = ControlBytes(500);
  ASSERT_TRUE(sender.Publish(kChannel, body).ok());
  Pump();
  ASSERT_EQ(received_.size(), 1u);
  EXPECT_EQ(received_[0], body) << "the trailer is stripped before the handler";
  std::string reason;
  auto decoded = DecodeLearnerControl(received_[0].data(), received_[0].size(), "run", &reason);
  ASSERT_TRUE(decoded.ok()) << decoded.status().ToString();
  EXPECT_EQ(decoded->step_budget, 500);
  EXPECT_EQ(drops_.Total(), 0);
  // and an LCM decoder reads the sealed bytes as they are (lcm-spy, lcm-logger): it stops at
  // the end of its fields
  auto sealed = sender.Seal(kChannel, body);
  ASSERT_TRUE(sealed.ok());
  lcmt_learner_control plain;
  EXPECT_EQ(plain.decode(sealed->data(), 0, static_cast<int>(sealed->size())), static_cast<int>(body.size()));
  EXPECT_EQ(plain.step_budget, 500);
}

TEST_F(AuthBusTest, TwoHandlersOnOneChannelEachGetTheMessageOnce) {
  AuthBus sender(lcm_.get(), Keys(), "learner", &drops_);
  AuthBus receiver(lcm_.get(), Keys(), "actor-0", &drops_);
  Listen(receiver, kChannel);
  Listen(receiver, kChannel);
  ASSERT_TRUE(sender.Publish(kChannel, ControlBytes(1)).ok());
  Pump();
  EXPECT_EQ(received_.size(), 2u);
  EXPECT_EQ(drops_.Total(), 0) << drops_.Summary() << " (the second handler must not see a replay)";
}

// every node's stats go on TDM_STATS_<node>: a prefix subscription hears them all, each
// checked under its own channel's key, and a forged one is dropped on the channel it came on
// Two handlers share one checked inner subscription per channel: cancelling one leaves the
// other, and the last one going ends the inner subscription too.
TEST_F(AuthBusTest, HandlersOfAChannelEndOneByOneAndTheLastEndsTheInnerSubscription) {
  AuthBus learner(lcm_.get(), Keys(), "learner", &drops_);
  AuthBus actor(lcm_.get(), Keys(), "actor-0", &drops_);
  int first = 0, second = 0;
  auto a = actor.Subscribe("TDM_CONTROL", [&](std::string_view, const uint8_t*, size_t) { ++first; });
  auto b = actor.Subscribe("TDM_CONTROL", [&](std::string_view, const uint8_t*, size_t) { ++second; });
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_TRUE(learner.Publish("TDM_CONTROL", ControlBytes(1)).ok());
  Pump();
  EXPECT_EQ(first, 1);
  EXPECT_EQ(second, 1);
  a->Cancel();
  ASSERT_TRUE(learner.Publish("TDM_CONTROL", ControlBytes(2)).ok());
  Pump();
  EXPECT_EQ(first, 1);
  EXPECT_EQ(second, 2);
  b->Cancel();
  ASSERT_TRUE(learner.Publish("TDM_CONTROL", ControlBytes(3)).ok());
  EXPECT_EQ(*lcm_->HandleFor(std::chrono::milliseconds(20)), 0) << "the inner subscription ended too";
  // and the channel can be subscribed again, as another kind even
  int authentic = 0;
  auto c = actor.SubscribeAuthentic(
      "TDM_CONTROL", [&](std::string_view, const uint8_t*, size_t, bool, const std::string&) { ++authentic; });
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  ASSERT_TRUE(learner.Publish("TDM_CONTROL", ControlBytes(4)).ok());
  Pump();
  EXPECT_EQ(authentic, 1);
  EXPECT_EQ(drops_.Total(), 0) << drops_.Summary();
}

TEST_F(AuthBusTest, APrefixSubscriptionHearsEveryNodesChannelChecked) {
  AuthBus learner(lcm_.get(), Keys(), "learner", &drops_);
  AuthBus actor(lcm_.get(), Keys(), "actor-0", &drops_);
  AuthBus monitor(lcm_.get(), Keys(), "tdm-monitor", &drops_);
  std::vector<std::string> channels;
  ASSERT_TRUE(common::Keep(monitor.SubscribePrefix(kStatsChannel, [&](std::string_view ch, const uint8_t*,
                                                                      size_t) { channels.emplace_back(ch); }),
                           &subs_)
                  .ok());
  EXPECT_EQ(StatsChannel("actor-0"), "TDM_STATS_actor_0");
  ASSERT_TRUE(learner.Publish(StatsChannel("learner"), ControlBytes(1)).ok());
  ASSERT_TRUE(actor.Publish(StatsChannel("actor-0"), ControlBytes(2)).ok());
  ASSERT_TRUE(lcm_->Publish(StatsChannel("intruder"), ControlBytes(3)).ok());  // unsigned
  ASSERT_TRUE(learner.Publish("TDM_STATX", ControlBytes(4)).ok());             // not the prefix
  Pump();
  EXPECT_EQ(channels, (std::vector<std::string>{"TDM_STATS_learner", "TDM_STATS_actor_0"}));
  EXPECT_EQ(drops_.Get("TDM_STATS_intruder", "auth_missing"), 1) << drops_.Summary();
}

TEST_F(AuthBusTest, UnsignedForgedAndFlippedMessagesAreDroppedByReason) {
  AuthBus receiver(lcm_.get(), Keys(), "actor-0", &drops_);
  Listen(receiver, kChannel);
  // an outsider's valid LCM message with stop = true and no trailer
  lcmt_learner_control stop{};
  StampHeader(Identity{"run", "learner"}, &stop);
  stop.stop = true;
  ASSERT_TRUE(lcm_->Publish(kChannel, Encode(stop)).ok());
  // signed with another run's key
  AuthOptions other;
  other.run_key = RandomKey();
  AuthBus outsider(lcm_.get(), other, "learner", &drops_);
  ASSERT_TRUE(outsider.Publish(kChannel, Encode(stop)).ok());
  // one bit flipped in each byte position class: body, trailer fields, tag
  AuthBus learner(lcm_.get(), Keys(), "learner", &drops_);
  auto sealed = learner.Seal(kChannel, ControlBytes(100));
  ASSERT_TRUE(sealed.ok());
  for (size_t at : {size_t{10}, sealed->size() - 30, sealed->size() - 1}) {
    std::vector<uint8_t> flipped = *sealed;
    flipped[at] ^= 0x04;
    ASSERT_TRUE(lcm_->Publish(kChannel, flipped).ok());
  }
  Pump();
  EXPECT_TRUE(received_.empty());
  EXPECT_EQ(drops_.Get(kChannel, "auth_missing"), 1);
  EXPECT_GE(drops_.Get(kChannel, "auth_bad_tag"), 3);
  EXPECT_EQ(drops_.Get(kChannel, "auth_bad_tag") + drops_.Get(kChannel, "auth_missing"), 5) << drops_.Summary();
}

TEST_F(AuthBusTest, ReplaysAndMovesToAnotherChannelAreDropped) {
  AuthBus learner(lcm_.get(), Keys(), "learner", &drops_);
  AuthBus receiver(lcm_.get(), Keys(), "actor-0", &drops_);
  Listen(receiver, kChannel);
  Listen(receiver, "TDM_WEIGHTS");
  auto first = learner.Seal(kChannel, ControlBytes(1));
  auto second = learner.Seal(kChannel, ControlBytes(2));
  ASSERT_TRUE(first.ok() && second.ok());
  // out of order within the window: both accepted once
  ASSERT_TRUE(lcm_->Publish(kChannel, *second).ok());
  ASSERT_TRUE(lcm_->Publish(kChannel, *first).ok());
  // the same bytes again, and on another channel
  ASSERT_TRUE(lcm_->Publish(kChannel, *first).ok());
  ASSERT_TRUE(lcm_->Publish(kChannel, *second).ok());
  ASSERT_TRUE(lcm_->Publish("TDM_WEIGHTS", *first).ok());
  Pump();
  EXPECT_EQ(received_.size(), 2u);
  EXPECT_EQ(drops_.Get(kChannel, "auth_replay"), 2);
  EXPECT_EQ(drops_.Get("TDM_WEIGHTS", "auth_bad_tag"), 1) << "the channel is inside the tag";
}

// A restart is a new incarnation with its own replay window: the new one is heard, a replay
// of the old one's delivered words is not; a message of the old one never delivered before is
// as fresh as its timestamp (incarnations need no order: old ones age out by timestamp).
TEST_F(AuthBusTest, ARestartedSenderIsFollowedAndReplaysOfItsOldIncarnationAreNot) {
  AuthBus receiver(lcm_.get(), Keys(), "actor-0", &drops_);
  Listen(receiver, kChannel);
  auto old_learner = std::make_unique<AuthBus>(lcm_.get(), Keys(), "learner", &drops_);
  auto old_message = old_learner->Seal(kChannel, ControlBytes(1));
  auto old_later = old_learner->Seal(kChannel, ControlBytes(3));
  ASSERT_TRUE(old_message.ok() && old_later.ok());
  ASSERT_TRUE(lcm_->Publish(kChannel, *old_message).ok());
  Pump();
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  AuthBus new_learner(lcm_.get(), Keys(), "learner", &drops_);
  ASSERT_GT(new_learner.incarnation(), old_learner->incarnation());
  ASSERT_TRUE(new_learner.Publish(kChannel, ControlBytes(2)).ok());
  Pump();
  ASSERT_TRUE(lcm_->Publish(kChannel, *old_message).ok());  // the dead process's words, replayed
  ASSERT_TRUE(new_learner.Publish(kChannel, ControlBytes(4)).ok());
  Pump();
  EXPECT_EQ(received_.size(), 3u);
  EXPECT_EQ(drops_.Get(kChannel, "auth_replay"), 1);
  ASSERT_TRUE(lcm_->Publish(kChannel, *old_later).ok());  // late, but never heard and within the skew
  Pump();
  EXPECT_EQ(received_.size(), 4u);
}

// A key holder's message under the real learner's name with a start time just inside the skew
// bound (9 s ahead) must not make the receiver drop the real learner afterwards.
TEST_F(AuthBusTest, AStartTimeJustInsideTheSkewUnderARealNameLatchesNothing) {
  AuthBus learner(lcm_.get(), Keys(), "learner", &drops_);
  AuthBus receiver(lcm_.get(), Keys(), "actor-0", &drops_);
  Listen(receiver, kChannel);
  const int64_t now = NowMicros();
  ASSERT_TRUE(
      lcm_->Publish(kChannel, SealAs(run_key_, kChannel, ControlBytes(9), "learner", now + 9'000'000, 1, now)).ok());
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(learner.Publish(kChannel, ControlBytes(i)).ok());
  Pump();
  EXPECT_EQ(received_.size(), 4u) << drops_.Summary();
  EXPECT_EQ(drops_.Total(), 0) << drops_.Summary();
}

// A key holder's message under the real learner's name and incarnation, with the highest seq
// the bound allows: the real learner's next message (stamped later) re-anchors the window, so
// it is silenced for no message; a replay of one of its earlier messages is still refused.
TEST_F(AuthBusTest, AForgedSeqFarAheadSilencesTheRealSenderOnlyUntilItsNextMessage) {
  AuthBus learner(lcm_.get(), Keys(), "learner", &drops_);
  AuthBus receiver(lcm_.get(), Keys(), "actor-0", &drops_);
  Listen(receiver, kChannel);
  auto early = learner.Seal(kChannel, ControlBytes(1));
  ASSERT_TRUE(early.ok());
  ASSERT_TRUE(lcm_->Publish(kChannel, *early).ok());
  Pump();
  ASSERT_EQ(received_.size(), 1u);
  const int64_t now = NowMicros();
  const uint64_t far = static_cast<uint64_t>(now - learner.incarnation());  // one per us since the start
  ASSERT_TRUE(
      lcm_->Publish(kChannel, SealAs(run_key_, kChannel, ControlBytes(9), "learner", learner.incarnation(), far, now))
          .ok());
  Pump();
  EXPECT_EQ(received_.size(), 2u) << "the forgery itself passes (it holds the key): " << drops_.Summary();
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(learner.Publish(kChannel, ControlBytes(10 + i)).ok());
  ASSERT_TRUE(lcm_->Publish(kChannel, *early).ok());  // a replay of its first message
  Pump();
  EXPECT_EQ(received_.size(), 5u) << drops_.Summary();
  EXPECT_EQ(drops_.Get(kChannel, "auth_replay"), 1) << drops_.Summary();
}

// Roles: an actor host holds a role key file, not the run key. Its transitions are heard; it
// cannot publish weights or control (refused before sending), and what an attacker with that
// file seals by hand is dropped: signed as an actor on the learner's channel (auth_wrong_role),
// or claiming the learner's role with the actor's signature (auth_bad_signature).
TEST_F(AuthBusTest, AnActorKeyCannotSignTheLearnersMessages) {
  AuthOptions actor_keys;
  actor_keys.role_key = DeriveRoleKey(run_key_, Role::kActor);
  actor_keys.role = Role::kActor;
  AuthBus actor(lcm_.get(), actor_keys, "actor-0", &drops_);
  AuthBus learner(lcm_.get(), Keys(), "learner", &drops_);
  std::vector<std::string> heard;
  for (const char* channel : {"TDM_TRANSITIONS", "TDM_WEIGHTS", "TDM_CONTROL", "TDM_PLAN_REPLY"}) {
    ASSERT_TRUE(common::Keep(learner.Subscribe(channel, [&heard](std::string_view name, const uint8_t*,
                                                                 size_t) { heard.emplace_back(name); }),
                             &subs_)
                    .ok());
  }
  const std::vector<uint8_t> body = ControlBytes(1);
  EXPECT_TRUE(actor.Publish("TDM_TRANSITIONS", body).ok());
  EXPECT_TRUE(actor.Publish("TDM_STATS_actor_0", body).ok());
  for (const char* channel : {"TDM_WEIGHTS", "TDM_CONTROL", "TDM_PLAN_REPLY", "PFX_TDM_WEIGHTS"}) {
    const Status refused = actor.Publish(channel, body);
    EXPECT_FALSE(refused.ok()) << channel;
    EXPECT_NE(refused.message().find("the actor role may not publish"), std::string::npos) << refused.message();
  }
  const int64_t now = NowMicros();
  ASSERT_TRUE(
      lcm_->Publish("TDM_WEIGHTS", SealAs(run_key_, "TDM_WEIGHTS", body, "actor-0", now, 1, now, Role::kActor)).ok());
  ASSERT_TRUE(lcm_->Publish("TDM_CONTROL", SealAs(run_key_, "TDM_CONTROL", body, "learner", now, 2, now, Role::kLearner,
                                                  /*sign_as=*/Role::kActor))
                  .ok());
  ASSERT_TRUE(
      lcm_->Publish("TDM_PLAN_REPLY", SealAs(run_key_, "TDM_PLAN_REPLY", body, "planner-0", now, 3, now, Role::kPlanner,
                                             /*sign_as=*/Role::kActor))
          .ok());
  Pump();
  EXPECT_EQ(heard, std::vector<std::string>{"TDM_TRANSITIONS"});
  EXPECT_EQ(drops_.Get("TDM_WEIGHTS", "auth_wrong_role"), 1) << drops_.Summary();
  EXPECT_EQ(drops_.Get("TDM_CONTROL", "auth_bad_signature"), 1) << drops_.Summary();
  EXPECT_EQ(drops_.Get("TDM_PLAN_REPLY", "auth_bad_signature"), 1) << drops_.Summary();

  // the actor checks the learner's words with the learner's public key alone
  AuthBus listener(lcm_.get(), actor_keys, "actor-1", &drops_);
  int weights = 0;
  ASSERT_TRUE(common::Keep(listener.Subscribe("TDM_WEIGHTS",
                                              [&weights](std::string_view, const uint8_t*, size_t) { ++weights; }),
                           &subs_)
                  .ok());
  ASSERT_TRUE(learner.Publish("TDM_WEIGHTS", body).ok());
  Pump();
  EXPECT_EQ(weights, 1) << drops_.Summary();
}

TEST(AuthRoles, TheTableGivesEachRoleItsChannels) {
  for (const char* channel : {"TDM_TRANSITIONS", "TDM_WEIGHTS", "TDM_CONTROL", "TDM_PLAN_REQUEST", "TDM_PLAN_REPLY",
                              "TDM_STATS_x", "SOMETHING_ELSE"}) {
    EXPECT_TRUE(RoleMayPublish(Role::kLearner, channel)) << channel;
  }
  EXPECT_TRUE(RoleMayPublish(Role::kActor, "P1_TDM_TRANSITIONS"));
  EXPECT_TRUE(RoleMayPublish(Role::kActor, "TDM_PLAN_REQUEST"));
  EXPECT_TRUE(RoleMayPublish(Role::kActor, "TDM_STATS_actor_0"));
  EXPECT_FALSE(RoleMayPublish(Role::kActor, "TDM_PLAN_REPLY"));
  EXPECT_FALSE(RoleMayPublish(Role::kActor, "TDM_STATS_x_TDM_WEIGHTS")) << "the weights name wins";
  EXPECT_FALSE(RoleMayPublish(Role::kActor, "SOMETHING_ELSE"));
  EXPECT_TRUE(RoleMayPublish(Role::kPlanner, "TDM_PLAN_REPLY"));
  EXPECT_TRUE(RoleMayPublish(Role::kPlanner, "TDM_STATS_planner_0"));
  EXPECT_FALSE(RoleMayPublish(Role::kPlanner, "TDM_TRANSITIONS"));
  EXPECT_FALSE(RoleMayPublish(Role::kPlanner, "TDM_CONTROL"));
}

// Role key files: derived deterministically, written 600 and never over a file, read back as
// a role key; a damaged one and a role that is not the node's are refused by name.
TEST(AuthRoles, RoleKeyFilesRoundTripAndAreCheckedOnRead) {
  const fs::path dir = fs::path(::testing::TempDir()) / "role_keys";
  fs::remove_all(dir);
  fs::create_directories(dir);
  const AuthKey run = RandomKey();
  const RoleKey actor = DeriveRoleKey(run, Role::kActor);
  EXPECT_EQ(DeriveRoleKey(run, Role::kActor).seed, actor.seed) << "deterministic";
  EXPECT_NE(DeriveRoleKey(run, Role::kPlanner).seed, actor.seed);
  EXPECT_NE(actor.wire, run.bytes) << "the wire key is not the run key";
  EXPECT_EQ(actor.wire, WireKeyOf(run).bytes);
  const std::string path = (dir / "actor.key").string();
  ASSERT_TRUE(WriteRoleKeyFile(path, actor).ok());
  EXPECT_EQ(WriteRoleKeyFile(path, actor).code(), StatusCode::kFailedPrecondition) << "never overwritten";
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  auto read = ReadNodeKeyFile(path);
  ASSERT_TRUE(read.ok()) << read.status().ToString();
  ASSERT_TRUE(read->role_key.has_value());
  EXPECT_FALSE(read->run_key.has_value());
  EXPECT_EQ(read->role_key->role, Role::kActor);
  EXPECT_EQ(read->role_key->seed, actor.seed);
  EXPECT_EQ(read->role_key->public_keys, actor.public_keys);

  auto as_learner = AuthOptionsFromFlags({{"--key", path}}, "tdm-learner", Role::kLearner, true, false);
  ASSERT_FALSE(as_learner.ok());
  EXPECT_NE(as_learner.status().message().find("holds the actor role's key"), std::string::npos)
      << as_learner.status().ToString();
  auto as_actor = AuthOptionsFromFlags({{"--key", path}}, "tdm-actor", Role::kActor, true, false);
  ASSERT_TRUE(as_actor.ok()) << as_actor.status().ToString();
  EXPECT_EQ(as_actor->role, Role::kActor);

  // one flipped byte of the seed: its public key no longer matches the listed one
  std::string bytes;
  {
    std::ifstream in(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(in), {});
  }
  bytes[8 + 1 + 32 + 5] ^= 1;
  const std::string damaged = (dir / "damaged.key").string();
  { std::ofstream(damaged, std::ios::binary) << bytes; }
  ::chmod(damaged.c_str(), 0600);
  auto bad = ReadNodeKeyFile(damaged);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("does not match the actor public key"), std::string::npos)
      << bad.status().ToString();
  bytes[8 + 1 + 32 + 5] ^= 1;
  bytes[8] = 7;  // no such role
  const std::string no_role = (dir / "no_role.key").string();
  { std::ofstream(no_role, std::ios::binary) << bytes; }
  ::chmod(no_role.c_str(), 0600);
  auto unknown = ReadNodeKeyFile(no_role);
  ASSERT_FALSE(unknown.ok());
  EXPECT_NE(unknown.status().message().find("role 7"), std::string::npos) << unknown.status().ToString();
  fs::remove_all(dir);
}

TEST_F(AuthBusTest, MessagesOutsideTheClockSkewBoundAreDropped) {
  AuthOptions strict = Keys();
  strict.max_skew_s = 0.005;
  AuthBus receiver(lcm_.get(), strict, "actor-0", &drops_);
  Listen(receiver, kChannel);
  AuthBus learner(lcm_.get(), Keys(), "learner", &drops_);
  auto late = learner.Seal(kChannel, ControlBytes(1));
  ASSERT_TRUE(late.ok());
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  ASSERT_TRUE(lcm_->Publish(kChannel, *late).ok());
  Pump();
  EXPECT_TRUE(received_.empty());
  EXPECT_EQ(drops_.Get(kChannel, "auth_clock_skew"), 1);
}

// One message with a key and a real sender's name must not make the receiver drop that sender
// for good: a start time in the future, or a seq no sender could have reached, is refused.
TEST_F(AuthBusTest, AFutureStartTimeOrAnImpossibleSeqUnderARealNameLatchesNothing) {
  AuthBus learner(lcm_.get(), Keys(), "learner", &drops_);
  AuthBus receiver(lcm_.get(), Keys(), "actor-0", &drops_);
  Listen(receiver, kChannel);
  ASSERT_TRUE(learner.Publish(kChannel, ControlBytes(1)).ok());
  Pump();
  ASSERT_EQ(received_.size(), 1u);
  const int64_t now = NowMicros();
  ASSERT_TRUE(lcm_->Publish(kChannel, SealAs(run_key_, kChannel, ControlBytes(9), "learner",
                                             std::numeric_limits<int64_t>::max(), 1, now))
                  .ok());
  ASSERT_TRUE(lcm_->Publish(kChannel, SealAs(run_key_, kChannel, ControlBytes(9), "learner", learner.incarnation(),
                                             std::numeric_limits<uint64_t>::max(), now))
                  .ok());
  // a start 60 s ahead: past the 10 s skew
  ASSERT_TRUE(
      lcm_->Publish(kChannel, SealAs(run_key_, kChannel, ControlBytes(9), "learner", now + 60'000'000, 1, now)).ok());
  Pump();
  EXPECT_EQ(received_.size(), 1u);
  EXPECT_EQ(drops_.Get(kChannel, "auth_clock_skew"), 2) << drops_.Summary();
  EXPECT_EQ(drops_.Get(kChannel, "auth_implausible_seq"), 1) << drops_.Summary();
  // the real learner goes on being heard
  ASSERT_TRUE(learner.Publish(kChannel, ControlBytes(2)).ok());
  ASSERT_TRUE(learner.Publish(kChannel, ControlBytes(3)).ok());
  Pump();
  EXPECT_EQ(received_.size(), 3u) << drops_.Summary();
}

// SubscribeAuthentic (the e-stop's): every authentic message is handed on, the late and the
// repeated ones marked not fresh with the reason; forgeries are still dropped.
TEST_F(AuthBusTest, AnAuthenticSubscriptionHandsOnLateAndRepeatedMessagesMarked) {
  const std::string channel = "ARM0_ROBOT_ESTOP";
  AuthBus robot(lcm_.get(), Keys(/*robot=*/true), "robot-sim", &drops_);
  AuthBus operator_bus(lcm_.get(), Keys(/*robot=*/true), "tdm-estop", &drops_);
  std::vector<std::pair<bool, std::string>> heard;
  ASSERT_TRUE(
      common::Keep(robot.SubscribeAuthentic(channel, [&](std::string_view, const uint8_t*, size_t, bool fresh,
                                                         const std::string& why) { heard.emplace_back(fresh, why); }),
                   &subs_)
          .ok());
  EXPECT_FALSE(robot.Subscribe(channel, [](std::string_view, const uint8_t*, size_t) {}).ok())
      << "one channel takes one kind of subscription";
  auto sealed = operator_bus.Seal(channel, ControlBytes(1));
  ASSERT_TRUE(sealed.ok());
  ASSERT_TRUE(lcm_->Publish(channel, *sealed).ok());
  ASSERT_TRUE(lcm_->Publish(channel, *sealed).ok());  // replayed
  const int64_t now = NowMicros();
  ASSERT_TRUE(lcm_->Publish(channel, SealAs(robot_key_, channel, ControlBytes(1), "watchdog", now - 60'000'000, 1,
                                            now - 60'000'000))
                  .ok());  // a minute late
  AuthKey wrong = RandomKey();
  ASSERT_TRUE(lcm_->Publish(channel, SealAs(wrong, channel, ControlBytes(1), "tdm-estop", now, 1, now)).ok());
  Pump();
  ASSERT_EQ(heard.size(), 3u);
  EXPECT_TRUE(heard[0].first);
  EXPECT_FALSE(heard[1].first);
  EXPECT_NE(heard[1].second.find("auth_replay"), std::string::npos) << heard[1].second;
  EXPECT_FALSE(heard[2].first);
  EXPECT_NE(heard[2].second.find("auth_clock_skew"), std::string::npos) << heard[2].second;
  EXPECT_EQ(drops_.Get(channel, "auth_bad_tag"), 1);
}

// A datagram bigger than any honest message on its channel is dropped as oversize before any
// hashing; the same size on a channel that allows it is authenticated as usual.
TEST_F(AuthBusTest, OversizeDatagramsAreDroppedBeforeAuthentication) {
  AuthBus learner(lcm_.get(), Keys(), "learner", &drops_);
  AuthBus receiver(lcm_.get(), Keys(), "actor-0", &drops_);
  Listen(receiver, "TDM_WEIGHTS");
  Listen(receiver, "TDM_TRANSITIONS");
  const std::vector<uint8_t> big(200 << 10, 0x5a);  // 200 KB of junk, as a flood would send
  ASSERT_TRUE(lcm_->Publish("TDM_WEIGHTS", big).ok());
  ASSERT_TRUE(lcm_->Publish("TDM_TRANSITIONS", big).ok());
  // a signed honest-sized message still passes
  ASSERT_TRUE(learner.Publish("TDM_WEIGHTS", ControlBytes(3)).ok());
  Pump();
  EXPECT_EQ(drops_.Get("TDM_WEIGHTS", "oversize"), 1) << drops_.Summary();
  EXPECT_EQ(drops_.Get("TDM_WEIGHTS", "auth_missing"), 0) << "no work past the size check";
  EXPECT_EQ(drops_.Get("TDM_TRANSITIONS", "oversize"), 0);
  EXPECT_EQ(drops_.Get("TDM_TRANSITIONS", "auth_missing"), 1) << "transitions may be this big: checked as usual";
  EXPECT_EQ(received_.size(), 1u);
}

TEST_F(AuthBusTest, TheRobotChannelsTakeTheirOwnKey) {
  const std::string command = "ARM0_ROBOT_COMMAND";
  EXPECT_TRUE(IsRobotChannel(command));
  EXPECT_FALSE(IsRobotChannel(kChannel));
  AuthBus learner(lcm_.get(), Keys(/*robot=*/false), "learner", &drops_);
  const Status refused = learner.Publish(command, ControlBytes(1));
  EXPECT_EQ(refused.code(), StatusCode::kFailedPrecondition) << refused.ToString();
  EXPECT_EQ(learner.Subscribe(command, [](std::string_view, const uint8_t*, size_t) {}).status().code(),
            StatusCode::kFailedPrecondition);
  AuthBus robot(lcm_.get(), Keys(/*robot=*/true), "robot-sim-0", &drops_);
  Listen(robot, command);
  // a robot command signed with the run key (a learner or an actor gone rogue) is refused
  AuthOptions run_key_as_robot_key = Keys();
  run_key_as_robot_key.robot_key = run_key_;
  AuthBus rogue(lcm_.get(), run_key_as_robot_key, "bridge-0", &drops_);
  ASSERT_TRUE(rogue.Publish(command, ControlBytes(1)).ok());
  AuthBus bridge(lcm_.get(), Keys(/*robot=*/true), "bridge-0", &drops_);
  ASSERT_TRUE(bridge.Publish(command, ControlBytes(2)).ok());
  Pump();
  EXPECT_EQ(received_.size(), 1u);
  EXPECT_EQ(drops_.Get(command, "auth_bad_tag"), 1);
}

TEST_F(AuthBusTest, InsecureMode_PassesThroughUnsigned) {
  AuthOptions none;
  none.insecure = true;
  AuthBus a(lcm_.get(), none, "learner", &drops_), b(lcm_.get(), none, "actor-0", &drops_);
  Listen(b, kChannel);
  const std::vector<uint8_t> body = ControlBytes(7);
  ASSERT_TRUE(a.Publish(kChannel, body).ok());
  Pump();
  ASSERT_EQ(received_.size(), 1u);
  EXPECT_EQ(received_[0], body);
  EXPECT_TRUE(a.insecure());
}

// An insecure node's stats say so on every node's own channel, prefixed or not.
TEST_F(AuthBusTest, InsecureModeMarksEveryStatsMessage) {
  AuthOptions none;
  none.insecure = true;
  AuthBus a(lcm_.get(), none, "actor-3", &drops_), b(lcm_.get(), none, "monitor", &drops_);
  for (const std::string& channel : {StatsChannel("actor-3"), "RUN7_" + StatsChannel("actor-3")}) {
    received_.clear();
    Listen(b, channel);
    lcmt_node_stats stats{};
    StampHeader(Identity{"run", "actor-3"}, &stats);
    stats.counter_name = {"episodes"};
    stats.counter_value = {4.0};
    stats.num_counters = 1;
    ASSERT_TRUE(a.Publish(channel, Encode(stats)).ok());
    Pump();
    ASSERT_EQ(received_.size(), 1u) << channel;
    lcmt_node_stats got;
    ASSERT_EQ(got.decode(received_[0].data(), 0, static_cast<int>(received_[0].size())),
              static_cast<int>(received_[0].size()));
    ASSERT_EQ(got.num_counters, 2) << channel;
    EXPECT_EQ(got.counter_name[1], "insecure");
    EXPECT_EQ(got.counter_value[1], 1.0);
  }
}

TEST(AuthKeys, KeyFilesAreMadeOnceReadStrictlyAndRefusedWhenExposed) {
  const fs::path dir = fs::path(::testing::TempDir()) / ("tdm_keys_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "run.key").string();
  fs::remove(path);
  ASSERT_TRUE(WriteNewKeyFile(path).ok());
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  auto key = ReadKeyFile(path);
  ASSERT_TRUE(key.ok()) << key.status().ToString();
  const Status again = WriteNewKeyFile(path);
  EXPECT_EQ(again.code(), StatusCode::kFailedPrecondition) << "never overwritten";
  auto same = ReadKeyFile(path);
  ASSERT_TRUE(same.ok());
  EXPECT_EQ(same->bytes, key->bytes);

  ::chmod(path.c_str(), 0644);
  auto exposed = ReadKeyFile(path);
  ASSERT_FALSE(exposed.ok());
  EXPECT_NE(exposed.status().message().find("mode 644"), std::string::npos) << exposed.status().ToString();
  const std::string short_key = (dir / "short.key").string();
  { std::ofstream(short_key) << "too short"; }
  ::chmod(short_key.c_str(), 0600);
  auto bad = ReadKeyFile(short_key);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.status().message().find("9 bytes (expected exactly 32"), std::string::npos) << bad.status().ToString();
  EXPECT_FALSE(ReadKeyFile((dir / "missing.key").string()).ok());
  fs::remove_all(dir);
}

TEST(AuthKeys, FlagsNeedAKeyOrAnExplicitInsecure) {
  auto none = AuthOptionsFromFlags({}, "tdm-actor", Role::kActor, true, false);
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.status().message().find("--insecure"), std::string::npos);
  auto insecure = AuthOptionsFromFlags({{"--insecure", "true"}}, "tdm-actor", Role::kActor, true, false);
  ASSERT_TRUE(insecure.ok());
  EXPECT_TRUE(insecure->insecure);
  EXPECT_FALSE(
      AuthOptionsFromFlags({{"--insecure", "true"}, {"--key", "/tmp/x"}}, "tdm-actor", Role::kActor, true, false).ok());
}

}  // namespace
}  // namespace tdm::wire
