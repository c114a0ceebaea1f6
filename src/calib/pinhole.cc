#include "ptzmr/calib/pinhole.h"

#include "ptzmr/util/error.h"

#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

namespace ptzmr::calib {

void PinholeCamera::Check() const {
  Require(width > 0 && height > 0, "camera image size must be positive");
  Require(fx > 0.0 && fy > 0.0, "camera focal lengths must be positive");
}

Eigen::Matrix3d PinholeCamera::K() const {
  Eigen::Matrix3d k;
  k << fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
  return k;
}

cv::Matx33d PinholeCamera::CameraMatrix() const {
  return {fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0};
}

cv::Mat PinholeCamera::DistortionCoefficients() const {
  return (cv::Mat_<double>(1, 5) << distortion.k1, distortion.k2, distortion.p1, distortion.p2,
          distortion.k3);
}

PinholeCamera PinholeCamera::FromOpenCv(const cv::Mat& camera_matrix, const cv::Mat& dist, cv::Size size) {
  Require(camera_matrix.rows == 3 && camera_matrix.cols == 3, "camera matrix must be 3 x 3");
  cv::Mat k;
  camera_matrix.convertTo(k, CV_64F);
  PinholeCamera cam;
  cam.width = size.width;
  cam.height = size.height;
  cam.fx = k.at<double>(0, 0);
  cam.fy = k.at<double>(1, 1);
  cam.cx = k.at<double>(0, 2);
  cam.cy = k.at<double>(1, 2);
  cv::Mat d;
  if (!dist.empty())
    dist.reshape(1, 1).convertTo(d, CV_64F);
  Require(d.empty() || d.cols == 4 || d.cols == 5 || d.cols == 8 || d.cols == 12 || d.cols == 14,
          "distortion must have 4, 5, 8, 12 or 14 coefficients");
  Require(d.cols <= 5 || cv::countNonZero(d.colRange(5, d.cols)) == 0,
          "only the distortion model (k1, k2, p1, p2, k3) is supported");
  const auto at = [&d](int i) { return i < d.cols ? d.at<double>(0, i) : 0.0; };
  cam.distortion = {at(0), at(1), at(2), at(3), at(4)};
  return cam;
}

Eigen::Vector2d PinholeCamera::PixelFromNormalized(const Eigen::Vector2d& normalized) const {
  const Eigen::Vector2d d = Distort(distortion, normalized);
  return {fx * d.x() + cx, fy * d.y() + cy};
}

Eigen::Vector2d PinholeCamera::Project(const Eigen::Vector3d& p) const {
  return PixelFromNormalized(p.head<2>() / p.z());
}

bool PinholeCamera::NormalizedFromPixel(const Eigen::Vector2d& pixel, Eigen::Vector2d* normalized) const {
  const Eigen::Vector2d distorted((pixel.x() - cx) / fx, (pixel.y() - cy) / fy);
  return Undistort(distortion, distorted, normalized);
}

bool PinholeCamera::IdealFromPixel(const Eigen::Vector2d& pixel, Eigen::Vector2d* ideal) const {
  Eigen::Vector2d n;
  if (!NormalizedFromPixel(pixel, &n))
    return false;
  *ideal = Eigen::Vector2d(fx * n.x() + cx, fy * n.y() + cy);
  return true;
}

Rigid3d RigidFromRvecTvec(const cv::Vec3d& rvec, const cv::Vec3d& tvec) {
  cv::Matx33d r;
  cv::Rodrigues(rvec, r);
  Eigen::Matrix3d r_eigen;
  cv::cv2eigen(r, r_eigen);
  Rigid3d t = Rigid3d::Identity();
  t.linear() = r_eigen;
  t.translation() = Eigen::Vector3d(tvec[0], tvec[1], tvec[2]);
  return t;
}

void RvecTvecFromRigid(const Rigid3d& cam_from_board, cv::Vec3d* rvec, cv::Vec3d* tvec) {
  cv::Matx33d r;
  const Eigen::Matrix3d rotation = cam_from_board.linear();
  cv::eigen2cv(rotation, r);
  cv::Rodrigues(r, *rvec);
  const Eigen::Vector3d t = cam_from_board.translation();
  *tvec = cv::Vec3d(t.x(), t.y(), t.z());
}

} // namespace ptzmr::calib
