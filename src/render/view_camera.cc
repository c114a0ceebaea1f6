#include "ptzmr/render/view_camera.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"

#include <Eigen/Geometry>
#include <cmath>

namespace ptzmr::render {

void ViewCamera::Check() const {
  Require(width > 0 && height > 0, "view size must be positive");
  Require(std::isfinite(focal_px) && focal_px > 0.0, "view focal length must be positive");
  Require(near_m > 0.0 && far_m > near_m, "view near/far planes must satisfy 0 < near < far");
}

Eigen::Matrix4f ViewCamera::ClipFromMount() const {
  const double w = width, h = height;
  Eigen::Matrix4d clip_from_view = Eigen::Matrix4d::Zero();
  clip_from_view(0, 0) = 2.0 * focal_px / w;
  clip_from_view(0, 2) = 2.0 * (cx + 0.5) / w - 1.0;
  clip_from_view(1, 1) = -2.0 * focal_px / h;
  clip_from_view(1, 2) = 1.0 - 2.0 * (cy + 0.5) / h;
  clip_from_view(2, 2) = (far_m + near_m) / (far_m - near_m);
  clip_from_view(2, 3) = -2.0 * far_m * near_m / (far_m - near_m);
  clip_from_view(3, 2) = 1.0;
  Eigen::Matrix4d view_from_mount = Eigen::Matrix4d::Identity();
  view_from_mount.topLeftCorner<3, 3>() = mount_from_view.transpose();
  view_from_mount.topRightCorner<3, 1>() = -mount_from_view.transpose() * eye_in_mount;
  return (clip_from_view * view_from_mount).cast<float>();
}

Projection ViewCamera::Project(const Eigen::Vector3d& point_in_mount) const {
  const Eigen::Vector3d p = mount_from_view.transpose() * (point_in_mount - eye_in_mount);
  Projection out;
  out.in_front = p.z() > 0.0;
  if (!out.in_front)
    return out;
  out.pixel = Eigen::Vector2d(focal_px * p.x() / p.z() + cx, focal_px * p.y() / p.z() + cy);
  out.in_image = out.pixel.x() >= -0.5 && out.pixel.y() >= -0.5 && out.pixel.x() < width - 0.5 &&
                 out.pixel.y() < height - 0.5;
  return out;
}

const char* ViewKindName(ViewKind kind) {
  switch (kind) {
  case ViewKind::kCamera:
    return "camera";
  case ViewKind::kAbove:
    return "above";
  case ViewKind::kOrbit:
    return "orbit";
  }
  return "?";
}

ViewKind ParseViewKind(const std::string& name) {
  if (name == "camera")
    return ViewKind::kCamera;
  if (name == "above")
    return ViewKind::kAbove;
  if (name == "orbit")
    return ViewKind::kOrbit;
  throw Error("unknown view '" + name + "' (choose camera, above or orbit)");
}

void ViewOptions::Check() const {
  Require(width >= 0 && height >= 0 && width <= 16384 && height <= 16384,
          "view size must be between 0 (= frame size) and 16384");
  Require((width == 0) == (height == 0), "give both view width and height, or neither");
  Require(std::isfinite(widen) && widen >= 1.0 && widen <= 20.0, "--widen must be in [1, 20]");
  Require(above_fov_deg > 1.0 && above_fov_deg < 170.0, "above field of view must be in (1, 170) degrees");
  Require(orbit_fov_deg > 1.0 && orbit_fov_deg < 170.0, "orbit field of view must be in (1, 170) degrees");
  Require(orbit_distance_radii > 0.0, "orbit distance must be positive");
  Require(orbit_elevation_deg > -89.0 && orbit_elevation_deg < 89.0,
          "orbit elevation must be in (-89, 89) degrees");
}

namespace {
double FocalFromFov(int height, double vertical_fov_deg) {
  return 0.5 * height / std::tan(0.5 * DegToRad(vertical_fov_deg));
}
} // namespace

ViewCamera LookAt(const Eigen::Vector3d& eye_in_mount, const Eigen::Vector3d& target_in_mount,
                  const cv::Size& size, double vertical_fov_deg, double near_m, double far_m) {
  const Eigen::Vector3d z = (target_in_mount - eye_in_mount).normalized();
  // Image "down" follows mount +Y; looking (nearly) straight up or down, mount −Z takes its place so
  // that pan 0 is at the top of the image.
  Eigen::Vector3d down_hint(0.0, 1.0, 0.0);
  if (std::abs(z.dot(down_hint)) > 0.999)
    down_hint = Eigen::Vector3d(0.0, 0.0, -1.0) * (z.y() > 0 ? 1.0 : -1.0);
  const Eigen::Vector3d x = down_hint.cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  ViewCamera view;
  view.width = size.width;
  view.height = size.height;
  view.focal_px = FocalFromFov(size.height, vertical_fov_deg);
  view.cx = 0.5 * (size.width - 1);
  view.cy = 0.5 * (size.height - 1);
  view.mount_from_view.col(0) = x;
  view.mount_from_view.col(1) = y;
  view.mount_from_view.col(2) = z;
  view.eye_in_mount = eye_in_mount;
  view.near_m = near_m;
  view.far_m = far_m;
  return view;
}

ViewCamera CameraView(const PtzPose& pose, const CameraIntrinsics& intrinsics, double widen,
                      const cv::Size& size, double sphere_radius_m) {
  Require(widen > 0.0, "widen must be positive");
  Require(intrinsics.width > 0 && intrinsics.height > 0, "camera view needs the frame size");
  ViewCamera view;
  view.width = size.width;
  view.height = size.height;
  // The output scales with its width relative to the frame; widen shrinks the focal length further.
  const double scale = static_cast<double>(size.width) / intrinsics.width;
  view.focal_px = pose.focal_px * scale / widen;
  // The principal point keeps its offset from the image centre, in output pixels.
  view.cx = 0.5 * (size.width - 1) + (intrinsics.cx - 0.5 * (intrinsics.width - 1)) * scale / widen;
  view.cy = 0.5 * (size.height - 1) + (intrinsics.cy - 0.5 * (intrinsics.height - 1)) * scale / widen;
  view.mount_from_view = MountFromCam(pose.pan_rad, pose.tilt_rad);
  view.near_m = 0.01 * sphere_radius_m;
  view.far_m = 2.0 * sphere_radius_m;
  return view;
}

ViewCamera AboveView(double sphere_radius_m, const cv::Size& size, double vertical_fov_deg) {
  // High enough that the rim (radius R, at the mount's height) fills the shorter image side.
  const double half_fov = 0.5 * DegToRad(vertical_fov_deg);
  const double height_m = 1.05 * sphere_radius_m / std::tan(half_fov) *
                          std::max(1.0, static_cast<double>(size.height) / size.width);
  const Eigen::Vector3d eye(0.0, -height_m, 0.0); // mount −Y is up
  return LookAt(eye, Eigen::Vector3d::Zero(), size, vertical_fov_deg, 0.01 * sphere_radius_m,
                height_m + 2.0 * sphere_radius_m);
}

ViewCamera OrbitView(double sphere_radius_m, const cv::Size& size, double azimuth_deg, double elevation_deg,
                     double distance_radii, double vertical_fov_deg) {
  const double distance_m = distance_radii * sphere_radius_m;
  // Azimuth as pan (positive right), elevation as tilt (positive up): the eye sits on the ray.
  const Eigen::Vector3d dir = DirectionFromRayAngles({DegToRad(azimuth_deg), DegToRad(elevation_deg)});
  const Eigen::Vector3d eye = distance_m * dir;
  return LookAt(eye, Eigen::Vector3d(0.0, 0.25 * sphere_radius_m, 0.0), size, vertical_fov_deg,
                0.01 * sphere_radius_m, distance_m + 2.0 * sphere_radius_m);
}

ViewCamera MakeView(const ViewOptions& options, long long frame_index, const PtzPose& pose,
                    const CameraIntrinsics& intrinsics, double sphere_radius_m) {
  options.Check();
  const cv::Size size = options.width > 0 ? cv::Size(options.width, options.height)
                                          : cv::Size(intrinsics.width, intrinsics.height);
  switch (options.kind) {
  case ViewKind::kCamera:
    return CameraView(pose, intrinsics, options.widen, size, sphere_radius_m);
  case ViewKind::kAbove:
    return AboveView(sphere_radius_m, size, options.above_fov_deg);
  case ViewKind::kOrbit:
    return OrbitView(sphere_radius_m, size,
                     options.orbit_start_deg + options.orbit_deg_per_frame * static_cast<double>(frame_index),
                     options.orbit_elevation_deg, options.orbit_distance_radii, options.orbit_fov_deg);
  }
  throw Error("unknown view kind");
}

} // namespace ptzmr::render
