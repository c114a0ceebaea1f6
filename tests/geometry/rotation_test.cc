#include "ptzmr/geometry/rotation.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>

#include "ptzmr/geometry/angles.h"

namespace ptzmr {
namespace {

TEST(Rotation, SignsFollowConventions) {
  // Positive pan turns the optical axis right (+X); positive tilt turns it up (−Y).
  const Eigen::Vector3d z(0, 0, 1);
  const Eigen::Vector3d right = MountFromCam(DegToRad(90), 0) * z;
  EXPECT_NEAR((right - Eigen::Vector3d(1, 0, 0)).norm(), 0.0, 1e-15);
  const Eigen::Vector3d up = MountFromCam(0, DegToRad(90)) * z;
  EXPECT_NEAR((up - Eigen::Vector3d(0, -1, 0)).norm(), 0.0, 1e-15);
}

TEST(Rotation, MountFromCamIsRyTimesRx) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> pan(-kPi, kPi), tilt(-kPi / 2, kPi / 2);
  for (int i = 0; i < 100; ++i) {
    const double p = pan(rng), t = tilt(rng);
    const Eigen::Matrix3d r = MountFromCam(p, t);
    EXPECT_LT((r - RotationY(p) * RotationX(t)).norm(), 1e-15);
    EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-14);
    EXPECT_NEAR(r.determinant(), 1.0, 1e-14);
  }
}

TEST(Rotation, DecomposeRecoversPanTiltRoll) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> pan(-kPi, kPi), tilt(-1.5, 1.5), roll(-1.0, 1.0);
  for (int i = 0; i < 1000; ++i) {
    const double p = pan(rng), t = tilt(rng), r = roll(rng);
    const PanTiltRoll d = DecomposePanTiltRoll(RotationY(p) * RotationX(t) * RotationZ(r));
    EXPECT_NEAR(WrapRad(d.pan_rad - p), 0.0, 1e-12);
    EXPECT_NEAR(d.tilt_rad, t, 1e-12);
    EXPECT_NEAR(d.roll_rad, r, 1e-12);
  }
  EXPECT_NEAR(DecomposePanTiltRoll(MountFromCam(0.3, -0.2)).roll_rad, 0.0, 1e-15);
}

}  // namespace
}  // namespace ptzmr
