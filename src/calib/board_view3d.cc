#include "ptzmr/calib/board_view3d.h"

#include "ptzmr/calib/svg_plot.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

namespace ptzmr::calib {

namespace {

struct Polygon {
  std::vector<Eigen::Vector3d> points; // world
  std::string fill, stroke, label;
  double fill_opacity = 0.3;
  bool closed = true;
};

std::string Num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", v);
  return buf;
}

} // namespace

std::string RenderBoardPoses3d(const std::vector<BoardView3dCamera>& cameras,
                               const std::vector<Rigid3d>& boards, const ChessboardSpec& board, int width_px,
                               int height_px) {
  std::vector<Polygon> polys;
  const double sq = board.square_size;
  const double x0 = -sq, x1 = board.cols * sq, y0 = -sq, y1 = board.rows * sq;
  for (size_t i = 0; i < boards.size(); ++i) {
    const Rigid3d& t = boards[i];
    polys.push_back({{t * Eigen::Vector3d(x0, y0, 0), t * Eigen::Vector3d(x1, y0, 0),
                      t * Eigen::Vector3d(x1, y1, 0), t * Eigen::Vector3d(x0, y1, 0)},
                     PaletteColor(i),
                     PaletteColor(i),
                     std::to_string(i + 1)});
  }
  // Scene size: from the boards' distance.
  double scene = 0.0;
  for (const Rigid3d& t : boards)
    scene = std::max(scene, t.translation().norm());
  for (const auto& c : cameras)
    scene = std::max(scene, c.world_from_cam.translation().norm());
  if (!(scene > 0.0))
    scene = 1.0;
  const double frustum_depth = 0.18 * scene;
  for (size_t k = 0; k < cameras.size(); ++k) {
    const auto& c = cameras[k];
    const double hw = 0.5 * c.camera.width / c.camera.fx * frustum_depth,
                 hh = 0.5 * c.camera.height / c.camera.fy * frustum_depth;
    const Rigid3d& t = c.world_from_cam;
    const Eigen::Vector3d o = t.translation();
    const Eigen::Vector3d q[4] = {
        t * Eigen::Vector3d(-hw, -hh, frustum_depth), t * Eigen::Vector3d(hw, -hh, frustum_depth),
        t * Eigen::Vector3d(hw, hh, frustum_depth), t * Eigen::Vector3d(-hw, hh, frustum_depth)};
    const std::string color = k == 0 ? "#222222" : "#aa3300";
    for (int i = 0; i < 4; ++i)
      polys.push_back({{o, q[i], q[(i + 1) % 4]}, color, color, "", 0.08});
    polys.push_back({{q[0], q[1], q[2], q[3]}, color, color, "", 0.15});
  }

  // View: turn the world about y (azimuth) and x (elevation); screen x right, screen y down = world y.
  const Eigen::Matrix3d view = RotationX(DegToRad(25.0)) * RotationY(DegToRad(55.0));
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  size_t count = 0;
  for (const auto& p : polys)
    for (const auto& v : p.points)
      centre += v, ++count;
  centre /= static_cast<double>(std::max<size_t>(count, 1));
  double lo_x = std::numeric_limits<double>::infinity(), hi_x = -lo_x, lo_y = lo_x, hi_y = -lo_x;
  for (const auto& p : polys)
    for (const auto& v : p.points) {
      const Eigen::Vector3d s = view * (v - centre);
      lo_x = std::min(lo_x, s.x()), hi_x = std::max(hi_x, s.x()), lo_y = std::min(lo_y, s.y()),
      hi_y = std::max(hi_y, s.y());
    }
  const double margin = 40, top = 36;
  const double scale = std::min((width_px - 2 * margin - 150) / std::max(hi_x - lo_x, 1e-9),
                                (height_px - top - margin - 30) / std::max(hi_y - lo_y, 1e-9));
  const auto screen = [&](const Eigen::Vector3d& v) {
    const Eigen::Vector3d s = view * (v - centre);
    return Eigen::Vector3d(margin + (s.x() - lo_x) * scale, top + 10 + (s.y() - lo_y) * scale, s.z());
  };
  // Painter's order: far (large view z) first.
  std::vector<std::pair<double, size_t>> order;
  for (size_t i = 0; i < polys.size(); ++i) {
    double z = 0.0;
    for (const auto& v : polys[i].points)
      z += screen(v).z();
    order.emplace_back(-z / static_cast<double>(polys[i].points.size()), i);
  }
  std::sort(order.begin(), order.end());

  std::ostringstream s;
  s << "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"" << width_px << "\" height=\"" << height_px
    << "\" viewBox=\"0 0 " << width_px << " " << height_px
    << "\" font-family=\"sans-serif\" font-size=\"12\">\n";
  s << "<rect width=\"" << width_px << "\" height=\"" << height_px << "\" fill=\"white\"/>\n";
  s << "<text x=\"" << width_px / 2
    << "\" y=\"22\" text-anchor=\"middle\" font-size=\"15\" font-weight=\"bold\">Board poses "
    << "relative to the camera" << (cameras.size() > 1 ? "s" : "") << " (3D view)</text>\n";
  for (const auto& [z, i] : order) {
    const Polygon& p = polys[i];
    s << "<polygon points=\"";
    Eigen::Vector2d mid = Eigen::Vector2d::Zero();
    for (const auto& v : p.points) {
      const Eigen::Vector3d q = screen(v);
      s << Num(q.x()) << "," << Num(q.y()) << " ";
      mid += q.head<2>();
    }
    mid /= static_cast<double>(p.points.size());
    s << "\" fill=\"" << p.fill << "\" fill-opacity=\"" << p.fill_opacity << "\" stroke=\"" << p.stroke
      << "\" stroke-width=\"1.2\"/>\n";
    if (!p.label.empty())
      s << "<text x=\"" << Num(mid.x()) << "\" y=\"" << Num(mid.y() + 4)
        << "\" text-anchor=\"middle\" font-size=\"11\" fill=\"" << p.stroke << "\">" << p.label
        << "</text>\n";
  }
  // Axes of the first camera's frame.
  const double axis = 0.3 * scene;
  const Eigen::Vector3d o = screen(Eigen::Vector3d::Zero());
  const char* names[3] = {"x", "y (down)", "z (optical axis)"};
  const char* colors[3] = {"#d62728", "#2ca02c", "#1f77b4"};
  s << "<defs>";
  for (int a = 0; a < 3; ++a)
    s << "<marker id=\"ax" << a
      << "\" markerWidth=\"8\" markerHeight=\"6\" refX=\"7\" refY=\"3\" orient=\"auto\"><path d=\"M0,0 L8,3 "
         "L0,6 z\" fill=\""
      << colors[a] << "\"/></marker>";
  s << "</defs>\n";
  for (int a = 0; a < 3; ++a) {
    const Eigen::Vector3d e = screen(axis * Eigen::Vector3d::Unit(a));
    s << "<line x1=\"" << Num(o.x()) << "\" y1=\"" << Num(o.y()) << "\" x2=\"" << Num(e.x()) << "\" y2=\""
      << Num(e.y()) << "\" stroke=\"" << colors[a] << "\" stroke-width=\"2\" marker-end=\"url(#ax" << a
      << ")\"/>\n";
    s << "<text x=\"" << Num(e.x() + 4) << "\" y=\"" << Num(e.y() - 4) << "\" fill=\"" << colors[a] << "\">"
      << names[a] << "</text>\n";
  }
  // Scale bar (a nice length in the board's units).
  const double raw = 0.25 * scene;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double bar = raw >= 5 * mag ? 5 * mag : raw >= 2 * mag ? 2 * mag : mag;
  const double bar_px = bar * scale, bx = margin, by = height_px - 18.0;
  s << "<line x1=\"" << bx << "\" y1=\"" << by << "\" x2=\"" << Num(bx + bar_px) << "\" y2=\"" << by
    << "\" stroke=\"black\" stroke-width=\"3\"/>\n<text x=\"" << Num(bx + bar_px + 8) << "\" y=\"" << by + 4
    << "\">" << bar << " units (square = " << board.square_size << ")</text>\n";
  // Legend.
  const double lx = width_px - 170.0, ly = 40.0;
  const size_t rows = cameras.size() + 1;
  s << "<rect x=\"" << lx << "\" y=\"" << ly << "\" width=\"160\" height=\"" << 10 + 17 * rows
    << "\" fill=\"white\" stroke=\"#888888\"/>\n";
  for (size_t k = 0; k < cameras.size(); ++k) {
    const double y = ly + 18 + 17.0 * static_cast<double>(k);
    s << "<rect x=\"" << lx + 8 << "\" y=\"" << y - 9 << "\" width=\"14\" height=\"10\" fill=\""
      << (k == 0 ? "#222222" : "#aa3300") << "\" fill-opacity=\"0.4\"/><text x=\"" << lx + 28 << "\" y=\""
      << y << "\">" << XmlEscape(cameras[k].name) << " frustum</text>\n";
  }
  const double y = ly + 18 + 17.0 * static_cast<double>(cameras.size());
  s << "<rect x=\"" << lx + 8 << "\" y=\"" << y - 9 << "\" width=\"14\" height=\"10\" fill=\""
    << PaletteColor(0) << "\" fill-opacity=\"0.4\"/><text x=\"" << lx + 28 << "\" y=\"" << y << "\">board n ("
    << boards.size() << " views)</text>\n";
  s << "</svg>\n";
  return s.str();
}

} // namespace ptzmr::calib
