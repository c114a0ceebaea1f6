// The PTZ camera model of CONVENTIONS §1. A pixel (x, y) (centre of the top-left pixel = (0, 0))
// at pose (pan θ, tilt φ, focal f) has the ray in the mount frame
//   ray_in_mount = R(θ, φ) · ((x − cx)/f, (y − cy)/f, 1)ᵀ         (after undistortion, if any)
// and a ray has the angles
//   ray_pan  = atan2(d_x, d_z)                  in (−π, π]
//   ray_tilt = atan2(−d_y, hypot(d_x, d_z))     in [−π/2, π/2]
#pragma once

#include <Eigen/Core>

#include "ptzmr/geometry/distortion.h"

namespace ptzmr {

// Pan, tilt (radians) and focal length (pixels of the image it refers to).
struct PtzPose {
  double pan_rad = 0.0;
  double tilt_rad = 0.0;
  double focal_px = 1.0;

  static PtzPose FromDegrees(double pan_deg, double tilt_deg, double focal_px);
  double pan_deg() const;
  double tilt_deg() const;
};

// What does not change with the pose: image size, principal point, lens distortion.
struct CameraIntrinsics {
  int width = 0;
  int height = 0;
  double cx = 0.0;
  double cy = 0.0;
  LensDistortion distortion;

  // Principal point at the image centre ((W − 1)/2, (H − 1)/2), no distortion.
  static CameraIntrinsics Centered(int width, int height);
  bool Contains(const Eigen::Vector2d& pixel) const;  // inside [-0.5, W-0.5) x [-0.5, H-0.5)
};

// Ray angles (pan, tilt) of a direction, radians.
struct RayAngles {
  double pan_rad = 0.0;
  double tilt_rad = 0.0;
};

RayAngles RayAnglesFromDirection(const Eigen::Vector3d& ray);
// Unit direction with the given angles: (cos t sin p, −sin t, cos t cos p).
Eigen::Vector3d DirectionFromRayAngles(const RayAngles& angles);

// Unit ray in the mount frame of a pixel. Returns the zero vector where the distortion model cannot be
// inverted (far outside the image of a strongly distorted lens).
Eigen::Vector3d PixelToRayInMount(const Eigen::Vector2d& pixel, const PtzPose& pose,
                                  const CameraIntrinsics& intrinsics);
// Unit ray in the camera frame of a pixel (same caveat).
Eigen::Vector3d PixelToRayInCam(const Eigen::Vector2d& pixel, double focal_px,
                                const CameraIntrinsics& intrinsics);

struct Projection {
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();
  bool in_front = false;  // the ray points into the half-space in front of the camera
  bool in_image = false;  // in front and the pixel lies inside the image
};
Projection ProjectRayInMount(const Eigen::Vector3d& ray_in_mount, const PtzPose& pose,
                             const CameraIntrinsics& intrinsics);

// The seed paper's small-angle form r = [θ + atan((x − u)/f), φ + atan((y − v)/f)], with the tilt
// sign turned to this project's (positive up). Kept only so benchmarks and tests can show its cost:
// it ignores how pan circles shrink with tilt, and errs by degrees off-centre at high tilt.
RayAngles SmallAngleRayAngles(const Eigen::Vector2d& pixel, const PtzPose& pose,
                              const CameraIntrinsics& intrinsics);

}  // namespace ptzmr
