// Background per view: occluders present in fewer than half the frames are removed (measured against
// the clean image), noise is averaged down, moving pixels are flagged, bad input is refused.
#include "ptzmr/map/background.h"
#include "ptzmr/util/error.h"
#include "testing/testing.h"

#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <random>

namespace ptzmr {
namespace {

cv::Mat CleanImage(int type, unsigned seed) {
  cv::Mat noise(240, 320, CV_8UC3);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::UNIFORM, 0, 256);
  cv::GaussianBlur(noise, noise, cv::Size(0, 0), 3.0);
  cv::normalize(noise, noise, 20, 235, cv::NORM_MINMAX);
  cv::Mat out;
  if (CV_MAT_DEPTH(type) == CV_16U) {
    noise.convertTo(out, CV_16UC3, 257.0);
  } else if (CV_MAT_DEPTH(type) == CV_32F) {
    noise.convertTo(out, CV_32FC3, 1.0 / 255.0);
  } else {
    out = noise;
  }
  return out;
}

struct Frames {
  std::vector<cv::Mat> frames;
  cv::Mat occluded; // CV_8U, 255 where some frame has an occluder
};

// num_frames noisy copies; `occluded_frames` of them carry a rectangle (a "person") at a different
// place each, so no pixel is covered in more than occluded_frames frames.
Frames MakeFrames(const cv::Mat& clean, int num_frames, int occluded_frames, double noise_sigma,
                  unsigned seed) {
  std::mt19937 rng(seed);
  Frames f;
  f.occluded = cv::Mat::zeros(clean.size(), CV_8U);
  const double scale = clean.depth() == CV_16U ? 257.0 : clean.depth() == CV_32F ? 1.0 / 255.0 : 1.0;
  for (int k = 0; k < num_frames; ++k) {
    cv::Mat frame;
    clean.convertTo(frame, CV_32FC3);
    cv::Mat noise(clean.size(), CV_32FC3);
    cv::randn(noise, 0.0, noise_sigma * scale);
    frame += noise;
    cv::Mat out;
    frame.convertTo(out, clean.type());
    for (int o = 0; o < occluded_frames; ++o) {
      if (k % occluded_frames != o || k >= occluded_frames * 2)
        continue;
      // Two occluders per occluded frame, each at its own place.
      for (int r = 0; r < 2; ++r) {
        const cv::Rect box(20 + 95 * o + 10 * r, 20 + 100 * r, 50, 90);
        out(box).setTo(cv::Scalar(255 * scale * (o % 2), 30 * scale, 200 * scale));
        f.occluded(box).setTo(255);
      }
    }
    f.frames.push_back(out);
  }
  return f;
}

TEST(MedianBackground, RemovesOccludersPresentInFewerThanHalfTheFrames) {
  const cv::Mat clean = CleanImage(CV_8UC3, 1);
  // 7 frames, occluders in frames 0..5 at three places: each pixel occluded in ≤ 2 frames (< 3.5).
  const Frames f = MakeFrames(clean, 7, 3, 3.0, 2);
  cv::Mat moving;
  const cv::Mat background = MedianBackground(f.frames, {}, &moving);
  ASSERT_EQ(background.type(), CV_8UC3);
  // Against the clean image, inside the occluded areas and everywhere.
  const double psnr_occluded = testing::Psnr(background, clean, f.occluded);
  const double psnr_all = testing::Psnr(background, clean);
  EXPECT_GT(psnr_occluded, 40.0); // σ = 3 noise on 5..7 frames averages to ≈ 1.2-1.3: ≈ 46 dB
  EXPECT_GT(psnr_all, 40.0);
  cv::Mat diff;
  cv::absdiff(background, clean, diff);
  double worst = 0.0;
  cv::minMaxLoc(diff.reshape(1), nullptr, &worst);
  EXPECT_LT(worst, 12.0); // no occluder pixel left (they differ by ≥ 30 levels)
  // A single frame is far worse in the occluded area (the test can fail).
  EXPECT_LT(testing::Psnr(f.frames[0], clean, f.occluded), 25.0);
  // The moving mask covers the occluders and little else.
  const double occluded_area = cv::countNonZero(f.occluded);
  cv::Mat hit;
  cv::bitwise_and(moving, f.occluded, hit);
  EXPECT_GT(cv::countNonZero(hit) / occluded_area, 0.99);
  cv::Mat false_alarm;
  cv::bitwise_and(moving, ~f.occluded, false_alarm);
  EXPECT_LT(cv::countNonZero(false_alarm) / static_cast<double>(clean.total()), 0.01);
}

TEST(MedianBackground, AveragingTheInliersIsLessNoisyThanThePlainMedian) {
  const cv::Mat clean = CleanImage(CV_8UC3, 3);
  const Frames f = MakeFrames(clean, 9, 1, 6.0, 4); // noise, one occluder in frames 0 and 1
  MedianBackgroundOptions plain;
  plain.average_inliers = false;
  const double psnr_median = testing::Psnr(MedianBackground(f.frames, plain), clean);
  const double psnr_refined = testing::Psnr(MedianBackground(f.frames), clean);
  // The median's efficiency is 2/π of the mean's: ≈ 2 dB of noise power.
  EXPECT_GT(psnr_refined, psnr_median + 1.0) << psnr_refined << " vs " << psnr_median;
}

TEST(MedianBackground, WorksOnSixteenBitAndFloatFrames) {
  for (int type : {CV_16UC3, CV_32FC3}) {
    const cv::Mat clean = CleanImage(type, 5);
    const Frames f = MakeFrames(clean, 5, 2, 2.0, 6);
    const cv::Mat background = MedianBackground(f.frames);
    ASSERT_EQ(background.type(), type);
    cv::Mat b8, c8;
    const double to8 = type == CV_16UC3 ? 1.0 / 257.0 : 255.0;
    background.convertTo(b8, CV_8UC3, to8);
    clean.convertTo(c8, CV_8UC3, to8);
    EXPECT_GT(testing::Psnr(b8, c8, f.occluded), 38.0) << "type " << type;
  }
}

TEST(MedianBackground, OneFrameIsReturnedAsItIs) {
  const cv::Mat clean = CleanImage(CV_8UC3, 7);
  cv::Mat moving;
  const cv::Mat out = MedianBackground({clean}, {}, &moving);
  EXPECT_EQ(cv::norm(out, clean, cv::NORM_INF), 0.0);
  EXPECT_EQ(cv::countNonZero(moving), 0);
}

TEST(MedianBackground, RefusesBadInput) {
  EXPECT_THROW(MedianBackground({}), Error);
  const cv::Mat a(10, 10, CV_8UC3, cv::Scalar::all(1));
  EXPECT_THROW(MedianBackground({a, cv::Mat(10, 11, CV_8UC3)}), Error);
  EXPECT_THROW(MedianBackground({a, cv::Mat(10, 10, CV_8UC1)}), Error);
  EXPECT_THROW(MedianBackground({cv::Mat(), cv::Mat()}), Error);
  EXPECT_THROW(MedianBackground({cv::Mat(4, 4, CV_64FC1), cv::Mat(4, 4, CV_64FC1)}), Error);
  MedianBackgroundOptions bad;
  bad.inlier_sigmas = -1.0;
  EXPECT_THROW(MedianBackground({a, a, a}, bad), Error);
}

} // namespace
} // namespace ptzmr
