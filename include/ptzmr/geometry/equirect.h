// Equirectangular panorama mapping of CONVENTIONS §2: a W × H image covering pan −180°..180° left to
// right and tilt 90°..−90° top to bottom, pixel centres at integer coordinates:
//   col = (ray_pan / 2π + 0.5) · W − 0.5
//   row = (0.5 − ray_tilt / π) · H − 0.5
#pragma once

#include <Eigen/Core>

#include "ptzmr/geometry/camera.h"

namespace ptzmr {

struct EquirectMapping {
  int width = 0;
  int height = 0;

  EquirectMapping() = default;
  EquirectMapping(int w, int h) : width(w), height(h) {}

  Eigen::Vector2d PixelFromAngles(const RayAngles& angles) const;
  Eigen::Vector2d PixelFromRay(const Eigen::Vector3d& ray) const;
  RayAngles AnglesFromPixel(const Eigen::Vector2d& pixel) const;
  Eigen::Vector3d RayFromPixel(const Eigen::Vector2d& pixel) const;
  double PixelsPerRadian() const;
};

}  // namespace ptzmr
