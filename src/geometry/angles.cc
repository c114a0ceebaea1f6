#include "ptzmr/geometry/angles.h"

#include <Eigen/Geometry>
#include <cmath>

namespace ptzmr {

double WrapRad(double rad) {
  double wrapped = std::remainder(rad, 2.0 * kPi);  // in [-pi, pi]
  if (wrapped <= -kPi) wrapped += 2.0 * kPi;
  return wrapped;
}

double WrapDeg(double deg) {
  double wrapped = std::remainder(deg, 360.0);
  if (wrapped <= -180.0) wrapped += 360.0;
  return wrapped;
}

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

}  // namespace ptzmr
