#include "ptzmr/geometry/distortion.h"

#include <Eigen/LU>
#include <cmath>

namespace ptzmr {

Eigen::Vector2d Distort(const LensDistortion& d, const Eigen::Vector2d& u) {
  const double x = u.x(), y = u.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  return {x * radial + 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x),
          y * radial + d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y};
}

Eigen::Matrix2d DistortJacobian(const LensDistortion& d, const Eigen::Vector2d& u) {
  const double x = u.x(), y = u.y();
  const double r2 = x * x + y * y;
  const double radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
  const double dradial_dr2 = d.k1 + r2 * (2.0 * d.k2 + 3.0 * r2 * d.k3);
  // d(r²)/dx = 2x, d(r²)/dy = 2y.
  Eigen::Matrix2d j;
  j(0, 0) = radial + x * dradial_dr2 * 2.0 * x + 2.0 * d.p1 * y + d.p2 * 6.0 * x;
  j(0, 1) = x * dradial_dr2 * 2.0 * y + 2.0 * d.p1 * x + d.p2 * 2.0 * y;
  j(1, 0) = y * dradial_dr2 * 2.0 * x + d.p1 * 2.0 * x + 2.0 * d.p2 * y;
  j(1, 1) = radial + y * dradial_dr2 * 2.0 * y + d.p1 * 6.0 * y + 2.0 * d.p2 * x;
  return j;
}

bool Undistort(const LensDistortion& d, const Eigen::Vector2d& distorted, Eigen::Vector2d* undistorted) {
  if (d.IsZero()) {
    *undistorted = distorted;
    return true;
  }
  Eigen::Vector2d u = distorted;
  for (int iter = 0; iter < 50; ++iter) {
    const Eigen::Vector2d residual = Distort(d, u) - distorted;
    if (residual.norm() < 1e-15 * (1.0 + distorted.norm())) {
      *undistorted = u;
      return true;
    }
    const Eigen::Matrix2d j = DistortJacobian(d, u);
    const double det = j.determinant();
    if (!std::isfinite(det) || std::abs(det) < 1e-12) return false;
    u -= j.inverse() * residual;
    if (!u.allFinite()) return false;
  }
  // Accept a result at the floating-point limit; reject anything worse.
  const bool ok = (Distort(d, u) - distorted).norm() < 1e-12 * (1.0 + distorted.norm());
  if (ok) *undistorted = u;
  return ok;
}

}  // namespace ptzmr
