// SIFT through ptzmr: the keypoint position correction (mirror symmetry, scale change, known sub-pixel
// shift), the strongest-N budget, and bad or featureless input.
#include "ptzmr/features/sift.h"
#include "ptzmr/util/error.h"
#include "test_images.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>

namespace ptzmr {
namespace {

using testing::Median;
using testing::PairByPosition;
using testing::PairResiduals;

SiftOptions AllFeatures(bool correct) {
  SiftOptions options;
  options.max_features = 0;
  options.correct_keypoint_offset = correct;
  return options;
}

struct Texture {
  const char* name;
  cv::Mat image;
};

std::vector<Texture> Textures() {
  return {{"procedural", testing::ProceduralTexture(640, 360, 7)}, {"panorama", testing::PanoramaCrop()}};
}

// Median of x + x′ − (W − 1) over keypoints paired between an image and its left-right mirror, and of
// y + y′ − (H − 1) for the up-down mirror. An unbiased detector gives 0.
struct MirrorSums {
  double x, y;
  std::size_t pairs_x, pairs_y, features;
};
MirrorSums MeasureMirror(const cv::Mat& image, const SiftOptions& options) {
  const FeatureSet features = DetectSift(image, options);
  cv::Mat flipped_x, flipped_y;
  cv::flip(image, flipped_x, 1);
  cv::flip(image, flipped_y, 0);
  const double w = image.cols, h = image.rows;
  const PairResiduals rx =
      PairByPosition(features, DetectSift(flipped_x, options),
                     [&](const cv::Point2d& p) { return cv::Point2d(w - 1.0 - p.x, p.y); });
  const PairResiduals ry =
      PairByPosition(features, DetectSift(flipped_y, options),
                     [&](const cv::Point2d& p) { return cv::Point2d(p.x, h - 1.0 - p.y); });
  return {Median(rx.dx), Median(ry.dy), rx.dx.size(), ry.dy.size(), features.size()};
}

// Mirror symmetry, corrected: x + x′ = W − 1. Measured here: exactly 0 (median) on both textures. Fails
// if the correction is lost (+0.5) or applied twice (−0.5).
TEST(SiftOffset, MirrorSymmetryHoldsWithCorrection) {
  for (const Texture& texture : Textures()) {
    ASSERT_FALSE(texture.image.empty()) << texture.name;
    const MirrorSums sums = MeasureMirror(texture.image, AllFeatures(true));
    SCOPED_TRACE(texture.name);
    EXPECT_GT(sums.features, 500u);
    EXPECT_GT(sums.pairs_x, sums.features * 3 / 4);
    EXPECT_GT(sums.pairs_y, sums.features * 3 / 4);
    EXPECT_NEAR(sums.x, 0.0, 0.02);
    EXPECT_NEAR(sums.y, 0.0, 0.02);
  }
}

// Detection at a reduced scale (the map's pose stage) reports full-resolution pixels: x + x′ = W − 1
// holds as well. Fails by −1 px if the mapping (x + 0.5) / scale − 0.5 loses its half-pixel terms.
TEST(SiftOffset, MirrorSymmetryHoldsAtReducedDetectionScale) {
  for (const Texture& texture : Textures()) {
    SiftOptions options = AllFeatures(true);
    options.detection_scale = 0.5;
    const MirrorSums sums = MeasureMirror(texture.image, options);
    SCOPED_TRACE(texture.name);
    EXPECT_GT(sums.features, 150u);
    EXPECT_GT(sums.pairs_x, sums.features * 3 / 4);
    EXPECT_GT(sums.pairs_y, sums.features * 3 / 4);
    EXPECT_NEAR(sums.x, 0.0, 0.04);
    EXPECT_NEAR(sums.y, 0.0, 0.04);
  }
}

// The raw OpenCV 4.6 detector: x + x′ = W − 1 + 0.5, i.e. +0.25 px per keypoint. If OpenCV ever fixes
// this, the test fails and kOpenCvSiftKeypointOffsetPx must be revisited.
TEST(SiftOffset, RawOpenCvKeypointsSitAQuarterPixelOff) {
  const MirrorSums sums = MeasureMirror(testing::PanoramaCrop(), AllFeatures(false));
  EXPECT_NEAR(sums.x, 2.0 * kOpenCvSiftKeypointOffsetPx, 0.02);
  EXPECT_NEAR(sums.y, 2.0 * kOpenCvSiftKeypointOffsetPx, 0.02);
}

// A zoom about the centre (x′ = s (x − c) + c) turns a constant offset b into a residual b (1 − s): the
// bias between images of different focal lengths. Measured uncorrected: b = 0.247–0.255 px; corrected
// residual below 0.005 px.
TEST(SiftOffset, ScaleChangeLeavesNoResidual) {
  for (const Texture& texture : Textures()) {
    const cv::Mat& image = texture.image;
    const double cx = (image.cols - 1) / 2.0, cy = (image.rows - 1) / 2.0;
    for (const double s : {1.5, 0.7}) {
      SCOPED_TRACE(std::string(texture.name) + " scale " + std::to_string(s));
      const cv::Mat affine = (cv::Mat_<double>(2, 3) << s, 0.0, (1.0 - s) * cx, 0.0, s, (1.0 - s) * cy);
      cv::Mat zoomed;
      cv::warpAffine(image, zoomed, affine, image.size(), cv::INTER_LANCZOS4, cv::BORDER_REFLECT);
      auto predict = [&](const cv::Point2d& p) {
        return cv::Point2d(s * (p.x - cx) + cx, s * (p.y - cy) + cy);
      };
      for (const bool correct : {true, false}) {
        const PairResiduals r = PairByPosition(DetectSift(image, AllFeatures(correct)),
                                               DetectSift(zoomed, AllFeatures(correct)), predict, 1.0, s);
        ASSERT_GT(r.dx.size(), 300u);
        const double expected = correct ? 0.0 : kOpenCvSiftKeypointOffsetPx * (1.0 - s);
        EXPECT_NEAR(Median(r.dx), expected, 0.01) << "correct=" << correct;
        EXPECT_NEAR(Median(r.dy), expected, 0.01) << "correct=" << correct;
      }
    }
  }
}

// A known sub-pixel shift, made exactly: an 8× texture moved by whole fine pixels, then area-reduced.
// (A bicubic warpAffine is not exact: it biases the shift by up to 0.03 px; Lanczos4 by ~0.01 px.)
// Measured: residual median below 0.003 px.
TEST(SiftOffset, KnownSubpixelShiftIsRecoveredWithoutBias) {
  constexpr int kFine = 8;
  cv::Mat fine;
  cv::resize(testing::PanoramaCrop(), fine, cv::Size(), kFine, kFine, cv::INTER_CUBIC);
  const cv::Size size(fine.cols - 4 * kFine, fine.rows - 4 * kFine);
  auto render = [&](int shift_x_fine, int shift_y_fine) {
    cv::Mat out;
    cv::resize(fine(cv::Rect(cv::Point(2 * kFine - shift_x_fine, 2 * kFine - shift_y_fine), size)), out,
               cv::Size(), 1.0 / kFine, 1.0 / kFine, cv::INTER_AREA);
    return out;
  };
  const FeatureSet base = DetectSift(render(0, 0), AllFeatures(true));
  for (const auto& [sx, sy] : std::vector<std::pair<int, int>>{{3, -5}, {1, 7}, {-6, 2}}) {
    const double dx = static_cast<double>(sx) / kFine, dy = static_cast<double>(sy) / kFine;
    SCOPED_TRACE("shift " + std::to_string(dx) + ", " + std::to_string(dy));
    const PairResiduals r =
        PairByPosition(base, DetectSift(render(sx, sy), AllFeatures(true)),
                       [&](const cv::Point2d& p) { return cv::Point2d(p.x + dx, p.y + dy); });
    ASSERT_GT(r.dx.size(), base.size() * 2 / 3);
    EXPECT_NEAR(Median(r.dx), 0.0, 0.01);
    EXPECT_NEAR(Median(r.dy), 0.0, 0.01);
  }
}

TEST(Sift, BudgetKeepsTheStrongest) {
  const cv::Mat& image = testing::PanoramaCrop();
  const FeatureSet all = DetectSift(image, AllFeatures(true));
  ASSERT_GT(all.size(), 1000u);
  SiftOptions options;
  options.max_features = 200;
  const FeatureSet some = DetectSift(image, options);
  ASSERT_EQ(some.size(), 200u);
  ASSERT_EQ(some.descriptors.rows, 200);
  ASSERT_EQ(some.descriptors.cols, 128);
  ASSERT_EQ(some.descriptors.type(), CV_32F);
  for (std::size_t i = 1; i < some.size(); ++i) {
    EXPECT_GE(std::abs(some.keypoints[i - 1].response), std::abs(some.keypoints[i].response));
  }
  // The same 200 as the strongest 200 of the unlimited run, with the same descriptors.
  for (std::size_t i = 0; i < some.size(); ++i) {
    EXPECT_EQ(some.keypoints[i].pt, all.keypoints[i].pt) << i;
    EXPECT_EQ(cv::norm(some.descriptors.row(static_cast<int>(i)), all.descriptors.row(static_cast<int>(i))),
              0.0);
  }
  EXPECT_EQ(some.Pixel(3), Eigen::Vector2d(some.keypoints[3].pt.x, some.keypoints[3].pt.y));
  EXPECT_EQ(some.Pixels().size(), some.size());
}

TEST(Sift, ColourAndGreyGiveTheSameFeatures) {
  const cv::Mat& grey = testing::PanoramaCrop();
  cv::Mat bgr, bgra;
  cv::cvtColor(grey, bgr, cv::COLOR_GRAY2BGR);
  cv::cvtColor(grey, bgra, cv::COLOR_GRAY2BGRA);
  SiftOptions options;
  options.max_features = 500;
  const FeatureSet a = DetectSift(grey, options), b = DetectSift(bgr, options), c = DetectSift(bgra, options);
  ASSERT_EQ(a.size(), b.size());
  ASSERT_EQ(a.size(), c.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a.keypoints[i].pt, b.keypoints[i].pt);
    EXPECT_EQ(a.keypoints[i].pt, c.keypoints[i].pt);
  }
}

TEST(Sift, MaskRestrictsDetection) {
  const cv::Mat& image = testing::PanoramaCrop();
  cv::Mat mask(image.size(), CV_8U, cv::Scalar(0));
  mask(cv::Rect(0, 0, image.cols / 2, image.rows)).setTo(255);
  const FeatureSet features = DetectSift(image, AllFeatures(true), mask);
  ASSERT_GT(features.size(), 100u);
  for (const cv::KeyPoint& k : features.keypoints)
    EXPECT_LT(static_cast<double>(k.pt.x), image.cols / 2.0);
  EXPECT_THROW(DetectSift(image, AllFeatures(true), cv::Mat(10, 10, CV_8U, cv::Scalar(1))), Error);
}

TEST(Sift, FeaturelessAndEmptyImagesGiveEmptySets) {
  SiftOptions options;
  for (const cv::Mat& image : {cv::Mat(), cv::Mat(360, 640, CV_8U, cv::Scalar(0)),
                               cv::Mat(360, 640, CV_8UC3, cv::Scalar(255, 255, 255)),
                               cv::Mat(3, 3, CV_8U, cv::Scalar(7)), cv::Mat(1, 1, CV_8U, cv::Scalar(200))}) {
    const FeatureSet features = DetectSift(image, options);
    EXPECT_TRUE(features.empty());
    EXPECT_EQ(features.descriptors.rows, 0);
  }
  // Tiny but not constant: must not crash (features or not).
  cv::Mat tiny(4, 5, CV_8U);
  cv::randu(tiny, 0, 255);
  EXPECT_NO_THROW(DetectSift(tiny, options));
  // A smooth ramp has no blobs.
  cv::Mat ramp(360, 640, CV_8U);
  for (int c = 0; c < ramp.cols; ++c)
    ramp.col(c).setTo(c * 255 / (ramp.cols - 1));
  EXPECT_LT(DetectSift(ramp, options).size(), 5u);
}

// A low-texture view still short of low_texture_features·scale² keypoints at a reduced detection
// scale is detected again at full resolution; above that bar the reduced-scale detection stands.
TEST(Sift, LowTextureViewAtReducedScaleFallsBackToFullResolution) {
  const cv::Mat image = testing::PanoramaCrop();
  SiftOptions low; // what the low-texture detector finds, at full and at half scale
  low.max_features = 0;
  low.contrast_threshold = 0.01;
  const FeatureSet full = DetectSift(image, low);
  low.detection_scale = 0.5;
  const std::size_t half_count = DetectSift(image, low).size();
  ASSERT_GT(half_count, 0u);
  ASSERT_GT(full.size(), half_count);

  SiftOptions options;
  options.max_features = 0;
  options.detection_scale = 0.5;
  options.contrast_threshold = 1.0; // nothing passes: always the low-texture detector
  options.low_texture_contrast_threshold = 0.01;
  options.low_texture_features = static_cast<int>(4 * half_count + 4); // bar = half_count + 1
  const FeatureSet fallback = DetectSift(image, options);
  ASSERT_EQ(fallback.size(), full.size());
  for (std::size_t i = 0; i < full.size(); ++i) {
    EXPECT_EQ(fallback.keypoints[i].pt, full.keypoints[i].pt);
    EXPECT_EQ(fallback.keypoints[i].size, full.keypoints[i].size);
  }
  options.low_texture_features = static_cast<int>(4 * half_count); // bar = half_count
  EXPECT_EQ(DetectSift(image, options).size(), half_count);
}

TEST(Sift, OtherDepthsAndBadInput) {
  const cv::Mat& grey = testing::PanoramaCrop();
  cv::Mat wide, real;
  grey.convertTo(wide, CV_16U, 257.0);
  grey.convertTo(real, CV_32F, 1.0 / 255.0);
  SiftOptions options;
  options.max_features = 300;
  const FeatureSet a = DetectSift(grey, options);
  EXPECT_EQ(DetectSift(wide, options).size(), a.size());
  EXPECT_EQ(DetectSift(real, options).size(), a.size());
  EXPECT_THROW(DetectSift(cv::Mat(20, 20, CV_8UC2, cv::Scalar(1, 2)), options), Error);
  EXPECT_THROW(DetectSift(cv::Mat(20, 20, CV_64F, cv::Scalar(1)), options), Error);
}

TEST(Sift, OptionsAreChecked) {
  SiftOptions options;
  EXPECT_NO_THROW(options.Check());
  options.max_features = -1;
  EXPECT_THROW(options.Check(), Error);
  options = SiftOptions();
  options.sigma = 0.0;
  EXPECT_THROW(options.Check(), Error);
  EXPECT_THROW(DetectSift(testing::PanoramaCrop(), options), Error);
  options = SiftOptions();
  options.octave_layers = 0;
  EXPECT_THROW(SiftDetector{options}, Error);
}

} // namespace
} // namespace ptzmr
