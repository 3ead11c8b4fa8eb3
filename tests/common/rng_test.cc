#include "common/rng.h"

#include <gtest/gtest.h>

namespace tdm::common {
namespace {

TEST(Rng, SameSeedSameStreamDifferentSeedDifferentStream) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 10; ++i) {
    const double x = a.Uniform();
    EXPECT_EQ(x, b.Uniform());
    EXPECT_NE(x, c.Uniform());
  }
}

TEST(Rng, SaveRestoreContinuesTheSameStream) {
  Rng a(5);
  a.Normal();  // leaves a cached normal inside the distribution
  const std::string state = a.SaveState();
  std::vector<double> expected;
  for (int i = 0; i < 5; ++i) expected.push_back(a.Normal() + a.Uniform());
  Rng b(999);
  ASSERT_TRUE(b.RestoreState(state).ok());
  for (int i = 0; i < 5; ++i) EXPECT_EQ(b.Normal() + b.Uniform(), expected[i]);
}

TEST(Rng, RestoreRejectsGarbageAndKeepsState) {
  Rng a(1), ref(1);
  Status s = a.RestoreState("not a state");
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(a.Uniform(), ref.Uniform());
}

TEST(Rng, UniformIntCoversInclusiveRange) {
  Rng rng(3);
  std::vector<int> counts(4, 0);
  for (int i = 0; i < 4000; ++i) counts[rng.UniformInt(0, 3)]++;
  for (int c : counts) EXPECT_NEAR(c, 1000, 150);  // fixed seed, ~5 sigma
}

}  // namespace
}  // namespace tdm::common
