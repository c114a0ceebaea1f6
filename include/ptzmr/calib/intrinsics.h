// Intrinsic calibration of one camera (Zhang's method through OpenCV's calibrateCamera: radial k1, k2,
// k3 and tangential p1, p2 distortion, sub-pixel corners) and the extrinsics of a stereo pair
// (stereoCalibrate with the intrinsics fixed). Results are OpenCV FileStorage YAML with the keys of
// OpenCV's own calibration samples (camera_matrix, distortion_coefficients, extrinsic_parameters,
// image_points, ...; M1, D1, M2, D2, R, T, E, F, R1, R2, P1, P2, Q for a pair), plus the image files,
// so that `ptzmr calib report` can draw everything from the file alone.
#pragma once

#include "ptzmr/calib/chessboard.h"
#include "ptzmr/calib/pinhole.h"

#include <filesystem>
#include <opencv2/core.hpp>
#include <string>
#include <vector>

namespace ptzmr::calib {

struct IntrinsicsOptions {
  ChessboardSpec board;
  ChessboardDetectOptions detect;
  bool fix_k3 = false;          // estimate only k1, k2 (CALIB_FIX_K3) for lenses with little distortion
  bool zero_tangential = false; // CALIB_ZERO_TANGENT_DIST
  int min_views = 3;            // Zhang needs >= 3 views of a plane for 4 intrinsics + distortion
  void Check() const;
};

// One calibrated camera with what it was calibrated from (per view: file, corners, board pose).
struct IntrinsicCalibration {
  PinholeCamera camera;
  ChessboardSpec board;
  double rms_px = 0.0;                                // RMS reprojection error over all corners
  std::vector<std::string> image_files;               // may be empty (calibrations made elsewhere)
  std::vector<std::vector<cv::Point2f>> image_points; // detected corners per view
  std::vector<Rigid3d> cam_from_board;                // board pose per view
  std::vector<double> per_view_rms_px;

  size_t NumViews() const { return image_points.size(); }
  bool HasViews() const { return !image_points.empty() && cam_from_board.size() == image_points.size(); }
  // Reprojected corners of view i with the calibrated model.
  std::vector<cv::Point2f> Reproject(size_t view) const;
};

// Calibrates from detected corners (one vector per view, ObjectPoints() order).
IntrinsicCalibration CalibrateIntrinsics(const std::vector<std::vector<cv::Point2f>>& image_points,
                                         cv::Size image_size, const IntrinsicsOptions& options,
                                         const std::vector<std::string>& image_files = {});
// Detects the board in every file (errors name the files that have none) and calibrates.
IntrinsicCalibration CalibrateIntrinsicsFromFiles(const std::vector<std::filesystem::path>& files,
                                                  const IntrinsicsOptions& options);

struct StereoCalibration {
  IntrinsicCalibration left, right;
  Rigid3d right_from_left = Rigid3d::Identity(); // (R, T) of stereoCalibrate
  double rms_px = 0.0;                           // stereo RMS over both images
  std::vector<double> per_view_rms_px;           // per pair (mean of left and right)

  cv::Matx33d EssentialMatrix() const;
  cv::Matx33d FundamentalMatrix() const;
  double BaselineLength() const { return right_from_left.translation().norm(); }
};

// Calibrates each camera, then the pair with the intrinsics fixed. Lists must have the same length;
// pair i is (left_files[i], right_files[i]).
StereoCalibration CalibrateStereoFromFiles(const std::vector<std::filesystem::path>& left_files,
                                           const std::vector<std::filesystem::path>& right_files,
                                           const IntrinsicsOptions& options);
StereoCalibration CalibrateStereo(const IntrinsicCalibration& left, const IntrinsicCalibration& right);

// FileStorage YAML (.yml/.yaml; .json and .xml work too). Writes are atomic.
void SaveIntrinsics(const std::filesystem::path& file, const IntrinsicCalibration& calibration);
IntrinsicCalibration LoadIntrinsics(const std::filesystem::path& file);
void SaveStereo(const std::filesystem::path& file, const StereoCalibration& calibration);
StereoCalibration LoadStereo(const std::filesystem::path& file);
// True if the file holds a stereo calibration (keys M1, M2, R, T), false for one camera.
bool IsStereoCalibrationFile(const std::filesystem::path& file);

} // namespace ptzmr::calib
