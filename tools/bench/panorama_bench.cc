// Panorama benchmark (stage 3 of `ptzmr map`, panorama.h): ComposePanorama on views rendered from a
// real panorama, side by side in one run: the baseline without the cap on the seam grid on one thread
// (the sequential loops of OpenCV's stitching_detailed), then the default on one thread and on all
// cores, with the sub-stage times, whether the last two are identical (they must be: the parallel
// seam cuts keep each piece's pairs in order), and the fidelity of each to the source panorama.
// Sets: 99 views of 320×180 (a dense grid, as the map bench's 99-view set) and 10 views of 640×360.
// Every view has a different exposure and an occluder of its own (a single-frame background), so that
// the seams have choices to make. Build Release; run alone.
//
//   ptzmr_panorama_bench [--panorama FILE] [--threads N] [--repeats N]
#include "cpu_clock.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/map/panorama.h"
#include "ptzmr/synth/view_render.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

namespace {

using ptzmr::bench::ProcessCpuSeconds;

struct ViewSet {
  std::string name;
  ptzmr::CameraIntrinsics intrinsics;
  std::vector<ptzmr::PtzPose> poses;
  std::vector<cv::Mat> images;
};

// A grid of cols × rows views, pan and tilt spaced for about half an image of overlap.
ViewSet MakeSet(const cv::Mat& panorama, const std::string& name, int width, int height, double focal_px,
                int cols, int rows, unsigned seed) {
  ViewSet set;
  set.name = name;
  set.intrinsics = ptzmr::CameraIntrinsics::Centered(width, height);
  const double hfov_deg = 2.0 * std::atan(width / (2.0 * focal_px)) * 180.0 / ptzmr::kPi;
  const double vfov_deg = 2.0 * std::atan(height / (2.0 * focal_px)) * 180.0 / ptzmr::kPi;
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> jitter(-0.5, 0.5), exposure(0.85, 1.15), unit(0.0, 1.0);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      const double pan = (c - 0.5 * (cols - 1)) * 0.5 * hfov_deg + jitter(rng);
      const double tilt = (r - 0.5 * (rows - 1)) * 0.5 * vfov_deg + jitter(rng);
      set.poses.push_back(ptzmr::PtzPose::FromDegrees(pan, tilt, focal_px));
      cv::Mat view = ptzmr::RenderView(panorama, set.poses.back(), set.intrinsics);
      view.convertTo(view, CV_8UC3, exposure(rng));
      // An occluder of this view only (a passer-by in a single-frame background).
      const int w = width / 8, h = height / 3;
      const cv::Rect box(static_cast<int>(unit(rng) * (width - w)),
                         static_cast<int>(unit(rng) * (height - h)), w, h);
      view(box).setTo(cv::Scalar(40.0 + 150.0 * unit(rng), 60.0, 200.0 * unit(rng)));
      set.images.push_back(view);
    }
  }
  return set;
}

struct Run {
  ptzmr::PanoramaReport report;
  double wall_s = 1e300;
  double cpu_s = 0.0;
};

Run Compose(const ViewSet& set, int threads, int repeats, double seam_total_megapix) {
  ptzmr::PanoramaOptions options;
  options.num_threads = threads;
  options.seam_total_megapix = seam_total_megapix;
  Run best;
  for (int k = 0; k < repeats; ++k) {
    const double cpu0 = ProcessCpuSeconds();
    const auto start = std::chrono::steady_clock::now();
    ptzmr::PanoramaReport report = ptzmr::ComposePanorama(set.images, set.poses, set.intrinsics, options);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    if (wall < best.wall_s) {
      best.wall_s = wall;
      best.cpu_s = ProcessCpuSeconds() - cpu0;
      best.report = std::move(report);
    }
  }
  return best;
}

// Against the source panorama (the scene without occluders), over the covered pixels away from the
// coverage edge: PSNR, and the fraction of pixels off by more than 40 levels (occluders left).
struct Fidelity {
  double psnr_db = 0.0;
  double occluded_fraction = 0.0;
};

Fidelity Compare(const cv::Mat& bgra, const cv::Mat& source) {
  cv::Mat truth, bgr, alpha, inner;
  cv::resize(source, truth, bgra.size(), 0, 0, cv::INTER_AREA);
  cv::cvtColor(bgra, bgr, cv::COLOR_BGRA2BGR);
  cv::extractChannel(bgra, alpha, 3);
  cv::erode(alpha, inner, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(7, 7)));
  const double count = std::max(1, cv::countNonZero(inner));
  const double mse = cv::norm(bgr, truth, cv::NORM_L2SQR, inner) / (3.0 * count);
  cv::Mat diff;
  cv::absdiff(bgr, truth, diff);
  std::vector<cv::Mat> channels;
  cv::split(diff, channels);
  const cv::Mat worst = cv::max(channels[0], cv::max(channels[1], channels[2]));
  Fidelity f;
  f.psnr_db = 10.0 * std::log10(255.0 * 255.0 / std::max(mse, 1e-12));
  f.occluded_fraction = cv::countNonZero((worst > 40) & inner) / count;
  return f;
}

void PrintRun(const char* label, const Run& run, const Run& baseline, const cv::Mat& source) {
  const ptzmr::PanoramaTimings& t = run.report.timings;
  const Fidelity f = Compare(run.report.panorama, source);
  std::printf("  %-14s %7.2f %7.2f %6.2fx | %5.2f %5.2f %5.2f %6.2f %5.2f %5.2f %5.2f | %6.2f %6.2f%%\n",
              label, run.wall_s, run.cpu_s, baseline.wall_s / run.wall_s, t.layout_s, t.low_warp_s, t.gains_s,
              t.seams_s, t.pieces_s, t.feed_s, t.blend_s, f.psnr_db, 100.0 * f.occluded_fraction);
}

double PsnrBetween(const cv::Mat& a, const cv::Mat& b) {
  cv::Mat a3, b3, both;
  cv::cvtColor(a, a3, cv::COLOR_BGRA2BGR);
  cv::cvtColor(b, b3, cv::COLOR_BGRA2BGR);
  cv::Mat alpha_a, alpha_b;
  cv::extractChannel(a, alpha_a, 3);
  cv::extractChannel(b, alpha_b, 3);
  both = alpha_a & alpha_b;
  const double n = cv::norm(a3, b3, cv::NORM_L2SQR, both) / (3.0 * std::max(1, cv::countNonZero(both)));
  return n > 0.0 ? 10.0 * std::log10(255.0 * 255.0 / n) : std::numeric_limits<double>::infinity();
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"Panorama composition on one thread and on all cores (same run, same views)"};
  std::string panorama_path = std::string(PTZMR_DEFAULT_SHARED_DATA) + "/panoramas/pannellum-examplepano.jpg";
  int threads = 0;
  int repeats = 1;
  app.add_option("--panorama", panorama_path, "Equirectangular image to render the views from")
      ->capture_default_str();
  app.add_option("--threads", threads, "Threads of the parallel run (0 = all cores)")
      ->check(CLI::Range(0, 256))
      ->capture_default_str();
  app.add_option("--repeats", repeats, "Runs per figure (the fastest is reported)")
      ->check(CLI::Range(1, 20))
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);

  const cv::Mat full = cv::imread(panorama_path, cv::IMREAD_COLOR);
  if (full.empty()) {
    std::fprintf(stderr, "ptzmr_panorama_bench: error: cannot read %s\n", panorama_path.c_str());
    return 1;
  }
  cv::Mat panorama;
  cv::resize(full, panorama, cv::Size(4096, 2048), 0, 0, cv::INTER_AREA);
  const std::vector<ViewSet> sets = {MakeSet(panorama, "99 x 320x180", 320, 180, 300.0, 11, 9, 1),
                                     MakeSet(panorama, "10 x 640x360", 640, 360, 600.0, 5, 2, 2)};
  std::printf("ComposePanorama, seconds (fastest of %d); baseline: no seam cap, one thread. PSNR and pixels "
              "more than 40\n"
              "levels off (occluders left) are against the source panorama, over the covered pixels\n",
              repeats);
  std::printf("  %-14s %7s %7s %7s | %5s %5s %5s %6s %5s %5s %5s | %6s %7s\n", "run", "wall", "cpu", "speed",
              "lay", "low", "gains", "seams", "piece", "feed", "blend", "PSNR", ">40lv");
  for (const ViewSet& set : sets) {
    // Baseline: no cap on the seam grid, one thread (the output and loop order of the code before the
    // cap and the parallel cuts).
    const double cap = ptzmr::PanoramaOptions{}.seam_total_megapix;
    const Run base = Compose(set, 1, repeats, 0.0);
    const Run one = Compose(set, 1, repeats, cap);
    const Run all = Compose(set, threads, repeats, cap);
    const cv::Mat& a = one.report.panorama;
    const cv::Mat& b = all.report.panorama;
    const double max_diff = a.size() == b.size() ? cv::norm(a, b, cv::NORM_INF) : -1.0;
    std::printf("%s: panorama %dx%d\n", set.name.c_str(), a.cols, a.rows);
    PrintRun("no cap, 1 thr", base, base, panorama);
    PrintRun("1 thread", one, base, panorama);
    PrintRun(threads == 0 ? "all cores" : "--threads", all, base, panorama);
    std::printf("  1 thread and parallel identical: %s (max difference %.0f); against no cap: PSNR %.2f dB\n",
                max_diff == 0.0 ? "yes" : "NO", max_diff, PsnrBetween(base.report.panorama, b));
  }
  return 0;
}
