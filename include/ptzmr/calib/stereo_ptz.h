// The PTZ stereo model of Gao & Ruan, "Binocular stereo localization using two pan-tilt-zoom
// cameras": a camera calibrated at pan = tilt = 0 with projection P0 = K [R0 | t0] has at readings
// (θ, φ) the projection
//   P(θ, φ) = H_rot(θ, φ) · P0,   H_rot = K · R_rot · K⁻¹                       (eqs. 10–12)
// where R_rot = cam_from_cam0 turns the (0, 0) camera frame into the current one. Three models of R_rot:
//   traditional  R_rot = I (the calibration at (0, 0) used as it is),
//   simple       R_rot = (R_y(θ)·R_x(φ))ᵀ from the readings (eq. 13, CONVENTIONS §1 signs),
//   LUT          R_rot from the look-up table of estimated Euler angles (eq. 16, ptz_lut.h).
// Localization maps each observation back to its (0, 0) view by H_rot⁻¹ and triangulates with the
// stereo calibration; E_W (eq. 19) is the mean distance of the located points to the true ones.
#pragma once

#include "ptzmr/calib/pinhole.h"
#include "ptzmr/calib/ptz_lut.h"

#include <Eigen/Core>
#include <optional>
#include <string>
#include <vector>

namespace ptzmr::calib {

enum class PtzModelKind { kTraditional, kSimple, kLut };
std::string ToString(PtzModelKind kind);
PtzModelKind ParsePtzModelKind(const std::string& name); // "traditional" | "simple" | "lut"

// How one camera's frame turns with its readings.
class PtzRotationModel {
public:
  static PtzRotationModel Traditional() { return PtzRotationModel(PtzModelKind::kTraditional, {}); }
  static PtzRotationModel Simple() { return PtzRotationModel(PtzModelKind::kSimple, {}); }
  static PtzRotationModel Lut(PtzLut lut);

  // R_rot⁻¹ = cam0_from_cam at the readings (degrees).
  Eigen::Matrix3d Cam0FromCam(double pan_deg, double tilt_deg) const;
  PtzModelKind kind() const { return kind_; }
  const PtzLut& lut() const { return lut_; }

private:
  PtzRotationModel(PtzModelKind kind, PtzLut lut) : kind_(kind), lut_(std::move(lut)) {}
  PtzModelKind kind_;
  PtzLut lut_;
};

// H_rot = K · cam_from_cam0 · K⁻¹: ideal (undistorted) pixels of the (0, 0) view -> the (θ, φ) view.
Eigen::Matrix3d RotationHomography(const Eigen::Matrix3d& K, const Eigen::Matrix3d& cam_from_cam0);

// Pixel of a point given in the (0, 0) camera frame, seen at the readings through the model
// (P(θ, φ) = H_rot · P0 followed by the lens distortion). nullopt behind the camera.
std::optional<Eigen::Vector2d> ProjectWithModel(const PinholeCamera& camera, const PtzRotationModel& model,
                                                double pan_deg, double tilt_deg,
                                                const Eigen::Vector3d& point_in_cam0);

// Two PTZ cameras: intrinsics and extrinsics at (0, 0) from the stereo calibration, one rotation model
// per camera. The world frame is the left camera's (0, 0) frame.
struct PtzStereoRig {
  PinholeCamera left, right;
  Rigid3d right0_from_left0 = Rigid3d::Identity();
  PtzRotationModel left_model = PtzRotationModel::Simple();
  PtzRotationModel right_model = PtzRotationModel::Simple();
};

struct PtzObservation {
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero(); // as detected (distorted)
  double pan_deg = 0.0;
  double tilt_deg = 0.0;
};

struct LocateResult {
  bool success = false;
  Eigen::Vector3d point_in_left0 = Eigen::Vector3d::Zero();
  double ray_gap = 0.0; // closest distance between the two rays (world units): how well they meet
};

// Undistorts each pixel, maps it to its (0, 0) view by H_rot⁻¹ and triangulates (midpoint of the
// common perpendicular of the two rays). Fails (no throw) for parallel rays or a point behind a camera.
LocateResult LocatePoint(const PtzStereoRig& rig, const PtzObservation& left, const PtzObservation& right);

// E_W of eq. 19: mean Euclidean distance between located and true points.
double MeanLocalizationError(const std::vector<Eigen::Vector3d>& located,
                             const std::vector<Eigen::Vector3d>& truth);

} // namespace ptzmr::calib
