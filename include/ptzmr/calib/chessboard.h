// Chessboard targets: the board's geometry, corner detection with sub-pixel refinement (OpenCV's
// findChessboardCorners + cornerSubPix) and a renderer for synthetic views of a board through a
// calibrated pinhole camera (exact, distortion included, anti-aliased by supersampling).
#pragma once

#include "ptzmr/calib/pinhole.h"

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace ptzmr::calib {

// A board of (cols + 1) x (rows + 1) squares has cols x rows inner corners. Board frame: origin at
// the first inner corner, x along a row of corners, y down the columns, z = 0 on the board (z into it).
struct ChessboardSpec {
  int cols = 9;             // inner corners per row
  int rows = 6;             // inner corners per column
  double square_size = 1.0; // side of a square in the user's unit (metres in synthetic rigs)

  void Check() const; // throws Error
  cv::Size PatternSize() const { return {cols, rows}; }
  int NumCorners() const { return cols * rows; }
  // Corners in findChessboardCorners' order (row by row), z = 0.
  std::vector<cv::Point3f> ObjectPoints() const;
  std::vector<Eigen::Vector3d> ObjectPointsEigen() const;
  std::string ToString() const; // "9 x 6 inner corners"
};

struct ChessboardDetectOptions {
  bool subpixel = true;
  int subpixel_half_window = 5; // cornerSubPix window (2·w + 1)²; small images want smaller windows
  void Check() const;
};

// Detects the inner corners in an image (any channels/depth 8-bit). Returns false when no board of
// this size is found; never throws for a missing board.
bool DetectChessboard(const cv::Mat& image, const ChessboardSpec& spec, std::vector<cv::Point2f>* corners,
                      const ChessboardDetectOptions& options = {});

// Reads an image and detects its corners. Throws Error naming the file if it cannot be read or holds
// no board of this size.
std::vector<cv::Point2f> DetectChessboardInFile(const std::filesystem::path& file, const ChessboardSpec& spec,
                                                cv::Size* image_size,
                                                const ChessboardDetectOptions& options = {});

// findChessboardCorners may start at either end of a board whose views differ by about 180°; this
// reverses `corners` when that brings them closer to `predicted` (same order as ObjectPoints()).
// Returns true if it reversed.
bool AlignCornerOrder(const std::vector<Eigen::Vector2d>& predicted, std::vector<cv::Point2f>* corners);

struct ChessboardRenderOptions {
  int supersample = 4;         // samples per pixel along each axis (anti-aliasing)
  double margin_squares = 0.8; // white border around the squares, in squares
  std::uint8_t black = 25;
  std::uint8_t white = 230;
  std::uint8_t background = 100;
  double noise_sigma = 0.0; // additive Gaussian noise, grey levels
  std::uint64_t seed = 1;
  void Check() const;
};

// Renders 8-bit grey views of a chessboard through one camera. Every output pixel is the mean of
// supersample² rays (undistorted once and cached) intersected with the board plane, so edges are
// exact in the distorted image and anti-aliased.
class ChessboardRenderer {
public:
  ChessboardRenderer(const PinholeCamera& camera, const ChessboardSpec& spec,
                     const ChessboardRenderOptions& options = {});
  // Board seen with the pose cam_from_board (board points into the camera frame). `noise_seed`
  // overrides options.seed (a different noise pattern per view).
  cv::Mat Render(const Rigid3d& cam_from_board, std::optional<std::uint64_t> noise_seed = std::nullopt) const;
  // Several boards in one view (the nearest along each ray wins).
  cv::Mat Render(const std::vector<Rigid3d>& cam_from_boards,
                 std::optional<std::uint64_t> noise_seed = std::nullopt) const;
  const PinholeCamera& camera() const { return camera_; }

private:
  PinholeCamera camera_;
  ChessboardSpec spec_;
  ChessboardRenderOptions options_;
  std::vector<Eigen::Vector3f> rays_; // undistorted ray (x, y, 1) per sample; z = 0 where invalid
};

// Exact corner pixels of a board pose (the truth the renderer draws).
std::vector<Eigen::Vector2d> ProjectBoard(const PinholeCamera& camera, const ChessboardSpec& spec,
                                          const Rigid3d& cam_from_board);

} // namespace ptzmr::calib
