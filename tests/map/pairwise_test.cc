// Pairwise rotation and focal lengths from SIFT matches of two views rendered from a real panorama
// at known poses, and the candidate-pair test of the view graph.
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/map/pairwise.h"
#include "ptzmr/map/view_graph.h"
#include "ptzmr/synth/view_render.h"
#include "testing/testing.h"

#include <cstdio>
#include <gtest/gtest.h>

namespace ptzmr {
namespace {

const cv::Mat& Panorama() {
  return testing::SharedPanorama("pannellum-examplepano.jpg");
}

const CameraIntrinsics kIntr = CameraIntrinsics::Centered(640, 360);

FeatureSet Features(const PtzPose& pose) {
  return DetectSift(RenderView(Panorama(), pose, kIntr), SiftOptions());
}

// Rotation between the cameras of two poses: ray_in_cam_a = R · ray_in_cam_b.
Eigen::Matrix3d CamAFromCamB(const PtzPose& a, const PtzPose& b) {
  return MountFromCam(a.pan_rad, a.tilt_rad).transpose() * MountFromCam(b.pan_rad, b.tilt_rad);
}

double RotationAngleDeg(const Eigen::Matrix3d& r) {
  return RadToDeg(std::acos(std::clamp((r.trace() - 1.0) / 2.0, -1.0, 1.0)));
}

TEST(EstimatePairwise, RecoversRotationAndFocalsOfOverlappingViews) {
  ASSERT_FALSE(Panorama().empty());
  struct Case {
    PtzPose a, b;
  };
  const Case cases[] = {
      {PtzPose::FromDegrees(10.0, -5.0, 600.0), PtzPose::FromDegrees(30.0, -2.0, 600.0)},  // same zoom
      {PtzPose::FromDegrees(-40.0, -8.0, 560.0), PtzPose::FromDegrees(-25.0, 2.0, 700.0)}, // zoom differs
  };
  for (const Case& c : cases) {
    const FeatureSet fa = Features(c.a), fb = Features(c.b);
    ASSERT_GT(fa.size(), 300u);
    for (const bool with_readings : {true, false}) {
      std::optional<double> ga, gb;
      if (with_readings)
        ga = c.a.focal_px * 1.03, gb = c.b.focal_px * 0.98; // approximate readings
      const PairwiseResult r = EstimatePairwise(fa, fb, kIntr, ga, gb, PairwiseOptions());
      ASSERT_TRUE(r.success) << "readings " << with_readings;
      EXPECT_GT(r.num_inliers, 100);
      EXPECT_GT(r.num_inliers, r.num_putative / 2);
      const Eigen::Matrix3d error = r.cam_a_from_cam_b.transpose() * CamAFromCamB(c.a, c.b);
      std::printf("readings %d: %d/%d inliers, rotation error %.5f deg, focal errors %.4f %% %.4f %%\n",
                  with_readings, r.num_inliers, r.num_putative, RotationAngleDeg(error),
                  100.0 * (r.focal_a_px / c.a.focal_px - 1.0), 100.0 * (r.focal_b_px / c.b.focal_px - 1.0));
      EXPECT_LT(RotationAngleDeg(error), 0.02) << "readings " << with_readings;
      EXPECT_NEAR(r.focal_a_px / c.a.focal_px, 1.0, 0.002) << "readings " << with_readings;
      EXPECT_NEAR(r.focal_b_px / c.b.focal_px, 1.0, 0.002) << "readings " << with_readings;
      // Inliers are true correspondences: their rays agree at the true poses within a few pixels.
      int wrong = 0;
      for (const auto& [ia, ib] : r.inliers) {
        const Eigen::Vector3d ray_a = PixelToRayInMount(fa.Pixel(static_cast<std::size_t>(ia)), c.a, kIntr);
        const Eigen::Vector3d ray_b = PixelToRayInMount(fb.Pixel(static_cast<std::size_t>(ib)), c.b, kIntr);
        if (AngleBetween(ray_a, ray_b) * c.a.focal_px > 4.0)
          ++wrong;
      }
      EXPECT_LT(wrong, r.num_inliers / 50 + 1);
    }
  }
}

TEST(EstimatePairwise, RejectsViewsThatDoNotOverlap) {
  const FeatureSet fa = Features(PtzPose::FromDegrees(0.0, -5.0, 600.0));
  const FeatureSet fb = Features(PtzPose::FromDegrees(150.0, -5.0, 600.0));
  const PairwiseResult r = EstimatePairwise(fa, fb, kIntr, 600.0, 600.0, PairwiseOptions());
  EXPECT_FALSE(r.success);
}

TEST(EstimatePairwise, FeaturelessViewGivesNoPairNotACrash) {
  const cv::Mat white(360, 640, CV_8UC3, cv::Scalar(255, 255, 255));
  const FeatureSet empty = DetectSift(white, SiftOptions());
  EXPECT_TRUE(empty.empty());
  const FeatureSet fa = Features(PtzPose::FromDegrees(0.0, -5.0, 600.0));
  EXPECT_FALSE(EstimatePairwise(fa, empty, kIntr, {}, {}, PairwiseOptions()).success);
  EXPECT_FALSE(EstimatePairwise(empty, empty, kIntr, {}, {}, PairwiseOptions()).success);
}

TEST(CandidatePairs, UsesReadingsWhereGivenAndAllPairsOtherwise) {
  std::vector<ViewFeatures> views(4);
  const double pans[] = {0.0, 40.0, 100.0, -170.0};
  for (std::size_t i = 0; i < 4; ++i) {
    views[i].name = "v" + std::to_string(i);
    views[i].pan_deg = pans[i];
    views[i].tilt_deg = 0.0;
    views[i].focal_px = 600.0; // half-diagonal field of view at f = 600 · (1 − 20 %): 37.4°
  }
  ViewPosesOptions options;
  using Pairs = std::vector<std::pair<int, int>>;
  // Limit 2 · 37.4° + 8° = 82.8°: 0–1 (40°) and 1–2 (60°) may overlap; 0–2 (100°), 2–3 (90°) not.
  EXPECT_EQ(CandidatePairs(views, kIntr, options), (Pairs{{0, 1}, {1, 2}}));
  views[3].pan_deg.reset(); // a view without readings may overlap anything
  EXPECT_EQ(CandidatePairs(views, kIntr, options), (Pairs{{0, 1}, {0, 3}, {1, 2}, {1, 3}, {2, 3}}));
}

} // namespace
} // namespace ptzmr
