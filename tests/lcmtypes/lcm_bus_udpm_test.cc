// LcmBus over real UDP multicast on loopback (ttl=0: packets never leave the host).
// Needs a multicast route; without one the test is skipped with the command that adds
// it (CI adds it: `ip route add 224.0.0.0/4 dev lo`).

#include <regex.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <string>
#include <thread>
#include <vector>

#include "common/drop_counters.h"
#include "lcmtypes/lcm_bus.h"

namespace tdm::wire {
namespace {

using std::chrono::milliseconds;

TEST(LcmBusUdpm, Loopback_SmallAndChunkSizedMessagesArrive) {
  std::vector<common::Subscription> subs_;  // kept to the test's end
  common::DropCounters drops;
  // LCM's group on a port of its own: other tests' traffic on 7667 cannot fill this socket
  Result<std::unique_ptr<LcmBus>> created = LcmBus::Create("udpm://239.255.76.67:7670?ttl=0", &drops);
  if (!created.ok()) GTEST_SKIP() << "no LCM multicast on this host: " << created.status().message();
  LcmBus& bus = **created;
  EXPECT_NE(bus.url().find("recv_buf_size=8388608"), std::string::npos) << bus.url();

  // a channel of our own, so concurrent runs on the same group do not cross
  const std::string channel = "TDM_TEST_UDPM_" + std::to_string(::getpid());
  std::vector<std::vector<uint8_t>> received;
  ASSERT_TRUE(common::Keep(bus.Subscribe(channel, [&](std::string_view, const uint8_t* data,
                                                      size_t size) { received.emplace_back(data, data + size); }),
                           &subs_)
                  .ok());

  // 1000 small messages (more than LCM's default queue of 30) and one weights-chunk-sized one
  constexpr int kSmall = 1000;
  for (int i = 0; i < kSmall; ++i) {
    std::vector<uint8_t> bytes(400, static_cast<uint8_t>(i));
    ASSERT_TRUE(bus.Publish(channel, bytes).ok());
  }
  std::vector<uint8_t> big(60000);
  for (size_t i = 0; i < big.size(); ++i) big[i] = static_cast<uint8_t>(i * 31);
  ASSERT_TRUE(bus.Publish(channel, big).ok());

  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (received.size() < kSmall + 1 && std::chrono::steady_clock::now() < deadline) {
    Result<int> handled = bus.HandleFor(milliseconds(200));
    ASSERT_TRUE(handled.ok()) << handled.status().ToString();
  }
  ASSERT_EQ(received.size(), static_cast<size_t>(kSmall + 1));
  for (int i = 0; i < kSmall; ++i) EXPECT_EQ(received[i], std::vector<uint8_t>(400, static_cast<uint8_t>(i))) << i;
  EXPECT_EQ(received.back(), big);
  EXPECT_EQ(drops.Total(), 0);
}

// true when LCM would take `channel` for `regex` (LCM anchors a subscription as ^...$)
bool LcmMatches(const std::string& regex, const std::string& channel) {
  regex_t compiled;
  EXPECT_EQ(regcomp(&compiled, ("^" + regex + "$").c_str(), REG_NOSUB | REG_EXTENDED), 0) << regex;
  const bool matched = regexec(&compiled, channel.c_str(), 0, nullptr, 0) == 0;
  regfree(&compiled);
  return matched;
}

TEST(RegexOfEveryNameBut, MatchesAllButTheNamesThemselves) {
  const std::vector<std::string> names = {"TDM_WEIGHTS",    "TDM_TRANSITIONS", "TDM_PLAN_REQUEST",
                                          "TDM_PLAN_REPLY", "ROBOT_ESTOP",     "AB"};
  const std::string regex = RegexOfEveryNameBut(names);
  for (const std::string& name : names) EXPECT_FALSE(LcmMatches(regex, name)) << name << " in " << regex;
  // prefixes, extensions, near misses and strangers are all watched
  for (const char* other :
       {"T", "TDM", "TDM_", "TDM_PLAN", "TDM_PLAN_", "TDM_WEIGHTSX", "TDM_WEIGHT", "XTDM_WEIGHTS", "A", "ABC", "B",
        "TDM_STATS_actor_0", "RUN1_TDM_WEIGHTS", "ROBOT_ESTOP_", "zz9", "TDM_PLAN_REPLIES", "TDM_TRANSITIONS_2"}) {
    EXPECT_TRUE(LcmMatches(regex, other)) << other << " in " << regex;
  }
  EXPECT_TRUE(LcmMatches(RegexOfEveryNameBut({}), "ANY"));
}

// LCM 1.3.1 keeps every channel name it hears for ever. A flood of new names makes the bus
// renew its lcm_t; its subscriptions go on working on the new one. The flood runs until the
// bus has renewed (or a 120 s guard), so the test does not depend on the machine's speed.
TEST(LcmBusUdpm, AFloodOfChannelNamesRenewsLcmAndSubscriptionsGoOn) {
  std::vector<common::Subscription> subs_;  // kept to the test's end
  const std::string url = "udpm://239.255.76.67:7683?ttl=0";
  common::DropCounters drops;
  Result<std::unique_ptr<LcmBus>> created = LcmBus::Create(url, &drops);
  if (!created.ok()) GTEST_SKIP() << "no LCM multicast on this host: " << created.status().message();
  LcmBus& bus = **created;
  common::DropCounters sender_drops;
  Result<std::unique_ptr<LcmBus>> sender = LcmBus::Create(url, &sender_drops);
  ASSERT_TRUE(sender.ok()) << sender.status().ToString();

  const std::string channel = "TDM_TEST_NAMES_" + std::to_string(::getpid());
  std::vector<std::string> received;
  ASSERT_TRUE(common::Keep(bus.Subscribe(channel, [&](std::string_view, const uint8_t* data,
                                                      size_t size) { received.emplace_back(data, data + size); }),
                           &subs_)
                  .ok());

  std::atomic<bool> renewed{false};
  std::thread flooder([&] {
    const std::vector<uint8_t> payload(8, 0x11);
    for (int i = 0; !renewed.load() && i < 10'000'000; ++i) {
      (void)(*sender)->Publish("FLOOD_" + std::to_string(::getpid()) + "_" + std::to_string(i), payload);
      if (i % 256 == 0) std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  const auto guard = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (bus.renewals() == 0 && std::chrono::steady_clock::now() < guard) {
    ASSERT_TRUE(bus.HandleFor(milliseconds(20)).ok());
  }
  renewed = true;
  flooder.join();
  ASSERT_GE(bus.renewals(), 1) << "120 s of new channel names and no renewal: " << drops.Summary();
  EXPECT_GE(drops.Get(common::DropCounters::kOtherChannels, "channel_name_flood"), 1) << drops.Summary();

  // the subscription made before the renewal still receives
  const std::vector<uint8_t> hello = {'h', 'i'};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (received.empty() && std::chrono::steady_clock::now() < deadline) {
    ASSERT_TRUE((*sender)->Publish(channel, hello).ok());
    ASSERT_TRUE(bus.HandleFor(milliseconds(100)).ok());
  }
  ASSERT_FALSE(received.empty()) << "nothing on " << channel << " after the renewal";
  EXPECT_EQ(received.back(), "hi");
}

// A bus that hears only its own few channels never renews.
TEST(LcmBusUdpm, HonestTrafficOnFewChannelsNeverRenews) {
  std::vector<common::Subscription> subs_;  // kept to the test's end
  common::DropCounters drops;
  Result<std::unique_ptr<LcmBus>> created = LcmBus::Create("udpm://239.255.76.67:7684?ttl=0", &drops);
  if (!created.ok()) GTEST_SKIP() << "no LCM multicast on this host: " << created.status().message();
  LcmBus& bus = **created;
  int received = 0;
  ASSERT_TRUE(
      common::Keep(bus.SubscribePrefix("TDM_TEST_FEW_", [&](std::string_view, const uint8_t*, size_t) { ++received; }),
                   &subs_)
          .ok());
  const std::vector<uint8_t> payload(8, 0x22);
  for (int i = 0; i < 5000; ++i) {
    ASSERT_TRUE(bus.Publish("TDM_TEST_FEW_" + std::to_string(i % 50), payload).ok());
    if (i % 100 == 0) {
      ASSERT_TRUE(bus.HandleFor(milliseconds(1)).ok());
    }
  }
  for (int idle = 0; idle < 3;) idle = *bus.HandleFor(milliseconds(100)) == 0 ? idle + 1 : 0;
  EXPECT_GT(received, 0);
  EXPECT_EQ(bus.renewals(), 0) << drops.Summary();
}

}  // namespace
}  // namespace tdm::wire
