#include "ptzmr/calib/ptz_lut.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/io/atomic_file.h"
#include "ptzmr/util/error.h"

#include <algorithm>
#include <ceres/ceres.h>
#include <cmath>
#include <map>
#include <opencv2/calib3d.hpp>
#include <set>

namespace ptzmr::calib {

Eigen::Matrix3d EulerAngles::Cam0FromCam() const {
  return RotationY(pan_rad) * RotationX(tilt_rad) * RotationZ(roll_rad);
}

Rigid3d EstimateBoardPose(const PinholeCamera& camera, const ChessboardSpec& board,
                          const std::vector<cv::Point2f>& corners) {
  Require(static_cast<int>(corners.size()) == board.NumCorners(),
          "board pose needs all corners of the board");
  cv::Vec3d rvec, tvec;
  Require(cv::solvePnP(board.ObjectPoints(), corners, camera.CameraMatrix(), camera.DistortionCoefficients(),
                       rvec, tvec, false, cv::SOLVEPNP_ITERATIVE),
          "board pose: solvePnP failed");
  cv::solvePnPRefineLM(board.ObjectPoints(), corners, camera.CameraMatrix(), camera.DistortionCoefficients(),
                       rvec, tvec);
  return RigidFromRvecTvec(rvec, tvec);
}

namespace {

// Reprojection residual of one corner for cam0_from_cam = R_y(a)·R_x(b)·R_z(c) (eq. 16).
struct RotationResidual {
  RotationResidual(const PinholeCamera& cam, const Eigen::Vector3d& p0, const cv::Point2f& obs)
      : cam_(cam), point_in_cam0_(p0), observed_(obs.x, obs.y) {}

  template <typename T> bool operator()(const T* const angles, T* residual) const {
    using std::cos;
    using std::sin;
    const T ca = cos(angles[0]), sa = sin(angles[0]);
    const T cb = cos(angles[1]), sb = sin(angles[1]);
    const T cc = cos(angles[2]), sc = sin(angles[2]);
    Eigen::Matrix<T, 3, 3> ry, rx, rz;
    ry << ca, T(0), sa, T(0), T(1), T(0), -sa, T(0), ca;
    rx << T(1), T(0), T(0), T(0), cb, -sb, T(0), sb, cb;
    rz << cc, -sc, T(0), sc, cc, T(0), T(0), T(0), T(1);
    const Eigen::Matrix<T, 3, 1> p = (ry * rx * rz).transpose() * point_in_cam0_.cast<T>();
    const T x = p(0) / p(2), y = p(1) / p(2);
    const LensDistortion& d = cam_.distortion;
    const T r2 = x * x + y * y;
    const T radial = T(1) + r2 * (T(d.k1) + r2 * (T(d.k2) + r2 * T(d.k3)));
    const T xd = x * radial + T(2.0 * d.p1) * x * y + T(d.p2) * (r2 + T(2) * x * x);
    const T yd = y * radial + T(d.p1) * (r2 + T(2) * y * y) + T(2.0 * d.p2) * x * y;
    residual[0] = T(cam_.fx) * xd + T(cam_.cx) - T(observed_.x());
    residual[1] = T(cam_.fy) * yd + T(cam_.cy) - T(observed_.y());
    return true;
  }

  const PinholeCamera& cam_;
  Eigen::Vector3d point_in_cam0_;
  Eigen::Vector2d observed_;
};

} // namespace

RotationFitReport FitViewRotation(const PinholeCamera& camera, const ChessboardSpec& board,
                                  const Rigid3d& cam0_from_board, const std::vector<cv::Point2f>& corners,
                                  const EulerAngles& initial) {
  RotationFitReport report;
  if (static_cast<int>(corners.size()) != board.NumCorners())
    return report;
  double angles[3] = {initial.pan_rad, initial.tilt_rad, initial.roll_rad};
  ceres::Problem problem;
  const auto points = board.ObjectPointsEigen();
  for (size_t i = 0; i < points.size(); ++i) {
    auto* cost = new ceres::AutoDiffCostFunction<RotationResidual, 2, 3>(
        new RotationResidual(camera, cam0_from_board * points[i], corners[i]));
    problem.AddResidualBlock(cost, nullptr, angles);
  }
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 100;
  options.function_tolerance = 1e-14;
  options.gradient_tolerance = 1e-14;
  options.parameter_tolerance = 1e-14;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  report.success = summary.IsSolutionUsable();
  report.angles = {angles[0], angles[1], angles[2]};
  report.rms_px = std::sqrt(2.0 * summary.final_cost / static_cast<double>(points.size()));
  report.iterations = static_cast<int>(summary.iterations.size());
  return report;
}

PtzLut::PtzLut(std::vector<double> pan_deg, std::vector<double> tilt_deg, std::vector<EulerAngles> angles,
               std::vector<double> fit_rms_px)
    : pan_deg_(std::move(pan_deg)), tilt_deg_(std::move(tilt_deg)), angles_(std::move(angles)),
      fit_rms_px_(std::move(fit_rms_px)) {
  Require(!pan_deg_.empty() && !tilt_deg_.empty(), "PTZ look-up table needs at least one pan and one tilt");
  Require(angles_.size() == pan_deg_.size() * tilt_deg_.size(), "PTZ look-up table size mismatch");
  Require(fit_rms_px_.empty() || fit_rms_px_.size() == angles_.size(), "PTZ look-up table rms size mismatch");
  Require(std::is_sorted(pan_deg_.begin(), pan_deg_.end()) &&
              std::adjacent_find(pan_deg_.begin(), pan_deg_.end()) == pan_deg_.end(),
          "PTZ look-up table pan samples must be strictly ascending");
  Require(std::is_sorted(tilt_deg_.begin(), tilt_deg_.end()) &&
              std::adjacent_find(tilt_deg_.begin(), tilt_deg_.end()) == tilt_deg_.end(),
          "PTZ look-up table tilt samples must be strictly ascending");
}

namespace {
// Cell index and weight of value in a sorted grid (clamped).
void Locate(const std::vector<double>& grid, double value, size_t* index, double* weight) {
  if (grid.size() == 1 || value <= grid.front()) {
    *index = 0;
    *weight = 0.0;
    return;
  }
  if (value >= grid.back()) {
    *index = grid.size() - 2;
    *weight = 1.0;
    return;
  }
  const size_t hi = static_cast<size_t>(std::upper_bound(grid.begin(), grid.end(), value) - grid.begin());
  *index = hi - 1;
  *weight = (value - grid[hi - 1]) / (grid[hi] - grid[hi - 1]);
}
} // namespace

EulerAngles PtzLut::Interpolate(double pan_deg, double tilt_deg) const {
  Require(!angles_.empty(), "empty PTZ look-up table");
  size_t i = 0, j = 0;
  double u = 0.0, v = 0.0;
  Locate(pan_deg_, pan_deg, &i, &u);
  Locate(tilt_deg_, tilt_deg, &j, &v);
  const size_t n = pan_deg_.size();
  const size_t i1 = std::min(i + 1, n - 1), j1 = std::min(j + 1, tilt_deg_.size() - 1);
  const auto at = [&](size_t a, size_t b) { return angles_[b * n + a]; };
  const auto mix = [&](double EulerAngles::*field) {
    return (1 - u) * (1 - v) * (at(i, j).*field) + u * (1 - v) * (at(i1, j).*field) +
           (1 - u) * v * (at(i, j1).*field) + u * v * (at(i1, j1).*field);
  };
  return {mix(&EulerAngles::pan_rad), mix(&EulerAngles::tilt_rad), mix(&EulerAngles::roll_rad)};
}

bool PtzLut::Covers(double pan_deg, double tilt_deg) const {
  return !angles_.empty() && pan_deg >= pan_deg_.front() && pan_deg <= pan_deg_.back() &&
         tilt_deg >= tilt_deg_.front() && tilt_deg <= tilt_deg_.back();
}

void PtzLutBuildOptions::Check() const {
  Require(max_fit_rms_px > 0.0, "max_fit_rms_px must be positive");
}

PtzLut BuildPtzLut(const PinholeCamera& camera, const ChessboardSpec& board, const Rigid3d& cam0_from_board,
                   std::vector<PtzLutSample> samples, const PtzLutBuildOptions& options) {
  options.Check();
  camera.Check();
  board.Check();
  Require(!samples.empty(), "PTZ look-up table needs board views");
  std::set<double> pans, tilts;
  std::map<std::pair<double, double>, size_t> index;
  for (size_t k = 0; k < samples.size(); ++k) {
    const auto& s = samples[k];
    const std::string name = s.source.empty() ? "view " + std::to_string(k) : s.source;
    Require(static_cast<int>(s.corners.size()) == board.NumCorners(),
            name + ": " + std::to_string(s.corners.size()) + " corners, the board has " + board.ToString());
    Require(index.emplace(std::make_pair(s.pan_deg, s.tilt_deg), k).second,
            name + ": a second view at pan " + std::to_string(s.pan_deg) + ", tilt " +
                std::to_string(s.tilt_deg));
    pans.insert(s.pan_deg);
    tilts.insert(s.tilt_deg);
  }
  const std::vector<double> pan_grid(pans.begin(), pans.end()), tilt_grid(tilts.begin(), tilts.end());
  std::vector<EulerAngles> angles;
  std::vector<double> rms;
  for (double tilt : tilt_grid)
    for (double pan : pan_grid) {
      const auto it = index.find({pan, tilt});
      Require(it != index.end(), "PTZ look-up table grid incomplete: no view at pan " + std::to_string(pan) +
                                     "°, tilt " + std::to_string(tilt) + "° (need every pan x every tilt)");
      PtzLutSample& s = samples[it->second];
      const std::string name = s.source.empty() ? "view " + std::to_string(it->second) : s.source;
      // Readings as the start (the simple method, eq. 13); corners put in the board's order.
      const EulerAngles reading{DegToRad(pan), DegToRad(tilt), 0.0};
      const Rigid3d cam_from_board =
          Rigid3d(Eigen::Matrix3d(reading.Cam0FromCam().transpose())) * cam0_from_board;
      AlignCornerOrder(ProjectBoard(camera, board, cam_from_board), &s.corners);
      const RotationFitReport fit = FitViewRotation(camera, board, cam0_from_board, s.corners, reading);
      Require(fit.success && fit.rms_px <= options.max_fit_rms_px,
              name + ": the board does not fit a rotation of the (0, 0) view (rms " +
                  std::to_string(fit.rms_px) + " px > " + std::to_string(options.max_fit_rms_px) +
                  " px): board moved or wrong readings?");
      angles.push_back(fit.angles);
      rms.push_back(fit.rms_px);
    }
  return PtzLut(pan_grid, tilt_grid, std::move(angles), std::move(rms));
}

void SavePtzLut(const std::filesystem::path& file, const PtzLut& lut) {
  const std::string ext = file.extension().string();
  Require(ext == ".yml" || ext == ".yaml" || ext == ".xml" || ext == ".json",
          "look-up table file " + file.string() + " must end in .yml, .yaml, .xml or .json");
  cv::FileStorage fs(ext, cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  fs << "ptz_lut_version" << 1;
  fs << "pan_deg" << cv::Mat(lut.pan_deg()).t() << "tilt_deg" << cv::Mat(lut.tilt_deg()).t();
  // One row per entry (tilt-major): Euler angles of eq. 16 in degrees, cam0_from_cam = R_y R_x R_z.
  cv::Mat e(static_cast<int>(lut.angles().size()), 3, CV_64F);
  for (int k = 0; k < e.rows; ++k) {
    const auto& a = lut.angles()[static_cast<size_t>(k)];
    e.at<double>(k, 0) = RadToDeg(a.pan_rad);
    e.at<double>(k, 1) = RadToDeg(a.tilt_rad);
    e.at<double>(k, 2) = RadToDeg(a.roll_rad);
  }
  fs << "euler_pan_tilt_roll_deg" << e;
  if (!lut.fit_rms_px().empty())
    fs << "fit_rms_px" << cv::Mat(lut.fit_rms_px()).t();
  AtomicWriteText(file, fs.releaseAndGetString());
}

PtzLut LoadPtzLut(const std::filesystem::path& file) {
  RequireReadableFile(file, "PTZ look-up table");
  cv::FileStorage fs;
  try {
    fs.open(file.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw Error("cannot parse PTZ look-up table " + file.string() + ": " + e.err);
  }
  Require(fs.isOpened() && !fs["ptz_lut_version"].empty(), file.string() + " is not a PTZ look-up table");
  int version = 0;
  fs["ptz_lut_version"] >> version;
  Require(version == 1, file.string() + ": PTZ look-up table version " + std::to_string(version) +
                            " is newer than this ptzmr reads (1)");
  cv::Mat pan, tilt, e, rms;
  fs["pan_deg"] >> pan;
  fs["tilt_deg"] >> tilt;
  fs["euler_pan_tilt_roll_deg"] >> e;
  fs["fit_rms_px"] >> rms;
  Require(!pan.empty() && !tilt.empty() && e.cols == 3, file.string() + ": incomplete PTZ look-up table");
  const auto to_vec = [](const cv::Mat& m) {
    cv::Mat d;
    m.convertTo(d, CV_64F);
    return std::vector<double>(d.begin<double>(), d.end<double>());
  };
  e.convertTo(e, CV_64F);
  std::vector<EulerAngles> angles;
  for (int k = 0; k < e.rows; ++k)
    angles.push_back(
        {DegToRad(e.at<double>(k, 0)), DegToRad(e.at<double>(k, 1)), DegToRad(e.at<double>(k, 2))});
  try {
    return PtzLut(to_vec(pan), to_vec(tilt), std::move(angles),
                  rms.empty() ? std::vector<double>{} : to_vec(rms));
  } catch (const Error& err) {
    throw Error(file.string() + ": " + err.what());
  }
}

} // namespace ptzmr::calib
