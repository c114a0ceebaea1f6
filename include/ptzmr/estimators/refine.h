// Levenberg–Marquardt refinement of a PTZ pose (pan, tilt, focal) on pixel ↔ key-ray
// correspondences, with analytic Jacobians, an optional robust loss, and the pose's covariance.
//
// Residual (px), per correspondence i, principal point c and distortion D fixed (CONVENTIONS §1):
//   p_i = R(θ, φ)ᵀ m_i = R_x(φ)ᵀ R_y(θ)ᵀ m_i            (key-ray in the camera frame)
//   n_i = (p_x / p_z, p_y / p_z),   r_i = f · D(n_i) + c − x_i
// Jacobian (J_D = ∂D/∂n, J_n = ∂n/∂p = [[1/p_z, 0, −p_x/p_z²], [0, 1/p_z, −p_y/p_z²]]):
//   ∂r/∂θ = f J_D J_n R_x(φ)ᵀ (dR_y(θ)ᵀ/dθ) m,   ∂r/∂φ = f J_D J_n (dR_x(φ)ᵀ/dφ) R_y(θ)ᵀ m,
//   ∂r/∂f = D(n).
// Reprojection error (not the angle) because pixel noise is what is Gaussian: it makes the
// covariance meaningful. A key-ray behind the camera (p_z ≤ 1e-9) contributes nothing and is counted.
//
// Robust loss ρ(s) of s = |r|² (Ceres' convention): Huber ρ = s for s ≤ δ², 2δ√s − δ² beyond;
// Cauchy ρ = δ² log(1 + s/δ²). Solved by iteratively reweighted least squares inside LM (weights
// w = ρ'(s)), the cost is ½ Σ ρ(|r_i|²).
//
// Covariance of (pan_rad, tilt_rad, focal_px): σ² (Jᵀ W J)⁻¹ at the solution, with
// σ² = Σ w_i |r_i|² / (2n − 3) estimated from the residuals (n used correspondences, 2 residuals
// each); the first-order (Gauss–Newton) approximation that holds for Gaussian pixel noise.
#pragma once

#include "ptzmr/geometry/camera.h"

#include <Eigen/Core>
#include <span>
#include <vector>

#include "ptzmr/estimators/robust_loss.h"

namespace ptzmr {

struct RefineOptions {
  int max_iterations = 30;
  RobustLoss loss = RobustLoss::kHuber;
  double loss_scale_px = 2.0;         // δ of the robust loss
  double initial_lambda = 1e-3;       // LM damping, relative to diag(JᵀJ)
  double function_tolerance = 1e-12;  // stop when the relative cost decrease is below this
  double parameter_tolerance = 1e-12; // stop when the relative step is below this
  bool refine_focal = true;           // false: pan and tilt only (focal fixed)
  double min_focal_px = 1.0;          // focal is kept above this

  void Check() const; // throws Error
};

struct RefineReport {
  bool success = false; // converged or ran out of iterations with a finite, not-worse cost
  int iterations = 0;
  double initial_cost = 0.0; // ½ Σ ρ(|r|²) at the start, px²
  double final_cost = 0.0;
  PtzPose pose;
  // Covariance of (pan_rad, tilt_rad, focal_px); with refine_focal = false the focal row and column
  // are 0. Zero if the problem was singular.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  double sigma_px = 0.0; // estimated noise per pixel coordinate
  int num_used = 0;      // correspondences that contributed (in the mask and in front)
};

// Refines `initial` on the correspondences whose inlier_mask entry is non-zero (all of them if the
// mask is empty). pixels are raw image pixels (distortion and principal point in intrinsics);
// rays_in_mount unit directions. No exceptions (options must pass Check()).
RefineReport RefinePtzPose(std::span<const Eigen::Vector2d> pixels,
                           std::span<const Eigen::Vector3d> rays_in_mount, const CameraIntrinsics& intrinsics,
                           const PtzPose& initial, const RefineOptions& options,
                           std::span<const char> inlier_mask = {});

// The same on the subset of indices (used by the RANSAC local optimisation).
RefineReport RefinePtzPoseOnIndices(std::span<const Eigen::Vector2d> pixels,
                                    std::span<const Eigen::Vector3d> rays_in_mount,
                                    const CameraIntrinsics& intrinsics, const PtzPose& initial,
                                    const RefineOptions& options, std::span<const int> indices);

// Residual r = projection − pixel (px) and its 2×3 Jacobian w.r.t. (pan_rad, tilt_rad, focal_px),
// as used by the refinement. Returns false if the ray is behind the camera. Exposed for tests.
bool PtzReprojectionResidual(const Eigen::Vector2d& pixel, const Eigen::Vector3d& ray_in_mount,
                             const CameraIntrinsics& intrinsics, const PtzPose& pose,
                             Eigen::Vector2d* residual, Eigen::Matrix<double, 2, 3>* jacobian);

} // namespace ptzmr
