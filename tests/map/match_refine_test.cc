// Match refinement by patch alignment (match_refine.h): exact sub-pixel correspondences between
// rendered views of known poses, rejection of flat patches, and the common tilt bias that SIFT's
// keypoint positions give the view poses of exact renders of the built-in scene (+0.016–0.025° in
// every view before the refinement), which must stay gone.
#include "ptzmr/features/sift.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/map/match_refine.h"
#include "ptzmr/map/view_graph.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/util/error.h"

#include <algorithm>
#include <cstdio>
#include <gtest/gtest.h>
#include <random>

namespace ptzmr {
namespace {

const cv::Mat& Scene() {
  static const cv::Mat scene = MakeBuiltinPanorama(4096, 1);
  return scene;
}

RotationPairModel TrueGeometry(const PtzPose& a, const PtzPose& b) {
  return {MountFromCam(a.pan_rad, a.tilt_rad).transpose() * MountFromCam(b.pan_rad, b.tilt_rad), a.focal_px,
          b.focal_px};
}

// Views 12° apart in pan and 3° in tilt, 6 % apart in zoom: points far off both centres, where the
// perspective stretches the image most.
TEST(MatchRefine, RecoversExactCorrespondences) {
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(320, 240);
  const PtzPose a = PtzPose::FromDegrees(0.0, -12.0, 300.0), b = PtzPose::FromDegrees(12.0, -15.0, 318.0);
  const cv::Mat image_a = RefinementImage(RenderView(Scene(), a, intrinsics));
  const cv::Mat image_b = RefinementImage(RenderView(Scene(), b, intrinsics));
  const RotationPairModel geometry = TrueGeometry(a, b);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> offset(-0.8, 0.8);
  int refined = 0, tried = 0;
  double worst = 0.0;
  std::vector<double> errors;
  for (int y = 20; y < 220; y += 12) {
    for (int x = 170; x < 300; x += 12) {
      const Eigen::Vector2d pa(x, y);
      const Projection truth = ProjectRayInMount(PixelToRayInMount(pa, a, intrinsics), b, intrinsics);
      if (!truth.in_front || truth.pixel.x() < 15 || truth.pixel.x() > 305 || truth.pixel.y() < 15 ||
          truth.pixel.y() > 225) {
        continue;
      }
      ++tried;
      const Eigen::Vector2d start = truth.pixel + Eigen::Vector2d(offset(rng), offset(rng));
      const RefinedMatch r = RefineMatch(image_a, image_b, intrinsics, geometry, pa, start, {});
      if (!r.success)
        continue;
      ++refined;
      EXPECT_EQ(r.pixel_a, pa);
      worst = std::max(worst, (r.pixel_b - truth.pixel).norm());
      errors.push_back((r.pixel_b - truth.pixel).norm());
    }
  }
  std::sort(errors.begin(), errors.end());
  ASSERT_GT(tried, 30);
  ASSERT_GT(refined, tried / 2);
  const double median = errors[errors.size() / 2], p80 = errors[errors.size() * 4 / 5];
  std::printf("refined %d of %d grid points, error median %.4f, 80th percentile %.4f, max %.4f px\n", refined,
              tried, median, p80, worst);
  // The start was up to 1.1 px off (median 0.6); patches on a grid, not at keypoints, include weak
  // corners whose error along the stronger edge stays larger.
  EXPECT_LT(median, 0.06);
  EXPECT_LT(p80, 0.15);
}

TEST(MatchRefine, RejectsFlatPatchesAndDistortedLenses) {
  CameraIntrinsics intrinsics = CameraIntrinsics::Centered(160, 120);
  const cv::Mat flat(120, 160, CV_32FC3, cv::Scalar(128.0, 0.0, 0.0));
  const RotationPairModel identity;
  EXPECT_FALSE(RefineMatch(flat, flat, intrinsics, identity, {80, 60}, {80, 60}, {}).success);
  const PtzPose a = PtzPose::FromDegrees(0.0, -12.0, 150.0);
  const cv::Mat textured = RefinementImage(RenderView(Scene(), a, intrinsics));
  RotationPairModel same{Eigen::Matrix3d::Identity(), 150.0, 150.0};
  intrinsics.distortion.k1 = -0.1;
  EXPECT_FALSE(RefineMatch(textured, textured, intrinsics, same, {80, 90}, {80, 90}, {}).success);
  intrinsics.distortion.k1 = 0.0;
  EXPECT_FALSE(RefineMatch(textured, textured, intrinsics, same, {2, 2}, {2, 2}, {}).success) << "border";
  MatchRefineOptions bad;
  bad.half_size = 1;
  EXPECT_THROW(bad.Check(), Error);
}

// Exact renders (no noise, no occluders, exact readings) of the built-in scene: SIFT's keypoint
// positions alone gave every view +0.016–0.025° of tilt and −0.1 % of focal length (measured with
// this very set-up); with the refinement the common tilt error is below 0.004° and the focal below
// 0.03 %.
TEST(MatchRefine, NoCommonTiltBiasOnExactViews) {
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(640, 360);
  std::vector<PtzPose> truth;
  for (const double tilt : {-20.0, -5.0}) {
    for (const double pan : {-30.0, -10.0, 10.0, 30.0})
      truth.push_back(PtzPose::FromDegrees(pan, tilt, pan > 0.0 ? 630.0 : 600.0));
  }
  SiftDetector detector(SiftOptions{});
  ViewRenderOptions render;
  render.supersample = 1;
  std::vector<ViewFeatures> views;
  for (std::size_t v = 0; v < truth.size(); ++v) {
    const cv::Mat image = RenderView(Scene(), truth[v], intrinsics, render);
    views.push_back({"v" + std::to_string(v), detector.Detect(image), RadToDeg(truth[v].pan_rad),
                     RadToDeg(truth[v].tilt_rad), truth[v].focal_px, RefinementImage(image)});
  }
  const ViewPosesReport report = EstimateViewPoses(views, intrinsics, ViewPosesOptions{});
  ASSERT_TRUE(report.success);
  EXPECT_EQ(report.num_refined_pairs, report.num_verified_pairs);
  double tilt_sum = 0.0, focal_sum = 0.0;
  for (std::size_t v = 0; v < truth.size(); ++v) {
    ASSERT_TRUE(report.kept[v]);
    tilt_sum += RadToDeg(report.poses[v].tilt_rad - truth[v].tilt_rad);
    focal_sum += report.poses[v].focal_px / truth[v].focal_px - 1.0;
  }
  const double n = static_cast<double>(truth.size());
  std::printf("mean tilt error %.5f deg, mean focal error %.4f %%, %d refined matches\n", tilt_sum / n,
              100.0 * focal_sum / n, report.num_refined_matches);
  EXPECT_LT(std::abs(tilt_sum / n), 0.004);
  EXPECT_LT(std::abs(focal_sum / n), 0.0003);
}

} // namespace
} // namespace ptzmr
