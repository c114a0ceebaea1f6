#include "ptzmr/geometry/angles.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace ptzmr {
namespace {

TEST(Angles, WrapDegIsHalfOpenAtMinus180) {
  EXPECT_DOUBLE_EQ(WrapDeg(180.0), 180.0);
  EXPECT_DOUBLE_EQ(WrapDeg(-180.0), 180.0);
  EXPECT_DOUBLE_EQ(WrapDeg(540.0), 180.0);
  EXPECT_DOUBLE_EQ(WrapDeg(-190.0), 170.0);
  EXPECT_DOUBLE_EQ(WrapDeg(359.5), -0.5);
  EXPECT_DOUBLE_EQ(WrapDeg(0.0), 0.0);
}

TEST(Angles, WrapRadMatchesWrapDeg) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-2000.0, 2000.0);
  for (int i = 0; i < 1000; ++i) {
    const double deg = u(rng);
    EXPECT_NEAR(RadToDeg(WrapRad(DegToRad(deg))), WrapDeg(deg), 1e-9);
    EXPECT_GT(WrapDeg(deg), -180.0);
    EXPECT_LE(WrapDeg(deg), 180.0);
  }
  EXPECT_DOUBLE_EQ(WrapRad(-kPi), kPi);
}

TEST(Angles, AngleBetweenIsAccurateForTinyAngles) {
  const Eigen::Vector3d a(0, 0, 1);
  for (double angle : {1e-12, 1e-8, 1e-4, 0.5, 2.0, 3.1}) {
    const Eigen::Vector3d b(std::sin(angle), 0, std::cos(angle));
    EXPECT_NEAR(AngleBetween(a, 5.0 * b), angle, 1e-15 + 1e-12 * angle);
  }
}

}  // namespace
}  // namespace ptzmr
