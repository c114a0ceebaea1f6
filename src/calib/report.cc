#include "ptzmr/calib/report.h"

#include "ptzmr/calib/board_view3d.h"
#include "ptzmr/calib/svg_plot.h"
#include "ptzmr/io/atomic_file.h"
#include "ptzmr/util/error.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

namespace fs = std::filesystem;

namespace ptzmr::calib {

void ReportOptions::Check() const {
  Require(max_undistorted_images >= 0, "report: max_undistorted_images must not be negative");
  Require(image_width_px >= 64 && image_width_px <= 4096, "report: image width must be 64..4096 px");
}

std::string Base64Encode(const std::vector<unsigned char>& bytes) {
  static const char* table = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (unsigned{bytes[i]} << 16) | (unsigned{bytes[i + 1]} << 8) | bytes[i + 2];
    for (int k = 3; k >= 0; --k)
      out += table[(v >> (6 * k)) & 63u];
  }
  if (i < bytes.size()) {
    const bool two = i + 1 < bytes.size();
    const unsigned v = (unsigned{bytes[i]} << 16) | (two ? unsigned{bytes[i + 1]} << 8 : 0u);
    out += table[(v >> 18) & 63u];
    out += table[(v >> 12) & 63u];
    out += two ? table[(v >> 6) & 63u] : '=';
    out += '=';
  }
  return out;
}

std::vector<std::string> ReportFigureIds(const std::string& prefix, bool has_views, bool has_images) {
  std::vector<std::string> ids;
  if (has_views)
    for (const char* id : {"errors_per_view", "error_scatter", "error_quiver"})
      ids.push_back(prefix + id);
  ids.push_back(prefix + "distortion_vectors");
  ids.push_back(prefix + "distortion_grid");
  if (has_images)
    ids.push_back(prefix + "undistorted");
  if (has_views)
    ids.push_back(prefix + "board_poses_3d");
  return ids;
}

namespace {

// Fixed-point text of v with `decimals` digits; decimals < 0: shortest (%g).
std::string Fmt(int decimals, double v) {
  char buf[64];
  if (decimals < 0)
    std::snprintf(buf, sizeof buf, "%g", v);
  else
    std::snprintf(buf, sizeof buf, "%.*f", decimals, v);
  return buf;
}

std::string Figure(const std::string& id, const std::string& content, const std::string& caption) {
  return "<figure class=\"plot\" id=\"" + id + "\">\n" + content + "<figcaption>" + caption +
         "</figcaption>\n</figure>\n";
}

std::string ViewName(const IntrinsicCalibration& c, size_t i) {
  return i < c.image_files.size() ? fs::path(c.image_files[i]).filename().string()
                                  : "view " + std::to_string(i + 1);
}

// Residuals detected − reprojected of every corner of every view.
struct Residuals {
  std::vector<std::vector<cv::Point2f>> detected, delta;
  double max_norm = 0.0;
};
Residuals ComputeResiduals(const IntrinsicCalibration& c) {
  Residuals r;
  for (size_t v = 0; v < c.NumViews(); ++v) {
    const auto reprojected = c.Reproject(v);
    std::vector<cv::Point2f> d;
    for (size_t i = 0; i < reprojected.size(); ++i) {
      d.push_back(c.image_points[v][i] - reprojected[i]);
      r.max_norm = std::max(r.max_norm, static_cast<double>(cv::norm(d.back())));
    }
    r.detected.push_back(c.image_points[v]);
    r.delta.push_back(std::move(d));
  }
  return r;
}

// 1, 2, 5 x 10^k nearest below x.
double NiceBelow(double x) {
  if (!(x > 0.0))
    return 1.0;
  const double mag = std::pow(10.0, std::floor(std::log10(x)));
  for (double m : {5.0, 2.0, 1.0})
    if (m * mag <= x)
      return m * mag;
  return mag;
}

std::string PerViewBars(const IntrinsicCalibration& c) {
  SvgPlot plot(760, 340);
  plot.Title("Reprojection error per image").XLabel("image").YLabel("RMS reprojection error (px)");
  std::vector<std::string> names;
  for (size_t i = 0; i < c.NumViews(); ++i)
    names.push_back(ViewName(c, i));
  std::vector<double> values = c.per_view_rms_px;
  if (values.size() != c.NumViews()) {
    values.clear();
    const Residuals r = ComputeResiduals(c);
    for (const auto& d : r.delta) {
      double s = 0.0;
      for (const auto& p : d)
        s += static_cast<double>(p.dot(p));
      values.push_back(std::sqrt(s / static_cast<double>(d.size())));
    }
  }
  plot.Bars(names, values, PaletteColor(0), "RMS of the image");
  plot.HorizontalLine(c.rms_px, PaletteColor(3), "overall RMS " + Fmt(3, c.rms_px) + " px");
  return plot.Render();
}

std::string ErrorScatter(const IntrinsicCalibration& c, const Residuals& r) {
  SvgPlot plot(440, 420);
  plot.Title("Corner residuals (detected − reprojected)")
      .XLabel("dx (px)")
      .YLabel("dy (px)")
      .EqualAspect()
      .YDown();
  for (size_t v = 0; v < r.delta.size(); ++v) {
    std::vector<double> x, y;
    for (const auto& d : r.delta[v])
      x.push_back(d.x), y.push_back(d.y);
    const bool named = r.delta.size() <= 8;
    plot.Points(x, y, PaletteColor(v), named ? ViewName(c, v) : (v == 0 ? "one colour per image" : ""), 2.2);
  }
  plot.Circle(0.0, 0.0, c.rms_px, "black", "RMS " + Fmt(3, c.rms_px) + " px");
  return plot.Render();
}

std::string ErrorQuiver(const IntrinsicCalibration& c, const Residuals& r) {
  const double w = c.camera.width, h = c.camera.height;
  const double scale = NiceBelow(0.05 * w / std::max(r.max_norm, 1e-9));
  SvgPlot plot(640, static_cast<int>(std::round(80 + 560 * h / w)));
  plot.Title("Residual vectors over the image").XLabel("x (px)").YLabel("y (px)").EqualAspect().YDown();
  plot.XRange(0, w).YRange(0, h);
  std::vector<double> x, y, dx, dy;
  for (size_t v = 0; v < r.delta.size(); ++v)
    for (size_t i = 0; i < r.delta[v].size(); ++i) {
      x.push_back(r.detected[v][i].x), y.push_back(r.detected[v][i].y);
      dx.push_back(scale * static_cast<double>(r.delta[v][i].x)),
          dy.push_back(scale * static_cast<double>(r.delta[v][i].y));
    }
  plot.Rect(0, 0, w, h, "black", "image border");
  plot.Arrows(x, y, dx, dy, PaletteColor(3),
              "residual x" + Fmt(-1, scale) + " (max " + Fmt(2, r.max_norm) + " px)");
  return plot.Render();
}

std::string DistortionVectors(const PinholeCamera& cam) {
  const double w = cam.width, h = cam.height;
  std::vector<double> x, y, dx, dy;
  double max_norm = 0.0;
  const int nx = 16, ny = std::max(2, static_cast<int>(std::round(16 * h / w)));
  for (int j = 0; j <= ny; ++j)
    for (int i = 0; i <= nx; ++i) {
      // Ideal pixel -> where the lens images it.
      const Eigen::Vector2d ideal(w * i / nx - 0.5, h * j / ny - 0.5);
      const Eigen::Vector2d n((ideal.x() - cam.cx) / cam.fx, (ideal.y() - cam.cy) / cam.fy);
      const Eigen::Vector2d d = cam.PixelFromNormalized(n) - ideal;
      x.push_back(ideal.x()), y.push_back(ideal.y()), dx.push_back(d.x()), dy.push_back(d.y());
      max_norm = std::max(max_norm, d.norm());
    }
  const double scale = max_norm > 0.6 * w / nx ? 1.0 : NiceBelow(0.6 * w / nx / std::max(max_norm, 1e-9));
  for (size_t k = 0; k < dx.size(); ++k)
    dx[k] *= scale, dy[k] *= scale;
  SvgPlot plot(640, static_cast<int>(std::round(80 + 560 * h / w)));
  plot.Title("Lens distortion: ideal pixel → imaged pixel")
      .XLabel("x (px)")
      .YLabel("y (px)")
      .EqualAspect()
      .YDown();
  plot.Rect(-0.5, -0.5, w - 0.5, h - 0.5, "black", "image border");
  plot.Points({cam.cx}, {cam.cy}, PaletteColor(2), "principal point", 4.0);
  plot.Arrows(x, y, dx, dy, PaletteColor(0),
              "displacement x" + Fmt(-1, scale) + " (max " + Fmt(1, max_norm) + " px)");
  return plot.Render();
}

std::string DistortionGrid(const PinholeCamera& cam) {
  const double w = cam.width, h = cam.height;
  SvgPlot plot(640, static_cast<int>(std::round(80 + 560 * h / w)));
  plot.Title("Warped grid: straight lines as the lens images them")
      .XLabel("x (px)")
      .YLabel("y (px)")
      .EqualAspect()
      .YDown();
  const int nx = 12, ny = std::max(2, static_cast<int>(std::round(12 * h / w)));
  const auto warp = [&cam](double u, double v) {
    return cam.PixelFromNormalized({(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy});
  };
  for (int pass = 0; pass < 2; ++pass) {
    const bool distorted = pass == 1;
    for (int k = 0; k <= nx + ny + 1; ++k) {
      const bool vertical = k <= nx;
      std::vector<double> x, y;
      for (int s = 0; s <= 60; ++s) {
        const double t = s / 60.0;
        const double u = vertical ? w * k / nx - 0.5 : w * t - 0.5;
        const double v = vertical ? h * t - 0.5 : h * (k - nx - 1) / ny - 0.5;
        const Eigen::Vector2d p = distorted ? warp(u, v) : Eigen::Vector2d(u, v);
        x.push_back(p.x()), y.push_back(p.y());
      }
      const bool first = k == 0;
      if (distorted)
        plot.Polyline(x, y, PaletteColor(0), first ? "imaged (distorted) grid" : "", false, 1.6);
      else
        plot.Polyline(x, y, "#aaaaaa", first ? "ideal grid" : "", true, 1.0);
    }
  }
  plot.Rect(-0.5, -0.5, w - 0.5, h - 0.5, "black", "image border");
  return plot.Render();
}

// Raw (with detected and reprojected corners) beside undistorted, as base64 PNGs.
std::string UndistortedImages(const IntrinsicCalibration& c, const ReportOptions& o, bool* any) {
  std::string html;
  *any = false;
  int shown = 0;
  for (size_t v = 0; v < c.image_files.size() && shown < o.max_undistorted_images; ++v) {
    const cv::Mat raw = cv::imread(c.image_files[v], cv::IMREAD_COLOR);
    if (raw.empty()) {
      html += "<p class=\"missing\">image not found: " + XmlEscape(c.image_files[v]) + "</p>\n";
      continue;
    }
    cv::Mat marked = raw.clone(), undistorted;
    cv::undistort(raw, undistorted, c.camera.CameraMatrix(), c.camera.DistortionCoefficients());
    if (v < c.image_points.size() && c.HasViews()) {
      for (const auto& p : c.image_points[v])
        cv::circle(marked, p, 4, {0, 200, 0}, 1, cv::LINE_AA);
      for (const auto& p : c.Reproject(v))
        cv::drawMarker(marked, p, {0, 0, 255}, cv::MARKER_CROSS, 7, 1, cv::LINE_AA);
    }
    for (cv::Mat* m : {&marked, &undistorted})
      cv::putText(*m, m == &marked ? "raw (o detected, + reprojected)" : "undistorted", {8, 22},
                  cv::FONT_HERSHEY_SIMPLEX, 0.6, {0, 255, 255}, 2, cv::LINE_AA);
    cv::Mat both;
    cv::hconcat(marked, undistorted, both);
    const double f = 2.0 * o.image_width_px / both.cols;
    if (f < 1.0)
      cv::resize(both, both, {}, f, f, cv::INTER_AREA);
    std::vector<unsigned char> png;
    cv::imencode(".png", both, png);
    html += "<img alt=\"" + XmlEscape(ViewName(c, v)) + "\" src=\"data:image/png;base64," +
            Base64Encode(png) + "\"/>\n";
    *any = true;
    ++shown;
  }
  return html;
}

std::string CameraTable(const IntrinsicCalibration& c) {
  const PinholeCamera& k = c.camera;
  const LensDistortion& d = k.distortion;
  std::ostringstream s;
  s << "<table><tr><th>image size</th><td>" << k.width << " x " << k.height << " px</td></tr>"
    << "<tr><th>focal length f<sub>x</sub>, f<sub>y</sub></th><td>" << Fmt(3, k.fx) << ", " << Fmt(3, k.fy)
    << " px</td></tr>"
    << "<tr><th>principal point c<sub>x</sub>, c<sub>y</sub></th><td>" << Fmt(3, k.cx) << ", " << Fmt(3, k.cy)
    << " px</td></tr>"
    << "<tr><th>radial k<sub>1</sub>, k<sub>2</sub>, k<sub>3</sub></th><td>" << Fmt(5, d.k1) << ", "
    << Fmt(5, d.k2) << ", " << Fmt(5, d.k3) << "</td></tr>"
    << "<tr><th>tangential p<sub>1</sub>, p<sub>2</sub></th><td>" << Fmt(6, d.p1) << ", " << Fmt(6, d.p2)
    << "</td></tr>"
    << "<tr><th>views</th><td>" << c.NumViews() << "</td></tr>"
    << "<tr><th>RMS reprojection error</th><td>" << Fmt(4, c.rms_px) << " px</td></tr>"
    << "<tr><th>board</th><td>" << c.board.ToString() << ", square " << Fmt(-1, c.board.square_size)
    << " units</td></tr></table>\n";
  return s.str();
}

std::string CameraSection(const IntrinsicCalibration& c, const std::string& prefix,
                          const std::string& heading, const ReportOptions& o) {
  std::string html = "<h2>" + XmlEscape(heading) + "</h2>\n" + CameraTable(c);
  if (c.HasViews()) {
    const Residuals r = ComputeResiduals(c);
    html += Figure(prefix + "errors_per_view", PerViewBars(c),
                   "RMS distance between detected and reprojected corners, per image; the dashed line is the "
                   "RMS over all.");
    html += "<div class=\"row\">";
    html += Figure(prefix + "error_scatter", ErrorScatter(c, r),
                   "Residual of every corner; a round cloud centred on 0 means no systematic error left.");
    html += Figure(prefix + "error_quiver", ErrorQuiver(c, r),
                   "Residuals drawn at the corners, magnified; aligned arrows in one region point to a model "
                   "error there.");
    html += "</div>\n";
  } else {
    html += "<p>The calibration file holds no per-view corners or poses: per-view plots are left out.</p>\n";
  }
  html += "<div class=\"row\">";
  html +=
      Figure(prefix + "distortion_vectors", DistortionVectors(c.camera),
             "Where the lens moves each ideal (pinhole) pixel: radial and tangential distortion together.");
  html += Figure(prefix + "distortion_grid", DistortionGrid(c.camera),
                 "A straight grid (dashed) and its image through the lens (solid).");
  html += "</div>\n";
  bool any = false;
  const std::string images = UndistortedImages(c, o, &any);
  if (any)
    html +=
        Figure(prefix + "undistorted", images,
               "Raw images (left, detected corners o and reprojected +) beside their undistorted versions.");
  else if (!images.empty())
    html += images;
  if (c.HasViews()) {
    std::vector<BoardView3dCamera> cams{{Rigid3d::Identity(), c.camera, "camera"}};
    std::vector<Rigid3d> boards = c.cam_from_board;
    html += Figure(
        prefix + "board_poses_3d", RenderBoardPoses3d(cams, boards, c.board),
        "Board poses relative to the camera (camera frame: x right, y down, z along the optical axis).");
  }
  return html;
}

std::string Page(const std::string& title, const std::string& body) {
  return "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>" + XmlEscape(title) +
         "</"
         "title>\n<style>body{font-family:sans-serif;margin:24px;max-width:1400px}figure{display:inline-"
         "block;"
         "vertical-align:top;margin:8px;border:1px solid "
         "#ddd;padding:6px}figcaption{font-size:13px;color:#444;"
         "max-width:640px}table{border-collapse:collapse}th,td{border:1px solid #ccc;padding:3px "
         "8px;text-align:left}"
         "img{max-width:100%}.missing{color:#b00}</style></head><body>\n<h1>" +
         XmlEscape(title) + "</h1>\n" + body + "</body></html>\n";
}

} // namespace

std::string MakeIntrinsicsReportHtml(const IntrinsicCalibration& c, const ReportOptions& o) {
  o.Check();
  return Page(o.title, CameraSection(c, "", "Camera", o));
}

std::string MakeStereoReportHtml(const StereoCalibration& c, const ReportOptions& o) {
  o.Check();
  std::string body = "<h2>Stereo pair</h2>\n<table>";
  const Eigen::Vector3d t = c.right_from_left.translation();
  const double angle = Eigen::AngleAxisd(c.right_from_left.linear()).angle();
  body += "<tr><th>baseline |T|</th><td>" + Fmt(4, t.norm()) + " units</td></tr>";
  body += "<tr><th>T (right from left)</th><td>" + Fmt(4, t.x()) + ", " + Fmt(4, t.y()) + ", " +
          Fmt(4, t.z()) + "</td></tr>";
  body += "<tr><th>rotation angle</th><td>" + Fmt(3, angle * 180.0 / 3.14159265358979323846) + "°</td></tr>";
  body += "<tr><th>stereo RMS reprojection error</th><td>" + Fmt(4, c.rms_px) + " px</td></tr></table>\n";
  if (!c.per_view_rms_px.empty()) {
    SvgPlot plot(760, 340);
    plot.Title("Stereo reprojection error per pair").XLabel("pair").YLabel("RMS reprojection error (px)");
    std::vector<std::string> names;
    for (size_t i = 0; i < c.per_view_rms_px.size(); ++i)
      names.push_back(ViewName(c.left, i));
    plot.Bars(names, c.per_view_rms_px, PaletteColor(0), "mean of left and right");
    plot.HorizontalLine(c.rms_px, PaletteColor(3), "stereo RMS " + Fmt(3, c.rms_px) + " px");
    body += Figure("stereo_errors_per_pair", plot.Render(), "Stereo RMS per image pair (left view named).");
  }
  if (c.left.HasViews()) {
    std::vector<BoardView3dCamera> cams{{Rigid3d::Identity(), c.left.camera, "left camera"},
                                        {c.right_from_left.inverse(), c.right.camera, "right camera"}};
    body += Figure("stereo_poses_3d", RenderBoardPoses3d(cams, c.left.cam_from_board, c.left.board),
                   "Both cameras and the board poses in the left camera's frame.");
  }
  body += CameraSection(c.left, "left_", "Left camera", o);
  body += CameraSection(c.right, "right_", "Right camera", o);
  return Page(o.title, body);
}

void WriteCalibrationReport(const fs::path& calibration_file, const fs::path& html_file,
                            const ReportOptions& o) {
  o.Check();
  const std::string html = IsStereoCalibrationFile(calibration_file)
                               ? MakeStereoReportHtml(LoadStereo(calibration_file), o)
                               : MakeIntrinsicsReportHtml(LoadIntrinsics(calibration_file), o);
  AtomicWriteText(html_file, html);
}

} // namespace ptzmr::calib
