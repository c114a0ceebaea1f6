// The view graph (stage 2 of the map builder) on small views of a real panorama where it once dropped
// views: 320×180 views of the pannellum panorama's sky over a thin band of dark forest, across the
// ±180° pan wrap (views v015–v017, v032–v034, v049 of a 99-view `ptzmr synth` data set). With Lowe's
// contrast threshold alone SIFT found 19–36 features in the upper row, and its pairs had 13–18 inliers
// against a floor of 20: three of these six views were dropped. With the map builder's SIFT (low-texture
// views detected again, sift.h) and the pairwise floor of 12 every view is kept.
#include "ptzmr/geometry/angles.h"
#include "ptzmr/map/map_builder.h"
#include "ptzmr/map/view_graph.h"
#include "ptzmr/synth/view_render.h"
#include "testing/testing.h"

#include <algorithm>
#include <array>
#include <cstdio>
#include <gtest/gtest.h>

namespace ptzmr {
namespace {

const cv::Mat& Panorama() {
  return testing::SharedPanorama("pannellum-examplepano.jpg");
}

TEST(EstimateViewPoses, KeepsLowTextureViewsOfSkyOverDarkForest) {
  ASSERT_FALSE(Panorama().empty());
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(320, 180);
  // (pan, tilt) of the truth; readings off by up to 0.5° and 3 % as `ptzmr synth` makes them.
  struct View {
    double pan, tilt, reading_dpan, reading_dtilt, reading_focal;
  };
  const View truth[] = {{169.41, 11.98, 0.3, -0.2, 306.0}, {-169.41, 11.98, -0.4, 0.3, 292.0},
                        {-148.24, 11.98, 0.2, 0.4, 309.0}, {169.41, 0.66, -0.3, -0.4, 297.0},
                        {-169.41, 0.66, 0.5, 0.1, 304.0},  {-148.24, 0.66, -0.1, -0.3, 291.0}};
  const MapBuildOptions map_options;
  SiftDetector detector(map_options.sift);
  std::vector<ViewFeatures> views;
  std::vector<PtzPose> poses;
  std::size_t fewest_features = 100000;
  for (const View& v : truth) {
    const PtzPose pose = PtzPose::FromDegrees(v.pan, v.tilt, 300.0);
    const cv::Mat image = RenderView(Panorama(), pose, intrinsics);
    ViewFeatures f{
        "v" + std::to_string(views.size()), detector.Detect(image), WrapDeg(v.pan + v.reading_dpan),
        v.tilt + v.reading_dtilt,           v.reading_focal,        RefinementImage(image)};
    fewest_features = std::min(fewest_features, f.features.size());
    views.push_back(std::move(f));
    poses.push_back(pose);
  }
  // The case stays hard: the upper row has few features even at the low-texture threshold.
  EXPECT_LT(fewest_features, 400u);
  const ViewPosesReport report = EstimateViewPoses(views, intrinsics, map_options.poses);
  ASSERT_TRUE(report.success);
  for (const DroppedView& d : report.dropped)
    ADD_FAILURE() << d.name << " dropped: " << d.reason;
  // Aligned errors (CONVENTIONS §6): one pan offset, the median of the six differences.
  std::array<double, 6> pan_diff{};
  for (std::size_t i = 0; i < pan_diff.size(); ++i)
    pan_diff[i] = WrapDeg(report.poses[i].pan_deg() - poses[i].pan_deg());
  std::array<double, 6> sorted = pan_diff;
  std::sort(sorted.begin(), sorted.end());
  const double offset = 0.5 * (sorted[2] + sorted[3]);
  for (std::size_t i = 0; i < views.size(); ++i) {
    const double pan_error = std::abs(WrapDeg(pan_diff[i] - offset));
    const double tilt_error = std::abs(report.poses[i].tilt_deg() - poses[i].tilt_deg());
    const double focal_error = std::abs(report.poses[i].focal_px / 300.0 - 1.0);
    std::printf("%s: %zu features, pan error %.5f°, tilt error %.5f°, focal error %.4f %%\n",
                views[i].name.c_str(), views[i].features.size(), pan_error, tilt_error, 100.0 * focal_error);
    // Six views of an open 40° × 11° strip: without a closed 360° loop the common scale of focal
    // length and angles is weakly observable (measured: 0.31–0.34 % focal, pan ≤ 0.061°, tilt ≤ 0.046°,
    // the same sign in every view); the targets are asserted on full data sets in
    // map_builder_test. Here: posed, not lost or grossly wrong.
    EXPECT_LT(pan_error, 0.15) << views[i].name;
    EXPECT_LT(tilt_error, 0.15) << views[i].name;
    EXPECT_LT(focal_error, 0.008) << views[i].name;
  }
}

} // namespace
} // namespace ptzmr
