// DropCounters stay bounded whatever the channel names: a flood of random names counts under
// one "other channels" key per reason once kMaxKeys keys exist, and no drop is lost.
#include "common/drop_counters.h"

#include <string>

#include <gtest/gtest.h>

namespace tdm::common {
namespace {

TEST(DropCounters, RandomChannelNamesCannotGrowTheCounters) {
  DropCounters drops;
  drops.Count("TDM_TRANSITIONS", "dims", "honest key first");
  for (int i = 0; i < 20000; ++i) drops.Count("TDM_STATS_flood" + std::to_string(i), "auth_bad_tag", "forged");
  const auto entries = drops.Snapshot();
  EXPECT_LE(entries.size(), DropCounters::kMaxKeys + 1);
  EXPECT_EQ(drops.Total(), 20001) << "every drop is still counted";
  EXPECT_EQ(drops.Get("TDM_TRANSITIONS", "dims"), 1);
  EXPECT_EQ(drops.Get(DropCounters::kOtherChannels, "auth_bad_tag"), 20000 - (DropCounters::kMaxKeys - 1));
  // a key named before the cap keeps counting by name
  drops.Count("TDM_TRANSITIONS", "dims", "again");
  EXPECT_EQ(drops.Get("TDM_TRANSITIONS", "dims"), 2);
}

}  // namespace
}  // namespace tdm::common
