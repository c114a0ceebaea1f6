#include "tracker_bench_variants.h"

#include "ptzmr/estimators/ptz_pose_estimator.h"
#include "ptzmr/geometry/angles.h"
#include "tracker_bench_report.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <functional>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace ptzmr::tracker_bench {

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

void RunVariant(const Variant& v, bool first_variant, const BenchOptions& b, const KeyRayMap& map,
                const CameraIntrinsics& cam, const Sequence& s, const std::string& dump_file, Row* row) {
  // ptzmr's rows run with every option given, the variant's own fields on top; (a) with the defaults
  // but all 4000 keypoints (its matches, the stronger baseline).
  TrackerOptions o = v.klt ? b.tracker : TrackerOptions{};
  o.use_klt = v.klt;
  o.detection_thread = v.thread;
  if (!v.klt)
    o.sift.max_features = SiftOptions{}.max_features;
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

} // namespace ptzmr::tracker_bench
