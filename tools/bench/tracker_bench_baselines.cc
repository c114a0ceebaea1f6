#include "tracker_bench_baselines.h"

#include "ptzmr/estimators/ptz_pose_estimator.h"
#include "ptzmr/features/matching.h"
#include "ptzmr/features/sift.h"
#include "ptzmr/geometry/angles.h"
#include "tracker_bench_report.h"

#include <ceres/ceres.h>
#include <opencv2/imgproc.hpp>
#include <vector>

namespace ptzmr::tracker_bench {
namespace {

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

} // namespace ptzmr::tracker_bench
