// RenderView and friends against the camera model, on synthetic and real panoramas.
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/equirect.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/util/error.h"
#include "testing/testing.h"

#include <cmath>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <random>

namespace ptzmr {
namespace {

// A panorama whose colour is a smooth function of the ray: B, G, R = 128 + 100 · (dx, dy, dz). A
// correct renderer reproduces the function at every pixel's ray, across the pan seam and the poles.
cv::Mat SphericalFunctionPanorama(int width) {
  const EquirectMapping mapping(width, width / 2);
  cv::Mat pano(width / 2, width, CV_32FC3);
  for (int r = 0; r < pano.rows; ++r) {
    for (int c = 0; c < pano.cols; ++c) {
      const Eigen::Vector3d d = mapping.RayFromPixel({c, r});
      pano.at<cv::Vec3f>(r, c) =
          cv::Vec3f(static_cast<float>(128 + 100 * d.x()), static_cast<float>(128 + 100 * d.y()),
                    static_cast<float>(128 + 100 * d.z()));
    }
  }
  return pano;
}

// Bilinear lookup written out independently of the library (wrapping in pan, mirrored over the poles).
cv::Vec3d ManualBilinear(const cv::Mat& pano, double col, double row) {
  const int x0 = static_cast<int>(std::floor(col)), y0 = static_cast<int>(std::floor(row));
  const double fx = col - x0, fy = row - y0;
  cv::Vec3d out(0, 0, 0);
  for (int dy = 0; dy < 2; ++dy) {
    for (int dx = 0; dx < 2; ++dx) {
      int x = x0 + dx, y = y0 + dy;
      if (y < 0) {
        y = -1 - y;
        x += pano.cols / 2;
      }
      if (y >= pano.rows) {
        y = 2 * pano.rows - 1 - y;
        x += pano.cols / 2;
      }
      x = ((x % pano.cols) + pano.cols) % pano.cols;
      const double w = (dx ? fx : 1 - fx) * (dy ? fy : 1 - fy);
      const cv::Vec3b p = pano.at<cv::Vec3b>(y, x);
      for (int c = 0; c < 3; ++c)
        out[c] += w * p[c];
    }
  }
  return out;
}

const cv::Mat& SmallScene() {
  static const cv::Mat pano = MakeBuiltinPanorama(1024, 3);
  return pano;
}

const cv::Mat& RealPanorama() {
  return testing::SharedPanorama("pannellum-examplepano.jpg");
}

TEST(ViewRender, PixelsMatchDirectLookups) {
  const cv::Mat& pano = SmallScene();
  const EquirectMapping mapping(pano.cols, pano.rows);
  for (const bool distorted : {false, true}) {
    CameraIntrinsics intr = CameraIntrinsics::Centered(96, 64);
    if (distorted)
      intr.distortion = {-0.15, 0.03, 0.001, -0.002, 0.0};
    const PtzPose pose = PtzPose::FromDegrees(37.0, 21.0, 90.0);
    ViewRenderOptions options;
    options.supersample = 1;
    const cv::Mat view = RenderView(pano, pose, intr, options);
    ASSERT_EQ(view.type(), CV_8UC3);
    ASSERT_EQ(view.size(), cv::Size(96, 64));
    std::mt19937 rng(5);
    for (int k = 0; k < 40; ++k) {
      const int x = static_cast<int>(rng() % 96), y = static_cast<int>(rng() % 64);
      const Eigen::Vector2d p = mapping.PixelFromRay(PixelToRayInMount({x, y}, pose, intr));
      const cv::Vec3d expected = ManualBilinear(pano, p.x(), p.y());
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(view.at<cv::Vec3b>(y, x)[c], expected[c], 0.51 + 0.05)
            << "pixel " << x << "," << y << " channel " << c << " distorted " << distorted;
      }
    }
  }
}

TEST(ViewRender, ReproducesSphericalFunctionAcrossSeamAndPoles) {
  const cv::Mat pano = SphericalFunctionPanorama(1024);
  const CameraIntrinsics intr = CameraIntrinsics::Centered(64, 48);
  for (const PtzPose& pose :
       {PtzPose::FromDegrees(180.0, 0.0, 40.0), PtzPose::FromDegrees(-179.5, 30.0, 60.0),
        PtzPose::FromDegrees(10.0, 90.0, 30.0), PtzPose::FromDegrees(-70.0, -90.0, 30.0),
        PtzPose::FromDegrees(135.0, 80.0, 25.0)}) {
    ViewRenderOptions options;
    options.supersample = 1;
    const cv::Mat view = RenderView(pano, pose, intr, options);
    double worst = 0.0;
    for (int y = 0; y < view.rows; ++y) {
      for (int x = 0; x < view.cols; ++x) {
        const Eigen::Vector3d d = PixelToRayInMount({x, y}, pose, intr);
        const cv::Vec3f v = view.at<cv::Vec3f>(y, x);
        for (int c = 0; c < 3; ++c)
          worst = std::max(worst, std::abs(static_cast<double>(v[c]) - (128 + 100 * d[c])));
      }
    }
    // Bilinear interpolation of a smooth function at 1024 px: errors ~ (π/512)² · 100 / 8 ≈ 5e-4.
    EXPECT_LT(worst, 0.01) << "pan " << pose.pan_deg() << " tilt " << pose.tilt_deg();
  }
}

TEST(ViewRender, PanWrapIsSeamless) {
  const cv::Mat& pano = SmallScene();
  // The panorama turned half a turn: its pan 0 is the original's pan 180.
  cv::Mat turned;
  cv::hconcat(pano.colRange(pano.cols / 2, pano.cols), pano.colRange(0, pano.cols / 2), turned);
  const CameraIntrinsics intr = CameraIntrinsics::Centered(120, 80);
  ViewRenderOptions options;
  options.supersample = 2;
  const cv::Mat across = RenderView(pano, PtzPose::FromDegrees(180.0, -5.0, 100.0), intr, options);
  const cv::Mat centred = RenderView(turned, PtzPose::FromDegrees(0.0, -5.0, 100.0), intr, options);
  cv::Mat diff;
  cv::absdiff(across, centred, diff);
  double max_diff = 0.0;
  cv::minMaxLoc(diff.reshape(1), nullptr, &max_diff);
  EXPECT_LE(max_diff, 1.0);
}

TEST(ViewRender, MapsAndSamplingEqualRenderView) {
  const cv::Mat& pano = SmallScene();
  CameraIntrinsics intr = CameraIntrinsics::Centered(80, 60);
  intr.distortion.k1 = -0.1;
  const PtzPose pose = PtzPose::FromDegrees(-100.0, 12.0, 70.0);
  ViewRenderOptions options;
  options.supersample = 3;
  const ViewMaps maps = ComputeViewMaps(pose, intr, pano.size(), 3);
  ASSERT_EQ(maps.map_x.size(), cv::Size(240, 180));
  const cv::Mat a = SampleEquirect(pano, maps), b = RenderView(pano, pose, intr, options);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  // A centre sample lies where the model puts it.
  const Eigen::Vector2d p =
      EquirectMapping(pano.cols, pano.rows).PixelFromRay(PixelToRayInMount({40, 30}, pose, intr));
  EXPECT_NEAR(maps.map_x.at<float>(91, 121), p.x(), 1e-3); // sample (1, 1) of pixel (40, 30)
  EXPECT_NEAR(maps.map_y.at<float>(91, 121), p.y(), 1e-3);
}

TEST(ViewRender, RealPanoramaRoundTripAtNativeResolution) {
  const cv::Mat& pano = RealPanorama();
  ASSERT_FALSE(pano.empty());
  const CameraIntrinsics intr = CameraIntrinsics::Centered(640, 360);
  const PtzPose pose = PtzPose::FromDegrees(40.0, -10.0, 650.0);
  EXPECT_EQ(AutomaticSupersample(pose, intr, pano.size(), 6), 1); // native resolution: no supersampling
  const cv::Mat view = RenderView(pano, pose, intr);
  // Sample the view back at every panorama pixel it covers (1 px inside its border).
  const EquirectMapping mapping(pano.cols, pano.rows);
  cv::Mat back = cv::Mat::zeros(pano.size(), CV_8UC3), mask = cv::Mat::zeros(pano.size(), CV_8UC1);
  const int c0 = static_cast<int>(mapping.PixelFromAngles({DegToRad(40.0 - 30.0), 0}).x());
  const int c1 = static_cast<int>(mapping.PixelFromAngles({DegToRad(40.0 + 30.0), 0}).x());
  const int r0 = static_cast<int>(mapping.PixelFromAngles({0, DegToRad(-10.0 + 20.0)}).y());
  const int r1 = static_cast<int>(mapping.PixelFromAngles({0, DegToRad(-10.0 - 20.0)}).y());
  // Where each covered panorama pixel lies in the view; the view is sampled there with Lanczos-4, so
  // the measurement's own interpolation adds little to the renderer's bilinear one.
  cv::Mat map_x(r1 - r0 + 1, c1 - c0 + 1, CV_32FC1, cv::Scalar(-10)), map_y = map_x.clone();
  int covered = 0;
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      const Projection proj = ProjectRayInMount(mapping.RayFromPixel({c, r}), pose, intr);
      const Eigen::Vector2d& q = proj.pixel;
      if (!proj.in_front || q.x() < 3 || q.y() < 3 || q.x() > intr.width - 4 || q.y() > intr.height - 4)
        continue;
      map_x.at<float>(r - r0, c - c0) = static_cast<float>(q.x());
      map_y.at<float>(r - r0, c - c0) = static_cast<float>(q.y());
      mask.at<uchar>(r, c) = 255;
      ++covered;
    }
  }
  cv::Mat sampled;
  cv::remap(view, sampled, map_x, map_y, cv::INTER_LANCZOS4, cv::BORDER_CONSTANT);
  sampled.copyTo(back(cv::Rect(c0, r0, c1 - c0 + 1, r1 - r0 + 1)));
  EXPECT_GT(covered, 150000);
  const double psnr = testing::Psnr(back, pano, mask);
  EXPECT_GE(psnr, 30.0);
  std::printf("round trip PSNR %.2f dB over %d pixels\n", psnr, covered);
}

TEST(ViewRender, SupersamplingReducesAliasing) {
  // Fine random texture: a view 5x coarser than the panorama aliases badly with one sample per pixel.
  cv::Mat pano(512, 1024, CV_8UC3);
  cv::RNG rng(7);
  rng.fill(pano, cv::RNG::UNIFORM, 0, 256);
  const CameraIntrinsics intr = CameraIntrinsics::Centered(64, 48);
  const PtzPose pose = PtzPose::FromDegrees(20.0, 10.0, 32.0); // 163 px/rad in the panorama vs 32 in the view
  const int automatic = AutomaticSupersample(pose, intr, pano.size(), 8);
  EXPECT_GE(automatic, 4);
  ViewRenderOptions one, reference;
  one.supersample = 1;
  reference.supersample = 24;
  const cv::Mat ref = RenderView(pano, pose, intr, reference);
  ViewRenderOptions automatic_options;
  automatic_options.max_supersample = 8;
  const double err_one = cv::norm(RenderView(pano, pose, intr, one), ref, cv::NORM_L2);
  const double err_auto = cv::norm(RenderView(pano, pose, intr, automatic_options), ref, cv::NORM_L2);
  EXPECT_LT(err_auto, 0.35 * err_one) << "one sample " << err_one << ", automatic " << err_auto;
}

TEST(ViewRender, ExposureMatchesAveragedSubframes) {
  const cv::Mat& pano = SmallScene();
  const CameraIntrinsics intr = CameraIntrinsics::Centered(120, 80);
  ViewRenderOptions options;
  options.supersample = 1;
  // A fast move across the pan seam: 0.6° pan (accelerating), 0.3° tilt and 1 % zoom during the
  // exposure (4 px at f = 400).
  std::vector<PtzPose> poses;
  for (int i = 0; i < 6; ++i) {
    const double u = i / 5.0;
    poses.push_back(PtzPose::FromDegrees(179.7 + 0.6 * u * u, -8.0 + 0.3 * u, 400.0 * std::exp(0.01 * u)));
  }
  cv::Mat sum = cv::Mat::zeros(80, 120, CV_32FC3);
  for (const PtzPose& p : poses)
    cv::accumulate(RenderView(pano, p, intr, options), sum);
  cv::Mat expected;
  sum.convertTo(expected, CV_8U, 1.0 / static_cast<double>(poses.size()));
  const cv::Mat blurred = RenderExposure(pano, poses, intr, options);
  cv::Mat diff;
  cv::absdiff(blurred, expected, diff);
  double max_diff = 0.0;
  cv::minMaxLoc(diff.reshape(1), nullptr, &max_diff);
  EXPECT_LE(max_diff, 2.0);
  EXPECT_LT(cv::mean(diff.reshape(1))[0], 0.3);
  // A still exposure is the plain render (up to float rounding of the pan shift at an edge).
  EXPECT_LE(cv::norm(RenderExposure(pano, {poses[0], poses[0]}, intr, options),
                     RenderView(pano, poses[0], intr, options), cv::NORM_INF),
            1.0);
}

TEST(ViewRender, RejectsBadInput) {
  const CameraIntrinsics intr = CameraIntrinsics::Centered(32, 24);
  EXPECT_THROW(RenderView(cv::Mat(), PtzPose::FromDegrees(0, 0, 30), intr), Error);
  EXPECT_THROW(RenderView(cv::Mat(100, 100, CV_8UC3), PtzPose::FromDegrees(0, 0, 30), intr), Error);
  EXPECT_THROW(RenderView(SmallScene(), PtzPose::FromDegrees(0, 0, 0), intr), Error);
  EXPECT_THROW(RenderView(SmallScene(), PtzPose::FromDegrees(0, 0, 30), CameraIntrinsics::Centered(0, 10)),
               Error);
  ViewRenderOptions bad;
  bad.supersample = -1;
  EXPECT_THROW(bad.Check(), Error);
}

} // namespace
} // namespace ptzmr
