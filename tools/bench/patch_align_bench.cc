// Following anchors into a turned and zoomed view: the patch aligner (src/tracking/patch_aligner.h,
// inverse compositional LK through the homography) against OpenCV's pyramidal LK on the whole anchor
// frame warped to the predicted pose (the tracker's other path, klt_patch_window_px = 0), with exact truth.
//
// Per scene (the built-in panorama, a real one) and motion: two 1280 x 720 views A and B are rendered;
// SIFT in A gives the anchors; their truth in B is the exact reprojection of their rays. The prediction
// of B is off by --prediction-error (pan and tilt, deg) and --prediction-focal-error (%), so the warp goes to
// the predicted pose and every point starts at its ray's projection there, as in the tracker. Figures: points
// found (within 2 px of the truth), per-point rms error, coherent error (|mean error vector|, what biases
// the pose), the pose error of EstimatePtzPose on the followed points, Gauss–Newton iterations per
// point, and µs per point: the follow itself ("us/pt") and the preparation that can be kept over frames
// while the warp holds ("+prep": the whole-frame warp and its pyramid for the cv rows, which the aligner
// does not need; the template sampling for the kept-templates row). Ratios are to cv LK window 15 /
// 4 levels with the warp (total), measured in the same run.
//
//   ptzmr_patch_align_bench [--panorama PATH] [--points 300] [--repeats 5] [--prediction-error 0.02]
//                           [--prediction-focal-error 0.2] [--detail]
#include "../../src/tracking/patch_aligner.h"
#include "ptzmr/estimators/ptz_pose_estimator.h"
#include "ptzmr/features/sift.h"
#include "ptzmr/geometry/camera.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/util/error.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

using namespace ptzmr;
using ptzmr::tracking_internal::AlignPatches;
using ptzmr::tracking_internal::PatchAlignOptions;
using ptzmr::tracking_internal::PatchAlignResult;

namespace {

struct Motion {
  const char* name;
  double pan_deg, tilt_deg, dpan_deg, dtilt_deg, zoom; // view A at (pan, tilt); B moved by d*, focal x zoom
};
const Motion kMotions[] = {
    {"pan 0.02", -1.0, -8.0, 0.02, 0.0, 1.0},
    {"pan 0.1", -1.0, -8.0, 0.1, 0.0, 1.0},
    {"pan 0.3", -1.0, -8.0, 0.3, 0.0, 1.0},
    {"pan 0.7", -1.0, -8.0, 0.7, 0.0, 1.0},
    {"zoom 1%", 20.0, -8.0, 0.0, 0.0, 1.01},
    {"zoom 2%", 20.0, -8.0, 0.0, 0.0, 1.02},
    {"pan 0.3 tilt -20", 40.0, -20.0, 0.3, 0.0, 1.0},
    {"pan 0.3 tilt 10", 60.0, 10.0, 0.3, 0.0, 1.0},
    {"pan.3 tilt.1 zoom1%", 80.0, -5.0, 0.3, 0.1, 1.01},
};
constexpr double kFocalPx = 1500.0;

// One view pair with its anchors.
struct Pair {
  cv::Mat a, b; // gray
  PtzPose pose_a, pose_b, predicted;
  std::vector<cv::Point2f> anchor_px, start_px, truth_px;
  std::vector<Eigen::Vector3d> rays;
  cv::Matx33d a_to_predicted;
};

cv::Matx33d Homography(const PtzPose& a, const PtzPose& b, const CameraIntrinsics& k) {
  cv::Point2f from[4], to[4];
  for (int i = 0; i < 4; ++i) {
    const Eigen::Vector2d p(k.cx + 300.0 * (i == 0   ? 1
                                            : i == 2 ? -1
                                                     : 0),
                            k.cy + 300.0 * (i == 1   ? 1
                                            : i == 3 ? -1
                                                     : 0));
    const Projection q = ProjectRayInMount(PixelToRayInMount(p, a, k), b, k);
    from[i] = cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y()));
    to[i] = cv::Point2f(static_cast<float>(q.pixel.x()), static_cast<float>(q.pixel.y()));
  }
  return cv::Matx33d(cv::getPerspectiveTransform(from, to));
}

Pair MakePair(const cv::Mat& panorama, const Motion& m, const CameraIntrinsics& k, int points,
              double prediction_error_deg, double prediction_focal_error) {
  Pair p;
  p.pose_a = PtzPose::FromDegrees(m.pan_deg, m.tilt_deg, kFocalPx);
  p.pose_b = PtzPose::FromDegrees(m.pan_deg + m.dpan_deg, m.tilt_deg + m.dtilt_deg, kFocalPx * m.zoom);
  p.predicted = PtzPose::FromDegrees(m.pan_deg + m.dpan_deg + prediction_error_deg,
                                     m.tilt_deg + m.dtilt_deg - 0.7 * prediction_error_deg,
                                     kFocalPx * m.zoom * (1.0 + prediction_focal_error));
  cv::cvtColor(RenderView(panorama, p.pose_a, k), p.a, cv::COLOR_BGR2GRAY);
  cv::cvtColor(RenderView(panorama, p.pose_b, k), p.b, cv::COLOR_BGR2GRAY);
  SiftOptions so;
  so.max_features = points;
  const FeatureSet features = DetectSift(p.a, so);
  for (const cv::KeyPoint& kp : features.keypoints) {
    const Eigen::Vector3d ray = PixelToRayInMount(Eigen::Vector2d(kp.pt.x, kp.pt.y), p.pose_a, k);
    const Projection truth = ProjectRayInMount(ray, p.pose_b, k),
                     start = ProjectRayInMount(ray, p.predicted, k);
    if (!truth.in_front || !k.Contains(truth.pixel) || !start.in_front)
      continue;
    p.anchor_px.push_back(kp.pt);
    p.truth_px.emplace_back(static_cast<float>(truth.pixel.x()), static_cast<float>(truth.pixel.y()));
    p.start_px.emplace_back(static_cast<float>(start.pixel.x()), static_cast<float>(start.pixel.y()));
    p.rays.push_back(ray);
  }
  p.a_to_predicted = Homography(p.pose_a, p.predicted, k);
  return p;
}

struct Method {
  std::string name;
  // Follows the pair's anchors; *found gets positions (NaN when lost), *iterations the Gauss–Newton
  // iterations per point (0 for cv); returns (follow µs, warp µs).
  std::function<std::pair<double, double>(const Pair&, std::vector<cv::Point2f>*, double*)> run;
};

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

Method CvLk(int window, int levels) {
  return {"cv LK " + std::to_string(window) + "/" + std::to_string(levels) + " + warp",
          [window, levels](const Pair& p, std::vector<cv::Point2f>* found, double* iterations) {
            *iterations = 0.0;
            const cv::Size win(window, window);
            const auto t0 = std::chrono::steady_clock::now();
            cv::Mat warped;
            std::vector<cv::Mat> warped_pyramid, frame_pyramid;
            cv::warpPerspective(p.a, warped, p.a_to_predicted, p.a.size(), cv::INTER_LINEAR,
                                cv::BORDER_REPLICATE);
            cv::buildOpticalFlowPyramid(warped, warped_pyramid, win, levels - 1, true);
            const double warp_s = Seconds(t0);
            cv::buildOpticalFlowPyramid(p.b, frame_pyramid, win, levels - 1,
                                        false); // not timed: the tracker has it
            std::vector<cv::Point2f> from(p.anchor_px.size());
            for (std::size_t i = 0; i < from.size(); ++i) {
              const cv::Vec3d q = p.a_to_predicted * cv::Vec3d(p.anchor_px[i].x, p.anchor_px[i].y, 1.0);
              from[i] = cv::Point2f(static_cast<float>(q[0] / q[2]), static_cast<float>(q[1] / q[2]));
            }
            *found = p.start_px;
            std::vector<uchar> status;
            std::vector<float> error;
            const auto t1 = std::chrono::steady_clock::now();
            cv::calcOpticalFlowPyrLK(
                warped_pyramid, frame_pyramid, from, *found, status, error, win, levels - 1,
                cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01),
                cv::OPTFLOW_USE_INITIAL_FLOW);
            const double follow_s = Seconds(t1);
            for (std::size_t i = 0; i < status.size(); ++i)
              if (!status[i])
                (*found)[i] = cv::Point2f(NAN, NAN);
            return std::make_pair(1e6 * follow_s, 1e6 * warp_s);
          }};
}

// The tracker's anchor pyramid (with derivatives) and frame pyramid exist already: not timed.
void AlignerPyramids(const Pair& p, const PatchAlignOptions& o, std::vector<cv::Mat>* anchor_pyramid,
                     std::vector<cv::Mat>* frame_pyramid) {
  const cv::Size win(o.window_px, o.window_px);
  cv::buildOpticalFlowPyramid(p.a, *anchor_pyramid, win, o.levels - 1, true);
  cv::buildOpticalFlowPyramid(p.b, *frame_pyramid, win, o.levels - 1, false);
}

// The aligner's results as found positions (NaN when not ok) and mean iterations per point.
void Found(const std::vector<PatchAlignResult>& results, std::vector<cv::Point2f>* found,
           double* iterations) {
  found->resize(results.size());
  *iterations = 0.0;
  for (std::size_t i = 0; i < results.size(); ++i) {
    (*found)[i] = results[i].ok ? results[i].position : cv::Point2f(NAN, NAN);
    *iterations += results[i].iterations / static_cast<double>(results.size());
  }
}

Method Aligner(const std::string& name, PatchAlignOptions o) {
  o.Check();
  return {name, [o](const Pair& p, std::vector<cv::Point2f>* found, double* iterations) {
            std::vector<cv::Mat> anchor_pyramid, frame_pyramid;
            AlignerPyramids(p, o, &anchor_pyramid, &frame_pyramid);
            std::vector<PatchAlignResult> results;
            const auto t0 = std::chrono::steady_clock::now();
            AlignPatches(anchor_pyramid, p.anchor_px, p.a_to_predicted, p.start_px, frame_pyramid, o,
                         &results);
            const double follow_s = Seconds(t0);
            Found(results, found, iterations);
            return std::make_pair(1e6 * follow_s, 0.0);
          }};
}

// The templates sampled first (timed as the preparation: the tracker can keep them while the warp
// holds, as it keeps its warped frame), then aligned.
Method KeptTemplates(const std::string& name, PatchAlignOptions o) {
  o.Check();
  return {name, [o](const Pair& p, std::vector<cv::Point2f>* found, double* iterations) {
            std::vector<cv::Mat> anchor_pyramid, frame_pyramid;
            AlignerPyramids(p, o, &anchor_pyramid, &frame_pyramid);
            ptzmr::tracking_internal::PatchTemplates templates;
            const auto t0 = std::chrono::steady_clock::now();
            templates.Build(anchor_pyramid, p.anchor_px, p.a_to_predicted, o);
            const double build_s = Seconds(t0);
            std::vector<PatchAlignResult> results;
            const auto t1 = std::chrono::steady_clock::now();
            templates.Align(p.start_px, frame_pyramid, &results);
            const double follow_s = Seconds(t1);
            Found(results, found, iterations);
            return std::make_pair(1e6 * follow_s, 1e6 * build_s);
          }};
}

struct Figures {
  double iterations = 0, found = 0, rms = 0, coherent = 0, coherent_max = 0, pan_err = 0, tilt_err = 0,
         follow_us = 0, warp_us = 0;
  int cases = 0;
};

// rms and coherent error of the found points (within 2 px of the truth).
std::pair<double, double> Errors(const std::vector<PatchAlignResult>& results, const Pair& p) {
  double sx = 0, sy = 0, s2 = 0, n = 0;
  for (std::size_t i = 0; i < results.size(); ++i) {
    const double dx = static_cast<double>(results[i].position.x - p.truth_px[i].x);
    const double dy = static_cast<double>(results[i].position.y - p.truth_px[i].y);
    if (!results[i].ok || !(std::hypot(dx, dy) <= 2.0))
      continue;
    sx += dx, sy += dy, s2 += dx * dx + dy * dy, ++n;
  }
  return {std::sqrt(s2 / n), std::hypot(sx / n, sy / n)};
}

// Templates kept from one predicted pose and aligned into frames further on (pan +0.1 deg, tilt +0.03
// deg, focal +0.2 % per step), against templates sampled for each frame: what Drift is worth in error.
void ReuseTable(const std::vector<std::pair<std::string, cv::Mat>>& scenes, const CameraIntrinsics& k,
                int points, double prediction_error, double prediction_focal_error) {
  std::printf("\nKept templates (sampled for step 0) vs sampled per frame (defaults; per step pan +0.1 deg, "
              "tilt +0.03 deg, focal +0.2 %%)\n%-8s %5s %9s | %10s %10s | %10s %10s\n",
              "scene", "step", "drift px", "rms kept", "rms fresh", "coh kept", "coh fresh");
  const PatchAlignOptions o;
  for (const auto& [scene_name, panorama] : scenes) {
    cv::Matx33d built;
    for (const int step : {0, 1, 2, 4, 8}) {
      const Motion m{"reuse", 10.0, -8.0, 0.3 + 0.1 * step, 0.03 * step, 1.0 + 0.002 * step};
      const Pair p = MakePair(panorama, m, k, points, prediction_error, prediction_focal_error);
      if (step == 0)
        built = p.a_to_predicted;
      std::vector<cv::Mat> anchor_pyramid, frame_pyramid;
      cv::buildOpticalFlowPyramid(p.a, anchor_pyramid, cv::Size(o.window_px, o.window_px), o.levels - 1,
                                  true);
      cv::buildOpticalFlowPyramid(p.b, frame_pyramid, cv::Size(o.window_px, o.window_px), o.levels - 1,
                                  false);
      ptzmr::tracking_internal::PatchTemplates kept;
      kept.Build(anchor_pyramid, p.anchor_px, built, o);
      std::vector<PatchAlignResult> kept_results, fresh_results;
      kept.Align(p.start_px, frame_pyramid, &kept_results);
      AlignPatches(anchor_pyramid, p.anchor_px, p.a_to_predicted, p.start_px, frame_pyramid, o,
                   &fresh_results);
      const auto [kept_rms, kept_coh] = Errors(kept_results, p);
      const auto [fresh_rms, fresh_coh] = Errors(fresh_results, p);
      std::printf("%-8s %5d %9.4f | %10.4f %10.4f | %10.4f %10.4f\n", scene_name.c_str(), step,
                  kept.Drift(p.a_to_predicted), kept_rms, fresh_rms, kept_coh, fresh_coh);
    }
  }
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"Patch aligner vs OpenCV LK with a whole-frame warp: accuracy with exact truth, cost"};
  std::string panorama_path = std::string(PTZMR_DEFAULT_SHARED_DATA) + "/panoramas/pannellum-examplepano.jpg";
  int points = 300, repeats = 5;
  double prediction_error = 0.02, prediction_focal_error_pct = 0.2;
  bool detail = false;
  app.add_option("--panorama", panorama_path, "real equirectangular panorama (the second scene)");
  app.add_option("--points", points, "SIFT anchors per view (at most)")->check(CLI::Range(10, 5000));
  app.add_option("--repeats", repeats, "timing runs per method and case (the fastest counts)")
      ->check(CLI::Range(1, 100));
  app.add_option("--prediction-error", prediction_error, "prediction's pan error, deg (tilt: -0.7x that)")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--prediction-focal-error", prediction_focal_error_pct, "prediction's focal length error, %")
      ->check(CLI::Range(0.0, 10.0));
  app.add_flag("--detail", detail, "a row per scene, motion and method");
  CLI11_PARSE(app, argc, argv);
  try {
    cv::setNumThreads(1);
    const cv::Mat real = cv::imread(panorama_path, cv::IMREAD_COLOR);
    Require(!real.empty(), "cannot read panorama " + panorama_path);
    const std::vector<std::pair<std::string, cv::Mat>> scenes = {{"builtin", MakeBuiltinPanorama(4096, 3)},
                                                                 {"real", real}};
    const CameraIntrinsics k = CameraIntrinsics::Centered(1280, 720);

    std::vector<Method> methods = {CvLk(15, 4), CvLk(31, 2)};
    PatchAlignOptions o;
    methods.push_back(Aligner("aligner defaults", o)); // 31/3, coarse window 15
    methods.push_back(KeptTemplates("aligner kept templ.", o));
    const auto variant = [&](const std::string& name, const std::function<void(PatchAlignOptions&)>& change) {
      PatchAlignOptions v = o;
      change(v);
      methods.push_back(Aligner(name, v));
    };
    variant("aligner 15/3", [](PatchAlignOptions& v) { v.window_px = 15, v.levels = 3; });
    variant("aligner 21/3 c21",
            [](PatchAlignOptions& v) { v.window_px = 21, v.levels = 3, v.coarse_window_px = 0; });
    variant("aligner 31/2 c31", [](PatchAlignOptions& v) { v.levels = 2, v.coarse_window_px = 0; });
    variant("aligner 31/2", [](PatchAlignOptions& v) { v.levels = 2; });
    variant("aligner 25/3", [](PatchAlignOptions& v) { v.window_px = 25; });
    variant("aligner 31/3 sigma10", [](PatchAlignOptions& v) { v.window_sigma = 10.0; });
    variant("aligner 31/3 gain", [](PatchAlignOptions& v) { v.gain_offset = true; });
    variant("aligner 31/3 eig0.5", [](PatchAlignOptions& v) { v.min_eigenvalue = 0.5; });

    std::vector<Figures> total(methods.size());
    if (detail)
      std::printf("%-8s %-20s %-20s %6s %8s %8s %9s %9s %8s\n", "scene", "motion", "method", "found",
                  "rms px", "coh px", "pan deg", "tilt deg", "us/pt");
    for (const auto& [scene_name, panorama] : scenes)
      for (const Motion& m : kMotions) {
        const Pair p = MakePair(panorama, m, k, points, prediction_error, 0.01 * prediction_focal_error_pct);
        const double n = static_cast<double>(p.anchor_px.size());
        for (std::size_t mi = 0; mi < methods.size(); ++mi) {
          std::vector<cv::Point2f> found;
          double follow_us = 1e30, warp_us = 1e30, iterations = 0.0;
          for (int r = 0; r < repeats; ++r) {
            const auto [f, w] = methods[mi].run(p, &found, &iterations);
            follow_us = std::min(follow_us, f), warp_us = std::min(warp_us, w);
          }
          double sx = 0, sy = 0, s2 = 0;
          std::vector<Eigen::Vector2d> px;
          std::vector<Eigen::Vector3d> rays;
          for (std::size_t i = 0; i < found.size(); ++i) {
            const double dx = static_cast<double>(found[i].x - p.truth_px[i].x);
            const double dy = static_cast<double>(found[i].y - p.truth_px[i].y);
            if (!(std::hypot(dx, dy) <= 2.0))
              continue;
            sx += dx, sy += dy, s2 += dx * dx + dy * dy;
            px.emplace_back(found[i].x, found[i].y);
            rays.push_back(p.rays[i]);
          }
          const double c = static_cast<double>(px.size());
          Figures f;
          f.iterations = iterations;
          f.found = c / n;
          f.rms = std::sqrt(s2 / c);
          f.coherent = std::hypot(sx / c, sy / c);
          const PtzPoseEstimateReport pose =
              EstimatePtzPose(px, rays, k, PtzPoseEstimateOptions{}, p.predicted.focal_px);
          f.pan_err = std::abs(pose.pose.pan_rad - p.pose_b.pan_rad) * 180.0 / M_PI;
          f.tilt_err = std::abs(pose.pose.tilt_rad - p.pose_b.tilt_rad) * 180.0 / M_PI;
          f.follow_us = follow_us / n, f.warp_us = warp_us / n;
          if (detail)
            std::printf("%-8s %-20s %-20s %5.1f%% %8.4f %8.4f %9.6f %9.6f %8.2f\n", scene_name.c_str(),
                        m.name, methods[mi].name.c_str(), 100.0 * f.found, f.rms, f.coherent, f.pan_err,
                        f.tilt_err, f.follow_us + f.warp_us);
          Figures& t = total[mi];
          t.found += f.found, t.rms += f.rms, t.coherent += f.coherent, t.pan_err += f.pan_err,
              t.tilt_err += f.tilt_err, t.follow_us += f.follow_us, t.warp_us += f.warp_us;
          t.iterations += f.iterations;
          t.coherent_max = std::max(t.coherent_max, f.coherent);
          ++t.cases;
        }
      }
    std::printf("\nMeans over %d cases (2 scenes x %zu motions, 1280x720, f %.0f px, up to %d SIFT anchors, "
                "prediction off by %.3f deg, focal %.2f %%); cost = min of %d runs, one thread\n",
                total[0].cases, std::size(kMotions), kFocalPx, points, prediction_error,
                prediction_focal_error_pct, repeats);
    std::printf("%-20s %6s %8s %8s %8s %10s %10s %8s %8s %8s | %6s %6s %6s %5s\n", "method", "found",
                "rms px", "coh px", "coh max", "pan deg", "tilt deg", "us/pt", "+prep", "total", "x rms",
                "x coh", "x cost", "it/pt");
    const Figures& base = total[0];
    for (std::size_t mi = 0; mi < methods.size(); ++mi) {
      const Figures& t = total[mi];
      const double c = t.cases;
      const double cost = (t.follow_us + t.warp_us) / c, base_cost = (base.follow_us + base.warp_us) / c;
      std::printf(
          "%-20s %5.1f%% %8.4f %8.4f %8.4f %10.6f %10.6f %8.2f %8.2f %8.2f | %6.2f %6.2f %6.2f %5.1f\n",
          methods[mi].name.c_str(), 100.0 * t.found / c, t.rms / c, t.coherent / c, t.coherent_max,
          t.pan_err / c, t.tilt_err / c, t.follow_us / c, t.warp_us / c, cost, t.rms / base.rms,
          t.coherent / base.coherent, cost / base_cost, t.iterations / c);
    }
    ReuseTable(scenes, k, points, prediction_error, 0.01 * prediction_focal_error_pct);
  } catch (const Error& e) {
    std::fprintf(stderr, "ptzmr_patch_align_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
