// The canvas of the panorama and the warp of a view onto it (ComposePanorama, panorama.h, steps 1-2).
// A view's footprint is its image border projected on the equirectangular panorama (CONVENTIONS §2),
// with pan wrap and poles handled; the canvas is the covered rows and the columns from the end of the
// largest pan gap (with wrap margins when the views cover 360°), as OpenCV's stitching_detailed works
// on the union of the warped ROIs (cv::detail::resultRoi). The warp is the exact camera model per
// pixel (ProjectRayInMount with the lens distortion) and cv::remap, like cv::detail::RotationWarper.
#include "panorama_internal.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace ptzmr::panorama_detail {
namespace {

// Columns (unwrapped, panorama pixels) and rows a view can touch: its border projected on the
// panorama (tilt and pan have no extrema inside a region without a pole), or whole rows to the pole
// when the image contains one.
struct Footprint {
  double col_min = 0.0, col_max = 0.0; // unwrapped around the view's centre column
  int row_min = 0, row_max = 0;        // inclusive
  bool full_width = false;
  bool valid = false;
};

Footprint ViewFootprint(const PtzPose& pose, const CameraIntrinsics& intr, int pano_w, int pano_h) {
  constexpr int kSamples = 64;
  constexpr double kMarginPx = 4.0;
  const double centre_pan = RayAnglesFromDirection(MountFromCam(pose.pan_rad, pose.tilt_rad).col(2)).pan_rad;
  Footprint fp;
  double tilt_min = 10.0, tilt_max = -10.0, du_min = 10.0, du_max = -10.0;
  const double x0 = -0.5, x1 = intr.width - 0.5, y0 = -0.5, y1 = intr.height - 0.5;
  for (int side = 0; side < 4; ++side) {
    for (int k = 0; k <= kSamples; ++k) {
      const double s = static_cast<double>(k) / kSamples;
      const Eigen::Vector2d p = side == 0   ? Eigen::Vector2d(x0 + s * (x1 - x0), y0)
                                : side == 1 ? Eigen::Vector2d(x0 + s * (x1 - x0), y1)
                                : side == 2 ? Eigen::Vector2d(x0, y0 + s * (y1 - y0))
                                            : Eigen::Vector2d(x1, y0 + s * (y1 - y0));
      const Eigen::Vector3d ray = PixelToRayInMount(p, pose, intr);
      if (ray.squaredNorm() == 0.0) {
        fp.full_width = true; // cannot trace the border: take whole rows
        tilt_min = -kPi / 2.0;
        tilt_max = kPi / 2.0;
        continue;
      }
      const RayAngles a = RayAnglesFromDirection(ray);
      tilt_min = std::min(tilt_min, a.tilt_rad);
      tilt_max = std::max(tilt_max, a.tilt_rad);
      const double du = WrapRad(a.pan_rad - centre_pan);
      du_min = std::min(du_min, du);
      du_max = std::max(du_max, du);
    }
  }
  const bool north = ProjectRayInMount(Eigen::Vector3d(0.0, -1.0, 0.0), pose, intr).in_image;
  const bool south = ProjectRayInMount(Eigen::Vector3d(0.0, 1.0, 0.0), pose, intr).in_image;
  if (north)
    tilt_max = kPi / 2.0;
  if (south)
    tilt_min = -kPi / 2.0;
  const double px_per_rad_col = pano_w / (2.0 * kPi);
  const double px_per_rad_row = pano_h / kPi;
  fp.row_min = std::max(0, static_cast<int>(std::floor((kPi / 2.0 - tilt_max) * px_per_rad_row - kMarginPx)));
  fp.row_max =
      std::min(pano_h - 1, static_cast<int>(std::ceil((kPi / 2.0 - tilt_min) * px_per_rad_row + kMarginPx)));
  const double centre_col = (centre_pan / (2.0 * kPi) + 0.5) * pano_w - 0.5;
  fp.col_min = centre_col + du_min * px_per_rad_col - kMarginPx;
  fp.col_max = centre_col + du_max * px_per_rad_col + kMarginPx;
  fp.full_width = fp.full_width || north || south || fp.col_max - fp.col_min >= pano_w - 1;
  fp.valid = fp.row_max >= fp.row_min;
  return fp;
}

} // namespace

int Mod(long a, int n) {
  return static_cast<int>(((a % n) + n) % n);
}

CanvasLayout LayOutCanvas(const std::vector<PtzPose>& poses, const CameraIntrinsics& intr, int pano_w,
                          double blend_strength) {
  const int n = static_cast<int>(poses.size());
  const int pano_h = pano_w / 2;
  // Footprints and the canvas: rows covered, columns from the end of the largest pan gap.
  std::vector<Footprint> fps(poses.size());
  std::vector<int> cover(static_cast<std::size_t>(pano_w) + 1, 0); // difference array over columns
  int row_min = pano_h, row_max = -1;
  for (int i = 0; i < n; ++i) {
    Footprint& fp = fps[static_cast<std::size_t>(i)];
    fp = ViewFootprint(poses[static_cast<std::size_t>(i)], intr, pano_w, pano_h);
    if (!fp.valid)
      continue;
    row_min = std::min(row_min, fp.row_min);
    row_max = std::max(row_max, fp.row_max);
    if (fp.full_width) {
      cover[0] += 1;
      cover[static_cast<std::size_t>(pano_w)] -= 1;
      continue;
    }
    const long a = static_cast<long>(std::floor(fp.col_min));
    const long len = static_cast<long>(std::ceil(fp.col_max)) - a + 1;
    const int start = Mod(a, pano_w);
    const int end = start + static_cast<int>(len);
    cover[static_cast<std::size_t>(start)] += 1;
    if (end <= pano_w) {
      cover[static_cast<std::size_t>(end)] -= 1;
    } else {
      cover[static_cast<std::size_t>(pano_w)] -= 1;
      cover[0] += 1;
      cover[static_cast<std::size_t>(end - pano_w)] -= 1;
    }
  }
  Require(row_max >= row_min, "panorama: no view lands on the panorama");
  std::vector<int> covered_count(static_cast<std::size_t>(pano_w));
  for (int c = 0, run = 0; c < pano_w; ++c)
    covered_count[static_cast<std::size_t>(c)] = run += cover[static_cast<std::size_t>(c)];
  // Largest circular run of uncovered columns; with none, start where the fewest views are cut.
  int best_gap = 0, gap_end = 0;
  for (int c = 0, run = 0; c < 2 * pano_w; ++c) {
    if (covered_count[static_cast<std::size_t>(c % pano_w)] == 0) {
      if (++run > best_gap && run <= pano_w) {
        best_gap = run;
        gap_end = (c + 1) % pano_w;
      }
    } else {
      run = 0;
    }
  }
  Canvas canvas;
  canvas.pano_width = pano_w;
  canvas.pano_height = pano_h;
  canvas.row0 = row_min;
  canvas.height = row_max - row_min + 1;
  if (best_gap > 0) {
    canvas.col0 = gap_end;
    canvas.width = pano_w - best_gap;
  } else {
    const int col0 = static_cast<int>(std::min_element(covered_count.begin(), covered_count.end()) -
                                      covered_count.begin());
    // Margins of twice the blend width (multi-band's pyramid reaches about one blend width).
    const double blend0 = std::sqrt(static_cast<double>(pano_w) * canvas.height) * blend_strength / 100.0;
    canvas.margin = std::min(pano_w / 2, static_cast<int>(std::ceil(2.0 * blend0)) + 8);
    canvas.col0 = Mod(col0 - canvas.margin, pano_w);
    canvas.width = pano_w + 2 * canvas.margin;
  }
  std::vector<Piece> pieces;
  for (int i = 0; i < n; ++i) {
    const Footprint& fp = fps[static_cast<std::size_t>(i)];
    if (!fp.valid)
      continue;
    const int y = fp.row_min - canvas.row0;
    const int h = fp.row_max - fp.row_min + 1;
    if (fp.full_width) {
      pieces.push_back({i, cv::Rect(0, y, canvas.width, h)});
      continue;
    }
    const long a = static_cast<long>(std::floor(fp.col_min));
    const int len = static_cast<int>(static_cast<long>(std::ceil(fp.col_max)) - a + 1);
    // The view's columns, and their copies one turn left and right (across the canvas edge, or in
    // the repeated margins of a 360° canvas).
    const int x = Mod(a - canvas.col0, pano_w);
    for (int turn = -1; turn <= 1; ++turn) {
      const int begin = std::max(0, x + turn * pano_w), end = std::min(canvas.width, x + turn * pano_w + len);
      if (end > begin)
        pieces.push_back({i, cv::Rect(begin, y, end - begin, h)});
    }
  }
  return {canvas, pieces};
}

cv::Rect ScaledRect(const cv::Rect& r, double scale) {
  const int x0 = static_cast<int>(std::floor(r.x * scale));
  const int y0 = static_cast<int>(std::floor(r.y * scale));
  const int x1 = std::max(x0 + 1, static_cast<int>(std::ceil((r.x + r.width) * scale)));
  const int y1 = std::max(y0 + 1, static_cast<int>(std::ceil((r.y + r.height) * scale)));
  return cv::Rect(x0, y0, x1 - x0, y1 - y0);
}

void WarpToCanvas(const cv::Mat& image, const PtzPose& pose, const CameraIntrinsics& intr,
                  const Canvas& canvas, const cv::Rect& rect, double scale, int interpolation,
                  cv::Mat* warped, cv::Mat* mask) {
  cv::Mat map_x(rect.height, rect.width, CV_32F);
  cv::Mat map_y(rect.height, rect.width, CV_32F);
  *mask = cv::Mat::zeros(rect.height, rect.width, CV_8U);
  const Eigen::Matrix3d cam_from_mount = MountFromCam(pose.pan_rad, pose.tilt_rad).transpose();
  std::vector<double> sin_pan(static_cast<std::size_t>(rect.width)), cos_pan(sin_pan.size());
  for (int u = 0; u < rect.width; ++u) {
    const double col = (rect.x + u + 0.5) / scale - 0.5 + canvas.col0;
    const double pan = ((col + 0.5) / canvas.pano_width - 0.5) * 2.0 * kPi;
    sin_pan[static_cast<std::size_t>(u)] = std::sin(pan);
    cos_pan[static_cast<std::size_t>(u)] = std::cos(pan);
  }
  const bool pinhole = intr.distortion.IsZero();
  cv::parallel_for_(cv::Range(0, rect.height), [&](const cv::Range& range) {
    for (int v = range.start; v < range.end; ++v) {
      const double row = (rect.y + v + 0.5) / scale - 0.5 + canvas.row0;
      const double tilt = (0.5 - (row + 0.5) / canvas.pano_height) * kPi;
      const double ct = std::cos(tilt), st = std::sin(tilt);
      float* mx = map_x.ptr<float>(v);
      float* my = map_y.ptr<float>(v);
      std::uint8_t* m = mask->ptr<std::uint8_t>(v);
      for (int u = 0; u < rect.width; ++u) {
        const Eigen::Vector3d ray(ct * sin_pan[static_cast<std::size_t>(u)], -st,
                                  ct * cos_pan[static_cast<std::size_t>(u)]);
        const Eigen::Vector3d c = cam_from_mount * ray;
        mx[u] = -10.0f;
        my[u] = -10.0f;
        if (!(c.z() > 1e-9))
          continue;
        Eigen::Vector2d n = c.head<2>() / c.z();
        if (!pinhole)
          n = Distort(intr.distortion, n);
        const double px = pose.focal_px * n.x() + intr.cx;
        const double py = pose.focal_px * n.y() + intr.cy;
        if (px >= -0.5 && py >= -0.5 && px < intr.width - 0.5 && py < intr.height - 0.5) {
          mx[u] = static_cast<float>(px);
          my[u] = static_cast<float>(py);
          m[u] = 255;
        }
      }
    }
  });
  cv::remap(image, *warped, map_x, map_y, interpolation, cv::BORDER_REFLECT_101);
}

} // namespace ptzmr::panorama_detail
