// The calibration report (after Hamzah et al., "Visualization of image distortion on camera
// calibration for stereo vision"): one self-contained HTML page drawn from any calibration file
// (`ptzmr calib intrinsics`/`stereo` output, or OpenCV's own calibration samples' files):
//   - per-image reprojection error bars,
//   - per-corner error vectors: scatter (dx, dy) and a quiver plot over the image,
//   - the distortion field over the image: displacement vectors and a warped grid,
//   - raw images beside their undistorted versions (PNG, base64),
//   - a 3D view of the board poses relative to the camera(s) (SVG).
// Each picture is a <figure class="plot" id="..."> with an inline <svg> or a data:image/png image.
#pragma once

#include "ptzmr/calib/intrinsics.h"

#include <filesystem>
#include <string>
#include <vector>

namespace ptzmr::calib {

struct ReportOptions {
  std::string title = "Calibration report";
  int max_undistorted_images = 2; // raw/undistorted pairs per camera
  int image_width_px = 420;       // width of the embedded images
  void Check() const;
};

// HTML page for one camera or a stereo pair. Images named in the calibration are read where they
// exist; a missing image is named on the page (the other pictures do not need it).
std::string MakeIntrinsicsReportHtml(const IntrinsicCalibration& calibration, const ReportOptions& options);
std::string MakeStereoReportHtml(const StereoCalibration& calibration, const ReportOptions& options);

// Reads a calibration file (one camera or a pair) and writes the page atomically.
void WriteCalibrationReport(const std::filesystem::path& calibration_file,
                            const std::filesystem::path& html_file, const ReportOptions& options);

// The ids of the pictures a report holds for one camera with per-view data ("left_" / "right_" /
// "" prefixes), and the stereo-only ones. Tests check them.
std::vector<std::string> ReportFigureIds(const std::string& prefix, bool has_views, bool has_images);

// Base64 of bytes (RFC 4648), for data: URIs.
std::string Base64Encode(const std::vector<unsigned char>& bytes);

} // namespace ptzmr::calib
