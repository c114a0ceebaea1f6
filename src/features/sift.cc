#include "ptzmr/features/sift.h"

#include "ptzmr/util/error.h"
#include "ptzmr/util/parallel.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <string>

namespace ptzmr {
namespace {

// 8-bit grey for cv::SIFT (which converts itself, but only from 8-bit BGR, and keeps 16-bit as is).
cv::Mat ToGrey8(const cv::Mat& image) {
  Require(image.dims == 2, "SIFT: the image must be two-dimensional");
  const int depth = image.depth();
  Require(depth == CV_8U || depth == CV_16U || depth == CV_32F,
          "SIFT: unsupported image depth (use 8-bit, 16-bit or float images)");
  cv::Mat grey;
  switch (image.channels()) {
  case 1:
    grey = image;
    break;
  case 3:
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
    break;
  case 4:
    cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
    break;
  default:
    throw Error("SIFT: the image must have 1, 3 or 4 channels, not " + std::to_string(image.channels()));
  }
  if (depth == CV_16U) {
    grey.convertTo(grey, CV_8U, 1.0 / 257.0);
  } else if (depth == CV_32F) {
    grey.convertTo(grey, CV_8U, 255.0); // float images are taken to be in [0, 1]
  }
  return grey;
}

} // namespace

void SiftOptions::Check() const {
  Require(max_features >= 0, "SIFT: max_features must be >= 0 (0 = all)");
  Require(octave_layers >= 1 && octave_layers <= 10, "SIFT: octave_layers must be in [1, 10]");
  Require(std::isfinite(contrast_threshold) && contrast_threshold >= 0.0,
          "SIFT: contrast_threshold must be a finite number >= 0");
  Require(std::isfinite(edge_threshold) && edge_threshold > 0.0, "SIFT: edge_threshold must be > 0");
  Require(std::isfinite(detection_scale) && detection_scale > 0.05 && detection_scale <= 1.0,
          "SIFT: detection_scale must lie in (0.05, 1]");
  Require(low_texture_features >= 0, "SIFT: low_texture_features must be >= 0 (0 = never)");
  Require(std::isfinite(low_texture_contrast_threshold) && low_texture_contrast_threshold >= 0.0,
          "SIFT: low_texture_contrast_threshold must be a finite number >= 0");
  Require(std::isfinite(sigma) && sigma > 0.0 && sigma < 10.0, "SIFT: sigma must be in (0, 10)");
}

std::vector<Eigen::Vector2d> FeatureSet::Pixels() const {
  std::vector<Eigen::Vector2d> pixels;
  pixels.reserve(keypoints.size());
  for (std::size_t i = 0; i < keypoints.size(); ++i)
    pixels.push_back(Pixel(i));
  return pixels;
}

SiftDetector::SiftDetector(const SiftOptions& options) : options_(options) {
  options_.Check();
  // nfeatures lets OpenCV drop the weak keypoints before computing descriptors (it keeps ties, so the
  // budget is enforced exactly again below).
  sift_ = cv::SIFT::create(options_.max_features, options_.octave_layers, options_.contrast_threshold,
                           options_.edge_threshold, options_.sigma);
  if (options_.low_texture_features > 0) {
    low_texture_sift_ =
        cv::SIFT::create(options_.max_features, options_.octave_layers,
                         options_.low_texture_contrast_threshold, options_.edge_threshold, options_.sigma);
  }
}

FeatureSet SiftDetector::Detect(const cv::Mat& image, const cv::Mat& mask) {
  FeatureSet features;
  features.descriptors = cv::Mat(0, 128, CV_32F);
  if (image.empty())
    return features;
  cv::Mat grey = ToGrey8(image);
  cv::Mat detection_mask = mask;
  if (!mask.empty()) {
    Require(mask.type() == CV_8UC1 && mask.size() == image.size(),
            "SIFT: the mask must be 8-bit, one channel, of the image's size");
  }
  // A constant image has no extrema; skip the pyramid.
  double min_value = 0.0, max_value = 0.0;
  cv::minMaxLoc(grey, &min_value, &max_value);
  if (max_value - min_value < 1.0)
    return features;

  double scale = options_.detection_scale;
  const cv::Mat full_grey = grey;
  if (scale < 1.0) {
    cv::resize(full_grey, grey, cv::Size(), scale, scale, cv::INTER_AREA);
    if (!mask.empty())
      cv::resize(mask, detection_mask, grey.size(), 0.0, 0.0, cv::INTER_NEAREST);
  }
  std::vector<cv::KeyPoint> keypoints;
  cv::Mat descriptors;
  sift_->detectAndCompute(grey, detection_mask, keypoints, descriptors);
  if (low_texture_sift_ && static_cast<int>(keypoints.size()) < options_.low_texture_features) {
    keypoints.clear();
    low_texture_sift_->detectAndCompute(grey, detection_mask, keypoints, descriptors);
    // Still short at a reduced scale (the count falls with the area, so the bar is scaled by scale²):
    // the view's few structures may be finer than the reduced image shows; detect at full resolution.
    if (scale < 1.0 &&
        static_cast<double>(keypoints.size()) < options_.low_texture_features * scale * scale) {
      scale = 1.0;
      keypoints.clear();
      low_texture_sift_->detectAndCompute(full_grey, mask, keypoints, descriptors);
    }
  }
  if (keypoints.empty())
    return features;

  // Strongest first; ties by position so the order does not depend on OpenCV's internal order.
  std::vector<int> order(keypoints.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
    const cv::KeyPoint& ka = keypoints[static_cast<std::size_t>(a)];
    const cv::KeyPoint& kb = keypoints[static_cast<std::size_t>(b)];
    const float ra = std::abs(ka.response), rb = std::abs(kb.response);
    if (ra != rb)
      return ra > rb;
    if (ka.pt.y != kb.pt.y)
      return ka.pt.y < kb.pt.y;
    if (ka.pt.x != kb.pt.x)
      return ka.pt.x < kb.pt.x;
    return ka.angle < kb.angle;
  });
  std::size_t keep = order.size();
  if (options_.max_features > 0)
    keep = std::min(keep, static_cast<std::size_t>(options_.max_features));

  const auto offset =
      static_cast<float>(options_.correct_keypoint_offset ? kOpenCvSiftKeypointOffsetPx : 0.0);
  features.keypoints.reserve(keep);
  features.descriptors.create(static_cast<int>(keep), descriptors.cols, CV_32F);
  for (std::size_t i = 0; i < keep; ++i) {
    const int source = order[i];
    cv::KeyPoint keypoint = keypoints[static_cast<std::size_t>(source)];
    keypoint.pt.x -= offset;
    keypoint.pt.y -= offset;
    if (scale < 1.0) { // pixel centres at integers in both images (CONVENTIONS §1)
      keypoint.pt.x = static_cast<float>((static_cast<double>(keypoint.pt.x) + 0.5) / scale - 0.5);
      keypoint.pt.y = static_cast<float>((static_cast<double>(keypoint.pt.y) + 0.5) / scale - 0.5);
      keypoint.size = static_cast<float>(static_cast<double>(keypoint.size) / scale);
    }
    features.keypoints.push_back(keypoint);
    descriptors.row(source).copyTo(features.descriptors.row(static_cast<int>(i)));
  }
  return features;
}

FeatureSet DetectSift(const cv::Mat& image, const SiftOptions& options, const cv::Mat& mask) {
  SiftDetector detector(options);
  return detector.Detect(image, mask);
}

std::vector<FeatureSet> DetectSiftEach(const std::vector<cv::Mat>& images, const SiftOptions& options,
                                       int num_threads) {
  options.Check();
  Require(num_threads >= 0, "SIFT: num_threads must not be negative");
  std::vector<FeatureSet> features(images.size());
  ParallelFor(images.size(), num_threads,
              [&](std::size_t i) { features[i] = DetectSift(images[i], options); });
  return features;
}

} // namespace ptzmr
