#include "common/status.h"

#include <gtest/gtest.h>

namespace tdm {
namespace {

Result<int> Half(int x) {
  if (x % 2 != 0) return InvalidArgumentError("Half: x is " + std::to_string(x) + ", expected even");
  return x / 2;
}

Result<int> Quarter(int x) {
  TDM_ASSIGN_OR_RETURN(int half, Half(x));
  TDM_ASSIGN_OR_RETURN(int quarter, Half(half));
  return quarter;
}

Status CheckPositive(int x) {
  if (x <= 0) return OutOfRangeError("x is " + std::to_string(x));
  return OkStatus();
}

Status Both(int a, int b) {
  TDM_RETURN_IF_ERROR(CheckPositive(a));
  TDM_RETURN_IF_ERROR(CheckPositive(b));
  return OkStatus();
}

TEST(Status, OkAndErrorsCarryCodeAndMessage) {
  EXPECT_TRUE(OkStatus().ok());
  EXPECT_EQ(OkStatus().ToString(), "OK");
  Status s = DataLossError("gap of 3");
  EXPECT_FALSE(s.ok());
  EXPECT_EQ(s.code(), StatusCode::kDataLoss);
  EXPECT_EQ(s.ToString(), "DATA_LOSS: gap of 3");
}

TEST(Status, MacrosPropagateTheFirstError) {
  EXPECT_EQ(*Quarter(8), 2);
  Result<int> bad = Quarter(6);  // 6 -> 3 -> odd
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().message(), "Half: x is 3, expected even");
  EXPECT_TRUE(Both(1, 2).ok());
  EXPECT_EQ(Both(1, -2).message(), "x is -2");
}

TEST(Status, ResultFromOkStatusIsAnError) {
  Result<int> r{OkStatus()};
  EXPECT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInternal);
}

TEST(StatusDeathTest, ValueOfErrorAborts) {
  Result<int> r = Half(3);
  EXPECT_DEATH({ (void)r.value(); }, "value\\(\\) of an error Result");
}

}  // namespace
}  // namespace tdm
