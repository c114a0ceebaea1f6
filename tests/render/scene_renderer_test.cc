// The scene renderer against exact truth: the panorama in the camera view reproduces the CPU reference
// view of the camera model; the projected frame lands on its own pixels; the outline on the frame's
// corners; tiled panoramas render as untiled ones.
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/distortion.h"
#include "ptzmr/render/scene_renderer.h"
#include "ptzmr/util/error.h"
#include "render_test_util.h"

#include <cstdlib>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace ptzmr::render {
namespace {

using testing::Bgr;
using testing::RealPanorama;
using testing::ReferenceView;
using testing::SharedOffscreenContext;

RendererOptions FullSphere() {
  RendererOptions options;
  options.sphere.full_sphere = true;
  return options;
}

void ExpectCameraViewMatchesReference(const std::string& name) {
  const cv::Mat& panorama = RealPanorama(name, 2048);
  ASSERT_FALSE(panorama.empty());
  SceneRenderer renderer(SharedOffscreenContext(), FullSphere());
  renderer.SetPanorama(panorama);
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(480, 270);
  // Poses across the pan seam, looking up, down, and near the nadir.
  const PtzPose poses[] = {PtzPose::FromDegrees(0.0, 0.0, 380.0), PtzPose::FromDegrees(179.0, -12.0, 420.0),
                           PtzPose::FromDegrees(-95.0, 35.0, 300.0),
                           PtzPose::FromDegrees(40.0, -70.0, 350.0)};
  for (const PtzPose& pose : poses) {
    const ViewCamera view = CameraView(pose, intrinsics, 1.0, {intrinsics.width, intrinsics.height}, 50.0);
    const cv::Mat rendered = renderer.Render(view, Layers::Parse("panorama"));
    const cv::Mat reference = ReferenceView(panorama, pose, intrinsics);
    const double psnr = ptzmr::testing::Psnr(Bgr(rendered), reference);
    EXPECT_GE(psnr, 28.0) << name << " pan " << pose.pan_deg() << " tilt " << pose.tilt_deg();
    std::printf("%s pan %.0f tilt %.0f f %.0f: PSNR %.1f dB\n", name.c_str(), pose.pan_deg(), pose.tilt_deg(),
                pose.focal_px, psnr);
  }
}

TEST(SceneRenderer, CameraViewReproducesReferencePannellum) {
  ExpectCameraViewMatchesReference("pannellum-examplepano.jpg");
}

TEST(SceneRenderer, CameraViewReproducesReferencePuyDeSancy) {
  ExpectCameraViewMatchesReference("aframe-puydesancy.jpg");
}

} // namespace
} // namespace ptzmr::render

namespace ptzmr::render {
namespace {

// A frame with structure everywhere (so misplacement shows) and no flat areas.
cv::Mat PatternFrame(int width, int height) {
  cv::Mat frame(height, width, CV_8UC3);
  for (int y = 0; y < height; ++y) {
    for (int x = 0; x < width; ++x) {
      frame.at<cv::Vec3b>(y, x) =
          cv::Vec3b(static_cast<uchar>((x * 7 + y * 3) % 256), static_cast<uchar>((x * x / 7 + y) % 256),
                    static_cast<uchar>((y * 11) % 256));
    }
  }
  cv::GaussianBlur(frame, frame, cv::Size(3, 3), 0.8);
  return frame;
}

TEST(SceneRenderer, FrameLayerInCameraViewIsTheFrame) {
  SceneRenderer renderer(SharedOffscreenContext(), FullSphere());
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(320, 180);
  const cv::Mat frame = PatternFrame(intrinsics.width, intrinsics.height);
  const PtzPose pose = PtzPose::FromDegrees(-33.0, -18.0, 290.0);
  renderer.SetFrame(frame, pose, intrinsics);
  const cv::Mat rendered =
      Bgr(renderer.Render(CameraView(pose, intrinsics, 1.0, frame.size(), 50.0), Layers::Parse("frame")));
  cv::Mat diff;
  cv::absdiff(rendered, frame, diff);
  double max_diff = 0.0;
  cv::minMaxLoc(diff.reshape(1), nullptr, &max_diff);
  EXPECT_LE(max_diff, 2.0);
}

TEST(SceneRenderer, DistortedFrameLandsWhereItsRaysPoint) {
  // A pinhole view at the frame's pose sees frame pixel Distort(n) at normalized position n.
  SceneRenderer renderer(SharedOffscreenContext(), FullSphere());
  CameraIntrinsics intrinsics = CameraIntrinsics::Centered(320, 180);
  intrinsics.cx += 3.0;
  intrinsics.cy -= 2.0;
  intrinsics.distortion.k1 = -0.12;
  intrinsics.distortion.k2 = 0.03;
  intrinsics.distortion.p1 = 0.002;
  const cv::Mat frame = PatternFrame(intrinsics.width, intrinsics.height);
  const PtzPose pose = PtzPose::FromDegrees(12.0, 8.0, 260.0);
  renderer.SetFrame(frame, pose, intrinsics);
  ViewCamera view = CameraView(pose, intrinsics, 1.0, frame.size(), 50.0);
  const cv::Mat rendered = Bgr(renderer.Render(view, Layers::Parse("frame")));
  cv::Mat map_x(frame.size(), CV_32FC1), map_y(frame.size(), CV_32FC1);
  for (int y = 0; y < frame.rows; ++y) {
    for (int x = 0; x < frame.cols; ++x) {
      const Eigen::Vector2d n((x - view.cx) / view.focal_px, (y - view.cy) / view.focal_px);
      const Eigen::Vector2d d = Distort(intrinsics.distortion, n);
      map_x.at<float>(y, x) = static_cast<float>(pose.focal_px * d.x() + intrinsics.cx);
      map_y.at<float>(y, x) = static_cast<float>(pose.focal_px * d.y() + intrinsics.cy);
    }
  }
  cv::Mat expected;
  cv::remap(frame, expected, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_CONSTANT);
  // Compare where the expected position is well inside the frame.
  cv::Mat mask = (map_x > 2.0) & (map_x < frame.cols - 3.0) & (map_y > 2.0) & (map_y < frame.rows - 3.0);
  EXPECT_GT(cv::countNonZero(mask), frame.total() / 2);
  EXPECT_GE(ptzmr::testing::Psnr(rendered, expected, mask), 40.0);
}

// Centre line of a thin red stroke: the mean coordinate of red pixels in a band.
TEST(SceneRenderer, OutlineLandsOnTheFrameCorners) {
  RendererOptions options = FullSphere();
  options.outline_width_px = 3.0;
  SceneRenderer renderer(SharedOffscreenContext(), options);
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(320, 180);
  const PtzPose pose = PtzPose::FromDegrees(70.0, -25.0, 300.0);
  renderer.SetFrame(PatternFrame(intrinsics.width, intrinsics.height), pose, intrinsics);
  const double widen = 1.5;
  const ViewCamera view = CameraView(pose, intrinsics, widen, {480, 270}, 50.0);
  const cv::Mat image = renderer.Render(view, Layers::Parse("outline"));
  cv::Mat red;
  cv::inRange(image, cv::Scalar(0, 0, 200, 200), cv::Scalar(60, 60, 255, 255), red);
  ASSERT_GT(cv::countNonZero(red), 500);
  // The frame's corner pixel edges in the view: c_view + (corner − c_frame) · scale / widen.
  const double scale = 480.0 / 320.0 / widen;
  const double left = view.cx + (-0.5 - intrinsics.cx) * scale,
               right = view.cx + (319.5 - intrinsics.cx) * scale;
  const double top = view.cy + (-0.5 - intrinsics.cy) * scale,
               bottom = view.cy + (179.5 - intrinsics.cy) * scale;
  // Each side's stroke centre (mean over red pixels in a band around the expected line, away from corners).
  const auto mean_x = [&red](double x0, int y_from, int y_to) {
    double sum = 0.0, n = 0.0;
    for (int y = y_from; y < y_to; ++y) {
      for (int x = static_cast<int>(x0) - 6; x <= static_cast<int>(x0) + 6; ++x) {
        if (x >= 0 && x < red.cols && red.at<uchar>(y, x))
          sum += x, n += 1.0;
      }
    }
    return n > 0 ? sum / n : -1e9;
  };
  const auto mean_y = [&red](double y0, int x_from, int x_to) {
    double sum = 0.0, n = 0.0;
    for (int x = x_from; x < x_to; ++x) {
      for (int y = static_cast<int>(y0) - 6; y <= static_cast<int>(y0) + 6; ++y) {
        if (y >= 0 && y < red.rows && red.at<uchar>(y, x))
          sum += y, n += 1.0;
      }
    }
    return n > 0 ? sum / n : -1e9;
  };
  const int y_mid0 = static_cast<int>(top) + 10, y_mid1 = static_cast<int>(bottom) - 10;
  const int x_mid0 = static_cast<int>(left) + 10, x_mid1 = static_cast<int>(right) - 10;
  // A stroke centred on the edge at coordinate e covers pixel centres within e ± w/2.
  EXPECT_NEAR(mean_x(left, y_mid0, y_mid1), left, 1.0);
  EXPECT_NEAR(mean_x(right, y_mid0, y_mid1), right, 1.0);
  EXPECT_NEAR(mean_y(top, x_mid0, x_mid1), top, 1.0);
  EXPECT_NEAR(mean_y(bottom, x_mid0, x_mid1), bottom, 1.0);
  // And the corners themselves are covered: the stroke passes through each within 1 px.
  for (const cv::Point2d corner : {cv::Point2d(left, top), cv::Point2d(right, top),
                                   cv::Point2d(right, bottom), cv::Point2d(left, bottom)}) {
    EXPECT_TRUE(
        red.at<uchar>(static_cast<int>(std::lround(corner.y)), static_cast<int>(std::lround(corner.x))) != 0)
        << corner;
  }
}

TEST(SceneRenderer, TiledPanoramaRendersAsUntiled) {
  const cv::Mat& panorama = RealPanorama("aframe-puydesancy.jpg", 2048);
  ASSERT_FALSE(panorama.empty());
  SceneRenderer whole(SharedOffscreenContext(), FullSphere());
  whole.SetPanorama(panorama);
  EXPECT_EQ(whole.tiling().count(), 1);
  RendererOptions small = FullSphere();
  small.max_texture_size = 600; // forces 4 x 2 tiles of 512 + 2·16 margin... at most 600
  SceneRenderer tiled(SharedOffscreenContext(), small);
  tiled.SetPanorama(panorama);
  EXPECT_GT(tiled.tiling().count(), 4);
  EXPECT_LE(tiled.tiling().texture_width(), 600);
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(320, 180);
  // Views across tile borders and the pan seam, magnified and minified.
  for (const PtzPose& pose : {PtzPose::FromDegrees(180.0, 0.0, 300.0), PtzPose::FromDegrees(0.0, 0.5, 900.0),
                              PtzPose::FromDegrees(-90.0, -45.0, 120.0)}) {
    const ViewCamera view = CameraView(pose, intrinsics, 1.0, {320, 180}, 50.0);
    const cv::Mat a = Bgr(whole.Render(view, Layers::Parse("panorama")));
    const cv::Mat b = Bgr(tiled.Render(view, Layers::Parse("panorama")));
    EXPECT_GE(ptzmr::testing::Psnr(a, b), 45.0) << pose.pan_deg() << " " << pose.tilt_deg();
  }
}

TEST(SceneRenderer, AboveViewLooksIntoTheBowl) {
  // Lower hemisphere green, upper blue: from above, the full sphere's near (upper) side is cut away.
  cv::Mat panorama(256, 512, CV_8UC3, cv::Scalar(255, 0, 0));
  panorama.rowRange(128, 256).setTo(cv::Scalar(0, 255, 0));
  for (const bool full : {false, true}) {
    RendererOptions options;
    options.sphere.full_sphere = full;
    SceneRenderer renderer(SharedOffscreenContext(), options);
    renderer.SetPanorama(panorama);
    const cv::Mat image = renderer.Render(AboveView(50.0, {160, 120}, 90.0), Layers::Parse("panorama"));
    const cv::Vec4b centre = image.at<cv::Vec4b>(60, 80);
    EXPECT_EQ(centre, cv::Vec4b(0, 255, 0, 255)) << "full sphere " << full;
  }
}

// Above view (looking down on the half-sphere) of a frame looking up across the horizon: the frame is
// drawn only on the half-sphere, inside the rim's disc; its outline must follow it there, not run out
// past the rim where the border's rays point above the horizon (issue 5).
struct AboveRender {
  cv::Mat red;         // outline pixels
  cv::Mat frame;       // pixels the frame was drawn on
  cv::Point2d centre;  // the mount's pixel
  double rim_px = 0.0; // radius of the rim's disc
};

AboveRender RenderAbove(const PtzPose& pose, bool full_sphere) {
  RendererOptions options;
  options.sphere.full_sphere = full_sphere;
  options.outline_width_px = 3.0;
  SceneRenderer renderer(SharedOffscreenContext(), options);
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(320, 180);
  renderer.SetFrame(PatternFrame(intrinsics.width, intrinsics.height), pose, intrinsics);
  const ViewCamera view = AboveView(options.sphere.radius_m, {320, 240}, 90.0);
  AboveRender out;
  cv::inRange(renderer.Render(view, Layers::Parse("outline")), cv::Scalar(0, 0, 200, 200),
              cv::Scalar(60, 60, 255, 255), out.red);
  cv::Mat frame_layer = renderer.Render(view, Layers::Parse("frame")), alpha;
  cv::extractChannel(frame_layer, alpha, 3);
  out.frame = alpha > 0;
  const Projection centre = view.Project(Eigen::Vector3d::Zero());
  const Projection rim = view.Project(Eigen::Vector3d(options.sphere.radius_m, 0.0, 0.0));
  out.centre = cv::Point2d(centre.pixel.x(), centre.pixel.y());
  out.rim_px = (rim.pixel - centre.pixel).norm();
  if (const char* dir = std::getenv("PTZMR_RENDER_TEST_PNG")) { // for looking at it
    cv::Mat picture = renderer.Render(view, Layers::Parse("frame,outline"));
    cv::circle(picture, out.centre, static_cast<int>(std::lround(out.rim_px)), cv::Scalar(255, 255, 0, 255));
    cv::imwrite(std::string(dir) + "/above_tilt" + std::to_string(static_cast<int>(pose.tilt_deg())) +
                    (full_sphere ? "_full" : "_half") + ".png",
                picture);
  }
  return out;
}

TEST(SceneRenderer, AboveViewOutlineStaysOnTheHalfSphere) {
  // Tilt +8°, vertical half field of view 16.7°: the frame spans tilt −8.7° … +24.7°.
  const AboveRender r = RenderAbove(PtzPose::FromDegrees(30.0, 8.0, 300.0), false);
  ASSERT_GT(cv::countNonZero(r.frame), 200);
  ASSERT_GT(cv::countNonZero(r.red), 100); // the border below the horizon is drawn
  cv::Mat near_frame;                      // within the stroke's width of a frame pixel
  cv::dilate(r.frame, near_frame, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(7, 7)));
  int outside_rim = 0, off_frame = 0;
  double farthest = 0.0;
  for (int y = 0; y < r.red.rows; ++y) {
    for (int x = 0; x < r.red.cols; ++x) {
      if (!r.red.at<uchar>(y, x))
        continue;
      const double radius = std::hypot(x - r.centre.x, y - r.centre.y);
      farthest = std::max(farthest, radius);
      outside_rim += radius > r.rim_px + 2.0 ? 1 : 0; // half the stroke width, plus a pixel
      off_frame += near_frame.at<uchar>(y, x) ? 0 : 1;
    }
  }
  EXPECT_EQ(outside_rim, 0) << "farthest outline pixel " << farthest << " px from the mount, rim "
                            << r.rim_px;
  EXPECT_EQ(off_frame, 0) << "outline pixels away from the drawn frame";
}

TEST(SceneRenderer, AboveViewOutlineFollowsTheFrameOnEitherSphere) {
  // Tilt +40°: the frame lies wholly above the horizon, so neither it nor its outline is on the
  // half-sphere.
  const AboveRender up = RenderAbove(PtzPose::FromDegrees(-60.0, 40.0, 300.0), false);
  EXPECT_EQ(cv::countNonZero(up.frame), 0);
  EXPECT_EQ(cv::countNonZero(up.red), 0);
  // On the whole sphere the frame across the horizon is drawn on both halves (above the horizon on the
  // upper inside wall, outside the rim's disc): the outline follows it there too.
  const AboveRender full = RenderAbove(PtzPose::FromDegrees(30.0, 8.0, 300.0), true);
  ASSERT_GT(cv::countNonZero(full.red), 100);
  cv::Mat near_frame, outside_rim = cv::Mat::zeros(full.red.size(), CV_8U);
  cv::dilate(full.frame, near_frame, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(7, 7)));
  EXPECT_EQ(cv::countNonZero(full.red & ~near_frame), 0);
  cv::circle(outside_rim, full.centre, static_cast<int>(full.rim_px + 3.0), cv::Scalar(255), cv::FILLED);
  EXPECT_GT(cv::countNonZero(full.red & ~outside_rim), 20) << "the outline above the horizon is drawn";
}

TEST(SceneRenderer, BadInput) {
  SceneRenderer renderer(SharedOffscreenContext());
  EXPECT_THROW(renderer.SetPanorama(cv::Mat()), Error);
  EXPECT_THROW(renderer.SetPanorama(cv::Mat(100, 100, CV_8UC3)), Error);
  RendererOptions tight;
  tight.max_texture_bytes = 1 << 20;
  SceneRenderer limited(SharedOffscreenContext(), tight);
  EXPECT_THROW(limited.SetPanorama(cv::Mat(512, 1024, CV_8UC3, cv::Scalar::all(0))), Error);
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(64, 48);
  EXPECT_THROW(renderer.SetFrame(cv::Mat(40, 64, CV_8UC3), PtzPose::FromDegrees(0, 0, 50), intrinsics),
               Error);
  EXPECT_THROW(renderer.SetFrame(cv::Mat(48, 64, CV_8UC3), PtzPose::FromDegrees(0, 0, -5), intrinsics),
               Error);
  EXPECT_THROW(Layers::Parse("panorama,sky"), Error);
  EXPECT_THROW(ParseViewKind("side"), Error);
}

} // namespace
} // namespace ptzmr::render
