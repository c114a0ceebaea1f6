// Tracker benchmark (issue 4): per-frame time and accuracy of ptzmr's tracker (KLT between SIFT
// frames) against (a) per-frame SIFT, the seed paper's method, (b) the paper's small-angle ray
// formula for the pose, (c) global matching with no prior; decode timed separately; memory per
// key-ray. One run on a synthetic commanded move over the built-in scene (or --panorama), map from the
// exact view poses. Release build; one core.
#include "ptzmr/estimators/ptz_pose_estimator.h"
#include "ptzmr/features/matching.h"
#include "ptzmr/features/sift.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/io/video_source.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/dataset_synth.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/tracking/tracker.h"

#include <CLI/CLI.hpp>
#include <algorithm>
#include <ceres/ceres.h>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace {
using namespace ptzmr;
using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

struct Row {
  std::string name;
  double ms = 0;
  std::vector<PtzPose> poses;
  std::vector<bool> ok;
};

double Quantile(std::vector<double> v, double q) {
  if (v.empty())
    return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

// The paper's small-angle model: key-ray angles = SmallAngleRayAngles(pixel, pose).
struct SmallAngleCost {
  Eigen::Vector2d pixel;
  RayAngles target;
  CameraIntrinsics intrinsics;
  bool operator()(const double* p, double* r) const {
    const RayAngles a = SmallAngleRayAngles(pixel, PtzPose{p[0], p[1], p[2]}, intrinsics);
    r[0] = WrapRad(a.pan_rad - target.pan_rad) * p[2];
    r[1] = (a.tilt_rad - target.tilt_rad) * p[2];
    return true;
  }
};

PtzPose FitSmallAngle(const std::vector<Eigen::Vector2d>& px, const std::vector<Eigen::Vector3d>& rays,
                      const std::vector<char>& mask, const CameraIntrinsics& intr, const PtzPose& start) {
  double p[3] = {start.pan_rad, start.tilt_rad, start.focal_px};
  ceres::Problem problem;
  for (std::size_t i = 0; i < px.size(); ++i) {
    if (!mask[i])
      continue;
    problem.AddResidualBlock(new ceres::NumericDiffCostFunction<SmallAngleCost, ceres::CENTRAL, 2, 3>(
                                 new SmallAngleCost{px[i], RayAnglesFromDirection(rays[i]), intr}),
                             new ceres::HuberLoss(2.0), p);
  }
  ceres::Solver::Options o;
  o.logging_type = ceres::SILENT;
  o.max_num_iterations = 20;
  ceres::Solver::Summary s;
  ceres::Solve(o, &problem, &s);
  return {p[0], p[1], p[2]};
}

} // namespace

int main(int argc, char** argv) {
  CLI::App app{"ptzmr tracker benchmark"};
  int width = 1280, height = 720, frames = 100;
  std::string panorama_path;
  app.add_option("--width", width)->capture_default_str();
  app.add_option("--height", height)->capture_default_str();
  app.add_option("--frames", frames)->capture_default_str();
  app.add_option("--panorama", panorama_path, "Equirectangular panorama (default: built-in scene)");
  CLI11_PARSE(app, argc, argv);
  cv::setNumThreads(1);

  const cv::Mat pano = panorama_path.empty() ? MakeBuiltinPanorama(4096, 3) : cv::imread(panorama_path);
  if (pano.empty()) {
    std::fprintf(stderr, "cannot read panorama\n");
    return 1;
  }
  const double scale = width / 1280.0;
  const CameraIntrinsics cam = CameraIntrinsics::Centered(width, height);
  std::vector<ViewObservations> views;
  for (double tilt = -30; tilt <= 15; tilt += 15) {
    for (double pan = -60; pan <= 60; pan += 20) {
      ViewObservations v;
      v.pose = PtzPose::FromDegrees(pan, tilt, 1000 * scale);
      v.intrinsics = cam;
      v.features = DetectSift(RenderView(pano, v.pose, cam), SiftOptions{});
      views.push_back(std::move(v));
    }
  }
  const KeyRayMap map = KeyRayMap::Build(views, KeyRayBuildOptions{});

  CommandedMoveOptions law;
  law.start_pan_deg = -10;
  law.start_focal_px = 1300 * scale;
  law.pan_min_deg = -35;
  law.pan_max_deg = 35;
  law.tilt_min_deg = -18;
  law.tilt_max_deg = 2;
  law.focal_min_px = 1100 * scale;
  law.focal_max_px = 2000 * scale;
  const CommandedMotion motion(law, MakeCommandSchedule(law, frames / 25.0, 9));
  std::vector<PtzPose> truth;
  const std::filesystem::path video = std::filesystem::temp_directory_path() / "ptzmr_tracker_bench.avi";
  {
    cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0,
                           {width, height});
    for (int i = 0; i < frames; ++i) {
      const TimedPose p = motion.At(i / 25.0);
      truth.push_back(PtzPose::FromDegrees(p.pan_deg, p.tilt_deg, p.focal_px));
      writer.write(RenderView(pano, truth.back(), cam));
    }
  }
  // Decode, separately.
  std::vector<cv::Mat> images;
  VideoSourceOptions vo;
  vo.quiet = true;
  auto source = VideoSource::Open(video.string(), vo);
  VideoFrame f;
  while (source->Read(&f))
    images.push_back(f.image);
  const double decode_ms = 1e3 * source->stats().decode_s / static_cast<double>(images.size());
  std::filesystem::remove(video);

  std::vector<Row> rows;
  TrackerOptions fast;
  Tracker tracker(map, cam, fast);
  for (const bool klt : {true, false}) {
    TrackerOptions o;
    o.use_klt = klt;
    Tracker t(map, cam, o);
    Row row;
    row.name = klt ? "ptzmr (KLT between SIFT frames)" : "(a) per-frame SIFT (paper's method)";
    for (std::size_t i = 0; i < images.size(); ++i) {
      const TrackerFrameResult r = t.Track(images[i], static_cast<double>(i) / 25.0);
      row.ms += 1e3 * r.seconds;
      row.poses.push_back(r.pose);
      row.ok.push_back(r.status == PoseStatus::kTracked);
    }
    if (klt) {
      std::printf("memory: map %.1f bytes/key-ray (%zu key-rays), tracker %.1f bytes/key-ray\n",
                  static_cast<double>(map.MemoryBytes()) / static_cast<double>(map.size()), map.size(),
                  static_cast<double>(t.MemoryBytes()) / static_cast<double>(map.size()));
    }
    rows.push_back(std::move(row));
  }
  // (b) and (c): per-frame SIFT with the same matching, then the small-angle pose; global matching.
  {
    Row small, global;
    small.name = "(b) small-angle ray formula";
    global.name = "(c) global matching, no prior";
    SiftDetector sift(SiftOptions{});
    const DescriptorIndex index(map.DescriptorsFloat(),
                                MatchOptions{MatcherType::kFlann, 0.8, 0.0, false, 4, 64});
    const PtzPoseEstimateOptions est;
    PtzPose previous = truth.front();
    for (std::size_t i = 0; i < images.size(); ++i) {
      cv::Mat gray;
      cv::cvtColor(images[i], gray, cv::COLOR_BGR2GRAY);
      // (c)
      Clock::time_point t0 = Clock::now();
      FeatureSet features = sift.Detect(gray);
      std::vector<Eigen::Vector2d> px;
      std::vector<Eigen::Vector3d> rays;
      for (const Match& m : index.Query(features.descriptors)) {
        px.push_back(features.Pixel(static_cast<std::size_t>(m.query)));
        rays.push_back(map[static_cast<std::size_t>(m.train)].ray_in_mount.cast<double>());
      }
      PtzPoseEstimateReport g = EstimatePtzPose(px, rays, cam, est);
      global.ms += 1e3 * Since(t0);
      global.poses.push_back(g.pose);
      global.ok.push_back(g.success);
      // (b): local gated matching at the previous pose, small-angle pose from the inliers.
      t0 = Clock::now();
      features = sift.Detect(gray);
      const std::vector<int> visible = map.QueryVisible(previous, cam, 40.0);
      std::vector<Eigen::Vector2d> predicted;
      for (int k : visible) {
        predicted.push_back(
            ProjectRayInMount(map[static_cast<std::size_t>(k)].ray_in_mount.cast<double>(), previous, cam)
                .pixel);
      }
      px.clear();
      rays.clear();
      for (const Match& m :
           MatchGated(features, map.DescriptorsFloat(visible), predicted, GatedMatchOptions{})) {
        px.push_back(features.Pixel(static_cast<std::size_t>(m.query)));
        rays.push_back(map[static_cast<std::size_t>(visible[static_cast<std::size_t>(m.train)])]
                           .ray_in_mount.cast<double>());
      }
      const PtzPoseEstimateReport l = EstimatePtzPose(px, rays, cam, est, previous.focal_px);
      const PtzPose p = l.success ? FitSmallAngle(px, rays, l.ransac.inlier_mask, cam, l.pose) : previous;
      small.ms += 1e3 * Since(t0);
      small.poses.push_back(p);
      small.ok.push_back(l.success);
      if (l.success)
        previous = l.pose;
    }
    rows.push_back(std::move(small));
    rows.push_back(std::move(global));
  }

  std::printf("\n%d frames %dx%d (decode %.2f ms/frame, MJPG, reported separately)\n", frames, width, height,
              decode_ms);
  std::printf("%-36s %9s %9s %8s %11s %11s %11s %11s %10s %8s\n", "method", "ms/frame", "frames/s", "vs (a)",
              "pan med°", "pan p95°", "tilt med°", "tilt p95°", "focal med%", "tracked");
  const double a_ms = rows[1].ms / static_cast<double>(images.size());
  for (const Row& r : rows) {
    std::vector<double> dpan, dtilt, dfocal;
    int ok = 0;
    for (std::size_t i = 0; i < r.poses.size(); ++i) {
      if (!r.ok[i])
        continue;
      ++ok;
      dpan.push_back(WrapDeg(r.poses[i].pan_deg() - truth[i].pan_deg()));
      dtilt.push_back(std::abs(r.poses[i].tilt_deg() - truth[i].tilt_deg()));
      dfocal.push_back(100 * std::abs(r.poses[i].focal_px / truth[i].focal_px - 1));
    }
    const double offset = Quantile(dpan, 0.5);
    for (double& d : dpan)
      d = std::abs(d - offset);
    const double ms = r.ms / static_cast<double>(images.size());
    std::printf("%-36s %9.2f %9.1f %7.1fx %11.5f %11.5f %11.5f %11.5f %10.4f %7.1f%%\n", r.name.c_str(), ms,
                1e3 / ms, a_ms / ms, Quantile(dpan, 0.5), Quantile(dpan, 0.95), Quantile(dtilt, 0.5),
                Quantile(dtilt, 0.95), Quantile(dfocal, 0.5),
                100.0 * ok / static_cast<double>(r.poses.size()));
  }
  return 0;
}
