#include "frame_checks.h"

#include <algorithm>
#include <cmath>

namespace ptzmr::tracking_internal {

bool FrameIntrinsics(const CameraIntrinsics& map_camera, cv::Size size, CameraIntrinsics* intrinsics,
                     std::string* note) {
  if (map_camera.width <= 0 || map_camera.height <= 0) {
    *note = "map has no camera size";
    return false;
  }
  const double s = static_cast<double>(size.width) / map_camera.width;
  const bool centred = std::abs(map_camera.cx - 0.5 * (map_camera.width - 1)) <= 1.0 &&
                       std::abs(map_camera.cy - 0.5 * (map_camera.height - 1)) <= 1.0;
  if (std::abs(map_camera.height * s - size.height) > 1.0 && centred && map_camera.distortion.IsZero()) {
    // Another aspect ratio (a cropped or letterboxed stream): with the principal point at the centre
    // and no distortion, the frame's own centre is its principal point (CONVENTIONS §1).
    *intrinsics = map_camera;
    intrinsics->width = size.width;
    intrinsics->height = size.height;
    intrinsics->cx = 0.5 * (size.width - 1);
    intrinsics->cy = 0.5 * (size.height - 1);
    return true;
  }
  if (std::abs(map_camera.height * s - size.height) > 1.0) {
    *note = "frame " + std::to_string(size.width) + "x" + std::to_string(size.height) +
            " has another aspect ratio than the map's camera " + std::to_string(map_camera.width) + "x" +
            std::to_string(map_camera.height);
    return false;
  }
  *intrinsics = map_camera;
  intrinsics->width = size.width;
  intrinsics->height = size.height;
  intrinsics->cx = (map_camera.cx + 0.5) * s - 0.5;
  intrinsics->cy = (map_camera.cy + 0.5) * s - 0.5;
  return true;
}

// Grey-level standard deviation on a 4-pixel lattice (a featureless-frame test at 1/16 of the cost).
double LatticeStddev(const cv::Mat& gray) {
  double sum = 0.0, sum2 = 0.0, n = 0.0;
  for (int y = 0; y < gray.rows; y += 4) {
    const std::uint8_t* row = gray.ptr<std::uint8_t>(y);
    long s = 0, s2 = 0;
    for (int x = 0; x < gray.cols; x += 4) {
      const int v = row[x];
      s += v;
      s2 += v * v;
    }
    sum += static_cast<double>(s);
    sum2 += static_cast<double>(s2);
    n += static_cast<double>((gray.cols + 3) / 4);
  }
  if (n == 0.0)
    return 0.0;
  const double mean = sum / n;
  return std::sqrt(std::max(0.0, sum2 / n - mean * mean));
}

} // namespace ptzmr::tracking_internal
