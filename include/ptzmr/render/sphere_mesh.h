// The sphere (or half-sphere) around the mount that carries the panorama, as a triangle mesh in the
// mount frame. The renderer colours it per fragment from the exact ray, so the tessellation only
// shapes the surface for depth and for views from outside the mount; the glTF export uses the
// per-vertex equirectangular texture coordinates.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace ptzmr::render {

struct SphereOptions {
  // false: the half-sphere below the horizon (tilt −90°..0°), the ground a PTZ camera looks at;
  // true: the whole sphere.
  bool full_sphere = false;
  double radius_m = 50.0;
  int pan_segments = 128;
  int tilt_segments_per_90deg = 32;

  void Check() const; // throws Error
  double MinTiltDeg() const { return -90.0; }
  double MaxTiltDeg() const { return full_sphere ? 90.0 : 0.0; }
};

struct SphereMesh {
  std::vector<Eigen::Vector3f> positions_in_mount;
  // Equirectangular texture coordinates of CONVENTIONS §2: u = pan/360° + ½, v = ½ − tilt/180°
  // (v = 0 at the top row); the pan ±180° seam has duplicated vertices.
  std::vector<Eigen::Vector2f> uvs;
  std::vector<std::uint32_t> indices; // triangles
};

SphereMesh MakeSphereMesh(const SphereOptions& options);

} // namespace ptzmr::render
