// Tracker benchmark (issue 4): per-frame time and accuracy of ptzmr's tracker (KLT between SIFT
// frames) against (a) per-frame SIFT, the seed paper's method, (b) the paper's small-angle ray
// formula for the pose, (c) global matching with no prior; decode timed separately; memory per
// key-ray. One run over several synthetic commanded moves (one per seed) of the built-in scene (or
// --panorama), map from the exact view poses; accuracy pooled over every frame of every seed, and over
// the moving frames alone (static frames, two frozen views, dilute the p95). Release build; one core.
#include "ptzmr/estimators/ptz_pose_estimator.h"
#include "ptzmr/features/matching.h"
#include "ptzmr/features/sift.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/io/video_source.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/dataset_synth.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/tracking/tracker.h"
#include "ptzmr/util/error.h"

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
#include <random>
#include <set>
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

double Quantile(std::vector<double> v, double q) {
  if (v.empty())
    return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

struct BenchOptions {
  int width = 1280, height = 720, frames = 100;
  std::string panorama_path;
  // Three seeds keep the default run (baselines and the long run included) near 4 min on one core.
  std::vector<unsigned> seeds = {9, 5, 7};
  int long_frames = 3000;
  bool baselines = true, sweep = false;
  bool only_a = false;      // of the baselines, (a) only
  bool fixed_start = false; // every seed starts at the same pose (before per-seed starts)
  std::string dump_path;
  TrackerOptions tracker; // ptzmr's settings from the command line

  void Check() const {
    Require(width >= 64 && height >= 64, "--width and --height must be at least 64 px");
    Require(frames >= 2, "--frames must be at least 2");
    Require(!seeds.empty(), "--seeds needs at least one seed");
    Require(std::set<unsigned>(seeds.begin(), seeds.end()).size() == seeds.size(),
            "--seeds lists a seed twice");
    Require(long_frames >= 0, "--long-frames must be >= 0");
    tracker.Check();
  }
};

// One seed's commanded move: true poses, decoded frames, and which frames move.
struct Sequence {
  unsigned seed = 0;
  std::vector<PtzPose> truth;
  std::vector<bool> moving; // true pose differs from the previous frame's (frame 0: false)
  std::vector<cv::Mat> images;
  double decode_s = 0.0;
};

bool PoseChanged(const PtzPose& a, const PtzPose& b) {
  return std::abs(a.pan_rad - b.pan_rad) > 1e-12 || std::abs(a.tilt_rad - b.tilt_rad) > 1e-12 ||
         std::abs(a.focal_px / b.focal_px - 1.0) > 1e-12;
}

// Renders the sequence to an MJPG file of this process (two benches at once must not write and
// decode each other's sequence), then decodes it, timed apart from the methods.
Sequence MakeSequence(const cv::Mat& pano, const CameraIntrinsics& cam, const CommandedMoveOptions& law,
                      int frames, unsigned seed) {
  Sequence s;
  s.seed = seed;
  const CommandedMotion motion(law, MakeCommandSchedule(law, frames / 25.0, seed));
  const std::filesystem::path video =
      std::filesystem::temp_directory_path() /
      ("ptzmr_tracker_bench." + std::to_string(getpid()) + "." + std::to_string(seed) + ".avi");
  {
    cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 25.0,
                           {cam.width, cam.height});
    for (int i = 0; i < frames; ++i) {
      const TimedPose p = motion.At(i / 25.0);
      s.truth.push_back(PtzPose::FromDegrees(p.pan_deg, p.tilt_deg, p.focal_px));
      s.moving.push_back(i > 0 && PoseChanged(s.truth[static_cast<std::size_t>(i)],
                                              s.truth[static_cast<std::size_t>(i - 1)]));
      writer.write(RenderView(pano, s.truth.back(), cam));
    }
  }
  VideoSourceOptions vo;
  vo.quiet = true;
  auto source = VideoSource::Open(video.string(), vo);
  VideoFrame f;
  while (source->Read(&f))
    s.images.push_back(f.image);
  s.decode_s = source->stats().decode_s;
  std::filesystem::remove(video);
  Require(s.images.size() == s.truth.size(), "the bench's video decoded to " +
                                                 std::to_string(s.images.size()) + " frames of " +
                                                 std::to_string(frames));
  return s;
}

// The law with a start pose of its own for this seed, inside its box (5 deg and 5 % of focal length in
// from its edges): sequences that all start at one pose share its first frames' error (a static start
// is posed the same in every one), so their pooled figures would rest on one draw.
CommandedMoveOptions SeedStart(CommandedMoveOptions law, unsigned seed) {
  std::mt19937 rng(seed * 7919u + 17u);
  const auto uniform = [&](double lo, double hi) {
    return std::uniform_real_distribution<double>(lo, hi)(rng);
  };
  law.start_pan_deg = uniform(law.pan_min_deg + 5.0, law.pan_max_deg - 5.0);
  law.start_tilt_deg = uniform(law.tilt_min_deg + 5.0, law.tilt_max_deg - 5.0);
  law.start_focal_px =
      std::exp(uniform(std::log(law.focal_min_px * 1.05), std::log(law.focal_max_px / 1.05)));
  return law;
}

// All seeds' frames, in order: the rows' poses line up with these.
struct PooledTruth {
  std::vector<PtzPose> pose;
  std::vector<bool> moving;
  std::vector<int> seed_index; // into BenchOptions::seeds
  void Append(const Sequence& s, int index) {
    pose.insert(pose.end(), s.truth.begin(), s.truth.end());
    moving.insert(moving.end(), s.moving.begin(), s.moving.end());
    seed_index.insert(seed_index.end(), s.truth.size(), index);
  }
};

struct Row {
  std::string name;
  double ms = 0;           // wall time, all seeds
  double cpu_ms = 0;       // tracker thread CPU time, all seeds
  double detect_ms = 0;    // detection thread time, all seeds
  double first_cpu_ms = 0; // the first frames' (one per seed: relocalisation against the whole map)
  int runs = 0;            // sequences run (first frames)
  int sift_frames = -1;    // SIFT frames on the tracker thread (-1: not counted)
  TrackerDetections detections;
  std::vector<double> frame_cpu; // per frame, ms
  std::vector<PtzPose> poses;
  std::vector<bool> ok;
};

// Aligned errors (CONVENTIONS §6): one pan offset per method over all its tracked frames of all seeds.
struct Accuracy {
  double pan_offset_deg = 0, pan_med = 0, pan_p95 = 0, tilt_med = 0, tilt_p95 = 0, focal_med_pct = 0;
  double pan_p95_moving = 0, tilt_p95_moving = 0;
  int frames = 0, tracked = 0, moving = 0;
};

double PanOffsetDeg(const Row& r, const PooledTruth& truth) {
  std::vector<double> dpan;
  for (std::size_t i = 0; i < r.poses.size(); ++i) {
    if (r.ok[i])
      dpan.push_back(WrapDeg(r.poses[i].pan_deg() - truth.pose[i].pan_deg()));
  }
  return Quantile(dpan, 0.5);
}

// Over the frames of one seed (seed_index >= 0) or of all (-1).
Accuracy Measure(const Row& r, const PooledTruth& truth, double pan_offset_deg, int seed_index) {
  Accuracy a;
  a.pan_offset_deg = pan_offset_deg;
  std::vector<double> dpan, dtilt, dfocal, dpan_moving, dtilt_moving;
  for (std::size_t i = 0; i < r.poses.size(); ++i) {
    if (seed_index >= 0 && truth.seed_index[i] != seed_index)
      continue;
    ++a.frames;
    if (!r.ok[i])
      continue;
    ++a.tracked;
    const PtzPose& t = truth.pose[i];
    const double pan = std::abs(WrapDeg(r.poses[i].pan_deg() - t.pan_deg()) - pan_offset_deg);
    const double tilt = std::abs(r.poses[i].tilt_deg() - t.tilt_deg());
    dpan.push_back(pan);
    dtilt.push_back(tilt);
    dfocal.push_back(100 * std::abs(r.poses[i].focal_px / t.focal_px - 1));
    if (truth.moving[i]) {
      dpan_moving.push_back(pan);
      dtilt_moving.push_back(tilt);
    }
  }
  a.moving = static_cast<int>(dpan_moving.size());
  a.pan_med = Quantile(dpan, 0.5);
  a.pan_p95 = Quantile(dpan, 0.95);
  a.tilt_med = Quantile(dtilt, 0.5);
  a.tilt_p95 = Quantile(dtilt, 0.95);
  a.focal_med_pct = Quantile(dfocal, 0.5);
  a.pan_p95_moving = Quantile(dpan_moving, 0.95);
  a.tilt_p95_moving = Quantile(dtilt_moving, 0.95);
  return a;
}

// A moving-frames figure, "n/a" when no tracked frame moved.
std::string MovingDeg(const Accuracy& a, double value) {
  char text[32] = "n/a";
  if (a.moving > 0)
    std::snprintf(text, sizeof(text), "%.5f", value);
  return text;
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

// Costs of the fast path's stages at this size (tracker thread CPU time, median of 20).
void PrintStageCosts(const Sequence& s, const CameraIntrinsics& cam) {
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
  cv::cvtColor(s.images[0], g0, cv::COLOR_BGR2GRAY);
  cv::cvtColor(s.images[1], g1, cv::COLOR_BGR2GRAY);
  const TrackerOptions o;
  const cv::Size win(o.klt_window_px, o.klt_window_px);
  std::vector<cv::Mat> p0, p1;
  cv::buildOpticalFlowPyramid(g0, p0, win, o.klt_levels, true);
  cv::buildOpticalFlowPyramid(g1, p1, win, o.klt_levels, true);
  std::vector<cv::Point2f> pts, next;
  cv::goodFeaturesToTrack(g0, pts, o.max_klt_points, 0.01, 10);
  std::vector<uchar> st;
  std::vector<float> err;
  const double cvt = time_ms([&] { cv::cvtColor(s.images[0], g0, cv::COLOR_BGR2GRAY); });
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
    rays.push_back(PixelToRayInMount(px.back(), s.truth[0], cam));
  }
  const double solve = time_ms([&] { EstimatePtzPose(px, rays, cam, o.estimate, s.truth[0].focal_px); });
  std::printf("stage costs (ms, %zu points, seed %u frame 0): grey %.2f, pyramid+derivatives %.2f, one LK "
              "pass %.2f, RANSAC+LM %.2f\n",
              pts.size(), s.seed, cvt, pyr, lk, solve);
}

struct Variant {
  std::string name;
  bool klt, thread;
  int window = 15, points = 300, iterations = 30;
  bool fb = true;
  int patch_window = TrackerOptions{}.klt_patch_window_px; // 0: cv LK on the warped anchor frame
};

std::vector<Variant> MakeVariants(const BenchOptions& b) {
  const TrackerOptions& t = b.tracker;
  std::vector<Variant> variants = {
      {"ptzmr (KLT + detection thread)", true, true, 15, t.max_klt_points, t.klt_iterations,
       t.klt_forward_backward, t.klt_patch_window_px},
      {"ptzmr, detection on one thread", true, false, 15, t.max_klt_points, t.klt_iterations,
       t.klt_forward_backward, t.klt_patch_window_px},
  };
  if (b.baselines) { // the ratios' reference; ptzmr's anchors followed the other way (tracker.h)
    variants.insert(variants.begin() + 1, Variant{"(a) per-frame SIFT (paper's method)", false, false});
  }
  if (b.baselines && !b.only_a) {
    variants.push_back({"ptzmr, cv LK on the warped frame", true, true, 15, t.max_klt_points,
                        t.klt_iterations, t.klt_forward_backward, 0});
  }
  if (b.sweep) {
    variants.push_back({"  window 21", true, true, 21, 300, 30, true});
    variants.push_back({"  150 points", true, true, 15, 150, 30, true});
    variants.push_back({"  10 iterations", true, true, 15, 300, 10, true});
    variants.push_back({"  no forward-backward", true, true, 15, 300, 30, false});
    variants.push_back({"  window 15, 150 points, 10 it.", true, true, 15, 150, 10, true});
    variants.push_back({"  window 15, 150 points, no f-b", true, true, 15, 150, 30, false});
  }
  return variants;
}

// Tracks one sequence with one variant, appending to its row; --dump writes the per-frame CSV.
void RunVariant(const Variant& v, bool first_variant, const BenchOptions& b, const KeyRayMap& map,
                const CameraIntrinsics& cam, const Sequence& s, const std::string& dump_file, Row* row) {
  TrackerOptions o;
  o.use_klt = v.klt;
  o.detection_thread = v.thread;
  o.sift_every_frames = b.tracker.sift_every_frames;
  o.sift_after_travel_fov = b.tracker.sift_after_travel_fov;
  o.thread_sift_every_frames = b.tracker.thread_sift_every_frames;
  o.strip_trigger = b.tracker.strip_trigger;
  if (v.klt) { // the options given apply to every row of ptzmr
    o.klt_template_drift_px = b.tracker.klt_template_drift_px;
    o.klt_warp_tolerance = b.tracker.klt_warp_tolerance;
    o.klt_max_scale_change = b.tracker.klt_max_scale_change;
    o.min_klt_points = b.tracker.min_klt_points;
    o.klt_followable_anchors = b.tracker.klt_followable_anchors;
    o.klt_reanchor_on_zoom = b.tracker.klt_reanchor_on_zoom;
    o.klt_reanchor_min_points = b.tracker.klt_reanchor_min_points;
    o.klt_fix_anchor_rays = b.tracker.klt_fix_anchor_rays;
    o.klt_detection_weight = b.tracker.klt_detection_weight;
  }
  o.max_strip_area = b.tracker.max_strip_area;
  if (v.klt) {
    o.sift.detection_scale = b.tracker.sift.detection_scale;
    o.sift.max_features = b.tracker.sift.max_features;
  } else {
    o.sift.max_features =
        SiftOptions{}.max_features; // (a) with all 4000 (its matches, the stronger baseline)
  }
  o.detection_lag_frames = b.tracker.detection_lag_frames;
  o.klt_window_px = v.window;
  o.max_klt_points = v.points;
  o.klt_iterations = v.iterations;
  o.klt_forward_backward = v.fb;
  o.klt_patch_window_px = v.patch_window;
  Tracker t(map, cam, o);
  const Clock::time_point t0 = Clock::now();
  const double cpu0 = ThreadCpuSeconds();
  std::vector<double> frame_cpu;
  std::vector<bool> sift_flags;
  std::vector<PtzPose> poses;
  std::vector<bool> ok;
  std::vector<int> inliers;
  for (std::size_t i = 0; i < s.images.size(); ++i) {
    const double c = ThreadCpuSeconds();
    const TrackerFrameResult r = t.Track(s.images[i], static_cast<double>(i) / 25.0);
    frame_cpu.push_back(1e3 * (ThreadCpuSeconds() - c));
    sift_flags.push_back(r.sift_frame);
    poses.push_back(r.pose);
    ok.push_back(r.status == PoseStatus::kTracked);
    inliers.push_back(r.inliers);
  }
  row->ms += 1e3 * Since(t0);
  row->cpu_ms += 1e3 * (ThreadCpuSeconds() - cpu0);
  row->detect_ms += 1e3 * t.DetectionThreadSeconds();
  row->detections.full += t.Detections().full;
  row->detections.strips += t.Detections().strips;
  row->first_cpu_ms += frame_cpu.front();
  ++row->runs;
  row->sift_frames = std::max(row->sift_frames, 0) +
                     static_cast<int>(std::count(sift_flags.begin(), sift_flags.end(), true));
  row->frame_cpu.insert(row->frame_cpu.end(), frame_cpu.begin(), frame_cpu.end());
  row->poses.insert(row->poses.end(), poses.begin(), poses.end());
  row->ok.insert(row->ok.end(), ok.begin(), ok.end());
  if (!dump_file.empty()) {
    std::ofstream dump(dump_file);
    dump << "frame,sift,tracked,cpu_ms,true_pan_deg,true_tilt_deg,true_focal_px,dpan_deg,dtilt_deg,dfocal_"
            "pct,inliers\n";
    for (std::size_t i = 0; i < poses.size(); ++i) {
      const PtzPose& truth = s.truth[i];
      dump << i << ',' << (sift_flags[i] ? 1 : 0) << ',' << (ok[i] ? 1 : 0) << ',' << frame_cpu[i] << ','
           << truth.pan_deg() << ',' << truth.tilt_deg() << ',' << truth.focal_px << ','
           << WrapDeg(poses[i].pan_deg() - truth.pan_deg()) << ',' << poses[i].tilt_deg() - truth.tilt_deg()
           << ',' << 100 * (poses[i].focal_px / truth.focal_px - 1) << ',' << inliers[i] << '\n';
    }
  }
  if (first_variant && row->runs == 1) {
    const TrackerMemory m = t.Memory();
    std::printf("memory: map %.1f bytes/key-ray (%zu key-rays); tracker: relocalisation index %.1f "
                "bytes/key-ray, frame buffers %.1f MB, other %.1f kB; map + index %.1f bytes/key-ray\n",
                static_cast<double>(map.MemoryBytes()) / static_cast<double>(map.size()), map.size(),
                static_cast<double>(m.relocalization_index) / static_cast<double>(map.size()),
                static_cast<double>(m.frame_buffers) / 1e6, static_cast<double>(m.other) / 1e3,
                static_cast<double>(map.MemoryBytes() + m.relocalization_index) /
                    static_cast<double>(map.size()));
  }
}

// (b) and (c) on one sequence: per-frame SIFT (one detection, charged to both: the result is the
// same), then (c) global matching and the exact pose, (b) matching gated at the previous pose and
// the small-angle pose from the inliers. Both run on this thread: CPU is its CPU time.
void RunSiftBaselines(const KeyRayMap& map, const CameraIntrinsics& cam, const Sequence& s, Row* small,
                      Row* global) {
  SiftDetector sift(SiftOptions{});
  const DescriptorIndex index(map.DescriptorsFloat(),
                              MatchOptions{MatcherType::kFlann, 0.8, 0.0, false, 4, 64});
  const PtzPoseEstimateOptions est;
  PtzPose previous = s.truth.front();
  const auto add_time = [](Row* row, Clock::time_point t0, double cpu0, double detect_ms,
                           double detect_cpu_ms) {
    const double cpu = 1e3 * (ThreadCpuSeconds() - cpu0) + detect_cpu_ms;
    row->ms += 1e3 * Since(t0) + detect_ms;
    row->cpu_ms += cpu;
    row->frame_cpu.push_back(cpu);
  };
  for (std::size_t i = 0; i < s.images.size(); ++i) {
    cv::Mat gray;
    cv::cvtColor(s.images[i], gray, cv::COLOR_BGR2GRAY);
    Clock::time_point t0 = Clock::now();
    double cpu0 = ThreadCpuSeconds();
    const FeatureSet features = sift.Detect(gray);
    const double detect_ms = 1e3 * Since(t0), detect_cpu_ms = 1e3 * (ThreadCpuSeconds() - cpu0);
    // (c)
    t0 = Clock::now();
    cpu0 = ThreadCpuSeconds();
    std::vector<Eigen::Vector2d> px;
    std::vector<Eigen::Vector3d> rays;
    for (const Match& m : index.Query(features.descriptors)) {
      px.push_back(features.Pixel(static_cast<std::size_t>(m.query)));
      rays.push_back(map[static_cast<std::size_t>(m.train)].ray_in_mount.cast<double>());
    }
    const PtzPoseEstimateReport g = EstimatePtzPose(px, rays, cam, est);
    add_time(global, t0, cpu0, detect_ms, detect_cpu_ms);
    global->poses.push_back(g.pose);
    global->ok.push_back(g.success);
    // (b)
    t0 = Clock::now();
    cpu0 = ThreadCpuSeconds();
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
    add_time(small, t0, cpu0, detect_ms, detect_cpu_ms);
    small->poses.push_back(p);
    small->ok.push_back(l.success);
    if (l.success)
      previous = l.pose;
  }
  for (Row* r : {small, global}) {
    r->first_cpu_ms += r->frame_cpu[r->frame_cpu.size() - s.images.size()];
    ++r->runs;
  }
}

// Memory over a long run: the sequence forth and back, repeated (continuous motion), RSS before/after.
std::string LongRun(const KeyRayMap& map, const CameraIntrinsics& cam, const Sequence& s, int long_frames) {
  Tracker t(map, cam, TrackerOptions{});
  const int half = static_cast<int>(s.images.size());
  double rss_start = 0.0, ms = 0.0;
  int tracked = 0;
  std::size_t tracker_start = 0;
  for (int i = 0; i < long_frames; ++i) {
    const int phase = i % (2 * half);
    const int k = phase < half ? phase : 2 * half - 1 - phase;
    const TrackerFrameResult r =
        t.Track(s.images[static_cast<std::size_t>(k)], static_cast<double>(i) / 25.0);
    ms += 1e3 * r.seconds;
    tracked += r.status == PoseStatus::kTracked ? 1 : 0;
    if (i == 2 * half - 1) { // after the first cycle: every buffer and the index exist
      rss_start = RssBytes();
      tracker_start = t.MemoryBytes();
    }
  }
  char text[512];
  std::snprintf(text, sizeof(text),
                "\nlong run (seed %u): %d frames (%.1f min at 25 frames/s), %.1f %% tracked, %.2f ms/frame; "
                "RSS %.1f MB after frame %d, %.1f MB at the end (%+.2f MB); tracker %.2f MB -> %.2f MB\n",
                s.seed, long_frames, long_frames / 25.0 / 60.0, 100.0 * tracked / long_frames,
                ms / long_frames, rss_start / 1e6, 2 * half, RssBytes() / 1e6, (RssBytes() - rss_start) / 1e6,
                static_cast<double>(tracker_start) / 1e6, static_cast<double>(t.MemoryBytes()) / 1e6);
  return text;
}

// The table, pooled over all seeds, then one accuracy line per seed and the threads' split.
void PrintTable(const BenchOptions& b, const std::vector<Row>& rows, int a_index, const PooledTruth& truth,
                double decode_s) {
  const double n_images = static_cast<double>(truth.pose.size());
  const int n_moving = static_cast<int>(std::count(truth.moving.begin(), truth.moving.end(), true));
  std::string seed_list;
  for (unsigned s : b.seeds)
    seed_list += (seed_list.empty() ? "" : ",") + std::to_string(s);
  std::string load_average = "?";
  {
    std::ifstream in("/proc/loadavg");
    std::getline(in, load_average);
  }
  std::printf("\n%.0f frames %dx%d: %zu seeds (%s) x %d frames, %d moving (true pose differs from the "
              "previous frame's); decode %.2f ms/frame, MJPG, reported separately; load average now: %s\n",
              n_images, b.width, b.height, b.seeds.size(), seed_list.c_str(), b.frames, n_moving,
              1e3 * decode_s / n_images, load_average.c_str());
  std::printf("%-36s %9s %9s %8s %9s %8s %8s %8s %9s %10s %9s %9s %8s %10s %10s %10s %10s %10s %10s %10s "
              "%8s %8s\n",
              "method", "ms/frame", "frames/s", "vs (a)", "cpu ms/f", "med cpu", "p95 cpu", "max cpu",
              "det ms/f", "cpu vs (a)", "total/f", "1 core/s", "vs (a)", "pan med°", "pan p95°", "tilt med°",
              "tilt p95°", "pan p95m°", "tilt p95m°", "focal med%", "tracked", "SIFT fr.");
  const double a_ms = a_index >= 0 ? rows[static_cast<std::size_t>(a_index)].ms / n_images : 0.0;
  const double a_cpu = a_index >= 0 ? rows[static_cast<std::size_t>(a_index)].cpu_ms / n_images : 0.0;
  // Ratios to (a) only when (a) ran (--baselines 1).
  const auto vs_a = [&](double ratio) {
    char text[32] = "n/a";
    if (a_index >= 0)
      std::snprintf(text, sizeof(text), "%.1fx", ratio);
    return std::string(text);
  };
  std::vector<double> offsets;
  for (const Row& r : rows) {
    offsets.push_back(PanOffsetDeg(r, truth));
    const Accuracy a = Measure(r, truth, offsets.back(), -1);
    const double ms = r.ms / n_images;
    const double total = (r.cpu_ms + r.detect_ms) / n_images; // both threads: the one-core cost
    std::printf("%-36s %9.2f %9.1f %8s %9.2f %8.2f %8.2f %8.2f %9.2f %10s %9.2f %9.1f %8s %10.5f %10.5f "
                "%10.5f %10.5f %10s %10s %10.4f %7.1f%% %8d\n",
                r.name.c_str(), ms, 1e3 / ms, vs_a(a_ms / ms).c_str(), r.cpu_ms / n_images,
                Quantile(r.frame_cpu, 0.5), Quantile(r.frame_cpu, 0.95),
                r.frame_cpu.empty() ? 0.0 : *std::max_element(r.frame_cpu.begin(), r.frame_cpu.end()),
                r.detect_ms / n_images, vs_a(a_cpu / (std::max(r.cpu_ms, r.detect_ms) / n_images)).c_str(),
                total, 1e3 / total, vs_a(a_cpu / total).c_str(), a.pan_med, a.pan_p95, a.tilt_med, a.tilt_p95,
                MovingDeg(a, a.pan_p95_moving).c_str(), MovingDeg(a, a.tilt_p95_moving).c_str(),
                a.focal_med_pct, 100.0 * a.tracked / n_images, r.sift_frames);
  }
  std::printf("pan offsets removed (median pan error over all seeds, CONVENTIONS §6):");
  for (std::size_t k = 0; k < rows.size(); ++k)
    std::printf("%s %s %+.5f°", k ? ";" : "", rows[k].name.c_str(), offsets[k]);
  std::printf("\n");
  // Per seed: ptzmr's and (a)'s p95 over that seed's frames (all | moving), the pooled offset.
  for (std::size_t s = 0; s < b.seeds.size(); ++s) {
    const int si = static_cast<int>(s);
    std::string line;
    for (int k : {0, a_index}) {
      if (k < 0)
        continue;
      const Accuracy a =
          Measure(rows[static_cast<std::size_t>(k)], truth, offsets[static_cast<std::size_t>(k)], si);
      char text[160];
      std::snprintf(text, sizeof(text), "%s %s pan/tilt p95° %.5f/%.5f, moving %s/%s (%d tracked)",
                    line.empty() ? "" : ";", k == 0 ? "ptzmr" : "(a)", a.pan_p95, a.tilt_p95,
                    MovingDeg(a, a.pan_p95_moving).c_str(), MovingDeg(a, a.tilt_p95_moving).c_str(),
                    a.tracked);
      line += text;
    }
    // The other rows only when they lost frames of this seed.
    for (std::size_t k = 0; k < rows.size(); ++k) {
      const Accuracy a = Measure(rows[k], truth, offsets[k], si);
      if (static_cast<int>(k) != 0 && static_cast<int>(k) != a_index && a.tracked < a.frames)
        line += "; " + rows[k].name + " " + std::to_string(a.tracked) + " tracked";
    }
    int moving = 0;
    for (std::size_t i = 0; i < truth.moving.size(); ++i)
      moving += truth.moving[i] && truth.seed_index[i] == si ? 1 : 0;
    std::printf("seed %u (%d of %d frames moving):%s\n", b.seeds[s], moving, b.frames, line.c_str());
  }
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const Row& r = rows[k];
    if (r.detect_ms <= 0.0 && r.sift_frames >= 0 && static_cast<int>(k) != a_index && r.runs > 0) {
      // One thread does everything: its CPU after the first frames is the steady rate on one core.
      const double later = n_images - r.runs;
      const double tracker = (r.cpu_ms - r.first_cpu_ms) / later;
      std::printf("%s: %.2f ms/frame mean after each sequence's first frame (the first, relocalisation "
                  "against the whole map: %.1f ms mean of %d; SIFT frames included): one core %.0f frames/s, "
                  "%s (a)\n",
                  r.name.c_str(), tracker, r.first_cpu_ms / r.runs, r.runs, 1e3 / std::max(tracker, 1e-3),
                  vs_a(a_cpu / tracker).c_str());
      continue;
    }
    if (r.detect_ms <= 0.0)
      continue;
    const double det = r.detect_ms / n_images;
    const double later = n_images - r.runs; // frames after each sequence's first
    const double tracker = (r.cpu_ms - r.first_cpu_ms) / later;
    const double total_later = (r.cpu_ms - r.first_cpu_ms + r.detect_ms) / later;
    std::printf("%s: tracker thread %.2f ms/frame mean after each sequence's first frame (the first, "
                "relocalisation against the whole map: %.1f ms mean of %d); detection thread %.2f ms/frame "
                "(jobs: %d full frame, %d strips): at the tracker thread's %.0f frames/s it needs %.0f %% of "
                "a second core; both threads %.2f ms/frame after the first frames (one core: %.0f frames/s, "
                "%s (a))\n",
                r.name.c_str(), tracker, r.first_cpu_ms / r.runs, r.runs, det, r.detections.full,
                r.detections.strips, 1e3 / std::max(tracker, 1e-3), 100.0 * det / std::max(tracker, 1e-3),
                total_later, 1e3 / total_later, vs_a(a_cpu / total_later).c_str());
  }
  std::printf(
      "ms/frame: wall time of the run per frame (decode excluded; ptzmr waits for a detection due "
      "at its frame, so this is the file-mode rate); cpu ms/f: the tracker thread's mean CPU time per "
      "frame (med, p95, max cpu: of the median, 95th-percentile and slowest frame; (b), (c) include their "
      "shared SIFT detection); det ms/f: the detection thread's; cpu vs (a): (a)'s CPU time over the busier "
      "thread's (the rate with two free cores, whatever the load); total/f: both threads' CPU per frame, "
      "the first frames included (the cost on one core), 1 core/s: its rate, vs (a): (a)'s CPU over it; "
      "pan/tilt med, p95: aligned |error| over the tracked frames of all seeds, p95m: over the moving "
      "frames only; SIFT fr.: SIFT frames on the tracker thread\n");
}

int Run(int argc, char** argv) {
  const Clock::time_point start = Clock::now();
  CLI::App app{"ptzmr tracker benchmark: time and accuracy of ptzmr's tracker against (a) per-frame SIFT, "
               "(b) the small-angle ray formula, (c) global matching, over one synthetic sequence per seed"};
  BenchOptions b;
  TrackerOptions& t = b.tracker;
  app.add_option(
         "--width", b.width,
         "Frame width, px, of the map's views and the sequences (focal lengths scale with width/1280)")
      ->capture_default_str();
  app.add_option("--height", b.height, "Frame height, px")->capture_default_str();
  app.add_option("--frames", b.frames, "Frames of each seed's sequence (25 frames/s)")->capture_default_str();
  app.add_option("--panorama", b.panorama_path,
                 "Equirectangular panorama the map and sequences are rendered from (default: built-in "
                 "scene)");
  CLI::Option* seeds_option =
      app.add_option("--seeds", b.seeds,
                     "Seeds of the random command schedules, comma-separated: one sequence each, every "
                     "method on each, accuracy and CPU pooled over all their frames")
          ->delimiter(',')
          ->capture_default_str();
  unsigned one_seed = 0;
  app.add_option("--seed", one_seed, "One sequence only: shorthand for --seeds N")->excludes(seeds_option);
  app.add_option("--patch-window", t.klt_patch_window_px,
                 "ptzmr's patch aligner window at full resolution (0: cv LK on the warped anchor frame; "
                 "tracker.h)")
      ->capture_default_str();
  app.add_option("--followable-anchors", t.klt_followable_anchors,
                 "ptzmr chooses anchors among the inliers its aligner can follow (tracker.h)")
      ->capture_default_str();
  app.add_option("--reanchor", t.klt_reanchor_on_zoom,
                 "ptzmr re-anchors on its followed points after a zoom instead of detecting (tracker.h)")
      ->capture_default_str();
  app.add_option(
         "--detection-weight", t.klt_detection_weight,
         "ptzmr: how far a new detection's anchors are held from the old ones' pose to its own (1 = all "
         "the way; tracker.h klt_detection_weight)")
      ->capture_default_str();
  app.add_option("--sift-after-travel", t.sift_after_travel_fov,
                 "ptzmr on one thread detects once the view has turned by this fraction of its width since "
                 "the last SIFT frame (0 = never; tracker.h sift_after_travel_fov)")
      ->capture_default_str();
  app.add_option("--fix-rays", t.klt_fix_anchor_rays,
                 "ptzmr poses an anchor set on rays fixed when it is made, not on its key-rays (tracker.h "
                 "klt_fix_anchor_rays)")
      ->capture_default_str();
  app.add_option("--reanchor-min-points", t.klt_reanchor_min_points,
                 "ptzmr re-anchors after a zoom only with at least this many followed inliers")
      ->capture_default_str();
  app.add_option("--min-points", t.min_klt_points, "ptzmr detects again below this many followed points")
      ->capture_default_str();
  app.add_option("--template-drift", t.klt_template_drift_px,
                 "Drift (px) of the homography at which ptzmr samples its anchors' templates again")
      ->capture_default_str();
  app.add_option("--warp-tolerance", t.klt_warp_tolerance,
                 "ptzmr's anchor frame warp tolerance, with --patch-window 0 (tracker.h)")
      ->capture_default_str();
  app.add_option("--zoom-change", t.klt_max_scale_change,
                 "|ln f| change since a detection that asks for a new one")
      ->capture_default_str();
  app.add_option("--iterations", t.klt_iterations, "ptzmr's LK iterations per level")->capture_default_str();
  app.add_option("--max-points", t.max_klt_points, "ptzmr's followed points at most")->capture_default_str();
  app.add_option("--strip-trigger", t.strip_trigger,
                 "Margin growth (fraction of the frame) that asks for a strip detection")
      ->capture_default_str();
  app.add_option("--max-strip-area", t.max_strip_area,
                 "Strips covering more of the frame than this are a full-frame detection")
      ->capture_default_str();
  app.add_option("--forward-backward", t.klt_forward_backward, "ptzmr's KLT forward-backward check")
      ->capture_default_str();
  app.add_option("--dump", b.dump_path,
                 "Per-frame CSVs <path>.seed<N>.<row>.csv of the tracker rows (frame, SIFT frame, CPU ms, "
                 "errors)");
  app.add_flag("--sweep", b.sweep,
               "Also run ptzmr with other KLT settings (window, points, iterations, forward-backward)");
  app.add_option("--baselines", b.baselines, "Also run (a), (b), (c) (slow: ~0.2 s/frame each)")
      ->capture_default_str();
  app.add_flag("--only-a", b.only_a, "Of the baselines, run (a) only (the ratios' reference)");
  app.add_flag("--fixed-start", b.fixed_start,
               "Start every seed's sequence at the same pose (pan -10, tilt -8, f 1300 px at 1280 wide), as "
               "before per-seed start poses");
  app.add_option("--detection-scale", t.sift.detection_scale,
                 "SIFT scale of ptzmr's detections (1 = full resolution; sift.h detection_scale)")
      ->capture_default_str();
  app.add_option("--sift-features", t.sift.max_features,
                 "SIFT keypoints kept per detection by ptzmr (the strongest; sift.h max_features)")
      ->capture_default_str();
  app.add_option("--sift-every", t.sift_every_frames, "Detection at least every N frames on one thread")
      ->capture_default_str();
  app.add_option("--thread-sift-every", t.thread_sift_every_frames,
                 "Detection at least every N frames with the detection thread")
      ->capture_default_str();
  app.add_option("--detection-lag", t.detection_lag_frames, "Frames between a detection job and its use")
      ->capture_default_str();
  app.add_option("--long-frames", b.long_frames,
                 "Frames of the memory run (the first seed's sequence there and back, repeated; 0 = skip)")
      ->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  if (app.count("--seed") > 0)
    b.seeds = {one_seed};
  b.Check();
  cv::setNumThreads(1);
  std::string load_average = "?";
  {
    std::ifstream in("/proc/loadavg");
    std::getline(in, load_average);
  }

  const cv::Mat pano = b.panorama_path.empty() ? MakeBuiltinPanorama(4096, 3) : cv::imread(b.panorama_path);
  Require(!pano.empty(), "cannot read panorama " + b.panorama_path);
  const double scale = b.width / 1280.0;
  const CameraIntrinsics cam = CameraIntrinsics::Centered(b.width, b.height);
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

  const std::vector<Variant> variants = MakeVariants(b);
  std::vector<Row> rows;
  int a_index = -1;
  for (const Variant& v : variants) {
    if (!v.klt)
      a_index = static_cast<int>(rows.size());
    rows.push_back(Row{});
    rows.back().name = v.name;
  }
  if (b.baselines && !b.only_a) {
    rows.push_back(Row{});
    rows.back().name = "(b) small-angle ray formula";
    rows.push_back(Row{});
    rows.back().name = "(c) global matching, no prior";
  }
  PooledTruth truth;
  double decode_s = 0.0;
  std::string long_run;
  // One sequence at a time (a 1280 x 720 sequence of 100 frames holds 280 MB of frames).
  for (std::size_t si = 0; si < b.seeds.size(); ++si) {
    const Sequence s =
        MakeSequence(pano, cam, b.fixed_start ? law : SeedStart(law, b.seeds[si]), b.frames, b.seeds[si]);
    truth.Append(s, static_cast<int>(si));
    decode_s += s.decode_s;
    if (si == 0)
      PrintStageCosts(s, cam);
    for (std::size_t k = 0; k < variants.size(); ++k) {
      const std::string dump = b.dump_path.empty() ? std::string()
                                                   : b.dump_path + ".seed" + std::to_string(s.seed) + "." +
                                                         std::to_string(k) + ".csv";
      RunVariant(variants[k], k == 0, b, map, cam, s, dump, &rows[k]);
    }
    if (b.baselines && !b.only_a)
      RunSiftBaselines(map, cam, s, &rows[variants.size()], &rows[variants.size() + 1]);
    if (si == 0 && b.long_frames > 0)
      long_run = LongRun(map, cam, s, b.long_frames);
    std::fflush(stdout);
  }
  std::printf("\nload average at start: %s", load_average.c_str());
  PrintTable(b, rows, a_index, truth, decode_s);
  std::printf("%s\nbench wall time %.0f s\n", long_run.c_str(), Since(start));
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
