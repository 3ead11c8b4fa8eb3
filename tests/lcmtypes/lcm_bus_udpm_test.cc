// LcmBus over real UDP multicast on loopback (ttl=0: packets never leave the host).
// Needs a multicast route; without one the test is skipped with the command that adds
// it (CI adds it: `ip route add 224.0.0.0/4 dev lo`).

#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <string>
#include <vector>

#include "common/drop_counters.h"
#include "lcmtypes/lcm_bus.h"

namespace tdm::wire {
namespace {

using std::chrono::milliseconds;

TEST(LcmBusUdpm, Loopback_SmallAndChunkSizedMessagesArrive) {
  common::DropCounters drops;
  // LCM's group on a port of its own: other tests' traffic on 7667 cannot fill this socket
  Result<std::unique_ptr<LcmBus>> created = LcmBus::Create("udpm://239.255.76.67:7670?ttl=0", &drops);
  if (!created.ok()) GTEST_SKIP() << "no LCM multicast on this host: " << created.status().message();
  LcmBus& bus = **created;
  EXPECT_NE(bus.url().find("recv_buf_size=8388608"), std::string::npos) << bus.url();

  // a channel of our own, so concurrent runs on the same group do not cross
  const std::string channel = "TDM_TEST_UDPM_" + std::to_string(::getpid());
  std::vector<std::vector<uint8_t>> received;
  ASSERT_TRUE(bus.Subscribe(channel, [&](std::string_view, const uint8_t* data,
                                         size_t size) { received.emplace_back(data, data + size); })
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

}  // namespace
}  // namespace tdm::wire
