// Internal to the map layer: bilinear sampling of three-channel float images, shared by the patch
// refinement of matches (match_refine.cc) and the photometric alignment (photometric_align.cc).
#pragma once

#include <Eigen/Core>
#include <cmath>
#include <opencv2/core.hpp>

namespace ptzmr::map_detail {

// Bilinear sample of the three channels of a CV_32FC3 image (e.g. value, d/dx, d/dy) at (x, y), pixel
// centres at integers; false where the 2×2 neighbourhood leaves the image.
inline bool Bilinear3(const cv::Mat& image, double x, double y, Eigen::Vector3d* value) {
  const double fx = std::floor(x), fy = std::floor(y);
  const int x0 = static_cast<int>(fx), y0 = static_cast<int>(fy);
  if (x0 < 0 || y0 < 0 || x0 + 1 >= image.cols || y0 + 1 >= image.rows)
    return false;
  const double ax = x - fx, ay = y - fy;
  const float* r0 = image.ptr<float>(y0) + 3 * x0;
  const float* r1 = image.ptr<float>(y0 + 1) + 3 * x0;
  for (int c = 0; c < 3; ++c) {
    const double top = double(r0[c]) + ax * double(r0[c + 3] - r0[c]);
    const double bottom = double(r1[c]) + ax * double(r1[c + 3] - r1[c]);
    (*value)[c] = top + ay * (bottom - top);
  }
  return true;
}

} // namespace ptzmr::map_detail
