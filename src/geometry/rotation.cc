#include "ptzmr/geometry/rotation.h"

#include <cmath>

namespace ptzmr {

Eigen::Matrix3d RotationY(double angle_rad) {
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  Eigen::Matrix3d r;
  r << c, 0, s, 0, 1, 0, -s, 0, c;
  return r;
}

Eigen::Matrix3d RotationX(double angle_rad) {
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  Eigen::Matrix3d r;
  r << 1, 0, 0, 0, c, -s, 0, s, c;
  return r;
}

Eigen::Matrix3d RotationZ(double angle_rad) {
  const double c = std::cos(angle_rad), s = std::sin(angle_rad);
  Eigen::Matrix3d r;
  r << c, -s, 0, s, c, 0, 0, 0, 1;
  return r;
}

Eigen::Matrix3d MountFromCam(double pan_rad, double tilt_rad) {
  // Written out: R_y(θ) · R_x(φ).
  const double cp = std::cos(pan_rad), sp = std::sin(pan_rad);
  const double ct = std::cos(tilt_rad), st = std::sin(tilt_rad);
  Eigen::Matrix3d r;
  r << cp, sp * st, sp * ct,  //
      0, ct, -st,             //
      -sp, cp * st, cp * ct;
  return r;
}

PanTiltRoll DecomposePanTiltRoll(const Eigen::Matrix3d& m) {
  // The optical axis (third column) is (cos φ sin θ, −sin φ, cos φ cos θ) whatever the roll;
  // the second row is (cos φ sin ψ, cos φ cos ψ, −sin φ).
  PanTiltRoll out;
  out.pan_rad = std::atan2(m(0, 2), m(2, 2));
  out.tilt_rad = std::atan2(-m(1, 2), std::hypot(m(0, 2), m(2, 2)));
  out.roll_rad = std::atan2(m(1, 0), m(1, 1));
  return out;
}

}  // namespace ptzmr
