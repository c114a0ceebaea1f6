// Photometric alignment of low-texture views (photometric_align.h): views of the real panorama's sky
// over the ridge line, rendered at exact truth poses with seeded sensor noise; the prior off by the
// readings' noise of `ptzmr synth` (0.5°, 3 %). And what must stay left out: a white wall and a sky
// that is a pure vertical gradient. The warp's Jacobians against central finite differences.
#include "ptzmr/geometry/angles.h"
#include "ptzmr/io/dataset.h"
#include "ptzmr/map/map_builder.h"
#include "ptzmr/map/match_refine.h"
#include "ptzmr/map/photometric_align.h"
#include "ptzmr/synth/view_render.h"
#include "testing/testing.h"

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <random>

namespace ptzmr {
namespace {

const CameraIntrinsics kCamera = CameraIntrinsics::Centered(320, 180);
constexpr double kFocal = 300.0;
// The sky-and-ridge row of the 99-view set (/tmp/mp/b100 in the task: 5 SIFT features at this pose).
constexpr double kSkyTilt = 23.3, kSkyPan = -146.25;

cv::Mat Noisy(const cv::Mat& image, unsigned seed, double sigma = 1.5) {
  cv::Mat noise(image.size(), CV_32FC3), out;
  cv::theRNG().state = seed;
  cv::randn(noise, 0.0, sigma);
  cv::Mat f;
  image.convertTo(f, CV_32FC3);
  f += noise;
  f.convertTo(out, CV_8UC3);
  return out;
}

cv::Mat Render(double pan_deg, double tilt_deg, unsigned seed, double focal_px = kFocal) {
  const cv::Mat& panorama = testing::SharedPanorama("pannellum-examplepano.jpg");
  return Noisy(RenderView(panorama, PtzPose::FromDegrees(pan_deg, tilt_deg, focal_px), kCamera), seed);
}

// The posed neighbours of the sky view: the row below (60 % overlap as in the data set) and the
// views beside it on that row.
std::vector<PhotometricReference> References() {
  std::vector<PhotometricReference> refs;
  unsigned seed = 10;
  for (const auto& [pan, tilt] :
       {std::pair{kSkyPan, kSkyTilt - 13.2}, std::pair{kSkyPan - 22.5, kSkyTilt - 13.2},
        std::pair{kSkyPan + 22.5, kSkyTilt - 13.2}}) {
    refs.push_back({RefinementImage(Render(pan, tilt, ++seed)), PtzPose::FromDegrees(pan, tilt, kFocal)});
  }
  return refs;
}

TEST(PhotometricAlign, WarpJacobianMatchesFiniteDifferences) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-0.6, 0.6), px(0.0, 320.0), py(0.0, 180.0);
  for (int trial = 0; trial < 20; ++trial) {
    const PtzPose target{angle(rng), 0.5 * angle(rng), 250.0 + 100.0 * std::abs(angle(rng))};
    const PtzPose reference{target.pan_rad + 0.2 * angle(rng), target.tilt_rad + 0.2 * angle(rng), 320.0};
    const Eigen::Vector2d pixel(px(rng), py(rng));
    Eigen::Vector2d u;
    Eigen::Matrix<double, 2, 3> jacobian;
    ASSERT_TRUE(WarpToReference(pixel, target, reference, kCamera, &u, &jacobian));
    // The ray seen by that pixel, for PixelOfRay.
    const Eigen::Vector3d ray = PixelToRayInMount(pixel, target, kCamera);
    Eigen::Vector2d x;
    Eigen::Matrix<double, 2, 3> ray_jacobian;
    ASSERT_TRUE(PixelOfRay(ray, target, kCamera, &x, &ray_jacobian));
    EXPECT_NEAR((x - pixel).norm(), 0.0, 1e-9);
    const double h = 1e-6;
    for (int p = 0; p < 3; ++p) {
      PtzPose plus = target, minus = target;
      if (p == 0)
        plus.pan_rad += h, minus.pan_rad -= h;
      else if (p == 1)
        plus.tilt_rad += h, minus.tilt_rad -= h;
      else
        plus.focal_px *= std::exp(h), minus.focal_px *= std::exp(-h);
      Eigen::Vector2d up, um, xp, xm;
      ASSERT_TRUE(WarpToReference(pixel, plus, reference, kCamera, &up, nullptr));
      ASSERT_TRUE(WarpToReference(pixel, minus, reference, kCamera, &um, nullptr));
      ASSERT_TRUE(PixelOfRay(ray, plus, kCamera, &xp, nullptr));
      ASSERT_TRUE(PixelOfRay(ray, minus, kCamera, &xm, nullptr));
      const Eigen::Vector2d numeric = (up - um) / (2 * h), numeric_ray = (xp - xm) / (2 * h);
      EXPECT_LT((jacobian.col(p) - numeric).norm(), 1e-5 * (1.0 + numeric.norm())) << "param " << p;
      EXPECT_LT((ray_jacobian.col(p) - numeric_ray).norm(), 1e-5 * (1.0 + numeric_ray.norm()))
          << "param " << p;
    }
  }
}

// The sky view (a ridge along its bottom edge, few SIFT features) from a prior off by the readings'
// noise: pan and tilt within 0.01° (0.05 px at f = 300), focal within 0.1 %.
TEST(PhotometricAlign, SkyOverRidgeIsPosedFromANoisyPrior) {
  const std::vector<PhotometricReference> refs = References();
  const cv::Mat target = RefinementImage(Render(kSkyPan, kSkyTilt, 1));
  const PtzPose truth = PtzPose::FromDegrees(kSkyPan, kSkyTilt, kFocal);
  for (const auto& [dpan, dtilt, dfocal] :
       {std::tuple{0.5, -0.4, 0.03}, std::tuple{-0.6, 0.5, -0.03}, std::tuple{0.3, 0.6, 0.02}}) {
    const PtzPose prior = PtzPose::FromDegrees(kSkyPan + dpan, kSkyTilt + dtilt, kFocal * (1.0 + dfocal));
    const PhotometricAlignResult r =
        AlignPhotometric(target, prior, refs, kCamera, PhotometricAlignOptions{});
    ASSERT_TRUE(r.success) << r.reason;
    EXPECT_NEAR(WrapDeg(r.pose.pan_deg() - truth.pan_deg()), 0.0, 0.01);
    EXPECT_NEAR(r.pose.tilt_deg() - truth.tilt_deg(), 0.0, 0.01);
    EXPECT_NEAR(r.pose.focal_px / truth.focal_px - 1.0, 0.0, 1e-3);
    EXPECT_GT(r.correlation, 0.9);
  }
}

TEST(PhotometricAlign, WhiteWallIsLeftOut) {
  const cv::Mat wall(180, 320, CV_8UC3, cv::Scalar(240, 240, 240));
  const PtzPose prior = PtzPose::FromDegrees(kSkyPan, kSkyTilt, kFocal);
  const PhotometricAlignResult r = AlignPhotometric(wall, prior, References(), kCamera, {});
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.reason.find("no texture to align"), std::string::npos) << r.reason;
}

// A clear sky that only darkens upward fixes tilt (and focal) but not pan: left out.
TEST(PhotometricAlign, GradientSkyIsLeftOut) {
  cv::Mat sky(180, 320, CV_8UC3);
  for (int y = 0; y < sky.rows; ++y)
    sky.row(y).setTo(cv::Scalar(200 - 0.3 * y, 150 - 0.2 * y, 120 - 0.1 * y));
  sky = Noisy(sky, 3);
  const PtzPose prior = PtzPose::FromDegrees(kSkyPan, kSkyTilt, kFocal);
  const PhotometricAlignResult r = AlignPhotometric(sky, prior, References(), kCamera, {});
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.reason.find("no texture to align"), std::string::npos) << r.reason;
  // A focal prior fixes focal, never pan: still left out.
  FocalPrior focal_prior;
  focal_prior.active = true, focal_prior.focal_px = kFocal, focal_prior.sigma = 5e-4;
  const PhotometricAlignResult with = AlignPhotometric(sky, prior, References(), kCamera, {}, focal_prior);
  EXPECT_FALSE(with.success);
  EXPECT_NE(with.reason.find("no texture to align"), std::string::npos) << with.reason;
}

TEST(PhotometricAlign, NoReferenceIsLeftOutWithAReason) {
  const PhotometricAlignResult r =
      AlignPhotometric(RefinementImage(Render(kSkyPan, kSkyTilt, 1)),
                       PtzPose::FromDegrees(kSkyPan, kSkyTilt, kFocal), {}, kCamera, {});
  EXPECT_FALSE(r.success);
  EXPECT_NE(r.reason.find("no posed view"), std::string::npos) << r.reason;
}

// The sky over the ridge at pan −168.75° (v000 of the 99-view set): the ridge is a band along the
// bottom edge, so ln f is fixed only weakly (focal scaling there looks like tilt) and its error leaks
// into tilt and pan. With the focal prior the posed views around give (their median focal 0.03 % off
// truth, σ 0.05 % as on that set), the view is posed within 0.005° in pan and tilt from a prior off
// by the readings' noise. Without it the information is too ill-conditioned to accept; accepted all
// the same (thresholds opened), pan or tilt miss by more than 0.008° and focal by more than 0.05 %.
TEST(PhotometricAlign, FocalPriorFixesABottomBandView) {
  constexpr double kPan = -168.75;
  std::vector<PhotometricReference> refs;
  unsigned seed = 10;
  for (const double dpan : {0.0, -22.5, 22.5})
    refs.push_back({RefinementImage(Render(kPan + dpan, kSkyTilt - 13.2, ++seed)),
                    PtzPose::FromDegrees(kPan + dpan, kSkyTilt - 13.2, kFocal)});
  const cv::Mat target = RefinementImage(Render(kPan, kSkyTilt, 1));
  FocalPrior focal_prior;
  focal_prior.active = true, focal_prior.focal_px = kFocal * 1.0003, focal_prior.sigma = 5e-4;
  for (const double dfocal : {0.03, -0.03}) {
    const PtzPose reading = PtzPose::FromDegrees(kPan + 0.4, kSkyTilt - 0.4, kFocal * (1.0 + dfocal));
    const PhotometricAlignResult without = AlignPhotometric(target, reading, refs, kCamera, {});
    EXPECT_FALSE(without.success);
    EXPECT_NE(without.reason.find("no texture to align"), std::string::npos) << without.reason;
    PhotometricAlignOptions open;
    open.min_isotropy = 1e-4, open.max_std_px = 1.0;
    const PhotometricAlignResult loose = AlignPhotometric(target, reading, refs, kCamera, open);
    ASSERT_TRUE(loose.success) << loose.reason;
    EXPECT_GT(
        std::max(std::abs(WrapDeg(loose.pose.pan_deg() - kPan)), std::abs(loose.pose.tilt_deg() - kSkyTilt)),
        0.008);
    EXPECT_GT(std::abs(loose.pose.focal_px / kFocal - 1.0), 5e-4);

    // From the reading's focal (3 % off the prior's), not the prior's: the prior, not the start, fixes f.
    const PhotometricAlignResult with = AlignPhotometric(target, reading, refs, kCamera, {}, focal_prior);
    ASSERT_TRUE(with.success) << with.reason;
    EXPECT_TRUE(with.focal_prior_used);
    EXPECT_NEAR(WrapDeg(with.pose.pan_deg() - kPan), 0.0, 0.005);
    EXPECT_NEAR(with.pose.tilt_deg() - kSkyTilt, 0.0, 0.005);
    EXPECT_NEAR(with.pose.focal_px / kFocal - 1.0, 0.0, 5e-4);
  }
}

// The prior is given only where the view's focal reading agrees with the references' (within 3× the
// readings' noise, estimated from the posed views): a view whose reading says another zoom (1.5×) is
// aligned without it and posed at its own focal length; a view at the sweep's zoom gets it.
TEST(PhotometricAlign, NoFocalPriorForAViewAtAnotherZoom) {
  std::vector<ViewFeatures> views;
  ViewPosesReport poses;
  int index = 0;
  const double reading_errors[] = {0.01, -0.02, 0.03};
  for (const PhotometricReference& r : References()) {
    views.push_back({"ref" + std::to_string(index),
                     {},
                     r.pose.pan_deg(),
                     r.pose.tilt_deg(),
                     kFocal * (1.0 + reading_errors[index]),
                     r.image});
    ++index;
    poses.poses.push_back(r.pose);
    poses.kept.push_back(true);
  }
  constexpr double kZoomed = 1.5 * kFocal, kZoomedTilt = kSkyTilt - 6.0;
  views.push_back({"sky",
                   {},
                   kSkyPan + 0.4,
                   kSkyTilt - 0.3,
                   kFocal * 1.02,
                   RefinementImage(Render(kSkyPan, kSkyTilt, 1))});
  views.push_back({"zoomed",
                   {},
                   kSkyPan - 0.3,
                   kZoomedTilt + 0.4,
                   kZoomed * 1.01,
                   RefinementImage(Render(kSkyPan, kZoomedTilt, 2, kZoomed))});
  for (const int v : {3, 4}) {
    poses.poses.push_back({});
    poses.kept.push_back(false);
    poses.dropped.push_back({v, views[static_cast<std::size_t>(v)].name, "featureless (0 SIFT features)"});
  }
  const PhotometricPosingReport report = PoseLeftOutViews(views, kCamera, {}, &poses);
  ASSERT_EQ(report.posed, 2) << (poses.dropped.empty() ? "" : poses.dropped[0].reason);
  EXPECT_EQ(report.with_focal_prior, 1);
  for (std::size_t k = 0; k < report.posed_views.size(); ++k) {
    const bool sky = report.posed_views[k] == "sky";
    EXPECT_EQ(report.notes[k].find("no focal prior") == std::string::npos, sky) << report.notes[k];
  }
  EXPECT_NEAR(WrapDeg(poses.poses[3].pan_deg() - kSkyPan), 0.0, 0.01);
  EXPECT_NEAR(poses.poses[3].tilt_deg() - kSkyTilt, 0.0, 0.01);
  EXPECT_NEAR(WrapDeg(poses.poses[4].pan_deg() - kSkyPan), 0.0, 0.01);
  EXPECT_NEAR(poses.poses[4].tilt_deg() - kZoomedTilt, 0.0, 0.01);
  EXPECT_NEAR(poses.poses[4].focal_px / kZoomed - 1.0, 0.0, 2e-3);
}

// The map builder's hook: a left-out view with readings becomes kept at the aligned pose and leaves
// the dropped list; a wall keeps its reason with the alignment's appended.
TEST(PhotometricAlign, LeftOutViewsArePosedInTheReport) {
  std::vector<ViewFeatures> views;
  ViewPosesReport poses;
  int index = 0;
  for (const PhotometricReference& r : References()) {
    views.push_back(
        {"ref" + std::to_string(index++), {}, r.pose.pan_deg(), r.pose.tilt_deg(), kFocal, r.image});
    poses.poses.push_back(r.pose);
    poses.kept.push_back(true);
  }
  views.push_back({"sky",
                   {},
                   kSkyPan + 0.4,
                   kSkyTilt - 0.3,
                   kFocal * 1.02,
                   RefinementImage(Render(kSkyPan, kSkyTilt, 1))});
  views.push_back({"wall",
                   {},
                   kSkyPan,
                   kSkyTilt,
                   kFocal,
                   RefinementImage(cv::Mat(180, 320, CV_8UC3, cv::Scalar(240, 240, 240)))});
  for (const int v : {3, 4}) {
    poses.poses.push_back({});
    poses.kept.push_back(false);
    poses.dropped.push_back({v, views[static_cast<std::size_t>(v)].name, "featureless (0 SIFT features)"});
  }
  const PhotometricPosingReport report = PoseLeftOutViews(views, kCamera, {}, &poses);
  EXPECT_EQ(report.attempted, 2);
  ASSERT_EQ(report.posed, 1);
  EXPECT_EQ(report.posed_views[0], "sky");
  EXPECT_TRUE(poses.kept[3]);
  EXPECT_NEAR(WrapDeg(poses.poses[3].pan_deg() - kSkyPan), 0.0, 0.01);
  EXPECT_NEAR(poses.poses[3].tilt_deg() - kSkyTilt, 0.0, 0.01);
  ASSERT_EQ(poses.dropped.size(), 1u);
  EXPECT_EQ(poses.dropped[0].name, "wall");
  EXPECT_EQ(poses.dropped[0].reason.rfind(
                "featureless (0 SIFT features); not posed photometrically: no texture", 0),
            0u)
      << poses.dropped[0].reason;
}

// End to end: BuildMap leaves the sky view out of stage 2 (too few SIFT features to verify a pair)
// and poses it photometrically; it is in the map, counted in the report, and nothing is dropped.
TEST(PhotometricAlign, BuildMapKeepsTheSkyView) {
  testing::TempDir dir;
  std::vector<ViewRow> rows;
  const auto add = [&](const std::string& name, double pan, double tilt, double pan_error, double tilt_error,
                       double focal_error, unsigned seed) {
    cv::imwrite((dir / (name + ".png")).string(), Render(pan, tilt, seed));
    rows.push_back({name, name + ".png", pan + pan_error, tilt + tilt_error, kFocal * (1.0 + focal_error)});
  };
  // The row below as in the 99-view set, readings off by the readings' noise.
  add("below_left", kSkyPan - 21.2, kSkyTilt - 11.3, 0.3, -0.2, 0.02, 21);
  add("below", kSkyPan - 2.0, kSkyTilt - 11.3, -0.2, 0.3, -0.03, 22);
  add("below_right", kSkyPan + 19.2, kSkyTilt - 11.3, 0.1, -0.4, 0.01, 23);
  // A second row, so that stage 2 fixes tilt and focal (one row alone leaves them coupled).
  add("low_left", kSkyPan - 21.2, kSkyTilt - 22.6, -0.1, 0.2, -0.02, 25);
  add("low", kSkyPan - 2.0, kSkyTilt - 22.6, 0.4, 0.1, 0.03, 26);
  add("low_right", kSkyPan + 19.2, kSkyTilt - 22.6, -0.3, -0.3, 0.01, 27);
  add("sky", kSkyPan, kSkyTilt, 0.4, -0.5, 0.03, 24);
  WriteViews(dir / "views.csv", rows);
  MapBuildOptions options;
  options.make_panorama = false;
  const MapBuildReport report = BuildMap(dir.path(), options);
  EXPECT_TRUE(report.dropped_views.empty()) << report.dropped_views[0];
  ASSERT_EQ(report.photometric.posed, 1);
  EXPECT_EQ(report.photometric.posed_views[0], "sky");
  ASSERT_EQ(report.map.views.size(), 7u);
  const PtzPose& below = report.map.views[1].pose;
  const PtzPose& sky = report.map.views[6].pose;
  EXPECT_EQ(report.map.views[6].name, "sky");
  // Relative to the SIFT-posed view below (the pan gauge follows the readings): within 0.02°.
  EXPECT_NEAR(WrapDeg(sky.pan_deg() - below.pan_deg()), 2.0, 0.02);
  EXPECT_NEAR(sky.tilt_deg(), kSkyTilt, 0.02);
  EXPECT_NEAR(sky.focal_px / kFocal - 1.0, 0.0, 2e-3);
}

} // namespace
} // namespace ptzmr
