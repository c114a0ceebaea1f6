// Benchmark of the estimators layer, each figure beside a baseline measured in the same run:
//   1. minimal solver per call: SolveTwoPoint vs OpenCV's 4-point homography solver
//      (cv::getPerspectiveTransform) on the same correspondences;
//   2. per frame, 300 correspondences with 30 % outliers and 0.5 px noise: EstimatePtzPose
//      (two-point RANSAC + LO + LM refine + covariance) vs cv::findHomography (RANSAC, same
//      threshold), the generic 8-DOF alternative, on the same points (key-rays projected into a
//      reference view).
// Single thread (cv::setNumThreads(1)); Release build. Prints a table.
#include "ptzmr/estimators/ptz_pose_estimator.h"
#include "ptzmr/estimators/two_point.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/camera.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

double Seconds(Clock::time_point a, Clock::time_point b) {
  return std::chrono::duration<double>(b - a).count();
}

double Median(std::vector<double> v) {
  if (v.empty())
    return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

struct Frame {
  ptzmr::PtzPose truth;
  std::vector<Eigen::Vector2d> pixels;
  std::vector<Eigen::Vector3d> rays;
  std::vector<cv::Point2f> ref_pixels;   // the key-rays seen in a reference view (for the homography)
  std::vector<cv::Point2f> frame_pixels; // the same pixels as cv points
  std::vector<char> is_inlier;
};

// A frame of a 1280×720 camera and the key-rays of its 300 matches; the reference view (where the
// key-rays were seen) is the frame's pose moved by a tenth of the field of view, same focal length.
Frame MakeFrame(std::mt19937_64* rng, int n, double noise_px, double outlier_ratio) {
  const ptzmr::CameraIntrinsics intr = ptzmr::CameraIntrinsics::Centered(1280, 720);
  std::uniform_real_distribution<double> pan(-ptzmr::kPi, ptzmr::kPi), tilt(-1.2, 1.2),
      log_f(std::log(400.0), std::log(8000.0));
  std::uniform_real_distribution<double> x(-0.5, 1279.5), y(-0.5, 719.5), unit(0, 1);
  std::normal_distribution<double> g(0.0, noise_px);
  Frame f;
  f.truth = {pan(*rng), tilt(*rng), std::exp(log_f(*rng))};
  const double fov = 2 * std::atan(640.0 / f.truth.focal_px);
  const ptzmr::PtzPose ref{f.truth.pan_rad + 0.1 * fov, f.truth.tilt_rad - 0.05 * fov, f.truth.focal_px};
  while (static_cast<int>(f.pixels.size()) < n) {
    const Eigen::Vector2d p(x(*rng), y(*rng));
    Eigen::Vector2d ray_pixel = p;
    const bool outlier = unit(*rng) < outlier_ratio;
    if (outlier) {
      do {
        ray_pixel = Eigen::Vector2d(x(*rng), y(*rng));
      } while ((ray_pixel - p).norm() < 20);
    }
    const Eigen::Vector3d ray = ptzmr::PixelToRayInMount(ray_pixel, f.truth, intr);
    const ptzmr::Projection in_ref = ptzmr::ProjectRayInMount(ray, ref, intr);
    if (!in_ref.in_front)
      continue;
    const Eigen::Vector2d observed = p + Eigen::Vector2d(g(*rng), g(*rng));
    f.pixels.push_back(observed);
    f.rays.push_back(ray);
    f.ref_pixels.emplace_back(static_cast<float>(in_ref.pixel.x()), static_cast<float>(in_ref.pixel.y()));
    f.frame_pixels.emplace_back(static_cast<float>(observed.x()), static_cast<float>(observed.y()));
    f.is_inlier.push_back(outlier ? 0 : 1);
  }
  return f;
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"ptzmr two-point solver and per-frame pose estimation benchmark"};
  int num_frames = 300;
  int num_points = 300;
  double outlier_ratio = 0.3;
  double noise_px = 0.5;
  app.add_option("--frames", num_frames, "frames (scenes) to time")->check(CLI::PositiveNumber);
  app.add_option("--points", num_points, "correspondences per frame")->check(CLI::Range(8, 100000));
  app.add_option("--outliers", outlier_ratio, "outlier fraction")->check(CLI::Range(0.0, 0.9));
  app.add_option("--noise", noise_px, "pixel noise sigma")->check(CLI::Range(0.0, 10.0));
  CLI11_PARSE(app, argc, argv);
  cv::setNumThreads(1);

  std::mt19937_64 rng(2024);
  std::vector<Frame> frames;
  for (int i = 0; i < num_frames; ++i)
    frames.push_back(MakeFrame(&rng, num_points, noise_px, outlier_ratio));
  const ptzmr::CameraIntrinsics intr = ptzmr::CameraIntrinsics::Centered(1280, 720);
  const Eigen::Vector2d principal(intr.cx, intr.cy);

  // --- 1. Minimal solvers on inlier samples of the frames. ---
  std::uniform_int_distribution<int> pick(0, num_points - 1);
  const int num_samples = 200000;
  std::vector<std::array<int, 5>> samples(static_cast<size_t>(num_samples)); // frame, 4 indices
  for (auto& s : samples) {
    s[0] = static_cast<int>(rng() % static_cast<uint64_t>(num_frames));
    for (int k = 1; k < 5; ++k)
      s[static_cast<size_t>(k)] = pick(rng);
  }
  ptzmr::TwoPointOptions two_point;
  std::array<ptzmr::PtzPose, 2> poses;
  long long solutions = 0;
  auto t0 = Clock::now();
  for (const auto& s : samples) {
    const Frame& f = frames[static_cast<size_t>(s[0])];
    const size_t a = static_cast<size_t>(s[1]), b = static_cast<size_t>(s[2]);
    solutions += ptzmr::SolveTwoPoint({f.pixels[a] - principal, f.pixels[b] - principal},
                                      {f.rays[a], f.rays[b]}, two_point, &poses);
  }
  auto t1 = Clock::now();
  const double two_point_ns = 1e9 * Seconds(t0, t1) / num_samples;
  double checksum = 0.0;
  t0 = Clock::now();
  for (const auto& s : samples) {
    const Frame& f = frames[static_cast<size_t>(s[0])];
    cv::Point2f src[4], dst[4];
    for (int k = 0; k < 4; ++k) {
      src[k] = f.ref_pixels[static_cast<size_t>(s[static_cast<size_t>(k + 1)])];
      dst[k] = f.frame_pixels[static_cast<size_t>(s[static_cast<size_t>(k + 1)])];
    }
    const cv::Mat h = cv::getPerspectiveTransform(src, dst);
    checksum += h.at<double>(0, 0);
  }
  t1 = Clock::now();
  const double homography_ns = 1e9 * Seconds(t0, t1) / num_samples;

  // --- 2. Per frame. ---
  ptzmr::PtzPoseEstimateOptions options;
  options.ransac.max_error = 2.0;
  options.Check();
  std::vector<double> no_lo_s, pan_err_no_lo;
  std::vector<double> ours_s, ransac_only_s, cv_s, pan_err, tilt_err, focal_err;
  long long refine_iterations = 0, lo_rounds = 0, ransac_trials = 0;
  int ours_ok = 0, cv_ok = 0, ours_inliers = 0, cv_inliers = 0, true_inliers = 0;
  for (size_t i = 0; i < frames.size(); ++i) {
    const Frame& f = frames[i];
    options.ransac.seed = i;
    t0 = Clock::now();
    const ptzmr::PtzPoseEstimateReport report = ptzmr::EstimatePtzPose(f.pixels, f.rays, intr, options);
    t1 = Clock::now();
    ours_s.push_back(Seconds(t0, t1));
    refine_iterations += report.refine.iterations;
    lo_rounds += report.ransac.num_local_optimizations;
    ransac_trials += report.ransac.num_trials;
    if (report.success) {
      ++ours_ok;
      ours_inliers += report.ransac.num_inliers;
      pan_err.push_back(std::abs(ptzmr::RadToDeg(ptzmr::WrapRad(report.pose.pan_rad - f.truth.pan_rad))));
      tilt_err.push_back(std::abs(ptzmr::RadToDeg(report.pose.tilt_rad - f.truth.tilt_rad)));
      focal_err.push_back(std::abs(report.pose.focal_px - f.truth.focal_px) / f.truth.focal_px);
    }
    for (const char c : f.is_inlier)
      true_inliers += c;

    // Without LO: RANSAC, then the same LM refinement.
    ptzmr::PtzPoseEstimateOptions no_lo = options;
    no_lo.local_optimization = false;
    t0 = Clock::now();
    const ptzmr::PtzPoseEstimateReport report_no_lo = ptzmr::EstimatePtzPose(f.pixels, f.rays, intr, no_lo);
    t1 = Clock::now();
    no_lo_s.push_back(Seconds(t0, t1));
    if (report_no_lo.success)
      pan_err_no_lo.push_back(
          std::abs(ptzmr::RadToDeg(ptzmr::WrapRad(report_no_lo.pose.pan_rad - f.truth.pan_rad))));

    // RANSAC alone (no LO, no refine) — the part comparable to findHomography's RANSAC loop.
    std::vector<Eigen::Vector2d> centered(f.pixels.size());
    for (size_t k = 0; k < f.pixels.size(); ++k)
      centered[k] = f.pixels[k] - principal;
    t0 = Clock::now();
    ptzmr::PtzPoseEstimator estimator(centered, f.rays, options.two_point);
    ptzmr::Ransac<ptzmr::PtzPoseEstimator> ransac(options.ransac);
    const auto plain = ransac.Estimate(estimator);
    t1 = Clock::now();
    ransac_only_s.push_back(Seconds(t0, t1));
    checksum += plain.score;

    cv::Mat mask;
    t0 = Clock::now();
    const cv::Mat h = cv::findHomography(f.ref_pixels, f.frame_pixels, cv::RANSAC, 2.0, mask, 2000, 0.9999);
    t1 = Clock::now();
    cv_s.push_back(Seconds(t0, t1));
    if (!h.empty()) {
      ++cv_ok;
      cv_inliers += cv::countNonZero(mask);
    }
  }

  const double ours_ms = 1e3 * Median(ours_s), ransac_ms = 1e3 * Median(ransac_only_s),
               cv_ms = 1e3 * Median(cv_s);
  std::printf(
      "ptzmr two-point benchmark: %d frames, %d correspondences, %.0f %% outliers, %.2f px noise, 1 thread\n",
      num_frames, num_points, 100 * outlier_ratio, noise_px);
  std::printf("%-44s %12s %12s %8s\n", "measure", "ptzmr", "baseline", "ratio");
  std::printf("%-44s %9.1f ns %9.1f ns %7.1fx   (baseline: cv::getPerspectiveTransform, 4 points)\n",
              "minimal solver per call", two_point_ns, homography_ns, homography_ns / two_point_ns);
  std::printf("%-44s %9.3f ms %9.3f ms %7.1fx   (baseline: cv::findHomography RANSAC 2 px)\n",
              "per frame: RANSAC + LO + LM + covariance", ours_ms, cv_ms, cv_ms / ours_ms);
  std::printf("%-44s %9.3f ms %9.3f ms %7.1fx\n", "per frame: RANSAC + LM + covariance (no LO)",
              1e3 * Median(no_lo_s), cv_ms, cv_ms / (1e3 * Median(no_lo_s)));
  std::printf("%-44s %9.3f ms %9.3f ms %7.1fx\n", "per frame: RANSAC only (no LO, no refine)", ransac_ms,
              cv_ms, cv_ms / ransac_ms);
  std::printf("%-44s %12d %12d\n", "frames with a model", ours_ok, cv_ok);
  std::printf("%-44s %12.1f %12.1f   (true inliers %.1f)\n", "mean inliers per frame",
              ours_ok ? static_cast<double>(ours_inliers) / ours_ok : 0.0,
              cv_ok ? static_cast<double>(cv_inliers) / cv_ok : 0.0,
              static_cast<double>(true_inliers) / num_frames);
  std::printf("ptzmr accuracy: median |pan| %.5f deg, |tilt| %.5f deg, focal %.4f %%; solutions per solver "
              "call %.3f\n",
              Median(pan_err), Median(tilt_err), 100 * Median(focal_err),
              static_cast<double>(solutions) / num_samples);
  std::printf("ptzmr without LO: %zu frames posed, median |pan| %.5f deg\n", pan_err_no_lo.size(),
              Median(pan_err_no_lo));
  std::printf("ptzmr per frame: %.1f RANSAC trials, %.2f LO rounds, %.1f final LM iterations\n",
              static_cast<double>(ransac_trials) / num_frames, static_cast<double>(lo_rounds) / num_frames,
              static_cast<double>(refine_iterations) / num_frames);
  std::printf("(checksum %.3g)\n", checksum);
  return 0;
}
