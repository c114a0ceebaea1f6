// The LUT method of Gao & Ruan ("Binocular stereo localization using two pan-tilt-zoom cameras",
// §3.2): real pan-tilt heads turn about axes that miss the optical centre and are not aligned with the
// camera, so the rotation between the (0, 0) view and a (pan, tilt) view is not R_y(pan)·R_x(tilt).
// For sampled readings the actual rotation — three Euler angles (eq. 16) — is estimated from a fixed
// calibration board by minimising the reprojection error, stored in a look-up table and interpolated
// bilinearly in between.
//
// Euler angles in this project's convention (CONVENTIONS §1): cam0_from_cam = R_y(a)·R_x(b)·R_z(c),
// so the ideal head has (a, b, c) = (pan, tilt, 0).
#pragma once

#include "ptzmr/calib/chessboard.h"
#include "ptzmr/calib/pinhole.h"

#include <Eigen/Core>
#include <filesystem>
#include <opencv2/core.hpp>
#include <vector>

namespace ptzmr::calib {

struct EulerAngles {
  double pan_rad = 0.0, tilt_rad = 0.0, roll_rad = 0.0;
  Eigen::Matrix3d Cam0FromCam() const; // R_y(pan)·R_x(tilt)·R_z(roll)
};

// Board pose in the (0, 0) view from its corners (solvePnP, iterative refinement).
Rigid3d EstimateBoardPose(const PinholeCamera& camera, const ChessboardSpec& board,
                          const std::vector<cv::Point2f>& corners);

struct RotationFitReport {
  bool success = false;
  EulerAngles angles;
  double rms_px = 0.0; // reprojection error after the fit
  int iterations = 0;
};

// Minimises Σ |x_i − π(K, dist, cam_from_cam0 · cam0_from_board · X_i)|² over the three angles
// (Levenberg-Marquardt, Ceres), starting from `initial` (e.g. the readings).
RotationFitReport FitViewRotation(const PinholeCamera& camera, const ChessboardSpec& board,
                                  const Rigid3d& cam0_from_board, const std::vector<cv::Point2f>& corners,
                                  const EulerAngles& initial);

struct PtzLutSample {
  double pan_deg = 0.0;
  double tilt_deg = 0.0;
  std::vector<cv::Point2f> corners; // board corners seen at these readings
  std::string source;               // file name (for messages); may be empty
};

// The table: Euler angles on a pan x tilt grid (degrees, ascending), bilinear in between, clamped to
// the grid's edge outside it.
class PtzLut {
public:
  PtzLut() = default;
  PtzLut(std::vector<double> pan_deg, std::vector<double> tilt_deg, std::vector<EulerAngles> angles,
         std::vector<double> fit_rms_px = {});

  EulerAngles Interpolate(double pan_deg, double tilt_deg) const;
  Eigen::Matrix3d Cam0FromCam(double pan_deg, double tilt_deg) const {
    return Interpolate(pan_deg, tilt_deg).Cam0FromCam();
  }
  bool Covers(double pan_deg, double tilt_deg) const;
  bool empty() const { return angles_.empty(); }

  const std::vector<double>& pan_deg() const { return pan_deg_; }
  const std::vector<double>& tilt_deg() const { return tilt_deg_; }
  // Entry (pan index i, tilt index j) at j * pan_deg().size() + i.
  const std::vector<EulerAngles>& angles() const { return angles_; }
  const std::vector<double>& fit_rms_px() const { return fit_rms_px_; }

private:
  std::vector<double> pan_deg_, tilt_deg_;
  std::vector<EulerAngles> angles_;
  std::vector<double> fit_rms_px_;
};

struct PtzLutBuildOptions {
  double max_fit_rms_px = 2.0; // a sample fitting worse than this is an error (wrong board, moved board)
  void Check() const;
};

// Builds the table from board views on a full grid of readings. cam0_from_board is the board's pose
// in the (0, 0) view (EstimateBoardPose). Throws Error naming the sample if the grid is incomplete, a
// view has the wrong number of corners or fits badly.
PtzLut BuildPtzLut(const PinholeCamera& camera, const ChessboardSpec& board, const Rigid3d& cam0_from_board,
                   std::vector<PtzLutSample> samples, const PtzLutBuildOptions& options = {});

void SavePtzLut(const std::filesystem::path& file, const PtzLut& lut);
PtzLut LoadPtzLut(const std::filesystem::path& file);

} // namespace ptzmr::calib
