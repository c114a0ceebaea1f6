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
#include <ctime>
#include <filesystem>
#include <fstream>
#include <functional>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>
#include <opencv2/videoio.hpp>
#include <string>
#include <unistd.h>

namespace {
using namespace ptzmr;
using Clock = std::chrono::steady_clock;

double Since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// CPU time of the calling thread (the tracker's own thread; the detection thread is counted apart).
double ThreadCpuSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// Resident set size (VmRSS of /proc/self/status), bytes.
double RssBytes() {
  std::ifstream in("/proc/self/status");
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0)
      return 1024.0 * std::stod(line.substr(6));
  }
  return 0.0;
}

struct Row {
  std::string name;
  double ms = 0;            // wall time, whole run
  double cpu_ms = 0;        // tracker thread CPU time, whole run
  double detect_ms = 0;     // detection thread time, whole run
  double median_cpu_ms = 0; // tracker thread CPU time of the median frame
  double p95_cpu_ms = 0;    // ... of the 95th-percentile frame
  double max_cpu_ms = 0;    // ... of the slowest frame
  double later_cpu_ms = 0;  // mean tracker thread CPU time per frame after the first (relocalisation)
  double first_cpu_ms = 0;  // the first frame's
  int sift_frames = -1;     // SIFT frames on the tracker thread (-1: not counted)
  TrackerDetections detections;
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

int Run(int argc, char** argv) {
  CLI::App app{"ptzmr tracker benchmark"};
  int width = 1280, height = 720, frames = 100;
  std::string panorama_path;
  app.add_option("--width", width)->capture_default_str();
  app.add_option("--height", height)->capture_default_str();
  app.add_option("--frames", frames)->capture_default_str();
  app.add_option("--panorama", panorama_path, "Equirectangular panorama (default: built-in scene)");
  int sift_every = TrackerOptions{}.sift_every_frames, detection_lag = TrackerOptions{}.detection_lag_frames;
  int long_frames = 3000;
  unsigned seed = 9;
  int max_points = TrackerOptions{}.max_klt_points, iterations = TrackerOptions{}.klt_iterations;
  double warp_tolerance = TrackerOptions{}.klt_warp_tolerance,
         zoom_change = TrackerOptions{}.klt_max_scale_change;
  app.add_option("--warp-tolerance", warp_tolerance, "ptzmr's anchor warp tolerance (tracker.h)")
      ->capture_default_str();
  app.add_option("--zoom-change", zoom_change, "|ln f| change since a detection that asks for a new one")
      ->capture_default_str();
  app.add_option("--iterations", iterations, "ptzmr's LK iterations per level")->capture_default_str();
  app.add_option("--max-points", max_points, "ptzmr's followed points at most")->capture_default_str();
  double strip_trigger = TrackerOptions{}.strip_trigger, max_strip_area = TrackerOptions{}.max_strip_area;
  bool forward_backward = TrackerOptions{}.klt_forward_backward;
  app.add_option("--strip-trigger", strip_trigger,
                 "Margin growth (fraction of the frame) that asks for a strip detection")
      ->capture_default_str();
  app.add_option("--max-strip-area", max_strip_area,
                 "Strips covering more of the frame than this are a full-frame detection")
      ->capture_default_str();
  app.add_option("--forward-backward", forward_backward, "ptzmr's KLT forward-backward check")
      ->capture_default_str();
  app.add_option("--seed", seed, "Seed of the random command schedule (the sequence's moves)")
      ->capture_default_str();
  double detection_scale = TrackerOptions{}.sift.detection_scale;
  bool baselines = true, sweep = false;
  std::string dump_path;
  app.add_option("--dump", dump_path,
                 "Per-frame CSVs <path>.<row>.csv of the tracker rows (frame, SIFT frame, CPU ms, errors)");
  app.add_flag("--sweep", sweep,
               "Also run ptzmr with other KLT settings (window, points, iterations, "
               "forward-backward)");
  app.add_option("--baselines", baselines, "Also run (a), (b), (c) (slow)")->capture_default_str();
  app.add_option("--detection-scale", detection_scale,
                 "SIFT scale of ptzmr's detections (1 = full resolution; sift.h detection_scale)")
      ->capture_default_str();
  app.add_option("--sift-every", sift_every, "Detection at least every N frames")->capture_default_str();
  app.add_option("--detection-lag", detection_lag, "Frames between a detection job and its use")
      ->capture_default_str();
  app.add_option("--long-frames", long_frames,
                 "Frames of the memory run (the sequence there and back, "
                 "repeated; 0 = skip)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  cv::setNumThreads(1);
  std::string load_average = "?";
  {
    std::ifstream in("/proc/loadavg");
    std::getline(in, load_average);
  }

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
  const CommandedMotion motion(law, MakeCommandSchedule(law, frames / 25.0, seed));
  std::vector<PtzPose> truth;
  // One file per process: two benches at once must not write (and decode) each other's sequence.
  const std::filesystem::path video =
      std::filesystem::temp_directory_path() / ("ptzmr_tracker_bench." + std::to_string(getpid()) + ".avi");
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

  // Costs of the fast path's stages at this size (tracker thread CPU time, median of 20).
  {
    const auto time_ms = [](const std::function<void()>& stage) {
      std::vector<double> t;
      for (int k = 0; k < 20; ++k) {
        const double c0 = ThreadCpuSeconds();
        stage();
        t.push_back(1e3 * (ThreadCpuSeconds() - c0));
      }
      return Quantile(t, 0.5);
    };
    cv::Mat g0, g1;
    cv::cvtColor(images[0], g0, cv::COLOR_BGR2GRAY);
    cv::cvtColor(images[1], g1, cv::COLOR_BGR2GRAY);
    const TrackerOptions o;
    const cv::Size win(o.klt_window_px, o.klt_window_px);
    std::vector<cv::Mat> p0, p1;
    cv::buildOpticalFlowPyramid(g0, p0, win, o.klt_levels, true);
    cv::buildOpticalFlowPyramid(g1, p1, win, o.klt_levels, true);
    std::vector<cv::Point2f> pts, next;
    cv::goodFeaturesToTrack(g0, pts, o.max_klt_points, 0.01, 10);
    std::vector<uchar> st;
    std::vector<float> err;
    const double cvt = time_ms([&] { cv::cvtColor(images[0], g0, cv::COLOR_BGR2GRAY); });
    const double pyr = time_ms([&] { cv::buildOpticalFlowPyramid(g1, p1, win, o.klt_levels, true); });
    const double lk = time_ms([&] {
      next = pts;
      cv::calcOpticalFlowPyrLK(p0, p1, pts, next, st, err, win, o.klt_levels,
                               cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01),
                               cv::OPTFLOW_USE_INITIAL_FLOW);
    });
    // A solve on max_klt_points exact correspondences of frame 0.
    std::vector<Eigen::Vector2d> px;
    std::vector<Eigen::Vector3d> rays;
    for (const cv::Point2f& p : pts) {
      px.emplace_back(p.x, p.y);
      rays.push_back(PixelToRayInMount(px.back(), truth[0], cam));
    }
    const double solve = time_ms([&] { EstimatePtzPose(px, rays, cam, o.estimate, truth[0].focal_px); });
    std::printf("stage costs (ms, %zu points): grey %.2f, pyramid+derivatives %.2f, one LK pass %.2f, "
                "RANSAC+LM %.2f\n",
                pts.size(), cvt, pyr, lk, solve);
  }

  std::vector<Row> rows;
  struct Variant {
    std::string name;
    bool klt, thread;
    int window = 15, points = 300, iterations = 30;
    bool fb = true;
  };
  std::vector<Variant> variants = {
      {"ptzmr (KLT + detection thread)", true, true, 15, max_points, iterations, forward_backward},
      {"(a) per-frame SIFT (paper's method)", false, false}, // row 1: the ratios' reference
      {"ptzmr, detection on one thread", true, false, 15, 300, 30, forward_backward},
  };
  if (sweep) {
    variants.push_back({"  window 21", true, true, 21, 300, 30, true});
    variants.push_back({"  150 points", true, true, 15, 150, 30, true});
    variants.push_back({"  10 iterations", true, true, 15, 300, 10, true});
    variants.push_back({"  no forward-backward", true, true, 15, 300, 30, false});
    variants.push_back({"  window 15, 150 points, 10 it.", true, true, 15, 150, 10, true});
    variants.push_back({"  window 15, 150 points, no f-b", true, true, 15, 150, 30, false});
  }
  for (const Variant& v : variants) {
    if (!baselines && !v.klt) { // keep row 1 as the reference slot
      Row skipped;
      skipped.name = v.name + " (skipped)";
      skipped.ms = skipped.cpu_ms = 1.0;
      rows.push_back(std::move(skipped));
      continue;
    }
    TrackerOptions o;
    o.use_klt = v.klt;
    o.detection_thread = v.thread;
    o.sift_every_frames = sift_every;
    o.strip_trigger = strip_trigger;
    if (&v == &variants.front()) {
      o.klt_warp_tolerance = warp_tolerance;
      o.klt_max_scale_change = zoom_change;
    }
    o.max_strip_area = max_strip_area;
    if (v.klt)
      o.sift.detection_scale = detection_scale;
    o.detection_lag_frames = detection_lag;
    o.klt_window_px = v.window;
    o.max_klt_points = v.points;
    o.klt_iterations = v.iterations;
    o.klt_forward_backward = v.fb;
    Tracker t(map, cam, o);
    Row row;
    row.name = v.name;
    const Clock::time_point t0 = Clock::now();
    const double cpu0 = ThreadCpuSeconds();
    std::vector<double> frame_cpu;
    std::vector<bool> sift_flags;
    row.sift_frames = 0;
    for (std::size_t i = 0; i < images.size(); ++i) {
      const double c = ThreadCpuSeconds();
      const TrackerFrameResult r = t.Track(images[i], static_cast<double>(i) / 25.0);
      frame_cpu.push_back(1e3 * (ThreadCpuSeconds() - c));
      row.sift_frames += r.sift_frame ? 1 : 0;
      sift_flags.push_back(r.sift_frame);
      row.poses.push_back(r.pose);
      row.ok.push_back(r.status == PoseStatus::kTracked);
    }
    row.ms = 1e3 * Since(t0);
    row.cpu_ms = 1e3 * (ThreadCpuSeconds() - cpu0);
    row.detect_ms = 1e3 * t.DetectionThreadSeconds();
    row.detections = t.Detections();
    row.median_cpu_ms = Quantile(frame_cpu, 0.5);
    row.p95_cpu_ms = Quantile(frame_cpu, 0.95);
    row.max_cpu_ms = *std::max_element(frame_cpu.begin(), frame_cpu.end());
    row.first_cpu_ms = frame_cpu.front();
    row.later_cpu_ms = frame_cpu.size() > 1 ? (1e3 * (ThreadCpuSeconds() - cpu0) - frame_cpu[0]) /
                                                  static_cast<double>(frame_cpu.size() - 1)
                                            : 0.0;
    if (!dump_path.empty()) {
      std::ofstream dump(dump_path + "." + std::to_string(&v - variants.data()) + ".csv");
      dump << "frame,sift,tracked,cpu_ms,true_pan_deg,true_tilt_deg,true_focal_px,dpan_deg,dtilt_deg,dfocal_"
              "pct\n";
      for (std::size_t i = 0; i < row.poses.size(); ++i) {
        dump << i << ',' << (sift_flags[i] ? 1 : 0) << ',' << (row.ok[i] ? 1 : 0) << ',' << frame_cpu[i]
             << ',' << truth[i].pan_deg() << ',' << truth[i].tilt_deg() << ',' << truth[i].focal_px << ','
             << WrapDeg(row.poses[i].pan_deg() - truth[i].pan_deg()) << ','
             << row.poses[i].tilt_deg() - truth[i].tilt_deg() << ','
             << 100 * (row.poses[i].focal_px / truth[i].focal_px - 1) << '\n';
      }
    }
    if (&v == &variants.front()) {
      const TrackerMemory m = t.Memory();
      std::printf("memory: map %.1f bytes/key-ray (%zu key-rays); tracker: relocalisation index %.1f "
                  "bytes/key-ray, frame buffers %.1f MB, other %.1f kB; map + index %.1f bytes/key-ray\n",
                  static_cast<double>(map.MemoryBytes()) / static_cast<double>(map.size()), map.size(),
                  static_cast<double>(m.relocalization_index) / static_cast<double>(map.size()),
                  static_cast<double>(m.frame_buffers) / 1e6, static_cast<double>(m.other) / 1e3,
                  static_cast<double>(map.MemoryBytes() + m.relocalization_index) /
                      static_cast<double>(map.size()));
    }
    rows.push_back(std::move(row));
  }
  // (b) and (c): per-frame SIFT with the same matching, then the small-angle pose; global matching.
  if (baselines) {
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
    small.cpu_ms = small.ms; // one thread (wall time: these two are timed by the clock)
    global.cpu_ms = global.ms;
    rows.push_back(std::move(small));
    rows.push_back(std::move(global));
  }

  std::printf(
      "\n%d frames %dx%d (decode %.2f ms/frame, MJPG, reported separately); load average at start: %s\n",
      frames, width, height, decode_ms, load_average.c_str());
  std::printf("%-36s %9s %9s %8s %9s %8s %8s %8s %9s %10s %9s %9s %8s %11s %11s %11s %11s %10s %8s %8s\n",
              "method", "ms/frame", "frames/s", "vs (a)", "cpu ms/f", "med cpu", "p95 cpu", "max cpu",
              "det ms/f", "cpu vs (a)", "total/f", "1 core/s", "vs (a)", "pan med°", "pan p95°", "tilt med°",
              "tilt p95°", "focal med%", "tracked", "SIFT fr.");
  const double n_images = static_cast<double>(images.size());
  const double a_ms = rows[1].ms / n_images;
  const double a_cpu = rows[1].cpu_ms / n_images;
  // Ratios to (a) only when (a) ran: with --baselines 0 its row is a placeholder.
  const auto vs_a = [&](double ratio) {
    char text[32] = "n/a";
    if (baselines)
      std::snprintf(text, sizeof(text), "%.1fx", ratio);
    return std::string(text);
  };
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const Row& r = rows[k];
    if (!baselines && k == 1)
      continue; // the placeholder of (a)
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
    const double ms = r.ms / n_images;
    const double total = (r.cpu_ms + r.detect_ms) / n_images; // both threads: the one-core cost
    std::printf("%-36s %9.2f %9.1f %8s %9.2f %8.2f %8.2f %8.2f %9.2f %10s %9.2f %9.1f %8s %11.5f "
                "%11.5f %11.5f "
                "%11.5f %10.4f %7.1f%% %8d\n",
                r.name.c_str(), ms, 1e3 / ms, vs_a(a_ms / ms).c_str(), r.cpu_ms / n_images, r.median_cpu_ms,
                r.p95_cpu_ms, r.max_cpu_ms, r.detect_ms / n_images,
                vs_a(a_cpu / (std::max(r.cpu_ms, r.detect_ms) / n_images)).c_str(), total, 1e3 / total,
                vs_a(a_cpu / total).c_str(), Quantile(dpan, 0.5), Quantile(dpan, 0.95), Quantile(dtilt, 0.5),
                Quantile(dtilt, 0.95), Quantile(dfocal, 0.5),
                100.0 * ok / static_cast<double>(r.poses.size()), r.sift_frames);
  }
  for (const Row& r : rows) {
    if (r.detect_ms <= 0.0)
      continue;
    const double det = r.detect_ms / n_images, tracker = r.later_cpu_ms;
    const double total_later = (r.cpu_ms - r.first_cpu_ms + r.detect_ms) / (n_images - 1);
    std::printf("%s: tracker thread %.2f ms/frame mean after the first frame (the first, relocalisation "
                "against the whole map: %.1f ms); detection thread %.2f ms/frame (jobs: %d full frame, %d "
                "strips): at the tracker thread's %.0f frames/s it needs %.0f %% of a "
                "second core; both threads %.2f ms/frame after the first frame (one core: %.0f frames/s, "
                "%s (a))\n",
                r.name.c_str(), tracker, r.first_cpu_ms, det, r.detections.full, r.detections.strips,
                1e3 / std::max(tracker, 1e-3), 100.0 * det / std::max(tracker, 1e-3), total_later,
                1e3 / total_later, vs_a(a_cpu / total_later).c_str());
  }
  std::printf(
      "ms/frame: wall time of the run per frame (decode excluded; ptzmr waits for a detection due "
      "at its frame, so this is the file-mode rate); cpu ms/f: the tracker thread's mean CPU time per "
      "frame (med, p95, max cpu: of the median, 95th-percentile and slowest frame); det "
      "ms/f: the detection thread's; cpu vs (a): (a)'s CPU time over the busier thread's (the rate "
      "with two free cores, whatever the load); total/f: both threads' CPU per frame, the first frame "
      "included (the cost on one core), 1 core/s: its rate, vs (a): (a)'s CPU over it; SIFT fr.: SIFT "
      "frames on the tracker thread\n");

  // Memory over a long run: the sequence forth and back, repeated (continuous motion), RSS before/after.
  if (long_frames > 0) {
    Tracker t(map, cam, TrackerOptions{});
    const int half = static_cast<int>(images.size());
    double rss_start = 0.0, ms = 0.0;
    int tracked = 0;
    std::size_t tracker_start = 0;
    for (int i = 0; i < long_frames; ++i) {
      const int phase = i % (2 * half);
      const int k = phase < half ? phase : 2 * half - 1 - phase;
      const TrackerFrameResult r =
          t.Track(images[static_cast<std::size_t>(k)], static_cast<double>(i) / 25.0);
      ms += 1e3 * r.seconds;
      tracked += r.status == PoseStatus::kTracked ? 1 : 0;
      if (i == 2 * half - 1) { // after the first cycle: every buffer and the index exist
        rss_start = RssBytes();
        tracker_start = t.MemoryBytes();
      }
    }
    std::printf(
        "\nlong run: %d frames (%.1f min at 25 frames/s), %.1f %% tracked, %.2f ms/frame; RSS %.1f MB "
        "after frame %d, %.1f MB at the end (%+.2f MB); tracker %.2f MB -> %.2f MB\n",
        long_frames, long_frames / 25.0 / 60.0, 100.0 * tracked / long_frames, ms / long_frames,
        rss_start / 1e6, 2 * half, RssBytes() / 1e6, (RssBytes() - rss_start) / 1e6,
        static_cast<double>(tracker_start) / 1e6, static_cast<double>(t.MemoryBytes()) / 1e6);
  }
  return 0;
}

} // namespace

// Bad options (a value Check() refuses) and unreadable input end in one line, not an abort.
int main(int argc, char** argv) {
  try {
    return Run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "ptzmr_tracker_bench: error: %s\n", e.what());
    return 1;
  }
}
