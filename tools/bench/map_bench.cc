// Benchmark of stage 2 of the map builder (the poses of the background views) against OpenCV's own
// pipeline on the same background images, in one run:
//   ptzmr       stage 2 as `ptzmr map` runs it: SIFT (offset-corrected, at the pose detection scale,
//               views in parallel) → candidate pairs from the readings → pairwise rotation RANSAC →
//               matches refined at full resolution → Ceres bundle adjustment (view_graph.h) →
//               left-out views with readings posed by direct alignment (photometric_align.h)
//   cv-stitcher cv::Stitcher PANORAMA with SIFT and detail::BundleAdjusterRay, estimateTransform()
//   cv-detail   the detail stages as OpenCV's samples/cpp/stitching_detailed.cpp configures them
//               (SIFT, BestOf2NearestMatcher match_conf 0.3, leaveBiggestComponent conf 1,
//               HomographyBasedEstimator, BundleAdjusterRay refine mask xxxxx, horizontal wave
//               correction)
//   hugin       hugin-tools' pto_gen, cpfind --prealigned, cpclean, autooptimiser with per-view hfov,
//               as child processes (hugin_runner.h; cpu = the tools' CPU time); skipped if not installed
// Both OpenCV columns work at full resolution (registration resolution = original), with OpenCV's own
// threading. Every method gets wall time and the CPU time of the whole process (all threads).
//
// Errors against background/truth.csv, aligned per CONVENTIONS §6 (one pan offset: the median pan
// difference). OpenCV's poses live in a frame of its own choosing (its first camera / wave
// correction): its R (camera→world, OpenCV camera axes = this project's) is first turned by the
// best-fitting global rotation onto the truth (orthogonal Procrustes), which favours OpenCV; ptzmr's
// poses get no such help (they are in the camera's coordinates already).
//
// Usage: ptzmr_map_bench --views DATASET/background [--views ...] [--no-stitcher] [--no-hugin]
// Make data sets with `ptzmr synth --panorama ../shared/data/panoramas/... --out DATASET`.
#include "cpu_clock.h"
#include "hugin_runner.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/io/dataset.h"
#include "ptzmr/map/background.h"
#include "ptzmr/map/map_builder.h"
#include "ptzmr/map/view_graph.h"
#include "ptzmr/util/error.h"

#include <CLI/CLI.hpp>
#include <Eigen/LU>
#include <Eigen/SVD>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/stitching.hpp>
#include <opencv2/stitching/detail/matchers.hpp>
#include <opencv2/stitching/detail/motion_estimators.hpp>

namespace {

using ptzmr::bench::ProcessCpuSeconds;

using Clock = std::chrono::steady_clock;
double Seconds(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct Result {
  std::string method;
  double seconds = 0.0;                        // wall
  double cpu_seconds = 0.0;                    // process CPU time (all threads)
  std::map<std::string, ptzmr::PtzPose> poses; // kept views
  std::vector<std::string> photometric;        // ptzmr: of which posed by photometric alignment
};

struct Errors {
  int compared = 0;
  double median_pan = 0, max_pan = 0, median_tilt = 0, max_tilt = 0, median_focal = 0, max_focal = 0;
};

double Median(std::vector<double> v) {
  if (v.empty())
    return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Aligned errors of the kept views (or of `only` among them; the pan offset is always the median
// over all kept views, as the map's gauge is).
bool verbose_photometric = false; // --photo-views: per-view errors

Errors Evaluate(const Result& r, const std::vector<ptzmr::ViewPoseRow>& truth,
                const std::vector<std::string>* only = nullptr) {
  std::vector<double> pan_diff;
  for (const auto& t : truth) {
    auto it = r.poses.find(t.view);
    if (it != r.poses.end())
      pan_diff.push_back(ptzmr::WrapDeg(it->second.pan_deg() - t.pan_deg));
  }
  Errors e;
  const double offset = Median(pan_diff);
  std::vector<double> pan, tilt, focal;
  for (const auto& t : truth) {
    auto it = r.poses.find(t.view);
    if (it == r.poses.end() ||
        (only != nullptr && std::find(only->begin(), only->end(), t.view) == only->end()))
      continue;
    pan.push_back(std::abs(ptzmr::WrapDeg(it->second.pan_deg() - t.pan_deg - offset)));
    tilt.push_back(std::abs(it->second.tilt_deg() - t.tilt_deg));
    focal.push_back(std::abs(it->second.focal_px / t.focal_px - 1.0) * 100.0);
  }
  e.compared = static_cast<int>(pan.size());
  if (pan.empty())
    return e;
  e.median_pan = Median(pan), e.max_pan = *std::max_element(pan.begin(), pan.end());
  e.median_tilt = Median(tilt), e.max_tilt = *std::max_element(tilt.begin(), tilt.end());
  e.median_focal = Median(focal), e.max_focal = *std::max_element(focal.begin(), focal.end());
  return e;
}

// OpenCV cameras (R: camera→world, focal) of the kept images → poses, after the best global
// rotation onto the truth.
std::map<std::string, ptzmr::PtzPose> FromOpenCv(const std::vector<cv::detail::CameraParams>& cameras,
                                                 const std::vector<int>& indices,
                                                 const std::vector<std::string>& names,
                                                 const std::map<std::string, ptzmr::ViewPoseRow>& truth) {
  std::vector<Eigen::Matrix3d> rotations;
  Eigen::Matrix3d correlation = Eigen::Matrix3d::Zero();
  for (std::size_t k = 0; k < cameras.size(); ++k) {
    cv::Mat r64;
    cameras[k].R.convertTo(r64, CV_64F);
    Eigen::Matrix3d r;
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        r(i, j) = r64.at<double>(i, j);
    rotations.push_back(r);
    const auto& t = truth.at(names[static_cast<std::size_t>(indices[k])]);
    correlation +=
        ptzmr::MountFromCam(ptzmr::DegToRad(t.pan_deg), ptzmr::DegToRad(t.tilt_deg)) * r.transpose();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(correlation, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  const Eigen::Matrix3d mount_from_world = svd.matrixU() * d * svd.matrixV().transpose();
  std::map<std::string, ptzmr::PtzPose> poses;
  for (std::size_t k = 0; k < cameras.size(); ++k) {
    const ptzmr::PanTiltRoll ptr = ptzmr::DecomposePanTiltRoll(mount_from_world * rotations[k]);
    poses[names[static_cast<std::size_t>(indices[k])]] = {ptr.pan_rad, ptr.tilt_rad, cameras[k].focal};
  }
  return poses;
}

// Stage 2 as BuildMap runs it (map_builder.cc): SIFT at the pose detection scale over the views in
// parallel, then EstimateViewPoses; `map` holds the map builder's options (the bench's flags only
// override its pose detection scale and refinement cap).
Result RunPtzmr(const std::vector<cv::Mat>& images, const std::vector<std::string>& names,
                const std::vector<ptzmr::ViewRow>& readings, const ptzmr::MapBuildOptions& map) {
  Result r{"ptzmr", 0.0, 0.0, {}, {}};
  const auto start = Clock::now();
  const double cpu_start = ProcessCpuSeconds();
  const ptzmr::SiftOptions sift = ptzmr::PoseSiftOptions(map, images[0].cols);
  std::vector<ptzmr::FeatureSet> features = ptzmr::DetectSiftEach(images, sift, map.num_threads);
  std::vector<ptzmr::ViewFeatures> views(images.size());
  for (std::size_t i = 0; i < images.size(); ++i) {
    views[i] = {names[i],
                std::move(features[i]),
                readings[i].pan_deg,
                readings[i].tilt_deg,
                readings[i].focal_px,
                ptzmr::RefinementImage(images[i])};
  }
  const double sift_seconds = Seconds(start);
  const auto intrinsics = ptzmr::CameraIntrinsics::Centered(images[0].cols, images[0].rows);
  ptzmr::ViewPosesOptions options = map.poses;
  options.bundle.num_threads = 2;
  ptzmr::ViewPosesReport report = ptzmr::EstimateViewPoses(views, intrinsics, options);
  // Left-out views with readings by direct alignment, as BuildMap does (photometric_align.h).
  ptzmr::PhotometricPosingReport photometric;
  if (map.photometric_posing)
    photometric = ptzmr::PoseLeftOutViews(views, intrinsics, map.photometric, &report);
  r.seconds = Seconds(start);
  r.cpu_seconds = ProcessCpuSeconds() - cpu_start;
  std::printf(
      "ptzmr stages: sift %.3f s (scale %.2f), pairs %.3f s (%d candidates, %d verified), refine %.3f s "
      "(%d pairs, %d matches), bundle %.3f s (%d matches, %d iterations, rms %.3f px)\n",
      sift_seconds, sift.detection_scale, report.pairwise_seconds, report.num_candidate_pairs,
      report.num_verified_pairs, report.refine_seconds, report.num_refined_pairs, report.num_refined_matches,
      report.bundle_seconds, report.bundle.num_matches, report.bundle.iterations, report.bundle.final_rms_px);
  std::printf("ptzmr photometric: %d of %d left-out views posed, %d with a focal prior (%.3f s)\n",
              photometric.posed, photometric.attempted, photometric.with_focal_prior, photometric.seconds);
  for (const std::string& note : photometric.notes)
    std::printf("ptzmr photometric %s\n", note.c_str());
  for (const ptzmr::DroppedView& d : report.dropped)
    std::printf("ptzmr dropped %s: %s\n", d.name.c_str(), d.reason.c_str());
  for (std::size_t i = 0; i < images.size(); ++i)
    if (report.kept[i])
      r.poses[names[i]] = report.poses[i];
  r.photometric = photometric.posed_views;
  return r;
}

Result RunStitcher(const std::vector<cv::Mat>& images, const std::vector<std::string>& names,
                   const std::map<std::string, ptzmr::ViewPoseRow>& truth) {
  Result r{"cv-stitcher", 0.0, 0.0, {}, {}};
  const auto start = Clock::now();
  const double cpu_start = ProcessCpuSeconds();
  cv::Ptr<cv::Stitcher> stitcher = cv::Stitcher::create(cv::Stitcher::PANORAMA);
  stitcher->setFeaturesFinder(cv::SIFT::create());
  stitcher->setBundleAdjuster(cv::makePtr<cv::detail::BundleAdjusterRay>());
  stitcher->setRegistrationResol(cv::Stitcher::ORIG_RESOL);
  const cv::Stitcher::Status status = stitcher->estimateTransform(images);
  r.seconds = Seconds(start);
  r.cpu_seconds = ProcessCpuSeconds() - cpu_start;
  if (status == cv::Stitcher::OK)
    r.poses = FromOpenCv(stitcher->cameras(), stitcher->component(), names, truth);
  return r;
}

Result RunDetail(const std::vector<cv::Mat>& images, const std::vector<std::string>& names,
                 const std::map<std::string, ptzmr::ViewPoseRow>& truth) {
  using namespace cv::detail;
  Result r{"cv-detail", 0.0, 0.0, {}, {}};
  const auto start = Clock::now();
  const double cpu_start = ProcessCpuSeconds();
  std::vector<ImageFeatures> features(images.size());
  cv::Ptr<cv::Feature2D> finder = cv::SIFT::create();
  computeImageFeatures(finder, images, features);
  for (std::size_t i = 0; i < features.size(); ++i)
    features[i].img_idx = static_cast<int>(i);
  std::vector<MatchesInfo> pairwise;
  BestOf2NearestMatcher matcher(false, 0.3f);
  matcher(features, pairwise);
  matcher.collectGarbage();
  const std::vector<int> indices = leaveBiggestComponent(features, pairwise, 1.0f);
  std::vector<CameraParams> cameras;
  HomographyBasedEstimator estimator;
  // OpenCV's estimator crashes on a single image (stitching_detailed exits there: "Need more images").
  bool ok = indices.size() >= 2 && estimator(features, pairwise, cameras);
  if (ok) {
    for (auto& c : cameras) {
      cv::Mat r32;
      c.R.convertTo(r32, CV_32F);
      c.R = r32;
    }
    cv::Ptr<BundleAdjusterBase> adjuster = cv::makePtr<BundleAdjusterRay>();
    adjuster->setConfThresh(1.0);
    cv::Mat_<uchar> mask(3, 3, static_cast<uchar>(0));
    mask(0, 0) = mask(0, 1) = mask(0, 2) = mask(1, 1) = mask(1, 2) = 1;
    adjuster->setRefinementMask(mask);
    ok = (*adjuster)(features, pairwise, cameras);
  }
  if (ok) {
    std::vector<cv::Mat> rmats;
    for (auto& c : cameras)
      rmats.push_back(c.R.clone());
    waveCorrect(rmats, WAVE_CORRECT_HORIZ);
    for (std::size_t i = 0; i < cameras.size(); ++i)
      cameras[i].R = rmats[i];
  }
  r.seconds = Seconds(start);
  r.cpu_seconds = ProcessCpuSeconds() - cpu_start;
  if (ok)
    r.poses = FromOpenCv(cameras, indices, names, truth);
  return r;
}

void RunDataset(const std::filesystem::path& dir, bool with_stitcher, bool with_detail, bool with_hugin,
                const ptzmr::MapBuildOptions& map) {
  const std::vector<ptzmr::ViewRow> rows = ptzmr::ReadViews(dir / "views.csv");
  const std::vector<ptzmr::ViewPoseRow> truth_rows = ptzmr::ReadViewPoses(dir / "truth.csv");
  std::map<std::string, ptzmr::ViewPoseRow> truth;
  for (const auto& t : truth_rows)
    truth[t.view] = t;
  // Backgrounds (stage 1, shared by all methods and not timed).
  std::vector<std::string> names;
  std::vector<ptzmr::ViewRow> readings;
  std::map<std::string, std::vector<cv::Mat>> frames;
  for (const auto& row : rows) {
    if (!frames.count(row.view))
      names.push_back(row.view), readings.push_back(row);
    cv::Mat image = cv::imread((dir / row.file).string(), cv::IMREAD_COLOR);
    ptzmr::Require(!image.empty(), (dir / row.file).string() + ": cannot read");
    frames[row.view].push_back(image);
  }
  std::vector<cv::Mat> images;
  for (const auto& name : names)
    images.push_back(ptzmr::MedianBackground(frames[name]));

  std::vector<Result> results;
  results.push_back(RunPtzmr(images, names, readings, map));
  if (with_stitcher)
    results.push_back(RunStitcher(images, names, truth));
  if (with_detail)
    results.push_back(RunDetail(images, names, truth));
  if (with_hugin) {
    const ptzmr::bench::HuginReport h = ptzmr::bench::RunHugin(images, names, readings);
    if (!h.available)
      std::printf("hugin: column skipped, %s\n", h.note.c_str());
    else
      std::printf("hugin: %s; %s; %d control points\n", h.note.c_str(), h.stages.c_str(), h.control_points);
    for (const std::string& name : h.unconnected)
      std::printf("hugin dropped %s: no control points to the biggest connected group\n", name.c_str());
    if (h.available)
      results.push_back(
          {h.method, h.seconds, h.cpu_seconds, FromOpenCv(h.cameras, h.indices, names, truth), {}});
  }

  std::printf("\n%s: %zu views of %dx%d\n", dir.string().c_str(), images.size(), images[0].cols,
              images[0].rows);
  std::printf("%-12s %6s %9s %9s %10s %10s %10s %10s %10s %10s\n", "method", "kept", "wall_s", "cpu_s",
              "pan_med°", "pan_max°", "tilt_med°", "tilt_max°", "focal_med%", "focal_max%");
  std::vector<Errors> errors;
  for (const Result& r : results) {
    const Errors e = Evaluate(r, truth_rows);
    errors.push_back(e);
    std::printf("%-12s %3d/%-3zu %9.3f %9.3f %10.5f %10.5f %10.5f %10.5f %10.4f %10.4f\n", r.method.c_str(),
                e.compared, images.size(), r.seconds, r.cpu_seconds, e.median_pan, e.max_pan, e.median_tilt,
                e.max_tilt, e.median_focal, e.max_focal);
    if (!r.photometric.empty()) {
      const Errors p = Evaluate(r, truth_rows, &r.photometric);
      std::printf("%-12s %3d/%-3zu %9s %9s %10.5f %10.5f %10.5f %10.5f %10.4f %10.4f\n", " photometric",
                  p.compared, images.size(), "", "", p.median_pan, p.max_pan, p.median_tilt, p.max_tilt,
                  p.median_focal, p.max_focal);
      if (verbose_photometric) {
        for (const auto& [name, pose] : r.poses) {
          const std::vector<std::string> one{name};
          const Errors v = Evaluate(r, truth_rows, &one);
          const bool photometric =
              std::find(r.photometric.begin(), r.photometric.end(), name) != r.photometric.end();
          std::printf("  %-10s %29s %10.5f %10s %10.5f %10s %10.4f\n",
                      (name + (photometric ? " *" : "")).c_str(), "", v.max_pan, "", v.max_tilt, "",
                      v.max_focal);
        }
      }
    }
  }
  for (std::size_t k = 1; k < results.size(); ++k) {
    const Errors& o = errors[k];
    std::printf(
        "ptzmr vs %-11s: %.1fx faster (wall), %.1fx less CPU, pan median error %.3f of it, max %.3f of it, "
        "tilt median %.3f of it\n",
        results[k].method.c_str(), results[k].seconds / results[0].seconds,
        results[k].cpu_seconds / results[0].cpu_seconds,
        o.median_pan > 0 ? errors[0].median_pan / o.median_pan : 0.0,
        o.max_pan > 0 ? errors[0].max_pan / o.max_pan : 0.0,
        o.median_tilt > 0 ? errors[0].median_tilt / o.median_tilt : 0.0);
  }
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"Stage 2 of ptzmr map (view poses) against OpenCV's stitching pipeline on the same views"};
  std::vector<std::string> dirs;
  bool no_stitcher = false, no_detail = false, no_hugin = false;
  app.add_option("--views", dirs, "DATASET/background folders (views.csv, truth.csv, frames)")->required();
  app.add_flag("--no-stitcher", no_stitcher, "Skip the cv::Stitcher column (slow on many views)");
  app.add_flag("--no-hugin", no_hugin, "Skip the Hugin column (hugin-tools; slow on many views)");
  app.add_flag("--no-detail", no_detail, "Skip the cv-detail column (for a quick look at ptzmr alone)");
  ptzmr::MapBuildOptions map;
  app.add_option("--pose-scale", map.pose_detection_scale,
                 "ptzmr: SIFT scale of the pose stage (never below --pose-min-width pixels across)")
      ->capture_default_str();
  app.add_option("--pose-min-width", map.pose_detection_min_width, "ptzmr: see --pose-scale")
      ->capture_default_str();
  app.add_option("--max-refined", map.poses.max_refined_per_pair,
                 "ptzmr: inliers refined per pair, spread over the image (0 = all)")
      ->capture_default_str();
  app.add_flag("!--no-photometric", map.photometric_posing,
               "ptzmr: leave out views SIFT cannot pose instead of aligning them photometrically");
  app.add_option("--photo-blur", map.photometric.blur_sigma_px,
                 "ptzmr: Gaussian smoothing of the photometric alignment's finest level, px")
      ->capture_default_str();
  app.add_flag("--photo-views", verbose_photometric,
               "ptzmr: print the errors of every view below the rows (* = posed photometrically)");
  app.add_flag("!--no-photo-focal-prior", map.photometric.focal_prior,
               "ptzmr: align left-out views without the focal prior from the posed views around them");
  app.add_option("--photo-refs", map.photometric.max_references,
                 "ptzmr: posed views a left-out view is aligned against (nearest first)")
      ->capture_default_str();
  app.add_option("--max-matching", map.poses.max_matching_features,
                 "ptzmr: strongest features matched per view (0 = all)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  try {
    for (const auto& d : dirs)
      RunDataset(d, !no_stitcher, !no_detail, !no_hugin, map);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ptzmr_map_bench: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
