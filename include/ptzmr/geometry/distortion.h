// OpenCV's lens distortion model (k1, k2, p1, p2, k3) on normalized camera coordinates
// (x, y) = (X/Z, Y/Z):
//   r² = x² + y²,  radial = 1 + k1 r² + k2 r⁴ + k3 r⁶
//   x' = x·radial + 2 p1 x y + p2 (r² + 2x²)
//   y' = y·radial + p1 (r² + 2y²) + 2 p2 x y
#pragma once

#include <Eigen/Core>

namespace ptzmr {

struct LensDistortion {
  double k1 = 0.0, k2 = 0.0, p1 = 0.0, p2 = 0.0, k3 = 0.0;

  bool IsZero() const { return k1 == 0.0 && k2 == 0.0 && p1 == 0.0 && p2 == 0.0 && k3 == 0.0; }
};

// Undistorted -> distorted normalized coordinates.
Eigen::Vector2d Distort(const LensDistortion& dist, const Eigen::Vector2d& undistorted);
// Distorted -> undistorted by Newton's method on the forward model (converges to ~1e-14 in a few
// steps for the distortions real lenses have; OpenCV's fixed-point undistortPoints stops near 1e-6).
// Returns false if it did not converge (the point lies outside where the model is invertible).
bool Undistort(const LensDistortion& dist, const Eigen::Vector2d& distorted, Eigen::Vector2d* undistorted);
// 2x2 Jacobian d(distorted)/d(undistorted).
Eigen::Matrix2d DistortJacobian(const LensDistortion& dist, const Eigen::Vector2d& undistorted);

}  // namespace ptzmr
