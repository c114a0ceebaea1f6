// The panorama on views rendered from a known panorama at exact poses: it reproduces the source
// where covered (PSNR), across pan ±180° and at the zenith, corrects views of different exposure,
// and is transparent exactly where no view saw.
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/equirect.h"
#include "ptzmr/map/panorama.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/util/error.h"
#include "testing/testing.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

namespace ptzmr {
namespace {

// The real panorama at 2048 x 1024 (326 px/rad), decoded once.
const cv::Mat& Source() {
  static const cv::Mat source = [] {
    const cv::Mat full = cv::imread(testing::SharedData("panoramas/pannellum-examplepano.jpg").string());
    cv::Mat small;
    if (!full.empty())
      cv::resize(full, small, cv::Size(2048, 1024), 0, 0, cv::INTER_AREA);
    return small;
  }();
  return source;
}

const CameraIntrinsics kIntr = CameraIntrinsics::Centered(640, 360);
constexpr double kFocal = 2048.0 / (2.0 * kPi); // views at the source's resolution

std::vector<PtzPose> Poses() {
  std::vector<PtzPose> poses;
  for (double pan : {-150.0, -90.0, -30.0, 30.0, 90.0, 150.0})
    poses.push_back(PtzPose::FromDegrees(pan, 0.0, kFocal));
  for (double pan : {-120.0, 0.0, 120.0})
    poses.push_back(PtzPose::FromDegrees(pan, 45.0, kFocal));
  poses.push_back(PtzPose::FromDegrees(10.0, 88.0, kFocal)); // sees the zenith
  return poses;
}

std::vector<cv::Mat> Render(const std::vector<PtzPose>& poses, const std::vector<double>& gains = {}) {
  std::vector<cv::Mat> views;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    cv::Mat v = RenderView(Source(), poses[i], kIntr);
    if (!gains.empty())
      v.convertTo(v, CV_8UC3, gains[i]);
    views.push_back(v);
  }
  return views;
}

// Pixels of the 2048 x 1024 panorama seen by some view (exact projection), as CV_8U 255.
cv::Mat TrueCoverage(const std::vector<PtzPose>& poses) {
  const EquirectMapping mapping(2048, 1024);
  cv::Mat cover = cv::Mat::zeros(1024, 2048, CV_8U);
  for (int r = 0; r < 1024; ++r) {
    for (int c = 0; c < 2048; ++c) {
      const Eigen::Vector3d ray = mapping.RayFromPixel(Eigen::Vector2d(c, r));
      for (const PtzPose& p : poses) {
        if (ProjectRayInMount(ray, p, kIntr).in_image) {
          cover.at<std::uint8_t>(r, c) = 255;
          break;
        }
      }
    }
  }
  return cover;
}

cv::Mat Bgr(const cv::Mat& bgra) {
  cv::Mat bgr;
  cv::cvtColor(bgra, bgr, cv::COLOR_BGRA2BGR);
  return bgr;
}

cv::Mat Alpha(const cv::Mat& bgra) {
  cv::Mat a;
  cv::extractChannel(bgra, a, 3);
  return a;
}

cv::Mat Erode(const cv::Mat& mask, int px) {
  cv::Mat out;
  cv::erode(mask, out, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * px + 1, 2 * px + 1)),
            cv::Point(-1, -1), 1, cv::BORDER_CONSTANT, 0);
  return out;
}

struct Composed {
  std::vector<PtzPose> poses;
  PanoramaReport report;
  cv::Mat coverage;
};

const Composed& Default() {
  static const Composed c = [] {
    Composed out;
    out.poses = Poses();
    out.report = ComposePanorama(Render(out.poses), out.poses, kIntr, PanoramaOptions{});
    out.coverage = TrueCoverage(out.poses);
    return out;
  }();
  return c;
}

TEST(ComposePanorama, ReproducesTheSourceWhereCovered) {
  ASSERT_FALSE(Source().empty());
  const Composed& c = Default();
  ASSERT_TRUE(c.report.success);
  ASSERT_EQ(c.report.panorama.size(), cv::Size(2048, 1024)); // 2π f_max
  ASSERT_EQ(c.report.panorama.type(), CV_8UC4);
  EXPECT_NEAR(c.report.px_per_rad, kFocal, 0.1);
  EXPECT_TRUE(c.report.unused_views.empty());
  const cv::Mat inner = Erode(c.coverage, 3);
  const double psnr = testing::Psnr(Bgr(c.report.panorama), Source(), inner);
  // Two resamplings (source → view, view → panorama) of a real photograph: ≈ 32 dB measured.
  EXPECT_GT(psnr, 30.0) << psnr;
  // Across pan ±180° (columns 0..40 and 2008..2047) and around the zenith (rows 0..30).
  cv::Mat seam_band = cv::Mat::zeros(inner.size(), CV_8U);
  seam_band.colRange(0, 40).setTo(255);
  seam_band.colRange(2008, 2048).setTo(255);
  cv::bitwise_and(seam_band, inner, seam_band);
  ASSERT_GT(cv::countNonZero(seam_band), 10000);
  EXPECT_GT(testing::Psnr(Bgr(c.report.panorama), Source(), seam_band), 30.0);
  cv::Mat zenith = cv::Mat::zeros(inner.size(), CV_8U);
  zenith.rowRange(0, 30).setTo(255);
  cv::bitwise_and(zenith, inner, zenith);
  ASSERT_GT(cv::countNonZero(zenith), 30000);
  EXPECT_GT(testing::Psnr(Bgr(c.report.panorama), Source(), zenith), 30.0);
}

TEST(ComposePanorama, IsTransparentExactlyWhereNoViewSaw) {
  const Composed& c = Default();
  const cv::Mat alpha = Alpha(c.report.panorama);
  // Outside the coverage grown by one pixel: alpha 0; inside it shrunk by one pixel: 255.
  cv::Mat grown;
  cv::dilate(c.coverage, grown, cv::Mat());
  cv::Mat leak;
  cv::bitwise_and(alpha, ~grown, leak);
  EXPECT_EQ(cv::countNonZero(leak), 0);
  cv::Mat inner = Erode(c.coverage, 1), holes;
  cv::bitwise_and(inner, ~alpha, holes);
  EXPECT_EQ(cv::countNonZero(holes), 0);
  EXPECT_GT(cv::countNonZero(~grown), 100000); // the nadir is unseen: the test has something to check
  cv::Mat a = Alpha(c.report.panorama);
  EXPECT_EQ(c.report.covered, cv::boundingRect(a));
}

TEST(ComposePanorama, GainCompensationCorrectsViewsOfDifferentExposure) {
  const std::vector<PtzPose> poses = Poses();
  const std::vector<double> gains = {0.8, 1.2, 0.9, 1.15, 0.85, 1.1, 1.0, 0.9, 1.1, 1.05};
  // Exposures on a darkened source (×0.75), so that no gain saturates a pixel: saturation, not the
  // compensation, would then decide the error.
  std::vector<cv::Mat> views = Render(poses);
  for (std::size_t i = 0; i < views.size(); ++i)
    views[i].convertTo(views[i], CV_8UC3, 0.75 * gains[i]);
  cv::Mat dark_source;
  Source().convertTo(dark_source, CV_8UC3, 0.75);
  const cv::Mat inner = Erode(Default().coverage, 3);
  PanoramaOptions no_gain;
  no_gain.gain_compensation = false;
  const PanoramaReport with = ComposePanorama(views, poses, kIntr, PanoramaOptions{});
  const PanoramaReport without = ComposePanorama(views, poses, kIntr, no_gain);
  // Up to one overall exposure (the gauge of the gains): fit it by least squares, then compare.
  auto psnr_after_global_gain = [&](const cv::Mat& bgra) {
    cv::Mat a, b;
    Bgr(bgra).convertTo(a, CV_64FC3);
    dark_source.convertTo(b, CV_64FC3);
    cv::Mat m3;
    cv::cvtColor(inner, m3, cv::COLOR_GRAY2BGR);
    m3.convertTo(m3, CV_64FC3, 1.0 / 255.0);
    const double k = cv::sum(a.mul(b).mul(m3))[0] / cv::sum(a.mul(a).mul(m3))[0];
    cv::Mat scaled;
    Bgr(bgra).convertTo(scaled, CV_8UC3, k);
    return testing::Psnr(scaled, dark_source, inner);
  };
  const double psnr_with = psnr_after_global_gain(with.panorama);
  const double psnr_without = psnr_after_global_gain(without.panorama);
  const double psnr_equal =
      testing::Psnr(Bgr(Default().report.panorama), Source(), inner) - 20.0 * std::log10(1.0 / 0.75);
  std::printf("PSNR: equal exposures %.2f dB (on the darkened scale), compensated %.2f dB, not %.2f dB\n",
              psnr_equal, psnr_with, psnr_without);
  EXPECT_GT(psnr_with, psnr_equal - 1.0) << psnr_with << " vs " << psnr_equal;
  EXPECT_GT(psnr_with, psnr_without + 3.0) << psnr_with << " vs " << psnr_without;
  // The gains undo the exposures up to one common factor, within 0.5 % (0.1 % measured).
  double mean = 0.0;
  for (std::size_t i = 0; i < gains.size(); ++i)
    mean += with.gains[i] * gains[i] / static_cast<double>(gains.size());
  for (std::size_t i = 0; i < gains.size(); ++i) {
    std::printf("view %zu: exposure %.2f, gain %.4f, product / mean %.4f\n", i, gains[i], with.gains[i],
                with.gains[i] * gains[i] / mean);
    EXPECT_NEAR(with.gains[i] * gains[i] / mean, 1.0, 0.005) << i;
  }
  for (double g : without.gains)
    EXPECT_EQ(g, 1.0);
}

TEST(ComposePanorama, SeamAndBlendVariantsAllCoverTheSameArea) {
  const std::vector<PtzPose> poses = {PtzPose::FromDegrees(170.0, 0.0, kFocal),
                                      PtzPose::FromDegrees(-160.0, 10.0, kFocal)};
  const std::vector<cv::Mat> views = Render(poses);
  const cv::Mat coverage = TrueCoverage(poses);
  for (auto seams :
       {PanoramaOptions::Seams::kNone, PanoramaOptions::Seams::kVoronoi, PanoramaOptions::Seams::kGraphCut}) {
    for (auto blend : {PanoramaOptions::Blend::kFeather, PanoramaOptions::Blend::kMultiBand}) {
      PanoramaOptions o;
      o.seams = seams;
      o.blend = blend;
      const PanoramaReport r = ComposePanorama(views, poses, kIntr, o);
      const cv::Mat alpha = Alpha(r.panorama);
      cv::Mat holes;
      cv::bitwise_and(Erode(coverage, 1), ~alpha, holes);
      EXPECT_EQ(cv::countNonZero(holes), 0);
      EXPECT_GT(testing::Psnr(Bgr(r.panorama), Source(), Erode(coverage, 3)), 30.0);
      // Coverage across ±180°: the bounding box spans the whole width.
      EXPECT_EQ(r.covered.width, 2048);
    }
  }
}

// Many views are cut on a coarser seam grid (seam_total_megapix): forced here on 10 views, the
// panorama still covers exactly what the views saw and reproduces the source.
TEST(ComposePanorama, ACappedSeamGridKeepsTheCoverageAndTheSource) {
  const Composed& c = Default();
  PanoramaOptions o;
  o.seam_total_megapix = 0.1; // about a fifth of the default grid's resolution on these views
  const PanoramaReport r = ComposePanorama(Render(c.poses), c.poses, kIntr, o);
  ASSERT_TRUE(r.success);
  const cv::Mat alpha = Alpha(r.panorama);
  cv::Mat grown, leak, holes;
  cv::dilate(c.coverage, grown, cv::Mat());
  cv::bitwise_and(alpha, ~grown, leak);
  cv::bitwise_and(Erode(c.coverage, 1), ~alpha, holes);
  EXPECT_EQ(cv::countNonZero(leak), 0);
  EXPECT_EQ(cv::countNonZero(holes), 0);
  EXPECT_GT(testing::Psnr(Bgr(r.panorama), Source(), Erode(c.coverage, 3)), 30.0);
  // The default cap leaves these 10 views on the per-view grid: the same panorama as without a cap.
  PanoramaOptions uncapped;
  uncapped.seam_total_megapix = 0.0;
  const PanoramaReport u = ComposePanorama(Render(c.poses), c.poses, kIntr, uncapped);
  EXPECT_EQ(cv::norm(u.panorama, c.report.panorama, cv::NORM_INF), 0.0);
  PanoramaOptions bad;
  bad.seam_total_megapix = -1.0;
  EXPECT_THROW(bad.Check(), Error);
}

TEST(ComposePanorama, SizeFollowsTheSharpestViewAndTheCap) {
  const std::vector<PtzPose> poses = {PtzPose::FromDegrees(0.0, 0.0, 300.0),
                                      PtzPose::FromDegrees(20.0, 0.0, 500.0)};
  const std::vector<cv::Mat> views = Render(poses);
  PanoramaOptions o;
  EXPECT_EQ(ComposePanorama(views, poses, kIntr, o).panorama.cols,
            2 * static_cast<int>(std::lround(kPi * 500.0)));
  o.max_width = 1000;
  EXPECT_EQ(ComposePanorama(views, poses, kIntr, o).panorama.cols, 1000);
  o.width = 512;
  EXPECT_EQ(ComposePanorama(views, poses, kIntr, o).panorama.size(), cv::Size(512, 256));
}

TEST(ComposePanorama, RefusesBadInput) {
  const std::vector<PtzPose> poses = {PtzPose::FromDegrees(0.0, 0.0, 300.0)};
  const cv::Mat view(360, 640, CV_8UC3, cv::Scalar::all(100));
  EXPECT_THROW(ComposePanorama({}, {}, kIntr), Error);
  EXPECT_THROW(ComposePanorama({view, view}, poses, kIntr), Error);
  EXPECT_THROW(ComposePanorama({cv::Mat(100, 100, CV_8UC3)}, poses, kIntr), Error);
  EXPECT_THROW(ComposePanorama({cv::Mat(360, 640, CV_16UC3)}, poses, kIntr), Error);
  EXPECT_THROW(ComposePanorama({view}, {PtzPose::FromDegrees(0.0, 0.0, -5.0)}, kIntr), Error);
  PanoramaOptions odd;
  odd.width = 1001;
  EXPECT_THROW(ComposePanorama({view}, poses, kIntr, odd), Error);
  // A grey and a BGRA view are accepted.
  cv::Mat grey(360, 640, CV_8UC1, cv::Scalar(90)), bgra(360, 640, CV_8UC4, cv::Scalar::all(90));
  EXPECT_TRUE(ComposePanorama({grey}, poses, kIntr).success);
  EXPECT_TRUE(ComposePanorama({bgra}, poses, kIntr).success);
  // Doubtful masks: one per view, 8-bit, of the camera's size.
  EXPECT_THROW(ComposePanorama({view}, poses, kIntr, {}, {cv::Mat(), cv::Mat()}), Error);
  EXPECT_THROW(ComposePanorama({view}, poses, kIntr, {}, {cv::Mat(360, 640, CV_32F)}), Error);
  EXPECT_THROW(ComposePanorama({view}, poses, kIntr, {}, {cv::Mat(10, 640, CV_8U)}), Error);
}

// An occluder left in one view's background where another view saw the scene: marked doubtful
// (consensus.h), the seams leave it to the other view, and nothing of it stays after blending.
TEST(ComposePanorama, SeamsLeaveDoubtfulPixelsToAViewThatSawThemClean) {
  const std::vector<PtzPose> poses = {PtzPose::FromDegrees(-15.0, 0.0, kFocal),
                                      PtzPose::FromDegrees(15.0, 0.0, kFocal)};
  std::vector<cv::Mat> views = Render(poses);
  const cv::Mat clean = views[0].clone();
  const cv::Rect box(330, 150, 40, 60); // near view 0's centre, inside view 1 too
  views[0](box).setTo(cv::Scalar(40, 30, 230));
  std::vector<cv::Mat> doubtful = {cv::Mat::zeros(360, 640, CV_8U), cv::Mat()};
  doubtful[0](box).setTo(255);
  PanoramaOptions options;
  options.width = 2048;
  const auto box_error = [&](const cv::Mat& panorama) {
    const cv::Mat back = Bgr(RenderView(panorama, poses[0], kIntr));
    return cv::norm(back(box), clean(box), cv::NORM_L1) / (3.0 * box.area());
  };
  // Without the occluder the box differs from view 0 only by resampling through the panorama.
  const double floor = box_error(ComposePanorama(Render(poses), poses, kIntr, options).panorama);
  const double without = box_error(ComposePanorama(views, poses, kIntr, options).panorama);
  const double with = box_error(ComposePanorama(views, poses, kIntr, options, doubtful).panorama);
  std::printf(
      "mean error in the box: %.1f levels without doubtful masks, %.1f with, %.1f without the occluder\n",
      without, with, floor);
  EXPECT_GT(without, 40.0) << "the seam keeps view 0 there unless told";
  EXPECT_LT(with, floor + 2.0);
}

// The warps and pairwise seam cuts run in parallel (pairs of distinct pieces at once, each piece's
// pairs in OpenCV's order): the panorama must be the same, bit for bit, on one thread or several.
TEST(ComposePanorama, IsTheSameOnOneThreadAndOnSeveral) {
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(320, 180);
  std::vector<PtzPose> poses;
  for (int k = 0; k < 8; ++k)
    poses.push_back(PtzPose::FromDegrees(-60.0 + 17.0 * k, k % 2 == 0 ? -5.0 : 8.0, 250.0 + 5.0 * k));
  std::vector<cv::Mat> views, doubtful;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    views.push_back(RenderView(Source(), poses[k], intrinsics));
    views.back().convertTo(views.back(), CV_8UC3, 0.9 + 0.03 * static_cast<double>(k));
    doubtful.push_back(cv::Mat::zeros(180, 320, CV_8U));
    doubtful.back()(cv::Rect(40 + 20 * static_cast<int>(k), 60, 50, 40)).setTo(255);
  }
  PanoramaOptions one, three;
  one.num_threads = 1;
  three.num_threads = 3;
  const PanoramaReport a = ComposePanorama(views, poses, intrinsics, one, doubtful);
  const PanoramaReport b = ComposePanorama(views, poses, intrinsics, three, doubtful);
  ASSERT_TRUE(a.success);
  ASSERT_EQ(a.panorama.size(), b.panorama.size());
  EXPECT_EQ(cv::norm(a.panorama, b.panorama, cv::NORM_INF), 0.0);
  EXPECT_EQ(a.gains, b.gains);
  EXPECT_GT(cv::countNonZero(Alpha(a.panorama)), 100000);
  // The sub-stage timings: each stage timed (a stage left out stays 0), and together they account
  // for the whole run (the laps are contiguous, so only a lap lost, e.g. a batch's time overwritten
  // instead of added over the two batches here, or work between laps left untimed, falls short;
  // 10 ms for a preemption between the last lap and the total's clock reading).
  const PanoramaTimings& t = b.timings;
  const double stages[] = {t.layout_s, t.low_warp_s, t.gains_s, t.seams_s, t.pieces_s, t.feed_s, t.blend_s};
  double sum = 0.0;
  for (const double s : stages) {
    EXPECT_GT(s, 0.0);
    sum += s;
  }
  std::printf("panorama stages: %.4f s of %.4f s total (pieces %.4f, feed %.4f)\n", sum, t.total_s,
              t.pieces_s, t.feed_s);
  EXPECT_LE(sum, t.total_s + 1e-9);
  EXPECT_GE(sum, 0.99 * t.total_s - 0.01);
  PanoramaOptions bad;
  bad.num_threads = -1;
  EXPECT_THROW(ComposePanorama(views, poses, intrinsics, bad), Error);
}

} // namespace
} // namespace ptzmr

namespace ptzmr {
namespace {

// Views around the whole circle with exposures 20 % apart and no gain compensation: multi-band
// blending makes every transition smooth, including the one across the canvas edge of a 360°
// panorama (before the wrap margins, that column was a hard step of ~40 grey levels).
TEST(ComposePanorama, BlendsAcrossTheWrapOfA360Panorama) {
  const cv::Mat flat(512, 1024, CV_8UC3, cv::Scalar(120, 120, 120));
  const CameraIntrinsics intrinsics = CameraIntrinsics::Centered(160, 120);
  std::vector<cv::Mat> images;
  std::vector<PtzPose> poses;
  for (int k = 0; k < 12; ++k) {
    poses.push_back(PtzPose::FromDegrees(-180.0 + 30.0 * k + 7.0, 0.0, 110.0));
    cv::Mat view = RenderView(flat, poses.back(), intrinsics);
    view.convertTo(view, CV_8UC3, k % 2 == 0 ? 0.8 : 1.2);
    images.push_back(view);
  }
  PanoramaOptions options;
  options.width = 1024;
  options.gain_compensation = false;
  const PanoramaReport report = ComposePanorama(images, poses, intrinsics, options);
  ASSERT_TRUE(report.success);
  // Mean absolute step between circularly adjacent columns over the rows covered by every column.
  cv::Mat grey;
  cv::cvtColor(report.panorama, grey, cv::COLOR_BGRA2GRAY);
  const int rows0 = 256 - 20, rows1 = 256 + 20;
  double worst = 0.0;
  int worst_col = -1;
  std::vector<double> steps(static_cast<std::size_t>(grey.cols));
  for (int c = 0; c < grey.cols; ++c) {
    const int prev = (c + grey.cols - 1) % grey.cols;
    double sum = 0.0;
    for (int r = rows0; r < rows1; ++r) {
      ASSERT_EQ(report.panorama.at<cv::Vec4b>(r, c)[3], 255) << "row " << r << " col " << c;
      sum += std::abs(grey.at<std::uint8_t>(r, c) - grey.at<std::uint8_t>(r, prev));
    }
    steps[static_cast<std::size_t>(c)] = sum / (rows1 - rows0);
    if (steps[static_cast<std::size_t>(c)] > worst)
      worst = steps[static_cast<std::size_t>(c)], worst_col = c;
  }
  // The largest step at least 40 columns away from the worst one: an ordinary blended transition.
  double elsewhere = 0.0;
  for (int c = 0; c < grey.cols; ++c) {
    const int d = std::abs(c - worst_col);
    if (std::min(d, grey.cols - d) >= 40)
      elsewhere = std::max(elsewhere, steps[static_cast<std::size_t>(c)]);
  }
  std::printf("largest mean step between adjacent columns: %.2f grey levels at column %d, %.2f elsewhere\n",
              worst, worst_col, elsewhere);
  // Views differ by 48 levels; blending spreads that over ~16 columns. Without the wrap margins the
  // canvas edge (column 42 here) was a hard step of 48 levels.
  EXPECT_LT(worst, 1.5 * elsewhere + 0.5);
  EXPECT_LT(worst, 6.0);
}

} // namespace
} // namespace ptzmr
