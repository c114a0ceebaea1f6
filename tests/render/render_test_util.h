// Helpers for the render tests: a shared headless context, the real panoramas (decoded once per test
// executable, downscaled), and the CPU reference view (camera model + cv::remap).
#pragma once

#include "ptzmr/geometry/camera.h"
#include "ptzmr/geometry/equirect.h"
#include "ptzmr/render/context.h"
#include "testing/testing.h"

#include <map>
#include <memory>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace ptzmr::render::testing {

inline GlContext& SharedOffscreenContext() {
  static std::unique_ptr<GlContext> context = CreateOffscreenContext();
  context->MakeCurrent();
  return *context;
}

// A real panorama of ../shared/data, resized to width × width/2 (cached per executable).
inline const cv::Mat& RealPanorama(const std::string& name, int width) {
  static std::map<std::pair<std::string, int>, cv::Mat> cache;
  auto& entry = cache[{name, width}];
  if (entry.empty()) {
    const cv::Mat full =
        cv::imread(ptzmr::testing::SharedData("panoramas/" + name).string(), cv::IMREAD_COLOR);
    if (full.empty())
      return entry;
    cv::resize(full, entry, cv::Size(width, width / 2), 0, 0, cv::INTER_AREA);
  }
  return entry;
}

// CPU reference of a PTZ view of an equirectangular panorama: each pixel's exact ray (CONVENTIONS §1),
// its panorama position (§2), a bilinear lookup wrapping in pan, averaged over s × s samples per pixel
// (so that views where the panorama is minified, near the poles, are not aliased).
inline cv::Mat ReferenceView(const cv::Mat& panorama, const PtzPose& pose, const CameraIntrinsics& intrinsics,
                             int supersample = 4) {
  const EquirectMapping mapping(panorama.cols, panorama.rows);
  const int s = supersample;
  cv::Mat map_x(intrinsics.height * s, intrinsics.width * s, CV_32FC1), map_y(map_x.size(), CV_32FC1);
  for (int y = 0; y < map_x.rows; ++y) {
    for (int x = 0; x < map_x.cols; ++x) {
      const Eigen::Vector2d pixel((x + 0.5) / s - 0.5, (y + 0.5) / s - 0.5);
      const Eigen::Vector2d p = mapping.PixelFromRay(PixelToRayInMount(pixel, pose, intrinsics));
      map_x.at<float>(y, x) = static_cast<float>(p.x());
      map_y.at<float>(y, x) = static_cast<float>(p.y());
    }
  }
  cv::Mat samples, view;
  cv::remap(panorama, samples, map_x, map_y, cv::INTER_LINEAR, cv::BORDER_WRAP);
  cv::resize(samples, view, cv::Size(intrinsics.width, intrinsics.height), 0, 0, cv::INTER_AREA);
  return view;
}

inline cv::Mat Bgr(const cv::Mat& bgra) {
  cv::Mat bgr;
  cv::cvtColor(bgra, bgr, cv::COLOR_BGRA2BGR);
  return bgr;
}

} // namespace ptzmr::render::testing
