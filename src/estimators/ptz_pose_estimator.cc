#include "ptzmr/estimators/ptz_pose_estimator.h"

#include "ptzmr/geometry/distortion.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace ptzmr {

namespace {

// f · |b − p| for every correspondence (see the header), b = (u, v, f)/|·|, p = R(θ, φ)ᵀ m.
void AngularSquaredResiduals(std::span<const Eigen::Vector2d> pixels, std::span<const Eigen::Vector3d> rays,
                             const PtzPose& pose, std::vector<double>* out) {
  const size_t n = pixels.size();
  out->resize(n);
  const Eigen::Matrix3d cam_from_mount = MountFromCam(pose.pan_rad, pose.tilt_rad).transpose();
  const double f = pose.focal_px;
  const double f2 = f * f;
  double* r2 = out->data();
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector3d p = cam_from_mount * rays[k];
    const Eigen::Vector2d& x = pixels[k];
    const double inv_b = 1.0 / std::sqrt(x.squaredNorm() + f2);
    const Eigen::Vector3d b(x.x() * inv_b, x.y() * inv_b, f * inv_b);
    r2[k] = f2 * (b - p).squaredNorm();
  }
}

RefineOptions DefaultLocalRefineOptions() {
  RefineOptions options;
  options.max_iterations = 5;
  options.loss = RobustLoss::kHuber;
  options.loss_scale_px = 2.0;
  return options;
}

} // namespace

PtzPoseEstimator::PtzPoseEstimator(std::span<const Eigen::Vector2d> pixels_centered,
                                   std::span<const Eigen::Vector3d> rays_in_mount,
                                   const TwoPointOptions& options)
    : pixels_(pixels_centered.first(std::min(pixels_centered.size(), rays_in_mount.size()))),
      rays_(rays_in_mount.first(std::min(pixels_centered.size(), rays_in_mount.size()))), options_(options),
      local_refine_(DefaultLocalRefineOptions()) {}

int PtzPoseEstimator::Estimate(const std::array<int, kMinSampleSize>& sample,
                               std::array<Model, kMaxNumModels>* models) const {
  const size_t i = static_cast<size_t>(sample[0]), j = static_cast<size_t>(sample[1]);
  return SolveTwoPoint({pixels_[i], pixels_[j]}, {rays_[i], rays_[j]}, options_, models);
}

void PtzPoseEstimator::SquaredResiduals(const Model& pose, std::vector<double>* squared_residuals_px2) const {
  AngularSquaredResiduals(pixels_, rays_, pose, squared_residuals_px2);
}

double PtzPoseEstimator::Residual(const Model& pose, int index) const {
  const size_t k = static_cast<size_t>(index);
  const Eigen::Vector3d p = MountFromCam(pose.pan_rad, pose.tilt_rad).transpose() * rays_[k];
  const Eigen::Vector3d b = Eigen::Vector3d(pixels_[k].x(), pixels_[k].y(), pose.focal_px).normalized();
  return pose.focal_px * (b - p).norm();
}

bool PtzPoseEstimator::Refine(const std::vector<int>& inliers, Model* pose) const {
  CameraIntrinsics centered; // principal point (0, 0), no distortion
  const RefineReport report = RefinePtzPoseOnIndices(pixels_, rays_, centered, *pose, local_refine_, inliers);
  if (!report.success)
    return false;
  *pose = report.pose;
  return true;
}

PtzPanTiltEstimator::PtzPanTiltEstimator(std::span<const Eigen::Vector2d> pixels_centered,
                                         std::span<const Eigen::Vector3d> rays_in_mount, double focal_px)
    : pixels_(pixels_centered.first(std::min(pixels_centered.size(), rays_in_mount.size()))),
      rays_(rays_in_mount.first(std::min(pixels_centered.size(), rays_in_mount.size()))), focal_px_(focal_px),
      local_refine_(DefaultLocalRefineOptions()) {
  local_refine_.refine_focal = false;
}

int PtzPanTiltEstimator::Estimate(const std::array<int, kMinSampleSize>& sample,
                                  std::array<Model, kMaxNumModels>* models) const {
  const size_t i = static_cast<size_t>(sample[0]);
  return SolveOnePointKnownFocal(pixels_[i], rays_[i], focal_px_, models);
}

void PtzPanTiltEstimator::SquaredResiduals(const Model& pose,
                                           std::vector<double>* squared_residuals_px2) const {
  AngularSquaredResiduals(pixels_, rays_, pose, squared_residuals_px2);
}

bool PtzPanTiltEstimator::Refine(const std::vector<int>& inliers, Model* pose) const {
  CameraIntrinsics centered;
  RefineOptions options = local_refine_;
  options.refine_focal = false;
  const RefineReport report = RefinePtzPoseOnIndices(pixels_, rays_, centered, *pose, options, inliers);
  if (!report.success)
    return false;
  *pose = report.pose;
  return true;
}

void PtzPoseEstimateOptions::Check() const {
  Require(known_focal_px >= 0.0 && std::isfinite(known_focal_px),
          "pose estimate: known_focal_px must be >= 0");
  ransac.Check();
  two_point.Check();
  refine.Check();
}

namespace {

template <class Estimator, class Sampler, class LocalOptimizer>
void RunRansac(const Estimator& estimator, const RansacOptions& options, RansacReport<PtzPose>* report) {
  Ransac<Estimator, Sampler, MsacScorer, LocalOptimizer> ransac(options);
  ransac.Estimate(estimator, report);
}

template <class Estimator>
void RunRansacVariant(const Estimator& estimator, const PtzPoseEstimateOptions& options,
                      RansacReport<PtzPose>* report) {
  if (options.prosac) {
    if (options.local_optimization)
      RunRansac<Estimator, ProsacSampler, RefineLocalOptimization>(estimator, options.ransac, report);
    else
      RunRansac<Estimator, ProsacSampler, NoLocalOptimization>(estimator, options.ransac, report);
  } else {
    if (options.local_optimization)
      RunRansac<Estimator, UniformSampler, RefineLocalOptimization>(estimator, options.ransac, report);
    else
      RunRansac<Estimator, UniformSampler, NoLocalOptimization>(estimator, options.ransac, report);
  }
}

} // namespace

PtzPoseEstimateReport EstimatePtzPose(std::span<const Eigen::Vector2d> pixels,
                                      std::span<const Eigen::Vector3d> rays_in_mount,
                                      const CameraIntrinsics& intrinsics,
                                      const PtzPoseEstimateOptions& options, double focal_guess_px) {
  PtzPoseEstimateReport out;
  if (focal_guess_px <= 0.0 && options.known_focal_px > 0.0)
    focal_guess_px = options.known_focal_px;
  const size_t n = std::min(pixels.size(), rays_in_mount.size());
  std::vector<Eigen::Vector2d> centered(n);
  const bool undistort = !intrinsics.distortion.IsZero() && focal_guess_px > 0.0;
  const Eigen::Vector2d principal(intrinsics.cx, intrinsics.cy);
  for (size_t i = 0; i < n; ++i) {
    centered[i] = pixels[i] - principal;
    Eigen::Vector2d normalized;
    if (undistort && Undistort(intrinsics.distortion, centered[i] / focal_guess_px, &normalized))
      centered[i] = normalized * focal_guess_px;
  }
  const bool known_focal = options.known_focal_px > 0.0;
  RefineOptions lo = options.refine;
  lo.max_iterations = std::min(lo.max_iterations, 3);
  PtzPoseEstimator estimator(centered, rays_in_mount.first(n), options.two_point);
  estimator.set_local_refine_options(lo);
  if (known_focal) {
    PtzPanTiltEstimator pan_tilt(centered, rays_in_mount.first(n), options.known_focal_px);
    pan_tilt.set_local_refine_options(lo);
    RunRansacVariant(pan_tilt, options, &out.ransac);
  } else {
    RunRansacVariant(estimator, options, &out.ransac);
  }
  RefineOptions refine_options = options.refine;
  if (known_focal)
    refine_options.refine_focal = false;
  out.pose = out.ransac.model;
  if (!out.ransac.success)
    return out;

  // Refine on the inliers; while the inlier set changes at the refined pose, again on the new set.
  std::vector<double> residuals;
  const double t2 = options.ransac.max_error * options.ransac.max_error;
  for (int pass = 0; pass < 3; ++pass) {
    RefineReport refined = RefinePtzPose(pixels.first(n), rays_in_mount.first(n), intrinsics, out.pose,
                                         refine_options, out.ransac.inlier_mask);
    if (!refined.success)
      break;
    out.refine = refined;
    out.pose = out.refine.pose;
    estimator.SquaredResiduals(out.pose, &residuals);
    bool changed = false;
    int inliers = 0;
    for (size_t i = 0; i < n; ++i) {
      const char inlier = residuals[i] < t2 ? 1 : 0;
      changed = changed || inlier != out.ransac.inlier_mask[i];
      out.ransac.inlier_mask[i] = inlier;
      inliers += inlier;
    }
    out.ransac.num_inliers = inliers;
    out.ransac.inlier_ratio = n > 0 ? static_cast<double>(inliers) / static_cast<double>(n) : 0.0;
    if (!changed)
      break;
  }
  out.success = out.refine.success && out.ransac.num_inliers > PtzPoseEstimator::kMinSampleSize;
  return out;
}

} // namespace ptzmr
