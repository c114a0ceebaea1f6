#include "ptzmr/estimators/two_point.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"

#include <Eigen/Geometry>
#include <cmath>

namespace ptzmr {

void TwoPointOptions::Check() const {
  Require(max_roll_rad > 0.0 && max_roll_rad <= kPi, "two-point: max_roll_rad must be in (0, pi]");
  Require(min_ray_angle_rad >= 0.0 && min_ray_angle_rad < kPi / 2,
          "two-point: min_ray_angle_rad must be in [0, pi/2)");
  Require(min_pixel_distance_px >= 0.0, "two-point: min_pixel_distance_px must be >= 0");
  Require(min_focal_px > 0.0 && max_focal_px > min_focal_px,
          "two-point: need 0 < min_focal_px < max_focal_px");
}

bool AlignTwoDirections(const Eigen::Vector3d& cam1, const Eigen::Vector3d& cam2,
                        const Eigen::Vector3d& mount1, const Eigen::Vector3d& mount2,
                        Eigen::Matrix3d* mount_from_cam) {
  // Triad on the bisector and the difference of the unit rays: both pairs get the same weight, and
  // when the angles agree the two triads are related by exactly the rotation sought.
  const Eigen::Vector3d c1 = cam1.normalized(), c2 = cam2.normalized();
  const Eigen::Vector3d m1 = mount1.normalized(), m2 = mount2.normalized();
  const Eigen::Vector3d c_sum = c1 + c2, c_diff = c1 - c2;
  const Eigen::Vector3d m_sum = m1 + m2, m_diff = m1 - m2;
  constexpr double kTiny = 1e-12;
  if (c_sum.norm() < kTiny || c_diff.norm() < kTiny || m_sum.norm() < kTiny || m_diff.norm() < kTiny)
    return false;
  Eigen::Matrix3d cam_triad, mount_triad;
  cam_triad.col(0) = c_sum.normalized();
  cam_triad.col(2) = cam_triad.col(0).cross(c_diff).normalized();
  cam_triad.col(1) = cam_triad.col(2).cross(cam_triad.col(0));
  mount_triad.col(0) = m_sum.normalized();
  mount_triad.col(2) = mount_triad.col(0).cross(m_diff).normalized();
  mount_triad.col(1) = mount_triad.col(2).cross(mount_triad.col(0));
  *mount_from_cam = mount_triad * cam_triad.transpose();
  return true;
}

int SolveTwoPoint(const std::array<Eigen::Vector2d, 2>& pixels_centered,
                  const std::array<Eigen::Vector3d, 2>& rays_in_mount, const TwoPointOptions& options,
                  std::array<PtzPose, 2>* poses) {
  const Eigen::Vector2d& p1 = pixels_centered[0];
  const Eigen::Vector2d& p2 = pixels_centered[1];
  const double d2 = (p1 - p2).squaredNorm();
  if (!(d2 >= options.min_pixel_distance_px * options.min_pixel_distance_px) || d2 == 0.0)
    return 0;

  const double n1 = rays_in_mount[0].norm(), n2 = rays_in_mount[1].norm();
  if (!(n1 > 0.0) || !(n2 > 0.0))
    return 0;
  const double norms = n1 * n2;
  const double cos_w = rays_in_mount[0].dot(rays_in_mount[1]) / norms;
  const double sin_w = rays_in_mount[0].cross(rays_in_mount[1]).norm() / norms;
  if (!(sin_w > std::sin(options.min_ray_angle_rad)) || !std::isfinite(cos_w))
    return 0;

  // Eq. (1) in its sine form, whose coefficients have no cancellation:
  //   s²(A + F)(B + F) = |c1 × c2|² = F·D² + C²,  D² = |p1 − p2|², C = u1 v2 − v1 u2
  //   ⇔ s² F² + (s²(A + B) − D²) F + (s² A B − C²) = 0.
  const double s2 = sin_w * sin_w;
  const double a = p1.dot(p2);
  const double big_a = p1.squaredNorm(), big_b = p2.squaredNorm();
  const double c = p1.x() * p2.y() - p1.y() * p2.x();
  const double qa = s2;
  const double qb = s2 * (big_a + big_b) - d2;
  const double qc = s2 * big_a * big_b - c * c;
  double disc = qb * qb - 4.0 * qa * qc;
  if (disc < 0.0) {
    // A double root (tangency) can come out slightly negative by rounding.
    if (disc < -1e-12 * qb * qb)
      return 0;
    disc = 0.0;
  }
  const double q = -0.5 * (qb + std::copysign(std::sqrt(disc), qb));
  std::array<double, 2> roots{};
  int num_roots = 0;
  if (q != 0.0) {
    roots[static_cast<size_t>(num_roots++)] = q / qa;
    const double other = qc / q;
    if (disc > 0.0)
      roots[static_cast<size_t>(num_roots++)] = other;
  }

  int num_poses = 0;
  const double min_f2 = options.min_focal_px * options.min_focal_px;
  const double max_f2 = options.max_focal_px * options.max_focal_px;
  for (int r = 0; r < num_roots; ++r) {
    const double f2 = roots[static_cast<size_t>(r)];
    if (!(f2 >= min_f2 && f2 <= max_f2))
      continue;
    // Squaring lost the sign of the cosine: the camera rays' dot product a + F must match it.
    if ((a + f2) * cos_w < 0.0)
      continue;
    const double f = std::sqrt(f2);
    const Eigen::Vector3d b1(p1.x(), p1.y(), f), b2(p2.x(), p2.y(), f);
    Eigen::Matrix3d mount_from_cam;
    if (!AlignTwoDirections(b1, b2, rays_in_mount[0], rays_in_mount[1], &mount_from_cam))
      continue;
    const PanTiltRoll ptr = DecomposePanTiltRoll(mount_from_cam);
    if (!(std::abs(ptr.roll_rad) <= options.max_roll_rad))
      continue;
    (*poses)[static_cast<size_t>(num_poses++)] = PtzPose{ptr.pan_rad, ptr.tilt_rad, f};
  }
  return num_poses;
}

int SolveOnePointKnownFocal(const Eigen::Vector2d& pixel_centered, const Eigen::Vector3d& ray_in_mount,
                            double focal_px, std::array<PtzPose, 2>* poses) {
  if (!(focal_px > 0.0))
    return 0;
  const double m_norm = ray_in_mount.norm();
  if (!(m_norm > 0.0))
    return 0;
  const Eigen::Vector3d m = ray_in_mount / m_norm;
  const Eigen::Vector3d b = Eigen::Vector3d(pixel_centered.x(), pixel_centered.y(), focal_px).normalized();
  // (R_x(t) b)_y = cos t·b_y − sin t·b_z = ρ cos(t + α) = m_y.
  const double rho = std::hypot(b.y(), b.z());
  const double alpha = std::atan2(b.z(), b.y());
  double ratio = m.y() / rho;
  if (std::abs(ratio) > 1.0) {
    if (std::abs(ratio) > 1.0 + 1e-12)
      return 0;
    ratio = std::copysign(1.0, ratio);
  }
  const double delta = std::acos(ratio);
  const std::array<double, 2> tilts = {WrapRad(-alpha + delta), WrapRad(-alpha - delta)};
  const int num_candidates = delta > 0.0 ? 2 : 1;
  const double target_pan = std::atan2(m.x(), m.z());
  if (std::hypot(m.x(), m.z()) < 1e-15)
    return 0; // a vertical ray leaves pan undetermined
  int n = 0;
  for (int i = 0; i < num_candidates; ++i) {
    const double t = tilts[static_cast<size_t>(i)];
    if (std::abs(t) > kPi / 2)
      continue;
    const double w = std::sin(t) * b.y() + std::cos(t) * b.z();
    (*poses)[static_cast<size_t>(n++)] = PtzPose{WrapRad(target_pan - std::atan2(b.x(), w)), t, focal_px};
  }
  return n;
}

} // namespace ptzmr
