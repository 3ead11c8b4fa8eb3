#include "common/softplus.h"

#include <cmath>
#include <limits>
#include <vector>

#include <gtest/gtest.h>

namespace tdm::common {
namespace {

TEST(SoftplusTest, MatchesDoublePrecisionAcrossTheRange) {
  std::vector<float> u;
  for (float x = -30.0f; x <= 30.0f; x += 0.0137f) u.push_back(x);  // > 1 chunk, odd tail
  std::vector<float> out = u;
  SoftplusInPlace(out.data(), static_cast<int64_t>(out.size()));
  double worst = 0;
  for (size_t i = 0; i < u.size(); ++i) {
    const double x = u[i];
    const double want = std::max(x, 0.0) + std::log1p(std::exp(-std::fabs(x)));
    worst = std::max(worst, std::fabs(out[i] - want) / want);
  }
  EXPECT_LT(worst, 5e-7);  // a few float ulps
}

TEST(SoftplusTest, SpecialValues) {
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> v = {0.0f, inf, -inf, std::nanf(""), 100.0f, -100.0f};
  SoftplusInPlace(v.data(), static_cast<int64_t>(v.size()));
  EXPECT_NEAR(v[0], std::log(2.0f), 1e-7f);
  EXPECT_EQ(v[1], inf);
  // 0 up to Eigen's vectorised exp, which clamps its input at -88.4 on SSE (e^-88.4 = 3e-39)
  // and underflows to 0 on AVX-512
  EXPECT_GE(v[2], 0.0f);
  EXPECT_LT(v[2], 1e-37f);
  EXPECT_TRUE(std::isnan(v[3]));  // a diverged network stays visible
  EXPECT_EQ(v[4], 100.0f);
  EXPECT_GE(v[5], 0.0f);
  EXPECT_LT(v[5], 1e-37f);  // e^-100 = 4e-44, up to the same clamp
}

}  // namespace
}  // namespace tdm::common
