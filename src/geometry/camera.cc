#include "ptzmr/geometry/camera.h"

#include <cmath>

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"

namespace ptzmr {

PtzPose PtzPose::FromDegrees(double pan_deg, double tilt_deg, double focal_px) {
  return {DegToRad(pan_deg), DegToRad(tilt_deg), focal_px};
}
double PtzPose::pan_deg() const { return RadToDeg(pan_rad); }
double PtzPose::tilt_deg() const { return RadToDeg(tilt_rad); }

CameraIntrinsics CameraIntrinsics::Centered(int width, int height) {
  CameraIntrinsics intr;
  intr.width = width;
  intr.height = height;
  intr.cx = (width - 1) / 2.0;
  intr.cy = (height - 1) / 2.0;
  return intr;
}

bool CameraIntrinsics::Contains(const Eigen::Vector2d& p) const {
  return p.x() >= -0.5 && p.y() >= -0.5 && p.x() < width - 0.5 && p.y() < height - 0.5;
}

RayAngles RayAnglesFromDirection(const Eigen::Vector3d& d) {
  return {std::atan2(d.x(), d.z()), std::atan2(-d.y(), std::hypot(d.x(), d.z()))};
}

Eigen::Vector3d DirectionFromRayAngles(const RayAngles& a) {
  const double ct = std::cos(a.tilt_rad);
  return {ct * std::sin(a.pan_rad), -std::sin(a.tilt_rad), ct * std::cos(a.pan_rad)};
}

Eigen::Vector3d PixelToRayInCam(const Eigen::Vector2d& pixel, double focal_px, const CameraIntrinsics& intr) {
  const Eigen::Vector2d distorted((pixel.x() - intr.cx) / focal_px, (pixel.y() - intr.cy) / focal_px);
  Eigen::Vector2d normalized;
  if (!Undistort(intr.distortion, distorted, &normalized)) return Eigen::Vector3d::Zero();
  return Eigen::Vector3d(normalized.x(), normalized.y(), 1.0).normalized();
}

Eigen::Vector3d PixelToRayInMount(const Eigen::Vector2d& pixel, const PtzPose& pose,
                                  const CameraIntrinsics& intr) {
  return MountFromCam(pose.pan_rad, pose.tilt_rad) * PixelToRayInCam(pixel, pose.focal_px, intr);
}

Projection ProjectRayInMount(const Eigen::Vector3d& ray_in_mount, const PtzPose& pose,
                             const CameraIntrinsics& intr) {
  Projection out;
  const Eigen::Vector3d ray_in_cam = MountFromCam(pose.pan_rad, pose.tilt_rad).transpose() * ray_in_mount;
  if (!(ray_in_cam.z() > 0.0)) return out;
  out.in_front = true;
  const Eigen::Vector2d normalized = ray_in_cam.head<2>() / ray_in_cam.z();
  const Eigen::Vector2d distorted = Distort(intr.distortion, normalized);
  out.pixel = pose.focal_px * distorted + Eigen::Vector2d(intr.cx, intr.cy);
  out.in_image = intr.Contains(out.pixel);
  return out;
}

RayAngles SmallAngleRayAngles(const Eigen::Vector2d& pixel, const PtzPose& pose,
                              const CameraIntrinsics& intr) {
  return {pose.pan_rad + std::atan((pixel.x() - intr.cx) / pose.focal_px),
          pose.tilt_rad - std::atan((pixel.y() - intr.cy) / pose.focal_px)};
}

}  // namespace ptzmr
