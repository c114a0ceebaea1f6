// SIFT features (Lowe 2004) through OpenCV 4.6's cv::SIFT, with its keypoint position bias removed.
//
// Why a correction: cv::SIFT doubles the image first (firstOctave = −1) with
// resize(INTER_LINEAR_EXACT), whose pixel i sits at i/2 − 0.25 in the input; the detector then
// reports pyramid coordinates scaled by 2^octave · 0.5 without that −0.25, and octaves above are
// taken by exact decimation (INTER_NEAREST keeps pixels 0, 2, 4, …), so every keypoint of every octave
// is +0.25 px off in x and in y. An image and its mirror give x + x′ = W − 1 + 0.5 instead of W − 1.
// Between images of different focal lengths f₁, f₂ the offset becomes an angle bias of
// 0.25 · (1/f₁ − 1/f₂) rad, which a tracker and a map builder cannot afford. DetectSift subtracts
// kOpenCvSiftKeypointOffsetPx; tests/features/sift_test.cc measures it (mirror symmetry, a known
// sub-pixel shift, a known scale change) and fails if the correction breaks or comes back twice.
//
// Always detect through this header, never through cv::SIFT directly.
#pragma once

#include <Eigen/Core>
#include <cstddef>
#include <opencv2/core.hpp>
#include <opencv2/features2d.hpp>
#include <vector>

namespace ptzmr {

// The position bias of OpenCV 4.6's SIFT keypoints, px, the same in x and in y (see above).
inline constexpr double kOpenCvSiftKeypointOffsetPx = 0.25;

struct SiftOptions {
  // Keep at most this many keypoints, the strongest by |response| (0 = all). A keypoint with several
  // orientations counts once per orientation, as OpenCV returns it.
  int max_features = 4000;
  // cv::SIFT's parameters (defaults as Lowe's and OpenCV's).
  int octave_layers = 3;
  double contrast_threshold = 0.04;
  double edge_threshold = 10.0;
  double sigma = 1.6;
  // Views of little texture (sky above a band of dark foliage, a hazy distance): when fewer than
  // low_texture_features keypoints pass contrast_threshold, the image is detected again at
  // low_texture_contrast_threshold (0 features = never). Lowe's threshold is tuned for well-textured
  // images; in such views it leaves too few features to verify any pair (measured on 320×180 views
  // of a real panorama: 13–36 at 0.04, 116–253 at 0.01). Off by default; the map builder turns it on.
  int low_texture_features = 0;
  double low_texture_contrast_threshold = 0.01;
  // Detect on the image resized by this factor (INTER_AREA; 1 = full resolution) and report keypoints
  // in full-resolution pixels (x = (x_small + 0.5) / scale − 0.5, size / scale). About 1/scale² less
  // work; for the map's pose stage, whose matches are then refined at full resolution (match_refine.h).
  // A low-texture view (above) still short of low_texture_features·scale² keypoints at the reduced
  // scale is detected at full resolution.
  double detection_scale = 1.0;
  // Subtract kOpenCvSiftKeypointOffsetPx from x and y of every keypoint (see the file comment).
  bool correct_keypoint_offset = true;

  // Throws Error on a value cv::SIFT cannot use.
  void Check() const;
};

// Keypoints and their descriptors, row i of descriptors belonging to keypoints[i].
struct FeatureSet {
  std::vector<cv::KeyPoint> keypoints; // pixel convention of CONVENTIONS §1 (corrected)
  cv::Mat descriptors;                 // CV_32F, N × 128 (empty when N = 0)

  std::size_t size() const { return keypoints.size(); }
  bool empty() const { return keypoints.empty(); }
  // Pixel (x, y) of keypoint i.
  Eigen::Vector2d Pixel(std::size_t i) const {
    return {static_cast<double>(keypoints[i].pt.x), static_cast<double>(keypoints[i].pt.y)};
  }
  // Pixels of all keypoints, in order.
  std::vector<Eigen::Vector2d> Pixels() const;
};

// SIFT keypoints and descriptors of an image (8-bit or 16-bit, 1, 3 or 4 channels; colour is
// converted to grey inside). mask: empty, or CV_8U of the image's size (detect where non-zero).
// Returns at most options.max_features keypoints, strongest first. An empty or featureless image gives
// an empty set. Throws Error on an image type or mask it cannot use; options are Check()ed.
FeatureSet DetectSift(const cv::Mat& image, const SiftOptions& options, const cv::Mat& mask = cv::Mat());

// DetectSift of every image, on up to num_threads threads (0 = hardware concurrency; cv::SIFT is only
// partly parallel inside). Results in image order.
std::vector<FeatureSet> DetectSiftEach(const std::vector<cv::Mat>& images, const SiftOptions& options,
                                       int num_threads = 0);

// The same with a detector kept between calls (saves re-creating cv::SIFT per frame). Not thread-safe:
// use one per thread.
class SiftDetector {
public:
  explicit SiftDetector(const SiftOptions& options);
  FeatureSet Detect(const cv::Mat& image, const cv::Mat& mask = cv::Mat());
  const SiftOptions& options() const { return options_; }

private:
  SiftOptions options_;
  cv::Ptr<cv::Feature2D> sift_;
  cv::Ptr<cv::Feature2D> low_texture_sift_; // null when low_texture_features is 0
};

} // namespace ptzmr
