#include "lcmtypes/typed_subscribe.h"

#include <gtest/gtest.h>

#include "lcmtypes/codec.h"

namespace tdm::wire {
namespace {

const std::string kRun = "run-1";
constexpr char kChannel[] = "TDM_CONTROL";

lcmt_learner_control Control(const std::string& run_id, int64_t budget) {
  lcmt_learner_control m{};
  StampHeader(Identity{run_id, "learner"}, &m);
  m.step_budget = budget;
  m.env_steps_received = 10;
  return m;
}

class TypedSubscribeTest : public ::testing::Test {
 protected:
  void SetUp() override {
    auto subscribed = Subscribe<lcmt_learner_control>(
        &bus_, kChannel, &drops_,
        [](const uint8_t* d, size_t n, std::string* why) { return DecodeLearnerControl(d, n, kRun, why); },
        [this](lcmt_learner_control control) { budgets_.push_back(control.step_budget); });
    ASSERT_TRUE(subscribed.ok()) << subscribed.status().ToString();
    subscription_ = std::move(subscribed).value();
  }
  void Deliver() { ASSERT_TRUE(bus_.HandleFor(std::chrono::milliseconds(0)).ok()); }

  common::InMemoryBus bus_;
  common::DropCounters drops_;
  common::Subscription subscription_;
  std::vector<int64_t> budgets_;
};

TEST_F(TypedSubscribeTest, TheHandlerGetsDecodedMessagesOnly) {
  ASSERT_TRUE(bus_.Publish(kChannel, Encode(Control(kRun, 500))).ok());
  ASSERT_TRUE(bus_.Publish(kChannel, Encode(Control("another-run", 600))).ok());  // valid, not ours
  ASSERT_TRUE(bus_.Publish(kChannel, {1, 2, 3}).ok());                            // not a control at all
  lcmt_learner_control negative = Control(kRun, 700);
  negative.env_steps_received = -5;  // decodes, but a value no learner sends
  ASSERT_TRUE(bus_.Publish(kChannel, Encode(negative)).ok());
  Deliver();
  EXPECT_EQ(budgets_, (std::vector<int64_t>{500}));
  EXPECT_EQ(drops_.Get(kChannel, "run_id"), 1) << drops_.Summary();
  EXPECT_EQ(drops_.Get(kChannel, "decode_failed"), 1) << drops_.Summary();
  EXPECT_EQ(drops_.Total(), 3) << drops_.Summary();
}

// a Subscription that is cancelled (or destroyed) calls its handler no more
TEST_F(TypedSubscribeTest, NothingIsCalledOnceTheSubscriptionIsGone) {
  ASSERT_TRUE(bus_.Publish(kChannel, Encode(Control(kRun, 400))).ok());
  Deliver();
  ASSERT_EQ(budgets_, (std::vector<int64_t>{400}));
  budgets_.clear();
  subscription_.Cancel();
  EXPECT_FALSE(subscription_.active());
  ASSERT_TRUE(bus_.Publish(kChannel, Encode(Control(kRun, 500))).ok());
  Deliver();
  EXPECT_TRUE(budgets_.empty());
  EXPECT_EQ(drops_.Total(), 0);
}

TEST(TypedSubscribe, MissingPartsAreRefused) {
  common::InMemoryBus bus;
  common::DropCounters drops;
  auto subscribed = Subscribe<lcmt_learner_control>(&bus, kChannel, &drops, {}, {});
  EXPECT_EQ(subscribed.status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace tdm::wire
