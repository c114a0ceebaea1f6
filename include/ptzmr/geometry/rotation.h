// The PTZ rotation of CONVENTIONS §1: mount frame X right, Y down, Z forward at pan = tilt = 0;
// positive pan turns right, positive tilt turns up.
//
//   R(θ, φ) = R_y(θ) · R_x(φ)      (camera-to-mount: ray_in_mount = R · ray_in_cam)
#pragma once

#include <Eigen/Core>

namespace ptzmr {

// R_y(θ) = [[cos θ, 0, sin θ], [0, 1, 0], [-sin θ, 0, cos θ]].
Eigen::Matrix3d RotationY(double angle_rad);
// R_x(φ) = [[1, 0, 0], [0, cos φ, -sin φ], [0, sin φ, cos φ]].
Eigen::Matrix3d RotationX(double angle_rad);
// R_z(ψ) = [[cos ψ, -sin ψ, 0], [sin ψ, cos ψ, 0], [0, 0, 1]] (roll about the optical axis).
Eigen::Matrix3d RotationZ(double angle_rad);

// mount_from_cam = R_y(pan) · R_x(tilt).
Eigen::Matrix3d MountFromCam(double pan_rad, double tilt_rad);

// Decomposes any rotation as mount_from_cam = R_y(pan) · R_x(tilt) · R_z(roll). For a rotation
// made by MountFromCam the roll is 0 (up to rounding); a non-zero roll measures how far a rotation is
// from a pure pan-tilt move. Pan in (-pi, pi], tilt in [-pi/2, pi/2].
struct PanTiltRoll {
  double pan_rad = 0.0;
  double tilt_rad = 0.0;
  double roll_rad = 0.0;
};
PanTiltRoll DecomposePanTiltRoll(const Eigen::Matrix3d& mount_from_cam);

}  // namespace ptzmr
