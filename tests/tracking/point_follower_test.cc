// The point follower's anchors (src/tracking/point_follower.h) on two rendered views with exact truth:
// anchors of a view at pose A, each on a key-ray of its own, followed into a view at pose B (a turn and
// a 3 % zoom) from predictions off by a fraction of a pixel, by a few pixels and by many. A small error
// takes AlignFromProbes' shortcut (the probes' similarity fit moves the other anchors, which are then
// aligned at full resolution only); a large one sends every anchor through every level. Up to 2.5 px
// off, the same points must reach their true projections as well as from the exact prediction.
#include "../../src/tracking/point_follower.h" // tracker internals
#include "ptzmr/geometry/camera.h"
#include "ptzmr/map/keyray_map.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/tracking/tracker.h"

#include <algorithm>
#include <cmath>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace ptzmr::tracking_internal {
namespace {

constexpr int kWidth = 640, kHeight = 360;

struct Views {
  CameraIntrinsics camera = CameraIntrinsics::Centered(kWidth, kHeight);
  PtzPose a = PtzPose::FromDegrees(-4.0, -6.0, 600.0);
  PtzPose b = PtzPose::FromDegrees(-3.4, -5.8, 618.0);
  cv::Mat gray_a, gray_b;
  KeyRayMap map; // one key-ray per anchor, on a grid of view A's pixels
};

const Views& GetViews() {
  static const Views views = [] {
    Views v;
    const cv::Mat panorama = MakeBuiltinPanorama(2048, 7);
    cv::cvtColor(RenderView(panorama, v.a, v.camera), v.gray_a, cv::COLOR_BGR2GRAY);
    cv::cvtColor(RenderView(panorama, v.b, v.camera), v.gray_b, cv::COLOR_BGR2GRAY);
    std::vector<KeyRay> rays;
    for (double y = 40.5; y < kHeight - 40; y += 17.0)
      for (double x = 40.25; x < kWidth - 40; x += 19.0) {
        KeyRay k;
        k.ray_in_mount = PixelToRayInMount({x, y}, v.a, v.camera).cast<float>();
        rays.push_back(k);
      }
    const cv::Mat descriptors = cv::Mat::zeros(static_cast<int>(rays.size()), 128, CV_8U);
    v.map = KeyRayMap(std::move(rays), descriptors, 5.0 * M_PI / 180.0);
    return v;
  }();
  return views;
}

struct Followed {
  Correspondences points;
  std::vector<double> error_px; // |followed − true projection at B|, per point
};

// The anchors (every key-ray's pixel at A) followed into B from `prediction`.
Followed Follow(const PtzPose& prediction) {
  const Views& v = GetViews();
  TrackerOptions options;
  options.max_klt_points = static_cast<int>(v.map.size());
  Correspondences anchors;
  for (std::size_t i = 0; i < v.map.size(); ++i) {
    const Eigen::Vector3d ray = v.map[i].ray_in_mount.cast<double>();
    anchors.Append(ProjectRayInMount(ray, v.a, v.camera).pixel, ray, static_cast<int>(i), 1.0f);
  }
  std::vector<cv::Mat> pyramid;
  BuildKltPyramid(v.gray_a, options, &pyramid, false);
  PointFollower follower(v.map, options);
  follower.SetAnchors(v.gray_a.clone(), std::move(pyramid), anchors, v.a);
  follower.BeginFrame(v.gray_b);
  Followed out;
  follower.Follow(prediction, v.camera, &out.points);
  for (std::size_t i = 0; i < out.points.size(); ++i) {
    const Eigen::Vector2d truth = ProjectRayInMount(out.points.rays[i], v.b, v.camera).pixel;
    out.error_px.push_back((out.points.pixels[i] - truth).norm());
  }
  return out;
}

double Quantile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 1e9
                   : v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

// The prediction B moved by (dpan, dtilt) pixels at B's focal length.
PtzPose Predicted(double dpan_px, double dtilt_px) {
  const PtzPose& b = GetViews().b;
  return {b.pan_rad + dpan_px / b.focal_px, b.tilt_rad + dtilt_px / b.focal_px, b.focal_px};
}

// From the exact prediction the anchors land at their true projections within the aligner's own error on
// a rendered pair (patch_aligner_test). From a prediction 0.3 or 1.2 px off, AlignFromProbes' shortcut
// (level 0, or levels 0 and 1, from the probes' similarity fit) must do as well; from 2.5 px off (beyond
// the shortcut's 2 px) every level runs. The templates are sampled through the PREDICTED homography, so
// a prediction off by δ deforms them by the perspective of a δ turn (1 % of scale at the frame's edge
// for 6 px here): the error grows with δ, whatever the path. (Sampling them again from the pose the
// anchors found, a second pass, brought 20 px to 0.016 px here; but in the RTSP reconnection test under
// load it made a first pass locked on a repeated structure's neighbour a lasting wrong lock: not done.)
TEST(PointFollower, AnchorsReachTheirTrueProjectionsFromGoodAndBadPredictions) {
  const Followed exact = Follow(GetViews().b);
  ASSERT_GE(exact.points.size(), GetViews().map.size() / 3); // the sky's anchors are featureless
  const double median = Quantile(exact.error_px, 0.5), p90 = Quantile(exact.error_px, 0.9);
  std::printf("exact prediction: %zu of %zu followed, error median %.4f p90 %.4f px\n", exact.points.size(),
              GetViews().map.size(), median, p90);
  EXPECT_LT(median, 0.02);
  EXPECT_LT(p90, 0.05);
  for (const double off_px : {0.3, 1.2, 2.5, 6.0, 20.0}) {
    SCOPED_TRACE("prediction off by " + std::to_string(off_px) + " px");
    const Followed f = Follow(Predicted(off_px, -0.4 * off_px));
    const double m = Quantile(f.error_px, 0.5), q = Quantile(f.error_px, 0.9);
    std::printf("off %.1f px: %zu followed, error median %.4f p90 %.4f px\n", off_px, f.points.size(), m, q);
    if (off_px <= 2.5) { // the same points, as well placed
      EXPECT_EQ(f.points.size(), exact.points.size());
      EXPECT_LT(m, median + 0.005 * off_px);
      EXPECT_LT(q, p90 + 0.005 * off_px);
    } else { // followed still, within a tenth of a pixel
      EXPECT_GE(f.points.size(), exact.points.size() * 9 / 10);
      EXPECT_LT(m, 0.1);
    }
  }
}

} // namespace
} // namespace ptzmr::tracking_internal
