// The calibrated pinhole camera of OpenCV's calibrateCamera: camera matrix
// K = [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] and distortion (k1, k2, p1, p2, k3) on normalized
// coordinates (ptzmr/geometry/distortion.h). Pixel (0, 0) is the centre of the top-left pixel.
#pragma once

#include "ptzmr/geometry/distortion.h"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace ptzmr::calib {

struct PinholeCamera {
  int width = 0;
  int height = 0;
  double fx = 1.0, fy = 1.0, cx = 0.0, cy = 0.0;
  LensDistortion distortion;

  void Check() const; // throws Error: positive size and focal lengths
  Eigen::Matrix3d K() const;
  cv::Matx33d CameraMatrix() const;
  // 1 x 5 (k1, k2, p1, p2, k3), OpenCV's order.
  cv::Mat DistortionCoefficients() const;
  static PinholeCamera FromOpenCv(const cv::Mat& camera_matrix, const cv::Mat& distortion, cv::Size size);

  // Point in the camera frame -> pixel (distorted). Valid for z > 0.
  Eigen::Vector2d Project(const Eigen::Vector3d& point_in_cam) const;
  // Normalized undistorted coordinates (x/z, y/z) -> pixel.
  Eigen::Vector2d PixelFromNormalized(const Eigen::Vector2d& normalized) const;
  // Pixel -> normalized undistorted coordinates; false where the distortion cannot be inverted.
  bool NormalizedFromPixel(const Eigen::Vector2d& pixel, Eigen::Vector2d* normalized) const;
  // Pixel -> undistorted ("ideal") pixel K·(x, y, 1): where a lens without distortion would image it.
  bool IdealFromPixel(const Eigen::Vector2d& pixel, Eigen::Vector2d* ideal) const;
};

// Rigid transform in the project's naming: b_from_a maps points of frame a into frame b.
using Rigid3d = Eigen::Isometry3d;

// OpenCV rvec/tvec <-> Rigid3d (cam_from_board, as solvePnP and calibrateCamera return them).
Rigid3d RigidFromRvecTvec(const cv::Vec3d& rvec, const cv::Vec3d& tvec);
void RvecTvecFromRigid(const Rigid3d& cam_from_board, cv::Vec3d* rvec, cv::Vec3d* tvec);

} // namespace ptzmr::calib
