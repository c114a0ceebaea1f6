#include "ptzmr/calib/intrinsics.h"

#include "ptzmr/io/atomic_file.h"
#include "ptzmr/util/error.h"

#include <cmath>
#include <ctime>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgcodecs.hpp>

namespace fs = std::filesystem;

namespace ptzmr::calib {

namespace {

std::string JoinNames(const std::vector<std::string>& names, size_t max_names = 6) {
  std::string out;
  for (size_t i = 0; i < names.size() && i < max_names; ++i)
    out += (i ? ", " : "") + names[i];
  if (names.size() > max_names)
    out += ", ... (" + std::to_string(names.size()) + " in all)";
  return out;
}

std::vector<std::vector<cv::Point3f>> ObjectPointsFor(const ChessboardSpec& board, size_t views) {
  return std::vector<std::vector<cv::Point3f>>(views, board.ObjectPoints());
}

std::vector<std::vector<cv::Point2f>> DetectAll(const std::vector<fs::path>& files,
                                                const IntrinsicsOptions& o, cv::Size* size) {
  std::vector<std::vector<cv::Point2f>> corners;
  std::vector<std::string> missing;
  for (const fs::path& f : files) {
    RequireReadableFile(f, "calibration image");
    const cv::Mat image = cv::imread(f.string(), cv::IMREAD_GRAYSCALE);
    Require(!image.empty(), "cannot decode image " + f.string());
    const cv::Size s = image.size();
    std::vector<cv::Point2f> found;
    if (!DetectChessboard(image, o.board, &found, o.detect)) {
      missing.push_back(f.string());
      continue;
    }
    corners.push_back(std::move(found));
    Require(size->empty() || s == *size,
            "image " + f.string() + " is " + std::to_string(s.width) + " x " + std::to_string(s.height) +
                ", the others " + std::to_string(size->width) + " x " + std::to_string(size->height));
    *size = s;
  }
  Require(missing.empty(), "no chessboard with " + o.board.ToString() + " found in " +
                               std::to_string(missing.size()) + " of " + std::to_string(files.size()) +
                               " images: " + JoinNames(missing) +
                               " (no board in view, or a board of another size: check the board size)");
  return corners;
}

// Reverses the right view's corners where findChessboardCorners started at the other end of the board
// than in the left view (the first-to-last corner directions then point opposite ways).
void AlignStereoOrder(const std::vector<cv::Point2f>& left, std::vector<cv::Point2f>* right) {
  const cv::Point2f dl = left.back() - left.front();
  const cv::Point2f dr = right->back() - right->front();
  if (dl.dot(dr) < 0.0f)
    std::reverse(right->begin(), right->end());
}

double Rms(const std::vector<cv::Point2f>& a, const std::vector<cv::Point2f>& b) {
  double sum = 0.0;
  for (size_t i = 0; i < a.size(); ++i) {
    const cv::Point2f d = a[i] - b[i];
    sum += static_cast<double>(d.dot(d));
  }
  return a.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(a.size()));
}

} // namespace

void IntrinsicsOptions::Check() const {
  board.Check();
  detect.Check();
  Require(min_views >= 3, "intrinsic calibration needs at least 3 views (min_views)");
}

std::vector<cv::Point2f> IntrinsicCalibration::Reproject(size_t view) const {
  Require(view < cam_from_board.size(), "view index out of range");
  cv::Vec3d rvec, tvec;
  RvecTvecFromRigid(cam_from_board[view], &rvec, &tvec);
  std::vector<cv::Point2f> out;
  cv::projectPoints(board.ObjectPoints(), rvec, tvec, camera.CameraMatrix(), camera.DistortionCoefficients(),
                    out);
  return out;
}

IntrinsicCalibration CalibrateIntrinsics(const std::vector<std::vector<cv::Point2f>>& image_points,
                                         cv::Size image_size, const IntrinsicsOptions& options,
                                         const std::vector<std::string>& image_files) {
  options.Check();
  Require(image_files.empty() || image_files.size() == image_points.size(), "one file name per view needed");
  Require(static_cast<int>(image_points.size()) >= options.min_views,
          "intrinsic calibration needs at least " + std::to_string(options.min_views) +
              " views of the board, got " + std::to_string(image_points.size()) +
              (image_files.empty() ? "" : ": " + JoinNames(image_files)));
  for (size_t i = 0; i < image_points.size(); ++i)
    Require(static_cast<int>(image_points[i].size()) == options.board.NumCorners(),
            "view " + (image_files.empty() ? std::to_string(i) : image_files[i]) + " has " +
                std::to_string(image_points[i].size()) + " corners, the board " + options.board.ToString());
  Require(image_size.width > 0 && image_size.height > 0, "image size must be positive");

  int flags = 0;
  if (options.fix_k3)
    flags |= cv::CALIB_FIX_K3;
  if (options.zero_tangential)
    flags |= cv::CALIB_ZERO_TANGENT_DIST;
  cv::Mat k, d, std_intr, std_extr, per_view;
  std::vector<cv::Mat> rvecs, tvecs;
  IntrinsicCalibration out;
  out.rms_px =
      cv::calibrateCamera(ObjectPointsFor(options.board, image_points.size()), image_points, image_size, k, d,
                          rvecs, tvecs, std_intr, std_extr, per_view, flags,
                          cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-12));
  Require(std::isfinite(out.rms_px), "calibration diverged (views too similar or degenerate?)");
  out.camera = PinholeCamera::FromOpenCv(k, d, image_size);
  out.board = options.board;
  out.image_files = image_files;
  out.image_points = image_points;
  for (size_t i = 0; i < rvecs.size(); ++i)
    out.cam_from_board.push_back(RigidFromRvecTvec(cv::Vec3d(rvecs[i]), cv::Vec3d(tvecs[i])));
  for (size_t i = 0; i < image_points.size(); ++i)
    out.per_view_rms_px.push_back(Rms(image_points[i], out.Reproject(i)));
  return out;
}

IntrinsicCalibration CalibrateIntrinsicsFromFiles(const std::vector<fs::path>& files,
                                                  const IntrinsicsOptions& options) {
  options.Check();
  std::vector<std::string> names;
  for (const auto& f : files)
    names.push_back(f.string());
  Require(static_cast<int>(files.size()) >= options.min_views,
          "intrinsic calibration needs at least " + std::to_string(options.min_views) + " images, got " +
              std::to_string(files.size()) + (names.empty() ? "" : ": " + JoinNames(names)));
  cv::Size size;
  const auto corners = DetectAll(files, options, &size);
  return CalibrateIntrinsics(corners, size, options, names);
}

cv::Matx33d StereoCalibration::EssentialMatrix() const {
  const Eigen::Vector3d t = right_from_left.translation();
  Eigen::Matrix3d tx;
  tx << 0, -t.z(), t.y(), t.z(), 0, -t.x(), -t.y(), t.x(), 0;
  const Eigen::Matrix3d e = tx * right_from_left.linear();
  cv::Matx33d out;
  cv::eigen2cv(e, out);
  return out;
}

cv::Matx33d StereoCalibration::FundamentalMatrix() const {
  const cv::Matx33d k1_inv = left.camera.CameraMatrix().inv();
  const cv::Matx33d k2_inv = right.camera.CameraMatrix().inv();
  cv::Matx33d f = k2_inv.t() * EssentialMatrix() * k1_inv;
  return f * (1.0 / f(2, 2));
}

StereoCalibration CalibrateStereo(const IntrinsicCalibration& left, const IntrinsicCalibration& right) {
  Require(left.NumViews() == right.NumViews(), "stereo calibration needs as many left views (" +
                                                   std::to_string(left.NumViews()) + ") as right views (" +
                                                   std::to_string(right.NumViews()) + ")");
  Require(left.board.cols == right.board.cols && left.board.rows == right.board.rows &&
              left.board.square_size == right.board.square_size,
          "left and right calibrations use different boards");
  Require(left.camera.width == right.camera.width && left.camera.height == right.camera.height,
          "left and right images differ in size");
  StereoCalibration out;
  out.left = left;
  out.right = right;
  cv::Mat k1(left.camera.CameraMatrix()), k2(right.camera.CameraMatrix());
  cv::Mat d1 = left.camera.DistortionCoefficients(), d2 = right.camera.DistortionCoefficients();
  cv::Mat r, t, e, f, per_view;
  out.rms_px = cv::stereoCalibrate(
      ObjectPointsFor(left.board, left.NumViews()), left.image_points, right.image_points, k1, d1, k2, d2,
      cv::Size(left.camera.width, left.camera.height), r, t, e, f, per_view, cv::CALIB_FIX_INTRINSIC,
      cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 100, 1e-10));
  Require(std::isfinite(out.rms_px), "stereo calibration diverged");
  Eigen::Matrix3d r_eigen;
  cv::cv2eigen(r, r_eigen);
  out.right_from_left.linear() = r_eigen;
  out.right_from_left.translation() = Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2));
  for (int i = 0; i < per_view.rows; ++i)
    out.per_view_rms_px.push_back(0.5 * (per_view.at<double>(i, 0) + per_view.at<double>(i, 1)));
  return out;
}

StereoCalibration CalibrateStereoFromFiles(const std::vector<fs::path>& left_files,
                                           const std::vector<fs::path>& right_files,
                                           const IntrinsicsOptions& options) {
  options.Check();
  Require(left_files.size() == right_files.size(),
          "left and right image lists differ in length: " + std::to_string(left_files.size()) + " left, " +
              std::to_string(right_files.size()) + " right (pair i is left[i] with right[i])");
  std::vector<std::string> left_names, right_names;
  for (const auto& f : left_files)
    left_names.push_back(f.string());
  for (const auto& f : right_files)
    right_names.push_back(f.string());
  Require(static_cast<int>(left_files.size()) >= options.min_views,
          "stereo calibration needs at least " + std::to_string(options.min_views) + " image pairs, got " +
              std::to_string(left_files.size()) + (left_names.empty() ? "" : ": " + JoinNames(left_names)));
  cv::Size left_size, right_size;
  const auto left_corners = DetectAll(left_files, options, &left_size);
  auto right_corners = DetectAll(right_files, options, &right_size);
  for (size_t i = 0; i < left_corners.size(); ++i)
    AlignStereoOrder(left_corners[i], &right_corners[i]);
  return CalibrateStereo(CalibrateIntrinsics(left_corners, left_size, options, left_names),
                         CalibrateIntrinsics(right_corners, right_size, options, right_names));
}

// ---- FileStorage ----

namespace {

void WriteCamera(cv::FileStorage& fs, const IntrinsicCalibration& c) {
  fs << "image_width" << c.camera.width << "image_height" << c.camera.height;
  fs << "board_width" << c.board.cols << "board_height" << c.board.rows << "square_size"
     << c.board.square_size;
  fs << "camera_matrix" << cv::Mat(c.camera.CameraMatrix());
  fs << "distortion_coefficients" << c.camera.DistortionCoefficients();
  fs << "avg_reprojection_error" << c.rms_px;
  fs << "nframes" << static_cast<int>(c.NumViews());
  if (!c.per_view_rms_px.empty())
    fs << "per_view_reprojection_errors" << cv::Mat(c.per_view_rms_px);
  if (c.HasViews()) {
    // OpenCV's calibration sample layout: one row (rvec, tvec) per view; corners N x corners 2-channel.
    cv::Mat extrinsics(static_cast<int>(c.NumViews()), 6, CV_64F);
    cv::Mat points(static_cast<int>(c.NumViews()), c.board.NumCorners(), CV_32FC2);
    for (int i = 0; i < extrinsics.rows; ++i) {
      cv::Vec3d rvec, tvec;
      RvecTvecFromRigid(c.cam_from_board[static_cast<size_t>(i)], &rvec, &tvec);
      for (int j = 0; j < 3; ++j) {
        extrinsics.at<double>(i, j) = rvec[j];
        extrinsics.at<double>(i, j + 3) = tvec[j];
      }
      for (int j = 0; j < points.cols; ++j)
        points.at<cv::Vec2f>(i, j) = c.image_points[static_cast<size_t>(i)][static_cast<size_t>(j)];
    }
    fs << "extrinsic_parameters" << extrinsics << "image_points" << points;
  }
  if (!c.image_files.empty()) {
    fs << "image_files"
       << "[";
    for (const auto& f : c.image_files)
      fs << f;
    fs << "]";
  }
}

IntrinsicCalibration ReadCamera(const cv::FileNode& node, const std::string& where) {
  IntrinsicCalibration c;
  cv::Mat k, d;
  node["camera_matrix"] >> k;
  node["distortion_coefficients"] >> d;
  Require(!k.empty(), where + ": no camera_matrix");
  int width = 0, height = 0;
  node["image_width"] >> width;
  node["image_height"] >> height;
  Require(width > 0 && height > 0, where + ": no image_width/image_height");
  c.camera = PinholeCamera::FromOpenCv(k, d, cv::Size(width, height));
  if (!node["board_width"].empty())
    node["board_width"] >> c.board.cols;
  if (!node["board_height"].empty())
    node["board_height"] >> c.board.rows;
  if (!node["square_size"].empty())
    node["square_size"] >> c.board.square_size;
  if (!node["avg_reprojection_error"].empty())
    node["avg_reprojection_error"] >> c.rms_px;
  cv::Mat per_view, extrinsics, points;
  node["per_view_reprojection_errors"] >> per_view;
  node["extrinsic_parameters"] >> extrinsics;
  node["image_points"] >> points;
  per_view.convertTo(per_view, CV_64F);
  for (int i = 0; i < static_cast<int>(per_view.total()); ++i)
    c.per_view_rms_px.push_back(per_view.at<double>(i));
  if (!extrinsics.empty() && !points.empty()) {
    Require(extrinsics.cols == 6 && extrinsics.rows == points.rows,
            where + ": extrinsic_parameters and image_points disagree");
    Require(points.cols == c.board.NumCorners(), where + ": image_points do not match the board size");
    extrinsics.convertTo(extrinsics, CV_64F);
    points.convertTo(points, CV_32FC2);
    for (int i = 0; i < points.rows; ++i) {
      const auto* e = extrinsics.ptr<double>(i);
      c.cam_from_board.push_back(RigidFromRvecTvec({e[0], e[1], e[2]}, {e[3], e[4], e[5]}));
      std::vector<cv::Point2f> row;
      for (int j = 0; j < points.cols; ++j)
        row.push_back(points.at<cv::Vec2f>(i, j));
      c.image_points.push_back(std::move(row));
    }
  }
  const cv::FileNode files = node["image_files"];
  if (files.isSeq())
    for (const auto& f : files)
      c.image_files.push_back(static_cast<std::string>(f));
  return c;
}

std::string Extension(const fs::path& file) {
  std::string ext = file.extension().string();
  Require(ext == ".yml" || ext == ".yaml" || ext == ".xml" || ext == ".json",
          "calibration file " + file.string() + " must end in .yml, .yaml, .xml or .json");
  return ext;
}

void WriteStorage(const fs::path& file, const std::function<void(cv::FileStorage&)>& write) {
  cv::FileStorage fs(Extension(file), cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
  const std::time_t now = std::time(nullptr);
  char stamp[64];
  std::strftime(stamp, sizeof stamp, "%Y-%m-%dT%H:%M:%SZ", std::gmtime(&now));
  fs << "calibration_time" << std::string(stamp);
  write(fs);
  AtomicWriteText(file, fs.releaseAndGetString());
}

cv::FileStorage OpenStorage(const fs::path& file) {
  RequireReadableFile(file, "calibration file");
  Extension(file);
  cv::FileStorage fs;
  try {
    fs.open(file.string(), cv::FileStorage::READ);
  } catch (const cv::Exception& e) {
    throw Error("cannot parse calibration file " + file.string() + ": " + e.err);
  }
  Require(fs.isOpened(), "cannot parse calibration file " + file.string());
  return fs;
}

} // namespace

void SaveIntrinsics(const fs::path& file, const IntrinsicCalibration& c) {
  WriteStorage(file, [&c](cv::FileStorage& fs) { WriteCamera(fs, c); });
}

IntrinsicCalibration LoadIntrinsics(const fs::path& file) {
  cv::FileStorage fs = OpenStorage(file);
  return ReadCamera(fs.root(), file.string());
}

void SaveStereo(const fs::path& file, const StereoCalibration& c) {
  WriteStorage(file, [&c](cv::FileStorage& fs) {
    const cv::Size size(c.left.camera.width, c.left.camera.height);
    cv::Mat k1(c.left.camera.CameraMatrix()), k2(c.right.camera.CameraMatrix());
    cv::Mat d1 = c.left.camera.DistortionCoefficients(), d2 = c.right.camera.DistortionCoefficients();
    cv::Mat r, t;
    const Eigen::Matrix3d rot = c.right_from_left.linear();
    const Eigen::Vector3d tr = c.right_from_left.translation();
    cv::eigen2cv(rot, r);
    cv::eigen2cv(tr, t);
    // Rectification as OpenCV's stereo_calib sample stores it.
    cv::Mat r1, r2, p1, p2, q;
    cv::stereoRectify(k1, d1, k2, d2, size, r, t, r1, r2, p1, p2, q, cv::CALIB_ZERO_DISPARITY, 0.0);
    fs << "image_width" << size.width << "image_height" << size.height;
    fs << "M1" << k1 << "D1" << d1 << "M2" << k2 << "D2" << d2;
    fs << "R" << r << "T" << t << "E" << cv::Mat(c.EssentialMatrix()) << "F"
       << cv::Mat(c.FundamentalMatrix());
    fs << "R1" << r1 << "R2" << r2 << "P1" << p1 << "P2" << p2 << "Q" << q;
    fs << "rms" << c.rms_px;
    if (!c.per_view_rms_px.empty())
      fs << "per_view_reprojection_errors" << cv::Mat(c.per_view_rms_px);
    fs << "left"
       << "{";
    WriteCamera(fs, c.left);
    fs << "}"
       << "right"
       << "{";
    WriteCamera(fs, c.right);
    fs << "}";
  });
}

StereoCalibration LoadStereo(const fs::path& file) {
  cv::FileStorage fs = OpenStorage(file);
  StereoCalibration c;
  cv::Mat r, t;
  fs["R"] >> r;
  fs["T"] >> t;
  Require(r.rows == 3 && r.cols == 3 && t.total() == 3, file.string() + ": no stereo R and T");
  r.convertTo(r, CV_64F);
  t.convertTo(t, CV_64F);
  if (!fs["left"].empty() && !fs["right"].empty()) {
    c.left = ReadCamera(fs["left"], file.string() + " (left)");
    c.right = ReadCamera(fs["right"], file.string() + " (right)");
  } else {
    // A plain OpenCV stereo file: M1, D1, M2, D2 and the image size.
    cv::Mat k1, d1, k2, d2;
    fs["M1"] >> k1;
    fs["D1"] >> d1;
    fs["M2"] >> k2;
    fs["D2"] >> d2;
    int width = 0, height = 0;
    fs["image_width"] >> width;
    fs["image_height"] >> height;
    Require(!k1.empty() && !k2.empty() && width > 0 && height > 0,
            file.string() + ": needs M1, D1, M2, D2, image_width, image_height");
    c.left.camera = PinholeCamera::FromOpenCv(k1, d1, {width, height});
    c.right.camera = PinholeCamera::FromOpenCv(k2, d2, {width, height});
  }
  Eigen::Matrix3d rot;
  cv::cv2eigen(r, rot);
  c.right_from_left.linear() = rot;
  c.right_from_left.translation() = Eigen::Vector3d(t.at<double>(0), t.at<double>(1), t.at<double>(2));
  if (!fs["rms"].empty())
    fs["rms"] >> c.rms_px;
  cv::Mat per_view;
  fs["per_view_reprojection_errors"] >> per_view;
  per_view.convertTo(per_view, CV_64F);
  for (int i = 0; i < static_cast<int>(per_view.total()); ++i)
    c.per_view_rms_px.push_back(per_view.at<double>(i));
  return c;
}

bool IsStereoCalibrationFile(const fs::path& file) {
  cv::FileStorage fs = OpenStorage(file);
  return !fs["R"].empty() && !fs["T"].empty() && (!fs["M1"].empty() || !fs["left"].empty());
}

} // namespace ptzmr::calib
