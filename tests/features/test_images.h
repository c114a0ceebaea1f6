// Textured test images for the features tests (deterministic), and keypoint pairing by position.
#pragma once

#include "ptzmr/features/sift.h"
#include "testing/testing.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

namespace ptzmr::testing {

// Grey texture with structure at many scales: smooth noise at three scales plus anti-aliased discs and
// rectangles, band-limited (Gaussian σ = 0.8 px) so that sub-pixel warps of it are accurate.
inline cv::Mat ProceduralTexture(int width, int height, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> unit(0.0f, 1.0f);
  cv::Mat acc(height, width, CV_32F, cv::Scalar(0.0));
  for (const int step : {64, 16, 4}) {
    cv::Mat small((height + step - 1) / step + 1, (width + step - 1) / step + 1, CV_32F);
    for (int r = 0; r < small.rows; ++r)
      for (int c = 0; c < small.cols; ++c)
        small.at<float>(r, c) = unit(rng);
    cv::Mat big;
    cv::resize(small, big, cv::Size(small.cols * step, small.rows * step), 0, 0, cv::INTER_CUBIC);
    acc += big(cv::Rect(0, 0, width, height)) * (static_cast<double>(step) / 84.0);
  }
  // Shapes drawn at 4× and reduced with area averaging: anti-aliased edges.
  constexpr int kSuper = 4;
  cv::Mat shapes(height * kSuper, width * kSuper, CV_8U, cv::Scalar(128));
  std::uniform_int_distribution<int> px(0, width * kSuper - 1), py(0, height * kSuper - 1);
  std::uniform_int_distribution<int> size(3 * kSuper, 25 * kSuper), grey(0, 255);
  const int count = width * height / 150;
  for (int i = 0; i < count; ++i) {
    const cv::Point center(px(rng), py(rng));
    const int s = size(rng);
    if (i % 2 == 0) {
      cv::circle(shapes, center, s / 2, cv::Scalar(grey(rng)), cv::FILLED);
    } else {
      cv::rectangle(shapes, cv::Rect(center.x, center.y, s, s * 2 / 3), cv::Scalar(grey(rng)), cv::FILLED);
    }
  }
  cv::Mat shapes_small;
  cv::resize(shapes, shapes_small, cv::Size(width, height), 0, 0, cv::INTER_AREA);
  cv::Mat shapes_f;
  shapes_small.convertTo(shapes_f, CV_32F, 1.0 / 255.0);
  cv::Mat mixed = 0.5 * acc + 0.5 * shapes_f;
  cv::Mat out;
  cv::normalize(mixed, mixed, 0.0, 255.0, cv::NORM_MINMAX);
  mixed.convertTo(out, CV_8U);
  cv::GaussianBlur(out, out, cv::Size(0, 0), 0.8);
  return out;
}

// A 640 × 360 grey crop of the real panorama (forest and granite at the horizon), decoded once.
inline const cv::Mat& PanoramaCrop() {
  static const cv::Mat crop = [] {
    const cv::Mat pano =
        cv::imread(SharedData("panoramas/pannellum-examplepano.jpg").string(), cv::IMREAD_GRAYSCALE);
    if (pano.empty())
      return cv::Mat();
    cv::Mat c = pano(cv::Rect(800, 920, 640, 360)).clone();
    cv::GaussianBlur(c, c, cv::Size(0, 0), 0.6); // band-limit JPEG noise so warps are exact enough
    return c;
  }();
  return crop;
}

// Residuals (b − predicted) of keypoints of `a` paired with keypoints of `b` by position: the nearest b
// keypoint within radius_px of predict(a) and of the expected size (size_scale · a's, within 20 %).
struct PairResiduals {
  std::vector<double> dx, dy;
};
inline PairResiduals PairByPosition(const FeatureSet& a, const FeatureSet& b,
                                    const std::function<cv::Point2d(const cv::Point2d&)>& predict,
                                    double radius_px = 1.0, double size_scale = 1.0) {
  PairResiduals out;
  for (const cv::KeyPoint& ka : a.keypoints) {
    const cv::Point2d p = predict(cv::Point2d(ka.pt.x, ka.pt.y));
    double best = radius_px * radius_px;
    const cv::KeyPoint* match = nullptr;
    for (const cv::KeyPoint& kb : b.keypoints) {
      const double ddx = static_cast<double>(kb.pt.x) - p.x, ddy = static_cast<double>(kb.pt.y) - p.y;
      const double d2 = ddx * ddx + ddy * ddy;
      const double size_ratio = static_cast<double>(kb.size) / (size_scale * static_cast<double>(ka.size));
      if (d2 < best && size_ratio > 0.8 && size_ratio < 1.25) {
        best = d2;
        match = &kb;
      }
    }
    if (match == nullptr)
      continue;
    out.dx.push_back(static_cast<double>(match->pt.x) - p.x);
    out.dy.push_back(static_cast<double>(match->pt.y) - p.y);
  }
  return out;
}

inline double Median(std::vector<double> v) {
  if (v.empty())
    return std::nan("");
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

} // namespace ptzmr::testing
