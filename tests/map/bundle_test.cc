// Bundle adjustment of a rotating camera on synthetic correspondences with exact truth: rays from
// known poses projected to pixels, Gaussian noise, outliers; analytic Jacobians against numeric ones.
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/map/bundle.h"
#include "ptzmr/util/error.h"

#include <cstdio>
#include <gtest/gtest.h>
#include <random>

namespace ptzmr {
namespace {

// Central differences of the residual with respect to every parameter, against the analytic Jacobian.
TEST(RayMatchCost, AnalyticJacobiansMatchFiniteDifferences) {
  CameraIntrinsics intr = CameraIntrinsics::Centered(640, 360);
  intr.distortion.p1 = 1e-4; // p1, p2 stay fixed but must enter the Jacobians correctly
  intr.distortion.p2 = -5e-5;
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> px(0.0, 639.0), py(0.0, 359.0), ang(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const RayMatchCost cost({px(rng), py(rng)}, {px(rng), py(rng)}, intr);
    std::vector<std::vector<double>> blocks = {
        {ang(rng) * 3.0, ang(rng) * 1.2, std::log(550.0 + 700.0 * std::abs(ang(rng)))},
        {ang(rng) * 3.0, ang(rng) * 1.2, std::log(550.0 + 700.0 * std::abs(ang(rng)))},
        {0.08 * ang(rng), 0.03 * ang(rng)},
        {0.05 * ang(rng)}};
    std::vector<double*> params = {blocks[0].data(), blocks[1].data(), blocks[2].data(), blocks[3].data()};
    std::vector<std::vector<double>> jac = {std::vector<double>(9), std::vector<double>(9),
                                            std::vector<double>(6), std::vector<double>(3)};
    double* jac_ptr[4] = {jac[0].data(), jac[1].data(), jac[2].data(), jac[3].data()};
    double residual[3];
    ASSERT_TRUE(cost.Evaluate(params.data(), residual, jac_ptr));
    for (std::size_t b = 0; b < blocks.size(); ++b) {
      const std::size_t size = blocks[b].size();
      for (std::size_t c = 0; c < size; ++c) {
        const double h = 1e-6;
        double plus[3], minus[3];
        blocks[b][c] += h;
        ASSERT_TRUE(cost.Evaluate(params.data(), plus, nullptr));
        blocks[b][c] -= 2.0 * h;
        ASSERT_TRUE(cost.Evaluate(params.data(), minus, nullptr));
        blocks[b][c] += h;
        for (std::size_t r = 0; r < 3; ++r) {
          const double numeric = (plus[r] - minus[r]) / (2.0 * h);
          EXPECT_NEAR(jac[b][r * size + c], numeric, 1e-6 * (1.0 + std::abs(numeric)))
              << "trial " << trial << " block " << b << " row " << r << " col " << c;
        }
      }
    }
  }
}

// Views of a camera at f ≈ 600 px over two rows; scene rays seen by several views.
struct SyntheticRig {
  CameraIntrinsics intr = CameraIntrinsics::Centered(640, 360);
  std::vector<PtzPose> truth;
  std::vector<RayMatch> matches;
  int num_outliers = 0;
};

SyntheticRig MakeRig(double noise_px, double outlier_fraction, const LensDistortion& lens, double roll_rad,
                     unsigned seed) {
  SyntheticRig rig;
  rig.intr.distortion = lens;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int row = 0; row < 2; ++row) {
    for (int col = 0; col < 6; ++col) {
      rig.truth.push_back(PtzPose::FromDegrees(-60.0 + 24.0 * col + 3.0 * row, -5.0 + 18.0 * row,
                                               560.0 + 15.0 * col + 30.0 * row));
    }
  }
  const Eigen::Matrix3d cam_from_rolled = RotationZ(roll_rad);
  const int num_points = 8000;
  for (int p = 0; p < num_points; ++p) {
    const RayAngles angles{DegToRad(-100.0 + 200.0 * unit(rng)), DegToRad(-35.0 + 65.0 * unit(rng))};
    const Eigen::Vector3d ray = DirectionFromRayAngles(angles);
    std::vector<std::pair<int, Eigen::Vector2d>> seen;
    for (int v = 0; v < static_cast<int>(rig.truth.size()); ++v) {
      // The camera is rolled about its optical axis: mount_from_cam = R_y R_x R_z(roll).
      const Eigen::Vector3d in_rolled = cam_from_rolled.transpose() *
                                        MountFromCam(rig.truth[static_cast<std::size_t>(v)].pan_rad,
                                                     rig.truth[static_cast<std::size_t>(v)].tilt_rad)
                                            .transpose() *
                                        ray;
      const Projection proj =
          ProjectRayInMount(MountFromCam(rig.truth[static_cast<std::size_t>(v)].pan_rad,
                                         rig.truth[static_cast<std::size_t>(v)].tilt_rad) *
                                in_rolled,
                            rig.truth[static_cast<std::size_t>(v)], rig.intr);
      if (proj.in_image)
        seen.push_back({v, proj.pixel + Eigen::Vector2d(noise(rng), noise(rng))});
    }
    for (std::size_t a = 0; a < seen.size(); ++a) {
      for (std::size_t b = a + 1; b < seen.size(); ++b) {
        RayMatch m{seen[a].first, seen[b].first, seen[a].second, seen[b].second};
        if (unit(rng) < outlier_fraction) {
          m.pixel_b = {639.0 * unit(rng), 359.0 * unit(rng)};
          ++rig.num_outliers;
        }
        rig.matches.push_back(m);
      }
    }
  }
  return rig;
}

void CheckRecovery(double noise_px, double angle_tol_deg, double focal_tol) {
  const SyntheticRig rig = MakeRig(noise_px, 0.1, {}, 0.0, 1);
  ASSERT_GT(rig.matches.size(), 2000u);
  std::mt19937 rng(3);
  std::normal_distribution<double> angle_noise(0.0, DegToRad(0.7)), focal_noise(0.0, 0.03);
  std::vector<PtzPose> initial = rig.truth;
  std::vector<std::optional<double>> readings;
  for (PtzPose& p : initial) {
    p.pan_rad += angle_noise(rng);
    p.tilt_rad += angle_noise(rng);
    p.focal_px *= 1.0 + focal_noise(rng);
    readings.push_back(RadToDeg(p.pan_rad));
  }
  BundleOptions options;
  const BundleReport report = BundleAdjust(initial, rig.intr, rig.matches, options, readings);
  ASSERT_TRUE(report.success) << report.message;
  if (noise_px > 0.0)
    std::printf("rms %g -> %g median %g inliers %d/%zu outliers %d iterations %d rounds %d %s\n",
                report.initial_rms_px, report.final_rms_px, report.final_median_px, report.num_inliers,
                rig.matches.size(), rig.num_outliers, report.iterations, report.rounds,
                report.message.c_str());
  EXPECT_LT(report.final_median_px, 2.0 * noise_px + 1e-9);
  // Outliers removed (a few may survive by chance when the random pixel lands near the true one).
  EXPECT_NEAR(static_cast<double>(rig.matches.size() - static_cast<std::size_t>(report.num_inliers)),
              static_cast<double>(rig.num_outliers), 0.02 * rig.num_outliers);
  // Aligned errors (CONVENTIONS §6): remove the median pan offset.
  std::vector<double> pan_diff;
  for (std::size_t v = 0; v < rig.truth.size(); ++v)
    pan_diff.push_back(report.poses[v].pan_rad - rig.truth[v].pan_rad);
  std::vector<double> sorted = pan_diff;
  std::nth_element(sorted.begin(), sorted.begin() + 6, sorted.end());
  const double offset = sorted[6];
  for (std::size_t v = 0; v < rig.truth.size(); ++v) {
    EXPECT_LT(std::abs(RadToDeg(pan_diff[v] - offset)), angle_tol_deg) << "view " << v;
    EXPECT_LT(std::abs(RadToDeg(report.poses[v].tilt_rad - rig.truth[v].tilt_rad)), angle_tol_deg)
        << "view " << v;
    EXPECT_LT(std::abs(report.poses[v].focal_px / rig.truth[v].focal_px - 1.0), focal_tol) << "view " << v;
  }
  // The gauge follows the readings: their noise (0.7° per view) averages to well under a degree.
  EXPECT_LT(std::abs(RadToDeg(offset)), 0.7);
}

// Exact correspondences (plus 10 % outliers): the optimum is the truth.
TEST(BundleAdjust, RecoversExactPosesDespiteOutliers) {
  CheckRecovery(0.0, 1e-7, 1e-9);
}

// 0.3 px noise on ~10 000 correspondences: errors at the statistical level of that noise.
TEST(BundleAdjust, RecoversPosesFromNoisyMatchesWithOutliers) {
  CheckRecovery(0.3, 0.012, 6e-4);
}

TEST(BundleAdjust, RecoversSharedDistortionAndRoll) {
  LensDistortion lens;
  lens.k1 = -0.08;
  lens.k2 = 0.02;
  const double roll = DegToRad(0.8);
  const SyntheticRig rig = MakeRig(0.1, 0.0, lens, roll, 2);
  std::vector<PtzPose> initial = rig.truth;
  for (PtzPose& p : initial) {
    p.pan_rad += DegToRad(0.3);
    p.focal_px *= 1.01;
  }
  CameraIntrinsics start = rig.intr;
  start.distortion = {};
  BundleOptions options;
  options.refine_distortion = true;
  options.refine_roll = true;
  const BundleReport report = BundleAdjust(initial, start, rig.matches, options);
  ASSERT_TRUE(report.success) << report.message;
  EXPECT_NEAR(report.distortion.k1, lens.k1, 2e-3);
  EXPECT_NEAR(report.distortion.k2, lens.k2, 4e-3);
  EXPECT_NEAR(RadToDeg(report.roll_rad), RadToDeg(roll), 0.01);
  for (std::size_t v = 0; v < rig.truth.size(); ++v) {
    EXPECT_LT(std::abs(RadToDeg(report.poses[v].tilt_rad - rig.truth[v].tilt_rad)), 0.006) << "view " << v;
    EXPECT_LT(std::abs(report.poses[v].focal_px / rig.truth[v].focal_px - 1.0), 5e-4) << "view " << v;
  }
  // Without the distortion and roll terms the fit is visibly worse.
  const BundleReport plain = BundleAdjust(initial, start, rig.matches, BundleOptions());
  EXPECT_GT(plain.final_rms_px, 3.0 * report.final_rms_px);
}

TEST(BundleAdjust, GaugeFollowsReadings) {
  const SyntheticRig rig = MakeRig(0.0, 0.0, {}, 0.0, 4);
  std::vector<std::optional<double>> readings;
  for (const PtzPose& p : rig.truth)
    readings.push_back(p.pan_deg() + 2.0); // camera's pan 0 is 2° off
  std::vector<PtzPose> initial = rig.truth;
  for (PtzPose& p : initial)
    p.pan_rad += DegToRad(-5.0);
  const BundleReport report = BundleAdjust(initial, rig.intr, rig.matches, BundleOptions(), readings);
  ASSERT_TRUE(report.success);
  for (std::size_t v = 0; v < rig.truth.size(); ++v) {
    EXPECT_NEAR(report.poses[v].pan_deg(), rig.truth[v].pan_deg() + 2.0, 1e-7);
  }
}

TEST(BundleAdjust, RejectsBadInput) {
  const CameraIntrinsics intr = CameraIntrinsics::Centered(640, 360);
  std::vector<PtzPose> poses(2, PtzPose{0.0, 0.0, 500.0});
  std::vector<RayMatch> matches = {RayMatch{0, 2, Eigen::Vector2d(1, 2), Eigen::Vector2d(3, 4)}};
  EXPECT_THROW(BundleAdjust(poses, intr, matches, BundleOptions()), Error);
  matches = {RayMatch{1, 1, Eigen::Vector2d(1, 2), Eigen::Vector2d(3, 4)}};
  EXPECT_THROW(BundleAdjust(poses, intr, matches, BundleOptions()), Error);
  BundleOptions bad;
  bad.rounds = 0;
  EXPECT_THROW(bad.Check(), Error);
}

} // namespace
} // namespace ptzmr
