// Virtual cameras of the scene. A ViewCamera is a pinhole in the OpenCV convention (x right, y down,
// z forward; pixel centres at integers) placed in the mount frame of CONVENTIONS §1 (X right, Y down,
// Z forward). OpenGL's eye looks down −Z with Y up; rather than flip the scene, ClipFromMount() maps
// OpenCV camera coordinates straight to clip space:
//   x_ndc = (2/W)(f·X/Z + cx + ½) − 1,  y_ndc = 1 − (2/H)(f·Y/Z + cy + ½),  w_clip = Z,
// so a mount point lands at exactly the pixel the camera model predicts (after the row flip of
// glReadPixels, which counts rows from the bottom).
#pragma once

#include "ptzmr/geometry/camera.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <string>

namespace ptzmr::render {

struct ViewCamera {
  int width = 0;
  int height = 0;
  double focal_px = 1.0;
  double cx = 0.0;
  double cy = 0.0;
  Eigen::Matrix3d mount_from_view = Eigen::Matrix3d::Identity();
  Eigen::Vector3d eye_in_mount = Eigen::Vector3d::Zero();
  double near_m = 0.05;
  double far_m = 1000.0;

  void Check() const; // throws Error
  // Column-major 4x4 for glUniformMatrix4fv.
  Eigen::Matrix4f ClipFromMount() const;
  // Pixel of a mount-frame point (in_front false behind the camera).
  Projection Project(const Eigen::Vector3d& point_in_mount) const;
};

enum class ViewKind { kCamera, kAbove, kOrbit };
const char* ViewKindName(ViewKind kind);
ViewKind ParseViewKind(const std::string& name); // throws Error listing the choices

struct ViewOptions {
  ViewKind kind = ViewKind::kCamera;
  // Output size; 0 = the frame's size.
  int width = 0;
  int height = 0;
  // camera: focal = frame focal / widen (and size = frame size · size_scale), so widen > 1 shows the
  // panorama around the live frame.
  double widen = 1.0;
  // above: vertical field of view looking straight down on the half-sphere.
  double above_fov_deg = 90.0;
  // orbit: eye on a circle around the mount looking at it.
  double orbit_distance_radii = 2.2;
  double orbit_elevation_deg = 35.0;
  double orbit_start_deg = 0.0;
  double orbit_deg_per_frame = 0.5;
  double orbit_fov_deg = 60.0;

  void Check() const; // throws Error
};

// A pinhole at eye_in_mount looking at target_in_mount with the image's "down" as close to the mount's
// down (+Y) as the viewing direction allows.
ViewCamera LookAt(const Eigen::Vector3d& eye_in_mount, const Eigen::Vector3d& target_in_mount,
                  const cv::Size& size, double vertical_fov_deg, double near_m, double far_m);

// The virtual camera at the tracked pose: the PTZ camera's rotation, its focal length / widen, the
// principal point scaled about the image centre.
ViewCamera CameraView(const PtzPose& pose, const CameraIntrinsics& intrinsics, double widen,
                      const cv::Size& size, double sphere_radius_m);
// Straight down on the half-sphere from above its rim, pan 0 (mount +Z) at the top of the image.
ViewCamera AboveView(double sphere_radius_m, const cv::Size& size, double vertical_fov_deg);
ViewCamera OrbitView(double sphere_radius_m, const cv::Size& size, double azimuth_deg, double elevation_deg,
                     double distance_radii, double vertical_fov_deg);

// The view of options.kind for a frame (index for the orbit's angle) at pose.
ViewCamera MakeView(const ViewOptions& options, long long frame_index, const PtzPose& pose,
                    const CameraIntrinsics& intrinsics, double sphere_radius_m);

} // namespace ptzmr::render
