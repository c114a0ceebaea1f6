// Features benchmark: SIFT time at 640×360 and 1280×720, and descriptor matching of one frame against
// a "map" of many features: brute force (the baseline), FLANN kd-trees, and spatially gated matching.
// Every figure is printed beside the baseline measured in the same run. Build Release; run alone.
//
//   ptzmr_features_bench [--panorama FILE] [--repeats N]
#include "ptzmr/features/matching.h"
#include "ptzmr/features/sift.h"

#include <CLI/CLI.hpp>
#include <chrono>
#include <cstdio>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <string>
#include <vector>

namespace {

using Clock = std::chrono::steady_clock;

template <typename F> double BestMs(int repeats, F&& f) {
  double best = 1e300;
  for (int i = 0; i < repeats; ++i) {
    const auto start = Clock::now();
    f();
    best = std::min(best, std::chrono::duration<double, std::milli>(Clock::now() - start).count());
  }
  return best;
}

// Fraction of matches whose train feature, mapped by the truth, lies within 2 px of the query's.
double CorrectFraction(const std::vector<ptzmr::Match>& matches, const ptzmr::FeatureSet& frame,
                       const std::vector<Eigen::Vector2d>& truth_px) {
  if (matches.empty())
    return 0.0;
  std::size_t correct = 0;
  for (const ptzmr::Match& m : matches) {
    const Eigen::Vector2d d =
        truth_px[static_cast<std::size_t>(m.train)] - frame.Pixel(static_cast<std::size_t>(m.query));
    correct += d.norm() < 2.0 ? 1 : 0;
  }
  return static_cast<double>(correct) / static_cast<double>(matches.size());
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"SIFT and matching timings (ratios against a baseline of the same run)"};
  std::string panorama_path = std::string(PTZMR_DEFAULT_SHARED_DATA) + "/panoramas/pannellum-examplepano.jpg";
  int repeats = 3;
  app.add_option("--panorama", panorama_path, "Equirectangular image to take views from");
  app.add_option("--repeats", repeats, "Runs per figure (the best is reported)")->check(CLI::Range(1, 100));
  CLI11_PARSE(app, argc, argv);

  const cv::Mat panorama = cv::imread(panorama_path, cv::IMREAD_GRAYSCALE);
  if (panorama.empty()) {
    std::fprintf(stderr, "ptzmr_features_bench: error: cannot read %s\n", panorama_path.c_str());
    return 1;
  }
  cv::setNumThreads(1); // one core: the figures the tracker's budget refers to

  // A 2560×1440 region at the horizon is the "map"; frames are views of its centre.
  const cv::Rect region(700, 560, 2560, 1440);
  const cv::Mat map_image = panorama(region).clone();

  std::printf("SIFT (one thread, best of %d)\n", repeats);
  std::printf("  %-12s %10s %10s %12s\n", "size", "features", "ms", "ms/Mpx");
  ptzmr::SiftOptions sift_options;
  sift_options.max_features = 0;
  double base_ms_per_mpx = 0.0;
  for (const cv::Size size : {cv::Size(640, 360), cv::Size(1280, 720)}) {
    cv::Mat frame;
    cv::resize(map_image(cv::Rect(640, 360, 1280, 720)), frame, size, 0, 0, cv::INTER_AREA);
    ptzmr::SiftDetector detector(sift_options);
    std::size_t count = 0;
    const double ms = BestMs(repeats, [&] { count = detector.Detect(frame).size(); });
    const double per_mpx = ms / (static_cast<double>(size.area()) * 1e-6);
    if (base_ms_per_mpx == 0.0)
      base_ms_per_mpx = per_mpx;
    std::printf("  %4dx%-7d %10zu %10.1f %12.1f  (%.2fx the 640x360 cost per pixel)\n", size.width,
                size.height, count, ms, per_mpx, per_mpx / base_ms_per_mpx);
  }

  // Map features and a frame: the centre 1280×720 rotated by 3° and shifted (truth known).
  const ptzmr::FeatureSet map_features = ptzmr::DetectSift(map_image, sift_options);
  const cv::Point2f center(1280.0f + 639.5f, 720.0f + 359.5f);
  cv::Mat frame_from_map = cv::getRotationMatrix2D(center, 3.0, 1.0);
  frame_from_map.at<double>(0, 2) -= 640.0;
  frame_from_map.at<double>(1, 2) -= 360.0;
  cv::Mat frame;
  cv::warpAffine(map_image, frame, frame_from_map, cv::Size(1280, 720), cv::INTER_LANCZOS4);
  ptzmr::SiftOptions frame_options;
  frame_options.max_features = 2000;
  const ptzmr::FeatureSet frame_features = ptzmr::DetectSift(frame, frame_options);
  const cv::Matx23d a(frame_from_map);
  std::vector<Eigen::Vector2d> truth_px, predicted_px;
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 3.0); // a prediction good to a few pixels
  for (std::size_t i = 0; i < map_features.size(); ++i) {
    const Eigen::Vector2d p = map_features.Pixel(i);
    const Eigen::Vector2d t(a(0, 0) * p.x() + a(0, 1) * p.y() + a(0, 2),
                            a(1, 0) * p.x() + a(1, 1) * p.y() + a(1, 2));
    truth_px.push_back(t);
    predicted_px.push_back(t + Eigen::Vector2d(noise(rng), noise(rng)));
  }
  // The candidates a tracker would pass: map features predicted inside the frame plus a margin.
  std::vector<int> visible;
  for (std::size_t i = 0; i < predicted_px.size(); ++i) {
    const Eigen::Vector2d& p = predicted_px[i];
    if (p.x() > -30 && p.y() > -30 && p.x() < 1310 && p.y() < 750)
      visible.push_back(static_cast<int>(i));
  }
  cv::Mat visible_descriptors(static_cast<int>(visible.size()), 128, CV_32F);
  std::vector<Eigen::Vector2d> visible_px, visible_truth;
  for (std::size_t k = 0; k < visible.size(); ++k) {
    map_features.descriptors.row(visible[k]).copyTo(visible_descriptors.row(static_cast<int>(k)));
    visible_px.push_back(predicted_px[static_cast<std::size_t>(visible[k])]);
    visible_truth.push_back(truth_px[static_cast<std::size_t>(visible[k])]);
  }

  std::printf("\nMatching %zu frame features (1280x720) against %zu map features (%zu predicted in view)\n",
              frame_features.size(), map_features.size(), visible.size());
  std::printf("  %-34s %9s %9s %9s %10s\n", "method", "ms", "speed-up", "matches", "correct");
  std::vector<ptzmr::Match> matches;
  ptzmr::MatchOptions brute;
  const double brute_ms = BestMs(repeats, [&] {
    matches = ptzmr::MatchDescriptors(frame_features.descriptors, map_features.descriptors, brute);
  });
  std::printf("  %-34s %9.1f %9.2f %9zu %9.1f%%\n", "brute force, whole map (baseline)", brute_ms, 1.0,
              matches.size(), 100.0 * CorrectFraction(matches, frame_features, truth_px));

  ptzmr::MatchOptions flann;
  flann.type = ptzmr::MatcherType::kFlann;
  double build_ms = 0.0;
  {
    const auto start = Clock::now();
    const ptzmr::DescriptorIndex index(map_features.descriptors, flann);
    build_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    const double query_ms = BestMs(repeats, [&] { matches = index.Query(frame_features.descriptors); });
    std::printf("  %-34s %9.1f %9.2f %9zu %9.1f%%   (index built once: %.1f ms)\n",
                "FLANN 4 trees, 64 checks, whole map", query_ms, brute_ms / query_ms, matches.size(),
                100.0 * CorrectFraction(matches, frame_features, truth_px), build_ms);
  }
  const double brute_visible_ms = BestMs(repeats, [&] {
    matches = ptzmr::MatchDescriptors(frame_features.descriptors, visible_descriptors, brute);
  });
  std::printf("  %-34s %9.1f %9.2f %9zu %9.1f%%\n", "brute force, predicted in view", brute_visible_ms,
              brute_ms / brute_visible_ms, matches.size(),
              100.0 * CorrectFraction(matches, frame_features, visible_truth));
  for (const double radius : {10.0, 20.0, 40.0}) {
    ptzmr::GatedMatchOptions gated;
    gated.gate_radius_px = radius;
    const double gated_ms = BestMs(repeats, [&] {
      matches = ptzmr::MatchGated(frame_features, visible_descriptors, visible_px, gated);
    });
    const std::string name = "gated, radius " + std::to_string(static_cast<int>(radius)) + " px";
    std::printf("  %-34s %9.1f %9.2f %9zu %9.1f%%\n", name.c_str(), gated_ms, brute_ms / gated_ms,
                matches.size(), 100.0 * CorrectFraction(matches, frame_features, visible_truth));
  }
  std::printf("(prediction noise 3 px per axis; 'correct' = within 2 px of the truth)\n");
  return 0;
}
