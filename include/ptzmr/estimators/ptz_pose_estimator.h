// RANSAC estimator (ransac.h concept) of a PTZ pose (pan, tilt, focal) from pixel ↔ key-ray
// correspondences, with the two-point solver (two_point.h) as the minimal solver, and the whole
// per-frame step EstimatePtzPose: RANSAC, then Levenberg–Marquardt on the inliers (refine.h).
//
// Residual: the angle between the observed pixel's camera ray b = (u, v, f)/|·| and the predicted
// one p = R(θ, φ)ᵀ m, expressed in pixels as f · |b − p| = f · 2 sin(angle/2) (the chord; within
// 1e-6 relative of f·angle for angles below 0.1°, and monotonic everywhere). Why the angle and not the
// reprojection error: it is defined for key-rays behind the camera (outliers can be anywhere on the
// sphere), does not blow up towards the image border at short focal lengths, and at the image centre
// equals the reprojection error in px, so one threshold in px means the same at every zoom.
// The final refinement minimises the reprojection error proper (refine.h), where the noise model is.
#pragma once

#include "ptzmr/estimators/ransac.h"
#include "ptzmr/estimators/refine.h"
#include "ptzmr/estimators/two_point.h"
#include "ptzmr/geometry/camera.h"

#include <Eigen/Core>
#include <array>
#include <span>
#include <vector>

namespace ptzmr {

class PtzPoseEstimator {
public:
  static constexpr int kMinSampleSize = 2;
  static constexpr int kMaxNumModels = 2;
  using Model = PtzPose;

  // pixels_centered: undistorted pixels minus the principal point; rays_in_mount: unit key-rays; the
  // same length. Both are referenced, not copied: they must outlive the estimator.
  PtzPoseEstimator(std::span<const Eigen::Vector2d> pixels_centered,
                   std::span<const Eigen::Vector3d> rays_in_mount, const TwoPointOptions& options = {});

  int NumData() const { return static_cast<int>(pixels_.size()); }
  int Estimate(const std::array<int, kMinSampleSize>& sample, std::array<Model, kMaxNumModels>* models) const;
  // Squared angular residuals in px² (see above).
  void SquaredResiduals(const Model& pose, std::vector<double>* squared_residuals_px2) const;
  // LO step: LM (local_refine_options(), by default 5 iterations, Huber δ = 2 px) of the reprojection
  // error on the inliers (principal point 0, no distortion: the pixels are centered and undistorted).
  bool Refine(const std::vector<int>& inliers, Model* pose) const;
  void set_local_refine_options(const RefineOptions& options) { local_refine_ = options; }
  const RefineOptions& local_refine_options() const { return local_refine_; }

  // Angular residual (px) of one correspondence (slow: builds the rotation; for tests and tools).
  double Residual(const Model& pose, int index) const;

private:
  std::span<const Eigen::Vector2d> pixels_;
  std::span<const Eigen::Vector3d> rays_;
  TwoPointOptions options_;
  RefineOptions local_refine_;
};

// The same with the focal length known (zoom unchanged since the last pose, or read from the
// camera): one-point samples (SolveOnePointKnownFocal), pan and tilt only, same residual.
class PtzPanTiltEstimator {
public:
  static constexpr int kMinSampleSize = 1;
  static constexpr int kMaxNumModels = 2;
  using Model = PtzPose;

  PtzPanTiltEstimator(std::span<const Eigen::Vector2d> pixels_centered,
                      std::span<const Eigen::Vector3d> rays_in_mount, double focal_px);

  int NumData() const { return static_cast<int>(pixels_.size()); }
  int Estimate(const std::array<int, kMinSampleSize>& sample, std::array<Model, kMaxNumModels>* models) const;
  void SquaredResiduals(const Model& pose, std::vector<double>* squared_residuals_px2) const;
  // LM on pan and tilt only (local_refine_options() with refine_focal = false).
  bool Refine(const std::vector<int>& inliers, Model* pose) const;
  void set_local_refine_options(const RefineOptions& options) { local_refine_ = options; }
  const RefineOptions& local_refine_options() const { return local_refine_; }

private:
  std::span<const Eigen::Vector2d> pixels_;
  std::span<const Eigen::Vector3d> rays_;
  double focal_px_;
  RefineOptions local_refine_;
};

struct PtzPoseEstimateOptions {
  RansacOptions ransac; // ransac.max_error in px of angular residual
  TwoPointOptions two_point;
  RefineOptions refine;
  bool local_optimization = true; // LO-RANSAC with a few LM steps on each new best
  bool prosac = false;            // the correspondences are sorted best first: PROSAC sampling
  // > 0: the focal length is known — one-point RANSAC over pan and tilt (PtzPanTiltEstimator) and
  // refinement of pan and tilt only (refine.refine_focal is ignored); the covariance's focal row
  // and column are 0.
  double known_focal_px = 0.0;
  void Check() const; // throws Error
};

struct PtzPoseEstimateReport {
  bool success = false;         // RANSAC found consensus and the refinement succeeded
  PtzPose pose;                 // refined pose (RANSAC's if the refinement failed)
  RansacReport<PtzPose> ransac; // inlier_mask is re-evaluated after the refinement
  RefineReport refine;
};

// The per-frame step: RANSAC over the two-point solver (pixels undistorted with `intrinsics`'
// distortion at focal focal_guess_px if it is non-zero — zero distortion needs no guess), LM on the
// inliers with the full camera model, inliers recomputed at the refined pose with the same threshold.
// pixels are raw image pixels. No exceptions (options must pass Check()).
PtzPoseEstimateReport EstimatePtzPose(std::span<const Eigen::Vector2d> pixels,
                                      std::span<const Eigen::Vector3d> rays_in_mount,
                                      const CameraIntrinsics& intrinsics,
                                      const PtzPoseEstimateOptions& options, double focal_guess_px = 0.0);

} // namespace ptzmr
