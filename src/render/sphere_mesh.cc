#include "ptzmr/render/sphere_mesh.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/camera.h"
#include "ptzmr/util/error.h"

#include <cmath>

namespace ptzmr::render {

void SphereOptions::Check() const {
  Require(std::isfinite(radius_m) && radius_m > 0.0, "sphere radius must be positive");
  Require(pan_segments >= 8 && pan_segments <= 4096, "sphere pan segments must be in [8, 4096]");
  Require(tilt_segments_per_90deg >= 2 && tilt_segments_per_90deg <= 2048,
          "sphere tilt segments must be in [2, 2048]");
}

SphereMesh MakeSphereMesh(const SphereOptions& options) {
  options.Check();
  const int rings = options.tilt_segments_per_90deg * (options.full_sphere ? 2 : 1);
  const int cols = options.pan_segments;
  const double tilt_top = DegToRad(options.MaxTiltDeg());
  const double tilt_bottom = DegToRad(options.MinTiltDeg());
  SphereMesh mesh;
  mesh.positions_in_mount.reserve(static_cast<std::size_t>((rings + 1) * (cols + 1)));
  for (int r = 0; r <= rings; ++r) {
    const double tilt = tilt_top + (tilt_bottom - tilt_top) * r / rings;
    for (int c = 0; c <= cols; ++c) {
      const double pan = -kPi + 2.0 * kPi * c / cols;
      const Eigen::Vector3d d = DirectionFromRayAngles({pan, tilt});
      mesh.positions_in_mount.push_back((options.radius_m * d).cast<float>());
      mesh.uvs.emplace_back(static_cast<float>(pan / (2.0 * kPi) + 0.5),
                            static_cast<float>(0.5 - tilt / kPi));
    }
  }
  const auto index = [cols](int r, int c) { return static_cast<std::uint32_t>(r * (cols + 1) + c); };
  // A ring at ±90° is one point repeated: the triangles with two corners on it are degenerate.
  const auto is_pole = [&](int r) {
    const double tilt = tilt_top + (tilt_bottom - tilt_top) * r / rings;
    return std::abs(std::abs(tilt) - kPi / 2.0) < 1e-9;
  };
  for (int r = 0; r < rings; ++r) {
    for (int c = 0; c < cols; ++c) {
      // Counter-clockwise seen from the mount (inside), the side every view of the panorama faces.
      if (!is_pole(r))
        mesh.indices.insert(mesh.indices.end(), {index(r, c), index(r + 1, c), index(r, c + 1)});
      if (!is_pole(r + 1)) {
        mesh.indices.insert(mesh.indices.end(), {index(r, c + 1), index(r + 1, c), index(r + 1, c + 1)});
      }
    }
  }
  return mesh;
}

} // namespace ptzmr::render
