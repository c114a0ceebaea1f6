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

// one_zoom: every view at 600 px (a mapping sweep), else 560–665 px; view `scaled_view` (if ≥ 0) has its
// true focal times `focal_scale`.
SyntheticRig MakeRig(double noise_px, double outlier_fraction, const LensDistortion& lens, double roll_rad,
                     unsigned seed, bool one_zoom = false, int scaled_view = -1, double focal_scale = 1.0) {
  SyntheticRig rig;
  rig.intr.distortion = lens;
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, noise_px);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  for (int row = 0; row < 2; ++row) {
    for (int col = 0; col < 6; ++col) {
      rig.truth.push_back(PtzPose::FromDegrees(-60.0 + 24.0 * col + 3.0 * row, -5.0 + 18.0 * row,
                                               one_zoom ? 600.0 : 560.0 + 15.0 * col + 30.0 * row));
    }
  }
  if (scaled_view >= 0)
    rig.truth[static_cast<std::size_t>(scaled_view)].focal_px *= focal_scale;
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

TEST(FocalPriorCost, AnalyticJacobianMatchesFiniteDifferences) {
  const FocalPriorCost cost(std::log(600.0), 5e-4, 0.3);
  std::vector<double> view = {0.4, -0.1, std::log(603.0)};
  const double* params[1] = {view.data()};
  double jac[3], residual = 0.0;
  double* jac_ptr[1] = {jac};
  ASSERT_TRUE(cost.Evaluate(params, &residual, jac_ptr));
  EXPECT_NEAR(residual, 0.3 * std::log(603.0 / 600.0) / 5e-4, 1e-9);
  for (std::size_t c = 0; c < 3; ++c) {
    const double h = 1e-6;
    double plus = 0.0, minus = 0.0;
    view[c] += h;
    ASSERT_TRUE(cost.Evaluate(params, &plus, nullptr));
    view[c] -= 2.0 * h;
    ASSERT_TRUE(cost.Evaluate(params, &minus, nullptr));
    view[c] += h;
    EXPECT_NEAR(jac[c], (plus - minus) / (2.0 * h), 1e-6 * (1.0 + std::abs(jac[c]))) << "col " << c;
  }
}

// A sweep at one zoom (12 views at 600 px with thousands of matches, 0.1 px noise) plus one extra
// view that overlaps the rest only along its left edge, with `num_weak_matches` scene points matched
// less precisely (0.3 px: little texture, as a sky view over a ridge).
struct SweepWithWeakView {
  SyntheticRig rig;
  int weak = 12;
  std::vector<PtzPose> initial;
  std::vector<std::optional<double>> focal_readings;
};

SweepWithWeakView MakeSweepWithWeakView(const PtzPose& weak_truth, int num_weak_matches, unsigned seed,
                                        int scaled_view = -1, double focal_scale = 1.0) {
  SweepWithWeakView sweep;
  sweep.rig = MakeRig(0.1, 0.0, {}, 0.0, seed, true, scaled_view, focal_scale);
  SyntheticRig& rig = sweep.rig;
  rig.truth.push_back(weak_truth);
  std::mt19937 rng(seed + 100);
  std::normal_distribution<double> noise(0.0, 0.3), reading_noise(0.0, 0.03), angle_noise(0.0, DegToRad(0.3));
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  auto project = [&](int v, const Eigen::Vector3d& ray) {
    const PtzPose& pose = rig.truth[static_cast<std::size_t>(v)];
    return ProjectRayInMount(ray, pose, rig.intr);
  };
  int points = 0;
  for (int attempt = 0; attempt < 100000 && points < num_weak_matches; ++attempt) {
    const Eigen::Vector3d ray =
        DirectionFromRayAngles({DegToRad(60.0 + 40.0 * unit(rng)), DegToRad(-30.0 + 50.0 * unit(rng))});
    const Projection in_weak = project(sweep.weak, ray);
    if (!in_weak.in_image)
      continue;
    bool matched = false;
    for (int v = 0; v < sweep.weak; ++v) {
      const Projection other = project(v, ray);
      if (!other.in_image)
        continue;
      rig.matches.push_back({sweep.weak, v, in_weak.pixel + Eigen::Vector2d(noise(rng), noise(rng)),
                             other.pixel + Eigen::Vector2d(noise(rng), noise(rng))});
      matched = true;
    }
    points += matched ? 1 : 0;
  }
  // Start as the map builder does: focal lengths from the readings (3 % noise), angles 0.3° off.
  for (std::size_t v = 0; v < rig.truth.size(); ++v) {
    PtzPose start = rig.truth[v];
    const double reading = rig.truth[v].focal_px * std::exp(reading_noise(rng));
    sweep.focal_readings.push_back(reading);
    start.focal_px = reading;
    if (v != 0) { // view 0 holds the pan gauge: errors are plain differences to the truth
      start.pan_rad += angle_noise(rng);
      start.tilt_rad += angle_noise(rng);
    }
    sweep.initial.push_back(start);
  }
  return sweep;
}

BundleReport AdjustSweep(const SweepWithWeakView& sweep, bool focal_prior) {
  BundleOptions options;
  options.focal_prior = focal_prior;
  return BundleAdjust(sweep.initial, sweep.rig.intr, sweep.rig.matches, options, {}, 0.0,
                      sweep.focal_readings);
}

// The weak view (8 points along its left edge) has its focal weakly fixed, and its error leaks into
// pan and tilt; the prior from the sweep pulls it in. Over 8 seeds: its focal error falls by more than
// half in each, its angle error (pan and tilt, which the 8 points' own noise also moves) by a fifth
// in RMS; the strong views follow the correction (through the weak view's matches) by < 2 % of it.
TEST(BundleAdjust, FocalPriorPullsInAWeakView) {
  double sum_sq_with = 0.0, sum_sq_without = 0.0;
  for (const unsigned seed : {11u, 12u, 13u, 14u, 15u, 16u, 17u, 18u}) {
    const SweepWithWeakView sweep = MakeSweepWithWeakView(PtzPose::FromDegrees(110.0, -5.0, 600.0), 8, seed);
    const BundleReport with = AdjustSweep(sweep, true), without = AdjustSweep(sweep, false);
    ASSERT_TRUE(with.success && without.success) << with.message << " / " << without.message;
    const std::size_t w = static_cast<std::size_t>(sweep.weak);
    // A reading 3 % off may fall outside 3× the spread that 13 views estimate: such a view gets none.
    EXPECT_GE(with.num_focal_priors, 10) << "seed " << seed;
    ASSERT_TRUE(with.has_focal_prior[w]) << "seed " << seed;
    EXPECT_EQ(without.num_focal_priors, 0);
    const PtzPose& truth = sweep.rig.truth[w];
    const double focal_with = std::abs(with.poses[w].focal_px / truth.focal_px - 1.0);
    const double focal_without = std::abs(without.poses[w].focal_px / truth.focal_px - 1.0);
    const double angle_with = std::hypot(RadToDeg(with.poses[w].pan_rad - truth.pan_rad),
                                         RadToDeg(with.poses[w].tilt_rad - truth.tilt_rad));
    const double angle_without = std::hypot(RadToDeg(without.poses[w].pan_rad - truth.pan_rad),
                                            RadToDeg(without.poses[w].tilt_rad - truth.tilt_rad));
    sum_sq_with += angle_with * angle_with;
    sum_sq_without += angle_without * angle_without;
    const double weak_shift = std::abs(std::log(with.poses[w].focal_px / without.poses[w].focal_px));
    double strong_shift = 0.0;
    for (std::size_t v = 0; v < w; ++v)
      strong_shift =
          std::max(strong_shift, std::abs(std::log(with.poses[v].focal_px / without.poses[v].focal_px)));
    std::printf(
        "seed %u: weak view focal error %.4f %% -> %.4f %%, angle error %.5f -> %.5f deg, strong views "
        "moved <= %.2g (prior %.3f px, sigma %.2g, w %.3f px)\n",
        seed, 100.0 * focal_without, 100.0 * focal_with, angle_without, angle_with, strong_shift,
        with.focal_prior_px, with.focal_prior_sigma, with.focal_prior_weight_px);
    EXPECT_LT(focal_with, 0.5 * focal_without) << "seed " << seed;
    EXPECT_LT(strong_shift, 0.02 * weak_shift) << "seed " << seed;
  }
  EXPECT_LT(std::sqrt(sum_sq_with), 0.8 * std::sqrt(sum_sq_without));
}

// Well-matched views (thousands of matches each) stay where their matches put them, including one whose
// true focal is 0.3 % off the prior's centre (6 σ of the prior's floor: a view at a slightly other zoom
// step). The matches fix the views' focal ratios tightly; their common scale (tied to the angles
// through the sweep's overlaps) less so, and the one pulling prior moves all views together by about
// 1 % of its offset (measured 3e-5).
TEST(BundleAdjust, FocalPriorLeavesWellMatchedViews) {
  const std::size_t off = 3; // a strong view in the first row, not view 0 (the pan gauge)
  const SweepWithWeakView sweep =
      MakeSweepWithWeakView(PtzPose::FromDegrees(110.0, -5.0, 600.0), 0, 41, static_cast<int>(off), 1.003);
  const BundleReport with = AdjustSweep(sweep, true), without = AdjustSweep(sweep, false);
  ASSERT_TRUE(with.success && without.success);
  EXPECT_GE(with.num_focal_priors, 10); // the view without matches is not adjusted
  ASSERT_TRUE(with.has_focal_prior[off]);
  // The prior's centre is the median of the views' focal lengths: at the other views' 600 px.
  EXPECT_NEAR(with.focal_prior_px / 600.0, 1.0, 3e-4);
  std::printf("view %zu: true %.3f px, with the prior %.4f px, without %.4f px (prior %.3f px, sigma %.2g)\n",
              off, sweep.rig.truth[off].focal_px, with.poses[off].focal_px, without.poses[off].focal_px,
              with.focal_prior_px, with.focal_prior_sigma);
  const auto ratio_to_view0 = [](const BundleReport& r, std::size_t v) {
    return r.poses[v].focal_px / r.poses[0].focal_px;
  };
  for (std::size_t v = 0; v < 12; ++v) {
    // The prior's shift: 1e-4 is a thirtieth of the offset (a prior that pulled the view a thirtieth
    // of the way fails), above the common shift measured.
    EXPECT_LT(std::abs(with.poses[v].focal_px / without.poses[v].focal_px - 1.0), 1e-4) << "view " << v;
    // Of the focal ratios, which the matches fix: 1e-5, a 300th of the offset (measured ≤ 5e-6).
    EXPECT_LT(std::abs(ratio_to_view0(with, v) / ratio_to_view0(without, v) - 1.0), 1e-5) << "view " << v;
    // Against the truth: 3e-4, a tenth of the offset, above the matches' own error (0.1 px noise).
    EXPECT_LT(std::abs(with.poses[v].focal_px / sweep.rig.truth[v].focal_px - 1.0), 3e-4) << "view " << v;
  }
}

// A view whose reading says 1.5× zoom is not of the sweep's zoom: no prior, so its focal is the
// matches' alone (the same as without the prior, up to the strong views' negligible shifts).
TEST(BundleAdjust, FocalPriorSkipsAViewAtAnotherZoom) {
  const SweepWithWeakView sweep = MakeSweepWithWeakView(PtzPose::FromDegrees(95.0, -5.0, 900.0), 40, 21);
  const BundleReport with = AdjustSweep(sweep, true), without = AdjustSweep(sweep, false);
  ASSERT_TRUE(with.success && without.success);
  const std::size_t w = static_cast<std::size_t>(sweep.weak);
  ASSERT_EQ(with.has_focal_prior.size(), w + 1);
  EXPECT_FALSE(with.has_focal_prior[w]);
  EXPECT_EQ(with.num_focal_priors, 12);
  EXPECT_NEAR(with.focal_prior_px, 600.0, 0.3);
  EXPECT_NEAR(with.poses[w].focal_px / without.poses[w].focal_px, 1.0, 1e-5);
  EXPECT_NEAR(with.poses[w].focal_px / 900.0, 1.0, 0.01);
}

// Without focal readings (or with the prior off) there is no prior: nothing tells which views share
// the sweep's zoom.
TEST(BundleAdjust, NoFocalPriorWithoutReadings) {
  const SweepWithWeakView sweep = MakeSweepWithWeakView(PtzPose::FromDegrees(110.0, -5.0, 600.0), 15, 31);
  BundleOptions options;
  const BundleReport report = BundleAdjust(sweep.initial, sweep.rig.intr, sweep.rig.matches, options);
  ASSERT_TRUE(report.success);
  EXPECT_EQ(report.num_focal_priors, 0);
  std::vector<std::optional<double>> wrong_size(3, 600.0);
  EXPECT_THROW(BundleAdjust(sweep.initial, sweep.rig.intr, sweep.rig.matches, options, {}, 0.0, wrong_size),
               Error);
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
  BundleOptions bad_prior;
  bad_prior.min_focal_prior_sigma = 0.0;
  EXPECT_THROW(bad_prior.Check(), Error);
}

} // namespace
} // namespace ptzmr
