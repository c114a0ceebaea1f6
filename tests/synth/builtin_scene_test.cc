// The built-in scene: deterministic, seamless, and textured where tracking looks.
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/util/error.h"

#include <gtest/gtest.h>
#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

namespace ptzmr {
namespace {

const cv::Mat& Scene2048() {
  static const cv::Mat pano = MakeBuiltinPanorama(2048, 1);
  return pano;
}

TEST(BuiltinScene, DeterministicFromSeed) {
  const cv::Mat a = MakeBuiltinPanorama(512, 4), b = MakeBuiltinPanorama(512, 4),
                c = MakeBuiltinPanorama(512, 5);
  ASSERT_EQ(a.size(), cv::Size(512, 256));
  ASSERT_EQ(a.type(), CV_8UC3);
  EXPECT_EQ(cv::norm(a, b, cv::NORM_INF), 0.0);
  EXPECT_GT(cv::norm(a, c, cv::NORM_L1) / static_cast<double>(a.total()), 5.0); // another scene
  EXPECT_THROW(MakeBuiltinPanorama(255, 1), Error);
  EXPECT_THROW(MakeBuiltinPanorama(1001, 1), Error);
}

TEST(BuiltinScene, NoSeamAtPan180) {
  const cv::Mat& pano = Scene2048();
  // The jump from the last column to the first is no larger than between neighbours elsewhere.
  cv::Mat first, last, mid_a, mid_b;
  pano.col(0).convertTo(first, CV_32F);
  pano.col(pano.cols - 1).convertTo(last, CV_32F);
  pano.col(pano.cols / 3).convertTo(mid_a, CV_32F);
  pano.col(pano.cols / 3 + 1).convertTo(mid_b, CV_32F);
  const double seam = cv::norm(first, last, cv::NORM_L1), inner = cv::norm(mid_a, mid_b, cv::NORM_L1);
  EXPECT_LT(seam, 2.0 * inner + 200.0 * 3) << "seam " << seam << " inner " << inner;
}

TEST(BuiltinScene, SiftFeaturesWhereTrackingLooks) {
  const cv::Mat& pano = Scene2048();
  const CameraIntrinsics intr = CameraIntrinsics::Centered(480, 270);
  auto sift = cv::SIFT::create();
  // A ring of views around the horizon and below it, at a focal length near the panorama's resolution.
  for (double tilt : {-25.0, -8.0, 5.0}) {
    for (double pan = -180.0; pan < 180.0; pan += 45.0) {
      const cv::Mat view = RenderView(pano, PtzPose::FromDegrees(pan, tilt, 330.0), intr);
      cv::Mat gray;
      cv::cvtColor(view, gray, cv::COLOR_BGR2GRAY);
      std::vector<cv::KeyPoint> keypoints;
      sift->detect(gray, keypoints);
      EXPECT_GE(keypoints.size(), 60u) << "pan " << pan << " tilt " << tilt;
    }
  }
  // The sky has a gradient and clouds, not a flat fill.
  const cv::Mat sky = RenderView(pano, PtzPose::FromDegrees(0.0, 60.0, 330.0), intr);
  cv::Scalar mean, stddev;
  cv::meanStdDev(sky, mean, stddev);
  EXPECT_GT(mean[0], mean[2]); // blue over red (BGR)
  EXPECT_GT(stddev[0] + stddev[1] + stddev[2], 3.0);
}

} // namespace
} // namespace ptzmr
