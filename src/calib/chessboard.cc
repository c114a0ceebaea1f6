#include "ptzmr/calib/chessboard.h"

#include "ptzmr/util/error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <random>

namespace ptzmr::calib {

void ChessboardSpec::Check() const {
  Require(cols >= 2 && rows >= 2, "chessboard needs at least 2 x 2 inner corners, got " + ToString());
  Require(cols != rows, "chessboard with equal inner corner counts (" + ToString() +
                            ") is ambiguous under rotation; use a board with cols != rows");
  Require(square_size > 0.0 && std::isfinite(square_size), "chessboard square size must be positive");
}

std::string ChessboardSpec::ToString() const {
  return std::to_string(cols) + " x " + std::to_string(rows) + " inner corners";
}

std::vector<cv::Point3f> ChessboardSpec::ObjectPoints() const {
  std::vector<cv::Point3f> pts;
  pts.reserve(static_cast<size_t>(NumCorners()));
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      pts.emplace_back(static_cast<float>(c * square_size), static_cast<float>(r * square_size), 0.0f);
  return pts;
}

std::vector<Eigen::Vector3d> ChessboardSpec::ObjectPointsEigen() const {
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(static_cast<size_t>(NumCorners()));
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c)
      pts.emplace_back(c * square_size, r * square_size, 0.0);
  return pts;
}

void ChessboardDetectOptions::Check() const {
  Require(subpixel_half_window >= 1 && subpixel_half_window <= 50, "sub-pixel window must be 1..50");
}

bool DetectChessboard(const cv::Mat& image, const ChessboardSpec& spec, std::vector<cv::Point2f>* corners,
                      const ChessboardDetectOptions& options) {
  Require(!image.empty(), "empty image");
  cv::Mat gray;
  if (image.channels() == 3)
    cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4)
    cv::cvtColor(image, gray, cv::COLOR_BGRA2GRAY);
  else
    gray = image;
  if (gray.depth() != CV_8U)
    gray.convertTo(gray, CV_8U);
  corners->clear();
  const int flags = cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE;
  if (!cv::findChessboardCorners(gray, spec.PatternSize(), *corners, flags) ||
      static_cast<int>(corners->size()) != spec.NumCorners()) {
    corners->clear();
    return false;
  }
  if (options.subpixel) {
    const int w = options.subpixel_half_window;
    cv::cornerSubPix(gray, *corners, cv::Size(w, w), cv::Size(-1, -1),
                     cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 60, 1e-4));
  }
  return true;
}

std::vector<cv::Point2f> DetectChessboardInFile(const std::filesystem::path& file, const ChessboardSpec& spec,
                                                cv::Size* image_size,
                                                const ChessboardDetectOptions& options) {
  Require(std::filesystem::is_regular_file(file), "image not found: " + file.string());
  const cv::Mat image = cv::imread(file.string(), cv::IMREAD_GRAYSCALE);
  Require(!image.empty(), "cannot decode image " + file.string());
  std::vector<cv::Point2f> corners;
  Require(DetectChessboard(image, spec, &corners, options),
          "no chessboard with " + spec.ToString() + " found in " + file.string() +
              " (no board in view, or a board of another size: check --board-cols/--board-rows)");
  if (image_size)
    *image_size = image.size();
  return corners;
}

bool AlignCornerOrder(const std::vector<Eigen::Vector2d>& predicted, std::vector<cv::Point2f>* corners) {
  Require(predicted.size() == corners->size(), "corner counts differ");
  double forward = 0.0, backward = 0.0;
  const size_t n = corners->size();
  for (size_t i = 0; i < n; ++i) {
    const auto& c = (*corners)[i];
    const auto& r = (*corners)[n - 1 - i];
    forward += (predicted[i] - Eigen::Vector2d(c.x, c.y)).squaredNorm();
    backward += (predicted[i] - Eigen::Vector2d(r.x, r.y)).squaredNorm();
  }
  if (backward >= forward)
    return false;
  std::reverse(corners->begin(), corners->end());
  return true;
}

void ChessboardRenderOptions::Check() const {
  Require(supersample >= 1 && supersample <= 16, "render supersample must be 1..16");
  Require(margin_squares >= 0.0, "render margin must not be negative");
  Require(noise_sigma >= 0.0, "render noise must not be negative");
}

ChessboardRenderer::ChessboardRenderer(const PinholeCamera& camera, const ChessboardSpec& spec,
                                       const ChessboardRenderOptions& options)
    : camera_(camera), spec_(spec), options_(options) {
  camera_.Check();
  spec_.Check();
  options_.Check();
  const int s = options_.supersample;
  rays_.resize(static_cast<size_t>(camera_.width) * camera_.height * s * s);
  size_t k = 0;
  for (int y = 0; y < camera_.height; ++y)
    for (int x = 0; x < camera_.width; ++x)
      for (int sy = 0; sy < s; ++sy)
        for (int sx = 0; sx < s; ++sx, ++k) {
          // Sample centres spread evenly over the pixel [x - 0.5, x + 0.5).
          const Eigen::Vector2d pixel(x - 0.5 + (sx + 0.5) / s, y - 0.5 + (sy + 0.5) / s);
          Eigen::Vector2d n;
          rays_[k] = camera_.NormalizedFromPixel(pixel, &n)
                         ? Eigen::Vector3f(static_cast<float>(n.x()), static_cast<float>(n.y()), 1.0f)
                         : Eigen::Vector3f::Zero();
        }
}

cv::Mat ChessboardRenderer::Render(const Rigid3d& cam_from_board,
                                   std::optional<std::uint64_t> noise_seed) const {
  return Render(std::vector<Rigid3d>{cam_from_board}, noise_seed);
}

cv::Mat ChessboardRenderer::Render(const std::vector<Rigid3d>& cam_from_boards,
                                   std::optional<std::uint64_t> noise_seed) const {
  // Per board: plane n·X = d in the camera frame and the map camera point -> board (x, y).
  struct Plane {
    Eigen::Vector3d normal, origin;
    Eigen::Matrix3d board_from_cam;
  };
  std::vector<Plane> planes;
  for (const Rigid3d& t : cam_from_boards)
    planes.push_back({t.linear().col(2), t.translation(), t.linear().transpose()});
  const double sq = spec_.square_size;
  const double x_min = -(1.0 + options_.margin_squares) * sq;
  const double x_max = (spec_.cols + options_.margin_squares) * sq;
  const double y_min = -(1.0 + options_.margin_squares) * sq;
  const double y_max = (spec_.rows + options_.margin_squares) * sq;

  const int s = options_.supersample;
  const double inv_samples = 1.0 / (s * s);
  cv::Mat out(camera_.height, camera_.width, CV_8U);
  std::mt19937_64 rng(noise_seed.value_or(options_.seed));
  std::normal_distribution<double> noise(0.0, options_.noise_sigma);
  size_t k = 0;
  for (int y = 0; y < camera_.height; ++y) {
    auto* row = out.ptr<std::uint8_t>(y);
    for (int x = 0; x < camera_.width; ++x) {
      double sum = 0.0;
      for (int i = 0; i < s * s; ++i, ++k) {
        const Eigen::Vector3d ray = rays_[k].cast<double>();
        double value = options_.background;
        double nearest = std::numeric_limits<double>::infinity();
        if (ray.z() == 0.0) {
          sum += value;
          continue;
        }
        for (const Plane& p : planes) {
          const double denom = p.normal.dot(ray);
          if (std::abs(denom) < 1e-12)
            continue;
          const double depth = p.normal.dot(p.origin) / denom; // ray (x, y, 1)·depth hits the plane
          if (!(depth > 0.0) || depth >= nearest)
            continue;
          const Eigen::Vector3d on_board = p.board_from_cam * (ray * depth - p.origin);
          if (on_board.x() < x_min || on_board.x() >= x_max || on_board.y() < y_min || on_board.y() >= y_max)
            continue;
          nearest = depth;
          // Squares: index (floor(x / sq) + 1, floor(y / sq) + 1) inside the 0..cols, 0..rows range.
          const double ix = std::floor(on_board.x() / sq) + 1.0;
          const double iy = std::floor(on_board.y() / sq) + 1.0;
          const bool in_squares = ix >= 0.0 && ix <= spec_.cols && iy >= 0.0 && iy <= spec_.rows;
          const bool dark = in_squares && (static_cast<long>(ix + iy) % 2 == 0);
          value = dark ? options_.black : options_.white;
        }
        sum += value;
      }
      double v = sum * inv_samples;
      if (options_.noise_sigma > 0.0)
        v += noise(rng);
      row[x] = cv::saturate_cast<std::uint8_t>(v);
    }
  }
  return out;
}

std::vector<Eigen::Vector2d> ProjectBoard(const PinholeCamera& camera, const ChessboardSpec& spec,
                                          const Rigid3d& cam_from_board) {
  std::vector<Eigen::Vector2d> out;
  for (const Eigen::Vector3d& p : spec.ObjectPointsEigen())
    out.push_back(camera.Project(cam_from_board * p));
  return out;
}

} // namespace ptzmr::calib
