#include "ptzmr/calib/stereo_ptz.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"

#include <cmath>

namespace ptzmr::calib {

std::string ToString(PtzModelKind kind) {
  switch (kind) {
  case PtzModelKind::kTraditional:
    return "traditional";
  case PtzModelKind::kSimple:
    return "simple";
  case PtzModelKind::kLut:
    return "lut";
  }
  return "?";
}

PtzModelKind ParsePtzModelKind(const std::string& name) {
  if (name == "traditional")
    return PtzModelKind::kTraditional;
  if (name == "simple")
    return PtzModelKind::kSimple;
  if (name == "lut")
    return PtzModelKind::kLut;
  throw Error("unknown PTZ model '" + name + "' (traditional, simple or lut)");
}

PtzRotationModel PtzRotationModel::Lut(PtzLut lut) {
  Require(!lut.empty(), "the LUT model needs a non-empty look-up table");
  return PtzRotationModel(PtzModelKind::kLut, std::move(lut));
}

Eigen::Matrix3d PtzRotationModel::Cam0FromCam(double pan_deg, double tilt_deg) const {
  switch (kind_) {
  case PtzModelKind::kTraditional:
    return Eigen::Matrix3d::Identity();
  case PtzModelKind::kSimple:
    return MountFromCam(DegToRad(pan_deg), DegToRad(tilt_deg)); // eq. 13
  case PtzModelKind::kLut:
    return lut_.Cam0FromCam(pan_deg, tilt_deg);
  }
  return Eigen::Matrix3d::Identity();
}

Eigen::Matrix3d RotationHomography(const Eigen::Matrix3d& K, const Eigen::Matrix3d& cam_from_cam0) {
  return K * cam_from_cam0 * K.inverse();
}

std::optional<Eigen::Vector2d> ProjectWithModel(const PinholeCamera& camera, const PtzRotationModel& model,
                                                double pan_deg, double tilt_deg,
                                                const Eigen::Vector3d& point_in_cam0) {
  const Eigen::Vector3d p = model.Cam0FromCam(pan_deg, tilt_deg).transpose() * point_in_cam0;
  if (!(p.z() > 0.0))
    return std::nullopt;
  return camera.Project(p);
}

namespace {
// Ray direction in the (0, 0) frame of one observation: undistort, then H_rot⁻¹ (on normalized
// coordinates H_rot⁻¹ is the rotation cam0_from_cam itself).
bool RayInCam0(const PinholeCamera& camera, const PtzRotationModel& model, const PtzObservation& obs,
               Eigen::Vector3d* ray) {
  Eigen::Vector2d n;
  if (!camera.NormalizedFromPixel(obs.pixel, &n))
    return false;
  *ray = (model.Cam0FromCam(obs.pan_deg, obs.tilt_deg) * Eigen::Vector3d(n.x(), n.y(), 1.0)).normalized();
  return true;
}
} // namespace

LocateResult LocatePoint(const PtzStereoRig& rig, const PtzObservation& left, const PtzObservation& right) {
  LocateResult out;
  Eigen::Vector3d d_left, d_right0;
  if (!RayInCam0(rig.left, rig.left_model, left, &d_left) ||
      !RayInCam0(rig.right, rig.right_model, right, &d_right0))
    return out;
  // Right ray in the world (left0) frame.
  const Rigid3d left0_from_right0 = rig.right0_from_left0.inverse();
  const Eigen::Vector3d c_right = left0_from_right0.translation();
  const Eigen::Vector3d d_right = left0_from_right0.linear() * d_right0;
  // Closest points c_l + s·d_l and c_r + t·d_r (c_l = 0): solve the 2 x 2 normal equations.
  const double a = d_left.dot(d_left), b = d_left.dot(d_right), c = d_right.dot(d_right);
  const double d = d_left.dot(c_right), e = d_right.dot(c_right);
  const double det = a * c - b * b;
  if (!(std::abs(det) > 1e-12))
    return out;
  const double s = (d * c - b * e) / det;
  const double t = (b * d - a * e) / det;
  if (!(s > 0.0) || !(t > 0.0))
    return out;
  const Eigen::Vector3d p_left = s * d_left, p_right = c_right + t * d_right;
  out.point_in_left0 = 0.5 * (p_left + p_right);
  out.ray_gap = (p_left - p_right).norm();
  out.success = true;
  return out;
}

double MeanLocalizationError(const std::vector<Eigen::Vector3d>& located,
                             const std::vector<Eigen::Vector3d>& truth) {
  Require(located.size() == truth.size() && !truth.empty(), "E_W needs as many located as true points");
  double sum = 0.0;
  for (size_t i = 0; i < truth.size(); ++i)
    sum += (located[i] - truth[i]).norm();
  return sum / static_cast<double>(truth.size());
}

} // namespace ptzmr::calib
