// LcmBus over LCM's in-process provider (memq://): raw publish/subscribe, exact channel
// matching, bounded queues, handler exceptions counted, timeouts.

#include "lcmtypes/lcm_bus.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "common/drop_counters.h"
#include "lcmtypes/channels.h"

namespace tdm::wire {
namespace {

using std::chrono::milliseconds;

std::vector<uint8_t> Bytes(const std::string& s) { return std::vector<uint8_t>(s.begin(), s.end()); }

struct Received {
  std::string channel;
  std::vector<uint8_t> bytes;
};

class LcmBusTest : public ::testing::Test {
 protected:
  void SetUp() override {
    Result<std::unique_ptr<LcmBus>> bus = LcmBus::Create("memq://", &drops_);
    ASSERT_TRUE(bus.ok()) << bus.status().ToString();
    bus_ = std::move(bus).value();
  }
  common::Bus::Handler Recorder() {
    return [this](std::string_view channel, const uint8_t* data, size_t size) {
      received_.push_back(Received{std::string(channel), std::vector<uint8_t>(data, data + size)});
    };
  }
  // handles until `n` messages arrived or a HandleFor times out
  int HandleUntil(size_t n) {
    int total = 0;
    while (received_.size() < n) {
      Result<int> handled = bus_->HandleFor(milliseconds(100));
      EXPECT_TRUE(handled.ok()) << handled.status().ToString();
      if (!handled.ok() || *handled == 0) break;
      total += *handled;
    }
    return total;
  }

  common::DropCounters drops_;
  std::unique_ptr<LcmBus> bus_;
  std::vector<Received> received_;
  std::vector<common::Subscription> subs_;  // the test's subscriptions, kept to its end
};

TEST_F(LcmBusTest, PublishSubscribe_RoundTripsRawBytes) {
  ASSERT_TRUE(common::Keep(bus_->Subscribe(kStatsChannel, Recorder()), &subs_).ok());
  std::vector<uint8_t> payload = {0, 1, 2, 255, 0, 7};
  ASSERT_TRUE(bus_->Publish(kStatsChannel, payload).ok());
  Result<int> handled = bus_->HandleFor(milliseconds(1000));
  ASSERT_TRUE(handled.ok()) << handled.status().ToString();
  EXPECT_EQ(*handled, 1);
  ASSERT_EQ(received_.size(), 1u);
  EXPECT_EQ(received_[0].channel, kStatsChannel);
  EXPECT_EQ(received_[0].bytes, payload);
  EXPECT_EQ(bus_->url(), "memq://");
}

TEST_F(LcmBusTest, EmptyMessage_Delivered) {
  ASSERT_TRUE(common::Keep(bus_->Subscribe(kControlChannel, Recorder()), &subs_).ok());
  ASSERT_TRUE(bus_->Publish(kControlChannel, {}).ok());
  EXPECT_EQ(HandleUntil(1), 1);
  ASSERT_EQ(received_.size(), 1u);
  EXPECT_TRUE(received_[0].bytes.empty());
}

TEST_F(LcmBusTest, Subscribe_MatchesTheExactChannelOnly) {
  ASSERT_TRUE(common::Keep(bus_->Subscribe("TDM_STATS", Recorder()), &subs_).ok());
  ASSERT_TRUE(common::Keep(bus_->Subscribe("A.B", Recorder()), &subs_).ok());  // '.' is literal, not a regex
  ASSERT_TRUE(common::Keep(bus_->Subscribe("RUN+1_X", Recorder()), &subs_).ok());
  for (const char* other : {"TDM_STATSX", "XTDM_STATS", "TDM_STAT", "tdm_stats", "AxB", "A.BB", "RUNN1_X"}) {
    ASSERT_TRUE(bus_->Publish(other, Bytes(other)).ok()) << other;
  }
  Result<int> handled = bus_->HandleFor(milliseconds(20));
  ASSERT_TRUE(handled.ok());
  EXPECT_EQ(received_.size(), 0u);
  for (const char* mine : {"TDM_STATS", "A.B", "RUN+1_X"}) ASSERT_TRUE(bus_->Publish(mine, Bytes(mine)).ok());
  HandleUntil(3);
  ASSERT_EQ(received_.size(), 3u);
  EXPECT_EQ(received_[0].channel, "TDM_STATS");
  EXPECT_EQ(received_[1].channel, "A.B");
  EXPECT_EQ(received_[2].channel, "RUN+1_X");
  EXPECT_EQ(received_[2].bytes, Bytes("RUN+1_X"));
}

TEST_F(LcmBusTest, TwoSubscribersOnOneChannel_BothCalled) {
  int second = 0;
  ASSERT_TRUE(common::Keep(bus_->Subscribe(kWeightsChannel, Recorder()), &subs_).ok());
  ASSERT_TRUE(common::Keep(
                  bus_->Subscribe(kWeightsChannel, [&](std::string_view, const uint8_t*, size_t) { ++second; }), &subs_)
                  .ok());
  ASSERT_TRUE(bus_->Publish(kWeightsChannel, Bytes("w")).ok());
  EXPECT_EQ(HandleUntil(1), 1);  // one message, two handlers
  EXPECT_EQ(received_.size(), 1u);
  EXPECT_EQ(second, 1);
}

// a prefix is matched as text, not as a regex: "A.B" does not match "AxB_1"
TEST_F(LcmBusTest, SubscribePrefix_MatchesEveryChannelStartingWithIt) {
  ASSERT_TRUE(common::Keep(bus_->SubscribePrefix("TDM_STATS_", Recorder()), &subs_).ok());
  ASSERT_TRUE(common::Keep(bus_->SubscribePrefix("A.B", Recorder()), &subs_).ok());
  for (const char* c : {"TDM_STATS_learner", "TDM_STATS_actor_0", "TDM_STATS", "XTDM_STATS_a", "A.B_1", "AxB_1"}) {
    ASSERT_TRUE(bus_->Publish(c, Bytes(c)).ok());
  }
  EXPECT_EQ(HandleUntil(3), 3);
  ASSERT_EQ(received_.size(), 3u);
  EXPECT_EQ(received_[0].channel, "TDM_STATS_learner");
  EXPECT_EQ(received_[1].channel, "TDM_STATS_actor_0");
  EXPECT_EQ(received_[2].channel, "A.B_1");
}

// LCM's default queue is 30 messages per subscription; ours holds 16384
TEST_F(LcmBusTest, TenThousandMessagesBeforeHandling_AllArriveInOrder) {
  constexpr int kMessages = 10000;
  ASSERT_TRUE(common::Keep(bus_->Subscribe(kTransitionsChannel, Recorder()), &subs_).ok());
  for (int i = 0; i < kMessages; ++i) ASSERT_TRUE(bus_->Publish(kTransitionsChannel, Bytes(std::to_string(i))).ok());
  EXPECT_EQ(HandleUntil(kMessages), kMessages);
  ASSERT_EQ(received_.size(), static_cast<size_t>(kMessages));
  for (int i = 0; i < kMessages; ++i) ASSERT_EQ(received_[i].bytes, Bytes(std::to_string(i))) << i;
  EXPECT_EQ(drops_.Total(), 0);
}

// one HandleFor call handles at most 4096 messages, so a node gets its turn between drains
TEST_F(LcmBusTest, AFloodIsDrainedInSlices) {
  constexpr int kMessages = 10000;
  ASSERT_TRUE(common::Keep(bus_->Subscribe(kTransitionsChannel, Recorder()), &subs_).ok());
  for (int i = 0; i < kMessages; ++i) ASSERT_TRUE(bus_->Publish(kTransitionsChannel, Bytes(std::to_string(i))).ok());
  std::vector<int> slices;
  for (;;) {
    auto handled = bus_->HandleFor(std::chrono::milliseconds(slices.empty() ? 100 : 0));
    ASSERT_TRUE(handled.ok());
    if (*handled == 0) break;
    slices.push_back(*handled);
  }
  EXPECT_EQ(slices, (std::vector<int>{4096, 4096, 1808}));
  ASSERT_EQ(received_.size(), static_cast<size_t>(kMessages));
}

// over udpm a subscription holds at most 16384 waiting messages (memq:// has no receive
// queue to bound): a flood sent before the node handles anything leaves at most that many
TEST(LcmBusUdpm, AFloodBeforeHandlingIsHeldBounded) {
  std::vector<common::Subscription> subs_;  // kept to the test's end
  if (system("ip route get 239.255.76.67 > /dev/null 2>&1") != 0) {
    GTEST_SKIP() << "no route for multicast; add one with: sudo ip route add 224.0.0.0/4 dev lo";
  }
  common::DropCounters drops;
  auto bus = LcmBus::Create("udpm://239.255.76.67:7681?ttl=0", &drops);
  ASSERT_TRUE(bus.ok()) << bus.status().ToString();
  int received = 0;
  ASSERT_TRUE(
      common::Keep((*bus)->Subscribe("FLOOD", [&](std::string_view, const uint8_t*, size_t) { ++received; }), &subs_)
          .ok());
  constexpr int kMessages = 30000;
  const std::vector<uint8_t> bytes(16, 0x5a);
  for (int i = 0; i < kMessages; ++i) ASSERT_TRUE((*bus)->Publish("FLOOD", bytes).ok());
  // LCM's receive thread empties the socket into the queue meanwhile (the kernel holds a few
  // thousand such datagrams at most); 2 s leaves it time even on a loaded machine
  std::this_thread::sleep_for(std::chrono::seconds(2));
  for (int idle = 0; idle < 3;) {
    auto handled = (*bus)->HandleFor(std::chrono::milliseconds(50));
    ASSERT_TRUE(handled.ok());
    idle = *handled == 0 ? idle + 1 : 0;
  }
  RecordProperty("udpm_flood_received", received);
  EXPECT_GT(received, 0);
  EXPECT_LE(received, 16384 + 1);  // and the one LCM's receive thread is handing over
}

TEST_F(LcmBusTest, ThrowingHandler_CountedAndNextMessageDelivered) {
  int calls = 0;
  ASSERT_TRUE(common::Keep(bus_->Subscribe(kPlanRequestChannel,
                                           [&](std::string_view, const uint8_t* data, size_t size) {
                                             ++calls;
                                             if (size > 0 && data[0] == 'x') throw std::runtime_error("bad request");
                                             if (size > 0 && data[0] == 'y') throw 42;
                                           }),
                           &subs_)
                  .ok());
  ASSERT_TRUE(common::Keep(bus_->Subscribe(kPlanRequestChannel, Recorder()), &subs_).ok());
  for (const char* m : {"x", "ok1", "y", "ok2"}) ASSERT_TRUE(bus_->Publish(kPlanRequestChannel, Bytes(m)).ok());
  EXPECT_EQ(HandleUntil(4), 4);
  EXPECT_EQ(calls, 4);
  // the other handler of the same channel still saw every message
  ASSERT_EQ(received_.size(), 4u);
  EXPECT_EQ(received_[3].bytes, Bytes("ok2"));
  EXPECT_EQ(drops_.Get(kPlanRequestChannel, "handler_exception"), 2);
}

// What waits for the handlers is bounded in bytes: 100 one-MB messages published before any
// HandleFor leave 64 MB queued (the rest dropped and counted as queue_full), delivered in order.
TEST_F(LcmBusTest, AFloodOfBigMessagesIsBoundedInBytes) {
  int count = 0;
  size_t max_first_byte = 0;
  ASSERT_TRUE(common::Keep(bus_->Subscribe(kTransitionsChannel,
                                           [&](std::string_view, const uint8_t* data, size_t size) {
                                             EXPECT_EQ(size, size_t{1} << 20);
                                             EXPECT_EQ(data[0], count % 256) << "in order";
                                             max_first_byte = std::max<size_t>(max_first_byte, data[0]);
                                             ++count;
                                           }),
                           &subs_)
                  .ok());
  for (int i = 0; i < 100; ++i) {
    std::vector<uint8_t> big(size_t{1} << 20, static_cast<uint8_t>(i));
    ASSERT_TRUE(bus_->Publish(kTransitionsChannel, big).ok());
  }
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(bus_->HandleFor(milliseconds(1)).ok());
  EXPECT_EQ(count, 64);
  EXPECT_EQ(drops_.Get(kTransitionsChannel, "queue_full"), 36) << drops_.Summary();
  // and the bus goes on
  ASSERT_TRUE(bus_->Publish(kTransitionsChannel, std::vector<uint8_t>(size_t{1} << 20, 64)).ok());
  ASSERT_TRUE(bus_->HandleFor(milliseconds(100)).ok());
  EXPECT_EQ(count, 65);
}

// A Subscription ends its handler: cancelled (or destroyed), it is called no more, other
// subscriptions of the channel go on, and one that outlives its bus does nothing.
TEST_F(LcmBusTest, ASubscriptionEndsWhenCancelledOrDestroyed) {
  int first = 0, second = 0;
  auto a = bus_->Subscribe(kStatsChannel, [&](std::string_view, const uint8_t*, size_t) { ++first; });
  auto b = bus_->Subscribe(kStatsChannel, [&](std::string_view, const uint8_t*, size_t) { ++second; });
  ASSERT_TRUE(a.ok() && b.ok());
  ASSERT_TRUE(bus_->Publish(kStatsChannel, Bytes("1")).ok());
  ASSERT_TRUE(bus_->HandleFor(milliseconds(100)).ok());
  EXPECT_EQ(first, 1);
  EXPECT_EQ(second, 1);
  a->Cancel();
  ASSERT_TRUE(bus_->Publish(kStatsChannel, Bytes("2")).ok());
  ASSERT_TRUE(bus_->HandleFor(milliseconds(100)).ok());
  EXPECT_EQ(first, 1) << "cancelled";
  EXPECT_EQ(second, 2);
  { common::Subscription gone = std::move(b).value(); }
  ASSERT_TRUE(bus_->Publish(kStatsChannel, Bytes("3")).ok());
  EXPECT_EQ(*bus_->HandleFor(milliseconds(20)), 0) << "nobody subscribes any more";
  EXPECT_EQ(second, 2) << "destroyed";
  // a message already queued when its subscription goes is not handed to it
  auto c = bus_->Subscribe(kStatsChannel, [&](std::string_view, const uint8_t*, size_t) { ++first; });
  ASSERT_TRUE(c.ok());
  ASSERT_TRUE(bus_->Publish(kStatsChannel, Bytes("4")).ok());
  c->Cancel();
  ASSERT_TRUE(bus_->HandleFor(milliseconds(20)).ok());
  EXPECT_EQ(first, 1);
  // outliving the bus
  auto d = bus_->Subscribe(kStatsChannel, Recorder());
  ASSERT_TRUE(d.ok());
  bus_.reset();
  d->Cancel();  // nothing to do, and no crash
}

TEST_F(LcmBusTest, NothingPending_HandleForTimesOutWithZero) {
  ASSERT_TRUE(common::Keep(bus_->Subscribe(kStatsChannel, Recorder()), &subs_).ok());
  const auto start = std::chrono::steady_clock::now();
  Result<int> handled = bus_->HandleFor(milliseconds(30));
  const auto elapsed = std::chrono::steady_clock::now() - start;
  ASSERT_TRUE(handled.ok()) << handled.status().ToString();
  EXPECT_EQ(*handled, 0);
  EXPECT_GE(elapsed, milliseconds(25));
  // a zero timeout returns at once
  handled = bus_->HandleFor(milliseconds(0));
  ASSERT_TRUE(handled.ok());
  EXPECT_EQ(*handled, 0);
  handled = bus_->HandleFor(milliseconds(-5));
  ASSERT_TRUE(handled.ok());
  EXPECT_EQ(*handled, 0);
}

TEST_F(LcmBusTest, ZeroTimeout_DrainsEverythingPending) {
  ASSERT_TRUE(common::Keep(bus_->Subscribe(kStatsChannel, Recorder()), &subs_).ok());
  for (int i = 0; i < 50; ++i) ASSERT_TRUE(bus_->Publish(kStatsChannel, Bytes("s")).ok());
  Result<int> handled = bus_->HandleFor(milliseconds(0));
  ASSERT_TRUE(handled.ok());
  EXPECT_EQ(*handled, 50);
}

TEST_F(LcmBusTest, BadChannelNames_InvalidArgument) {
  const std::string too_long(64, 'A');
  for (const std::string& bad : {std::string(""), too_long, std::string("HAS SPACE"), std::string("TAB\t")}) {
    EXPECT_EQ(bus_->Publish(bad, Bytes("x")).code(), StatusCode::kInvalidArgument) << "'" << bad << "'";
    EXPECT_EQ(bus_->Subscribe(bad, Recorder()).status().code(), StatusCode::kInvalidArgument) << "'" << bad << "'";
  }
  EXPECT_EQ(bus_->Subscribe(kStatsChannel, nullptr).status().code(), StatusCode::kInvalidArgument);
  // the bus still works
  ASSERT_TRUE(common::Keep(bus_->Subscribe(std::string(63, 'B'), Recorder()), &subs_).ok());
  ASSERT_TRUE(bus_->Publish(std::string(63, 'B'), Bytes("x")).ok());
  EXPECT_EQ(HandleUntil(1), 1);
}

TEST(LcmBus, UnknownProvider_Unavailable) {
  common::DropCounters drops;
  Result<std::unique_ptr<LcmBus>> bus = LcmBus::Create("bogus://nowhere", &drops);
  ASSERT_FALSE(bus.ok());
  EXPECT_EQ(bus.status().code(), StatusCode::kUnavailable);
  EXPECT_NE(bus.status().message().find("bogus://nowhere"), std::string::npos) << bus.status().message();
}

// tests run with LCM_DEFAULT_URL=memq:// (tests/CMakeLists.txt), as Drake's do
TEST(LcmBus, EmptyUrl_UsesLcmDefaultUrl) {
  common::DropCounters drops;
  Result<std::unique_ptr<LcmBus>> bus = LcmBus::Create("", &drops);
  ASSERT_TRUE(bus.ok()) << bus.status().ToString();
  const char* env = std::getenv("LCM_DEFAULT_URL");
  if (env != nullptr && std::string(env) == "memq://") {
    EXPECT_EQ((*bus)->url(), "memq://");
  }
}

TEST(WithReceiveBuffer, AddsRecvBufSizeToUdpmOnly) {
  EXPECT_EQ(WithReceiveBuffer("udpm://239.255.76.67:7667"), "udpm://239.255.76.67:7667?recv_buf_size=8388608");
  EXPECT_EQ(WithReceiveBuffer("udpm://239.255.76.67:7667?ttl=0"),
            "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=8388608");
  EXPECT_EQ(WithReceiveBuffer("udpm://239.255.76.67:7667?ttl=1", 1 << 20),
            "udpm://239.255.76.67:7667?ttl=1&recv_buf_size=1048576");
  EXPECT_EQ(WithReceiveBuffer("udpm://239.255.76.67:7667?"), "udpm://239.255.76.67:7667?recv_buf_size=8388608");
  EXPECT_EQ(WithReceiveBuffer("udpm://239.255.76.67:7667?recv_buf_size=100"),
            "udpm://239.255.76.67:7667?recv_buf_size=100");
  EXPECT_EQ(WithReceiveBuffer("memq://"), "memq://");
  EXPECT_EQ(WithReceiveBuffer("file:///tmp/log?mode=r"), "file:///tmp/log?mode=r");
  EXPECT_EQ(WithReceiveBuffer(""), "");
}

}  // namespace
}  // namespace tdm::wire
