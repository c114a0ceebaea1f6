// Uses the installed camera model: the principal point at pan 90° looks along +X (CONVENTIONS §1).
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/camera.h"

#include <cmath>
#include <cstdio>

int main() {
  const ptzmr::CameraIntrinsics intrinsics = ptzmr::CameraIntrinsics::Centered(640, 360);
  const ptzmr::PtzPose pose = ptzmr::PtzPose::FromDegrees(90.0, 0.0, 500.0);
  const Eigen::Vector3d ray = ptzmr::PixelToRayInMount({intrinsics.cx, intrinsics.cy}, pose, intrinsics);
  if ((ray - Eigen::Vector3d(1.0, 0.0, 0.0)).norm() > 1e-12) {
    std::printf("consumer wrong ray %g %g %g\n", ray.x(), ray.y(), ray.z());
    return 1;
  }
  std::printf("consumer ok: ray %g %g %g\n", ray.x(), ray.y(), ray.z());
  return 0;
}
