#include "ptzmr/geometry/camera.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"

namespace ptzmr {
namespace {

TEST(Camera, PrincipalPointLooksAlongTheOpticalAxis) {
  const CameraIntrinsics intr = CameraIntrinsics::Centered(1280, 720);
  EXPECT_DOUBLE_EQ(intr.cx, 639.5);
  EXPECT_DOUBLE_EQ(intr.cy, 359.5);
  const PtzPose pose = PtzPose::FromDegrees(30.0, -20.0, 1000.0);
  const RayAngles a = RayAnglesFromDirection(PixelToRayInMount({639.5, 359.5}, pose, intr));
  EXPECT_NEAR(RadToDeg(a.pan_rad), 30.0, 1e-12);
  EXPECT_NEAR(RadToDeg(a.tilt_rad), -20.0, 1e-12);
}

TEST(Camera, KnownValuesOffCentre) {
  // At pan = tilt = 0 a pixel f to the right of the centre is 45° right; f above is 45° up.
  const CameraIntrinsics intr = CameraIntrinsics::Centered(2001, 2001);
  const PtzPose pose = PtzPose::FromDegrees(0, 0, 1000.0);
  RayAngles a = RayAnglesFromDirection(PixelToRayInMount({2000.0, 1000.0}, pose, intr));
  EXPECT_NEAR(RadToDeg(a.pan_rad), 45.0, 1e-12);
  EXPECT_NEAR(RadToDeg(a.tilt_rad), 0.0, 1e-12);
  a = RayAnglesFromDirection(PixelToRayInMount({1000.0, 0.0}, pose, intr));
  EXPECT_NEAR(RadToDeg(a.pan_rad), 0.0, 1e-12);
  EXPECT_NEAR(RadToDeg(a.tilt_rad), 45.0, 1e-12);
}

TEST(Camera, RayAnglesRoundTrip) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> pan(-kPi, kPi), tilt(-kPi / 2 + 1e-6, kPi / 2 - 1e-6);
  for (int i = 0; i < 1000; ++i) {
    const RayAngles a{pan(rng), tilt(rng)};
    const RayAngles b = RayAnglesFromDirection(DirectionFromRayAngles(a));
    EXPECT_NEAR(WrapRad(b.pan_rad - a.pan_rad), 0.0, 1e-12);
    EXPECT_NEAR(b.tilt_rad, a.tilt_rad, 1e-12);
  }
}

// Pixel -> ray -> pixel over the whole image, every pose range the conventions allow.
TEST(Camera, PixelRayPixelRoundTripBelow1e9Px) {
  const CameraIntrinsics intr = CameraIntrinsics::Centered(1280, 720);
  std::mt19937 rng(5);
  double worst = 0.0;
  for (double pan_deg = -180.0; pan_deg <= 180.0; pan_deg += 45.0) {
    for (double tilt_deg : {-89.0, -60.0, -15.0, 0.0, 30.0, 75.0, 89.0}) {
      for (double focal : {200.0, 900.0, 5000.0, 20000.0}) {
        const PtzPose pose = PtzPose::FromDegrees(pan_deg, tilt_deg, focal);
        for (double y = -0.5; y <= 719.5; y += 719.0 / 9) {
          for (double x = -0.5; x <= 1279.5; x += 1279.0 / 15) {
            const Eigen::Vector3d ray = PixelToRayInMount({x, y}, pose, intr);
            ASSERT_NEAR(ray.norm(), 1.0, 1e-14);
            const Projection p = ProjectRayInMount(ray, pose, intr);
            ASSERT_TRUE(p.in_front);
            worst = std::max(worst, (p.pixel - Eigen::Vector2d(x, y)).norm());
          }
        }
      }
    }
  }
  EXPECT_LT(worst, 1e-9);
}

TEST(Camera, RoundTripWithDistortion) {
  CameraIntrinsics intr = CameraIntrinsics::Centered(1280, 720);
  intr.distortion = {-0.25, 0.07, 0.0005, -0.0003, -0.01};
  const PtzPose pose = PtzPose::FromDegrees(-120.0, 40.0, 900.0);
  for (double y = 0; y < 720; y += 40) {
    for (double x = 0; x < 1280; x += 40) {
      const Projection p = ProjectRayInMount(PixelToRayInMount({x, y}, pose, intr), pose, intr);
      EXPECT_LT((p.pixel - Eigen::Vector2d(x, y)).norm(), 1e-6);
    }
  }
}

TEST(Camera, VisibilityFlags) {
  const CameraIntrinsics intr = CameraIntrinsics::Centered(640, 360);
  const PtzPose pose = PtzPose::FromDegrees(0, 0, 500.0);
  EXPECT_FALSE(ProjectRayInMount({0, 0, -1}, pose, intr).in_front);
  EXPECT_FALSE(ProjectRayInMount({1, 0, 0}, pose, intr).in_front);
  const Projection side = ProjectRayInMount({1, 0, 1}, pose, intr);  // 45°: outside a 65° wide view
  EXPECT_TRUE(side.in_front);
  EXPECT_FALSE(side.in_image);
  EXPECT_TRUE(ProjectRayInMount({0.1, 0.1, 1}, pose, intr).in_image);
}

// The seed paper's r = [θ + atan((x−u)/f), φ + atan((y−v)/f)]: on a row through the centre the exact
// pan is θ + atan(tan a / cos φ) for a pixel a off the axis (a = atan((x − cx)/f)), so the small-angle
// form errs by atan(tan a / cos φ) − a in pan.
TEST(Camera, SmallAngleFormulaErrsByTheExpectedAmount) {
  const CameraIntrinsics intr = CameraIntrinsics::Centered(1280, 720);
  for (double tilt_deg : {0.0, 30.0, 60.0, -70.0}) {
    const PtzPose pose = PtzPose::FromDegrees(10.0, tilt_deg, 640.0);
    for (double dx : {-600.0, -200.0, 100.0, 639.5}) {
      const Eigen::Vector2d px(intr.cx + dx, intr.cy);
      const double a = std::atan(dx / pose.focal_px);
      const RayAngles exact = RayAnglesFromDirection(PixelToRayInMount(px, pose, intr));
      const RayAngles approx = SmallAngleRayAngles(px, pose, intr);
      const double expected_pan_error = std::atan(std::tan(a) / std::cos(pose.tilt_rad)) - a;
      EXPECT_NEAR(WrapRad(exact.pan_rad - approx.pan_rad), expected_pan_error, 1e-12);
      const double expected_tilt =
          std::atan2(std::sin(pose.tilt_rad), std::hypot(std::tan(a), std::cos(pose.tilt_rad)));
      EXPECT_NEAR(exact.tilt_rad, expected_tilt, 1e-12);
    }
  }
  // At tilt 60°, 40° off-centre horizontally: degrees of error.
  const PtzPose pose = PtzPose::FromDegrees(0.0, 60.0, 639.5 / std::tan(DegToRad(40.0)));
  const Eigen::Vector2d edge(1279.0, intr.cy);
  const double err = RadToDeg(std::abs(RayAnglesFromDirection(PixelToRayInMount(edge, pose, intr)).pan_rad -
                                       SmallAngleRayAngles(edge, pose, intr).pan_rad));
  EXPECT_GT(err, 15.0);
  // ...and it is exact at the centre and along the centre column at tilt 0.
  const RayAngles centre = SmallAngleRayAngles({intr.cx, intr.cy}, pose, intr);
  EXPECT_NEAR(centre.pan_rad, pose.pan_rad, 1e-15);
  EXPECT_NEAR(centre.tilt_rad, pose.tilt_rad, 1e-15);
}

}  // namespace
}  // namespace ptzmr
