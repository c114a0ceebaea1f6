#include "ptzmr/geometry/equirect.h"

#include <gtest/gtest.h>

#include <random>

#include "ptzmr/geometry/angles.h"

namespace ptzmr {
namespace {

TEST(Equirect, CentreAndEdges) {
  const EquirectMapping m(4096, 2048);
  // Pan 0, tilt 0 is the centre of the image: between pixels 2047 and 2048, rows 1023 and 1024.
  Eigen::Vector2d p = m.PixelFromAngles({0.0, 0.0});
  EXPECT_DOUBLE_EQ(p.x(), 2047.5);
  EXPECT_DOUBLE_EQ(p.y(), 1023.5);
  // Pan ±180° lies on the left and right edges (-0.5 and W - 0.5), the same meridian.
  EXPECT_DOUBLE_EQ(m.PixelFromAngles({-kPi, 0.0}).x(), -0.5);
  EXPECT_DOUBLE_EQ(m.PixelFromAngles({kPi, 0.0}).x(), 4095.5);
  // Poles on the top and bottom edges.
  EXPECT_DOUBLE_EQ(m.PixelFromAngles({0.3, kPi / 2}).y(), -0.5);
  EXPECT_DOUBLE_EQ(m.PixelFromAngles({0.3, -kPi / 2}).y(), 2047.5);
  // The ray straight back (pan 180°) maps to the right edge; atan2 gives +pi for it.
  EXPECT_DOUBLE_EQ(m.PixelFromRay({0.0, 0.0, -1.0}).x(), 4095.5);
  // Straight up (−Y) is the top edge.
  EXPECT_DOUBLE_EQ(m.PixelFromRay({0.0, -1.0, 0.0}).y(), -0.5);
  EXPECT_NEAR(m.PixelsPerRadian(), 4096 / (2 * kPi), 1e-12);
}

TEST(Equirect, PixelRayPixelRoundTrip) {
  const EquirectMapping m(4096, 2048);
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> col(-0.49, 4095.49), row(-0.49, 2047.49);
  for (int i = 0; i < 10000; ++i) {
    const Eigen::Vector2d p(col(rng), row(rng));
    EXPECT_LT((m.PixelFromRay(m.RayFromPixel(p)) - p).norm(), 1e-9);
  }
}

TEST(Equirect, ColumnsAreDegreesOfPan) {
  const EquirectMapping m(3600, 1800);  // 10 px per degree
  const Eigen::Vector2d a = m.PixelFromAngles({DegToRad(10.0), DegToRad(-20.0)});
  EXPECT_NEAR(a.x(), 1800.0 + 100.0 - 0.5, 1e-9);
  EXPECT_NEAR(a.y(), 900.0 + 200.0 - 0.5, 1e-9);
}

}  // namespace
}  // namespace ptzmr
