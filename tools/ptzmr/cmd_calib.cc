// `ptzmr calib intrinsics|stereo|report`: chessboard calibration of one camera or a stereo pair at
// pan = tilt = 0 (Zhang's method through OpenCV) and the calibration report page.
#include "command.h"
#include "ptzmr/calib/intrinsics.h"
#include "ptzmr/calib/report.h"
#include "ptzmr/util/error.h"

#include <cstdio>
#include <memory>
#include <string>
#include <vector>

namespace {

using namespace ptzmr::calib;

struct BoardCliOptions {
  int cols = 9;
  int rows = 6;
  double square_size = 1.0;
  bool fix_k3 = false;
  bool zero_tangential = false;
  int subpixel_window = 5;

  IntrinsicsOptions ToOptions() const {
    IntrinsicsOptions o;
    o.board = {cols, rows, square_size};
    o.detect.subpixel_half_window = subpixel_window;
    o.fix_k3 = fix_k3;
    o.zero_tangential = zero_tangential;
    return o;
  }
};

void AddBoardOptions(CLI::App* sub, BoardCliOptions* b) {
  sub->add_option("--board-cols", b->cols, "Inner corners per board row")->capture_default_str();
  sub->add_option("--board-rows", b->rows, "Inner corners per board column")->capture_default_str();
  sub->add_option("--square-size", b->square_size, "Side of a board square in your unit (m, mm, ...)")
      ->capture_default_str();
  sub->add_flag("--fix-k3", b->fix_k3,
                "Estimate only k1, k2 (and p1, p2): for lenses with little distortion");
  sub->add_flag("--zero-tangential", b->zero_tangential, "Assume no tangential distortion (p1 = p2 = 0)");
  sub->add_option("--subpixel-window", b->subpixel_window, "Half size of the cornerSubPix window (px)")
      ->capture_default_str();
}

std::vector<std::filesystem::path> Paths(const std::vector<std::string>& names) {
  return {names.begin(), names.end()};
}

struct IntrinsicsCli {
  BoardCliOptions board;
  std::vector<std::string> images;
  std::string out;
};

struct StereoCli {
  BoardCliOptions board;
  std::vector<std::string> left, right;
  std::string out;
};

struct ReportCli {
  std::string calib, out, title = "Calibration report";
  int images = 2;
};

void RunIntrinsics(const IntrinsicsCli& o) {
  const IntrinsicCalibration c = CalibrateIntrinsicsFromFiles(Paths(o.images), o.board.ToOptions());
  SaveIntrinsics(o.out, c);
  std::printf("calibrated %zu views: RMS %.4f px, fx %.3f fy %.3f cx %.3f cy %.3f, k1 %.5f k2 %.5f p1 %.6f "
              "p2 %.6f k3 %.5f -> %s\n",
              c.NumViews(), c.rms_px, c.camera.fx, c.camera.fy, c.camera.cx, c.camera.cy,
              c.camera.distortion.k1, c.camera.distortion.k2, c.camera.distortion.p1, c.camera.distortion.p2,
              c.camera.distortion.k3, o.out.c_str());
}

void RunStereo(const StereoCli& o) {
  const StereoCalibration c = CalibrateStereoFromFiles(Paths(o.left), Paths(o.right), o.board.ToOptions());
  SaveStereo(o.out, c);
  const Eigen::Vector3d t = c.right_from_left.translation();
  std::printf("calibrated %zu pairs: stereo RMS %.4f px (left %.4f, right %.4f), T = (%.4f, %.4f, %.4f), "
              "baseline %.4f -> %s\n",
              c.left.NumViews(), c.rms_px, c.left.rms_px, c.right.rms_px, t.x(), t.y(), t.z(), t.norm(),
              o.out.c_str());
}

void RunReport(const ReportCli& o) {
  ReportOptions r;
  r.title = o.title;
  r.max_undistorted_images = o.images;
  WriteCalibrationReport(o.calib, o.out, r);
  std::printf("wrote %s\n", o.out.c_str());
}

void AddCalibCommand(CLI::App& app) {
  CLI::App* calib =
      app.add_subcommand("calib", "Chessboard calibration of a camera or a stereo pair, and its report");
  calib->require_subcommand(1);
  calib->footer(
      "Calibrate at pan = tilt = 0 from chessboard images (Zhang's method, OpenCV calibrateCamera with\n"
      "sub-pixel corners; distortion k1, k2, p1, p2, k3), then the pair (stereoCalibrate, intrinsics "
      "fixed).\n"
      "Results are OpenCV FileStorage files (.yml/.yaml/.xml/.json) with OpenCV's usual keys\n"
      "(camera_matrix, distortion_coefficients, ...; M1, D1, M2, D2, R, T, E, F, R1, R2, P1, P2, Q).\n"
      "Example:\n"
      "  ptzmr calib stereo --left left*.jpg --right right*.jpg --board-cols 9 --board-rows 6 \\\n"
      "      --square-size 0.025 --out stereo.yml\n"
      "  ptzmr calib report --calib stereo.yml --out report.html");

  auto io = std::make_shared<IntrinsicsCli>();
  CLI::App* intr = calib->add_subcommand("intrinsics", "Calibrate one camera from chessboard images");
  intr->add_option("--images", io->images,
                   "Chessboard images (at least 3, every one showing the whole board)")
      ->required();
  intr->add_option("--out", io->out, "Calibration file to write (.yml)")->required();
  AddBoardOptions(intr, &io->board);
  intr->callback([io] { RunIntrinsics(*io); });

  auto so = std::make_shared<StereoCli>();
  CLI::App* st = calib->add_subcommand("stereo", "Calibrate both cameras and the pair from image pairs");
  st->add_option("--left", so->left, "Left images")->required();
  st->add_option("--right", so->right, "Right images, in the same order (pair i = left i, right i)")
      ->required();
  st->add_option("--out", so->out, "Stereo calibration file to write (.yml)")->required();
  AddBoardOptions(st, &so->board);
  st->callback([so] { RunStereo(*so); });

  auto ro = std::make_shared<ReportCli>();
  CLI::App* rep = calib->add_subcommand("report", "One self-contained HTML page of a calibration's pictures");
  rep->footer(
      "Draws, from a calibration file of `ptzmr calib intrinsics|stereo` (or OpenCV's samples): per-image\n"
      "reprojection error bars, per-corner error vectors (scatter and quiver plot), the distortion field\n"
      "(vectors and a warped grid), raw beside undistorted images, and a 3D view of the board poses.\n"
      "Images are embedded (base64 PNG, inline SVG): the page needs no other file.");
  rep->add_option("--calib", ro->calib, "Calibration file (.yml)")->required();
  rep->add_option("--out", ro->out, "HTML page to write")->required();
  rep->add_option("--title", ro->title, "Page title")->capture_default_str();
  rep->add_option("--images", ro->images, "Raw/undistorted image pairs to show per camera")
      ->capture_default_str();
  rep->callback([ro] { RunReport(*ro); });
}

} // namespace

PTZMR_REGISTER_COMMAND(AddCalibCommand, 80);
