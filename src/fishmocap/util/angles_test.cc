#include "fishmocap/util/angles.h"

#include <gtest/gtest.h>

#include <cmath>

namespace fishmocap {
namespace {

TEST(Angles, PiIsTheNearestDouble) { EXPECT_EQ(kPi, std::acos(-1.0)); }

TEST(Angles, KnownValues) {
  EXPECT_EQ(Radians(180.0), std::acos(-1.0));
  EXPECT_EQ(Radians(-180.0), -kPi);
  EXPECT_EQ(Radians(90.0), kPi / 2);
  EXPECT_EQ(Radians(360.0), 2 * kPi);
  EXPECT_EQ(Radians(0.0), 0.0);
  EXPECT_EQ(Degrees(std::acos(-1.0)), 180.0);
  EXPECT_EQ(Degrees(kPi / 2), 90.0);
  EXPECT_EQ(Degrees(kPi / 4), 45.0);
  EXPECT_EQ(Degrees(0.0), 0.0);
}

TEST(Angles, UsableInConstantExpressions) {
  static_assert(Radians(180.0) == kPi);
  static_assert(Degrees(kPi) == 180.0);
}

// The factor is rounded once: the helpers compute x * (kPi / 180.0) and
// x * (180.0 / kPi), which for 3 degrees differs from 3 * kPi / 180 in the
// last bit.
TEST(Angles, RoundTheFactorOnce) {
  EXPECT_EQ(Radians(3.0), 3.0 * (kPi / 180.0));
  EXPECT_NE(Radians(3.0), 3.0 * kPi / 180.0);
  EXPECT_EQ(Degrees(0.3), 0.3 * (180.0 / kPi));
}

TEST(Angles, RoundTripsToWithinRounding) {
  for (int degrees = -720; degrees <= 720; ++degrees) {
    EXPECT_DOUBLE_EQ(Degrees(Radians(degrees)), degrees) << degrees;
  }
  for (double radians = -7.0; radians <= 7.0; radians += 0.001) {
    EXPECT_DOUBLE_EQ(Radians(Degrees(radians)), radians) << radians;
  }
}

}  // namespace
}  // namespace fishmocap
