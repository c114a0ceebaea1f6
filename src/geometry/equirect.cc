#include "ptzmr/geometry/equirect.h"

#include "ptzmr/geometry/angles.h"

namespace ptzmr {

Eigen::Vector2d EquirectMapping::PixelFromAngles(const RayAngles& a) const {
  return {(a.pan_rad / (2.0 * kPi) + 0.5) * width - 0.5, (0.5 - a.tilt_rad / kPi) * height - 0.5};
}

Eigen::Vector2d EquirectMapping::PixelFromRay(const Eigen::Vector3d& ray) const {
  return PixelFromAngles(RayAnglesFromDirection(ray));
}

RayAngles EquirectMapping::AnglesFromPixel(const Eigen::Vector2d& p) const {
  return {((p.x() + 0.5) / width - 0.5) * 2.0 * kPi, (0.5 - (p.y() + 0.5) / height) * kPi};
}

Eigen::Vector3d EquirectMapping::RayFromPixel(const Eigen::Vector2d& p) const {
  return DirectionFromRayAngles(AnglesFromPixel(p));
}

double EquirectMapping::PixelsPerRadian() const { return width / (2.0 * kPi); }

}  // namespace ptzmr
