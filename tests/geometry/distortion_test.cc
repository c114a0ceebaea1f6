#include "ptzmr/geometry/distortion.h"

#include <gtest/gtest.h>

#include <random>

namespace ptzmr {
namespace {

// A typical wide lens (k1 < 0 barrel) and a pincushion with tangential terms.
const LensDistortion kBarrel{-0.28, 0.09, 0.0008, -0.0005, -0.012};
const LensDistortion kPincushion{0.12, -0.02, -0.001, 0.0012, 0.004};

TEST(Distortion, ZeroIsIdentity) {
  const Eigen::Vector2d p(0.3, -0.2);
  EXPECT_EQ(Distort(LensDistortion{}, p), p);
  Eigen::Vector2d u;
  ASSERT_TRUE(Undistort(LensDistortion{}, p, &u));
  EXPECT_EQ(u, p);
}

TEST(Distortion, MatchesOpenCvFormulaAtAKnownPoint) {
  // x=0.5, y=0.25: r²=0.3125, radial = 1 + k1 r² + k2 r⁴ + k3 r⁶ (OpenCV's projectPoints).
  const LensDistortion d{0.1, 0.01, 0.001, 0.002, 0.0001};
  const double r2 = 0.3125, radial = 1 + 0.1 * r2 + 0.01 * r2 * r2 + 0.0001 * r2 * r2 * r2;
  const Eigen::Vector2d got = Distort(d, {0.5, 0.25});
  EXPECT_NEAR(got.x(), 0.5 * radial + 2 * 0.001 * 0.125 + 0.002 * (r2 + 0.5), 1e-15);
  EXPECT_NEAR(got.y(), 0.25 * radial + 0.001 * (r2 + 0.125) + 2 * 0.002 * 0.125, 1e-15);
}

TEST(Distortion, InverseBelowMicroPixelOverTheImage) {
  // 1280 x 720 at f = 900: normalized coordinates up to ±0.71 x ±0.4; 1e-6 px = 1.1e-9 normalized.
  const double f = 900.0;
  for (const LensDistortion& d : {kBarrel, kPincushion}) {
    for (double x = -639.5; x <= 639.5; x += 32.0) {
      for (double y = -359.5; y <= 359.5; y += 24.0) {
        const Eigen::Vector2d distorted(x / f, y / f);
        Eigen::Vector2d u;
        ASSERT_TRUE(Undistort(d, distorted, &u)) << x << "," << y;
        EXPECT_LT(f * (Distort(d, u) - distorted).norm(), 1e-6);
      }
    }
  }
}

TEST(Distortion, JacobianMatchesFiniteDifferences) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  const double h = 1e-7;
  for (int i = 0; i < 200; ++i) {
    const Eigen::Vector2d p(u(rng), u(rng));
    const Eigen::Matrix2d j = DistortJacobian(kBarrel, p);
    for (int k = 0; k < 2; ++k) {
      Eigen::Vector2d dp = Eigen::Vector2d::Zero();
      dp[k] = h;
      const Eigen::Vector2d numeric = (Distort(kBarrel, p + dp) - Distort(kBarrel, p - dp)) / (2 * h);
      EXPECT_LT((j.col(k) - numeric).norm(), 1e-7);
    }
  }
}

}  // namespace
}  // namespace ptzmr
