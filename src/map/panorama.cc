#include "ptzmr/map/panorama.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"
#include "ptzmr/util/progress.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>
#include <opencv2/stitching/detail/blenders.hpp>
#include <opencv2/stitching/detail/seam_finders.hpp>
#include <string>

namespace ptzmr {
namespace {

// The canvas: the covered rows and columns of the full panorama. Canvas pixel (x, y) at full scale
// is panorama column x + col0 (modulo the width) and row y + row0. Where the views cover all 360°,
// the canvas repeats `margin` columns at both ends, so that seams and blending see across the wrap;
// only columns [margin, width − margin) are kept.
struct Canvas {
  int pano_width = 0;
  int pano_height = 0;
  int col0 = 0;
  int row0 = 0;
  int width = 0;
  int height = 0;
  int margin = 0;
};

// A view's part of the canvas (a view across the canvas edge has two).
struct Piece {
  int view = 0;
  cv::Rect roi; // full-scale canvas pixels
};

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

int Mod(long a, int n) {
  return static_cast<int>(((a % n) + n) % n);
}

// Warps image onto the canvas rectangle `rect` of the canvas at `scale` (rect in scaled pixels):
// scaled pixel (u, v) is full-scale canvas position ((u + 0.5) / scale − 0.5, …). The exact camera
// model per pixel, then cv::remap. mask: 255 where the ray falls inside the image.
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

// One gain per view: least squares on the mean intensities Ī_ij of view i where it overlaps view j,
//   Σ_ij N_ij ((g_i Ī_ij − g_j Ī_ji)² / σ_N² + (1 − g_i)² / σ_g²),  σ_N = 10, σ_g = 1
// (Brown & Lowe 2007, §6, as OpenCV's GainCompensator, with a weaker prior σ_g, see below).
std::vector<double> SolveGains(const std::vector<std::vector<double>>& count,
                               const std::vector<std::vector<double>>& mean) {
  const int n = static_cast<int>(count.size());
  // σ_g = 1 rather than the paper's 0.1: at mean intensity ~100 a prior of 0.1 weighs as much as the data
  // and leaves ~10 % of a 1.25x exposure step visible; the prior only has to fix the overall level.
  constexpr double kSigmaN = 10.0, kSigmaG = 1.0;
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd b = Eigen::VectorXd::Zero(n);
  for (int i = 0; i < n; ++i) {
    a(i, i) += 1e-9; // views without overlaps keep gain 1
    b(i) += 1e-9;
    for (int j = 0; j < n; ++j) {
      if (i == j)
        continue;
      const double nij = count[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      if (nij <= 0.0)
        continue;
      const double iij = mean[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)];
      const double iji = mean[static_cast<std::size_t>(j)][static_cast<std::size_t>(i)];
      // ∂/∂g_i of the (i, j) and (j, i) terms.
      a(i, i) += 2.0 * nij * (iij * iij / (kSigmaN * kSigmaN)) + nij / (kSigmaG * kSigmaG);
      a(i, j) -= 2.0 * nij * iij * iji / (kSigmaN * kSigmaN);
      b(i) += nij / (kSigmaG * kSigmaG);
    }
  }
  const Eigen::VectorXd g = a.ldlt().solve(b);
  std::vector<double> gains(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i)
    gains[static_cast<std::size_t>(i)] = std::isfinite(g(i)) && g(i) > 0.0 ? g(i) : 1.0;
  return gains;
}

// The pixels each piece may take in the seam search: its warp mask without its doubtful pixels
// (consensus.h) where a piece of another view saw the ray with confidence, so that seams go around
// what a view's frames could not agree on when another view has it clean (ghost removal by seam
// placement, as Uyttendaele et al. 2001 and enblend's masks do).
std::vector<cv::Mat> SeamDomains(const std::vector<Piece>& pieces, const std::vector<cv::Rect>& rects,
                                 const std::vector<cv::Mat>& masks, const std::vector<cv::Mat>& doubtful) {
  std::vector<cv::Mat> domains(pieces.size());
  for (std::size_t p = 0; p < pieces.size(); ++p)
    domains[p] = masks[p].clone();
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    if (doubtful[p].empty())
      continue;
    for (int y = 0; y < rects[p].height; ++y) {
      const std::uint8_t* d = doubtful[p].ptr<std::uint8_t>(y);
      std::uint8_t* m = domains[p].ptr<std::uint8_t>(y);
      for (int x = 0; x < rects[p].width; ++x) {
        if (d[x] == 0 || m[x] == 0)
          continue;
        const cv::Point at = rects[p].tl() + cv::Point(x, y);
        for (std::size_t q = 0; q < pieces.size(); ++q) {
          if (pieces[q].view == pieces[p].view || !rects[q].contains(at))
            continue;
          const cv::Point local = at - rects[q].tl();
          if (masks[q].at<std::uint8_t>(local) != 0 &&
              (doubtful[q].empty() || doubtful[q].at<std::uint8_t>(local) == 0)) {
            m[x] = 0;
            break;
          }
        }
      }
    }
  }
  return domains;
}

// Replaces the pixels of `image` (CV_8UC3) outside `mask` by a smooth continuation of those inside
// (push-pull: masked means up a pyramid, then filled back down). Multi-band blending reads pixels
// outside a view's mask through its Laplacian pyramid, so an occluder just outside the seam would
// leak into the coarse bands; with the fill it cannot (what enblend does with its masks).
void FillOutsideMask(const cv::Mat& mask, cv::Mat* image) {
  if (cv::countNonZero(mask) == 0 || cv::countNonZero(mask) == static_cast<int>(mask.total()))
    return;
  std::vector<cv::Mat> colour(1), weight(1);
  mask.convertTo(weight[0], CV_32F, 1.0 / 255.0);
  image->convertTo(colour[0], CV_32FC3);
  cv::Mat w3;
  cv::cvtColor(weight[0], w3, cv::COLOR_GRAY2BGR);
  colour[0] = colour[0].mul(w3);
  while (colour.back().cols > 1 && colour.back().rows > 1 && colour.size() < 12) {
    cv::Mat c, w;
    cv::pyrDown(colour.back(), c);
    cv::pyrDown(weight.back(), w);
    colour.push_back(c);
    weight.push_back(w);
  }
  // Normalised colour at the coarsest level, then each finer level keeps its own where it has weight.
  const auto normalise = [](const cv::Mat& c, const cv::Mat& w) {
    cv::Mat w3n, out;
    cv::cvtColor(cv::max(w, 1e-6), w3n, cv::COLOR_GRAY2BGR);
    cv::divide(c, w3n, out);
    return out;
  };
  cv::Mat filled = normalise(colour.back(), weight.back());
  for (int level = static_cast<int>(colour.size()) - 2; level >= 0; --level) {
    const std::size_t l = static_cast<std::size_t>(level);
    cv::Mat up;
    cv::pyrUp(filled, up, colour[l].size());
    const cv::Mat own = normalise(colour[l], weight[l]);
    cv::Mat alpha, alpha3;
    cv::min(weight[l] * 4.0, 1.0, alpha); // trust the level's own mean where it has enough weight
    cv::cvtColor(alpha, alpha3, cv::COLOR_GRAY2BGR);
    cv::Mat one_minus;
    cv::subtract(cv::Scalar::all(1.0), alpha3, one_minus);
    filled = own.mul(alpha3) + up.mul(one_minus);
  }
  cv::Mat filled8;
  filled.convertTo(filled8, CV_8UC3);
  filled8.copyTo(*image, mask == 0);
}

cv::Mat ToBgr(const cv::Mat& image) {
  if (image.type() == CV_8UC3)
    return image;
  cv::Mat out;
  if (image.type() == CV_8UC1)
    cv::cvtColor(image, out, cv::COLOR_GRAY2BGR);
  if (image.type() == CV_8UC4)
    cv::cvtColor(image, out, cv::COLOR_BGRA2BGR);
  return out;
}

} // namespace

void PanoramaOptions::Check() const {
  Require(max_width >= 0, "panorama: max_width must be ≥ 0");
  Require(width >= 0 && width % 2 == 0, "panorama: width must be 0 (automatic) or even");
  Require(std::isfinite(blend_strength) && blend_strength >= 0.0 && blend_strength <= 100.0,
          "panorama: blend_strength must be in [0, 100]");
  Require(std::isfinite(seam_megapix) && seam_megapix > 0.0, "panorama: seam_megapix must be > 0");
  Require(interpolation == cv::INTER_NEAREST || interpolation == cv::INTER_LINEAR ||
              interpolation == cv::INTER_CUBIC || interpolation == cv::INTER_LANCZOS4,
          "panorama: interpolation must be nearest, linear, cubic or Lanczos");
}

PanoramaReport ComposePanorama(const std::vector<cv::Mat>& images, const std::vector<PtzPose>& poses,
                               const CameraIntrinsics& intr, const PanoramaOptions& options,
                               const std::vector<cv::Mat>& doubtful) {
  options.Check();
  Require(!images.empty(), "panorama: no views");
  Require(images.size() == poses.size(), "panorama: " + std::to_string(images.size()) + " images but " +
                                             std::to_string(poses.size()) + " poses");
  Require(doubtful.empty() || doubtful.size() == images.size(),
          "panorama: " + std::to_string(doubtful.size()) + " doubtful masks for " +
              std::to_string(images.size()) + " images");
  for (std::size_t i = 0; i < doubtful.size(); ++i) {
    Require(doubtful[i].empty() || (doubtful[i].type() == CV_8UC1 && doubtful[i].cols == intr.width &&
                                    doubtful[i].rows == intr.height),
            "panorama: doubtful mask " + std::to_string(i) + " must be 8-bit, of the camera's size");
  }
  Require(intr.width > 0 && intr.height > 0, "panorama: intrinsics without an image size");
  const int n = static_cast<int>(images.size());
  std::vector<cv::Mat> bgr(images.size());
  double max_focal = 0.0;
  for (int i = 0; i < n; ++i) {
    const cv::Mat& im = images[static_cast<std::size_t>(i)];
    Require(im.cols == intr.width && im.rows == intr.height,
            "panorama: view " + std::to_string(i) + " is " + std::to_string(im.cols) + "x" +
                std::to_string(im.rows) + ", the camera " + std::to_string(intr.width) + "x" +
                std::to_string(intr.height));
    Require(im.type() == CV_8UC1 || im.type() == CV_8UC3 || im.type() == CV_8UC4,
            "panorama: view " + std::to_string(i) + " must be 8-bit grey, BGR or BGRA");
    const PtzPose& p = poses[static_cast<std::size_t>(i)];
    Require(std::isfinite(p.pan_rad) && std::isfinite(p.tilt_rad) && std::isfinite(p.focal_px) &&
                p.focal_px > 0.0,
            "panorama: view " + std::to_string(i) + " has an invalid pose");
    bgr[static_cast<std::size_t>(i)] = ToBgr(im);
    max_focal = std::max(max_focal, p.focal_px);
  }
  PanoramaReport report;
  int pano_w = options.width;
  if (pano_w == 0) {
    pano_w = 2 * static_cast<int>(std::lround(kPi * max_focal));
    if (options.max_width > 0)
      pano_w = std::min(pano_w, options.max_width - options.max_width % 2);
  }
  pano_w = std::max(pano_w, 4);
  const int pano_h = pano_w / 2;
  report.px_per_rad = pano_w / (2.0 * kPi);
  Progress progress("panorama", static_cast<std::size_t>(3 * n + 2), options.quiet);

  // Footprints and the canvas: rows covered, columns from the end of the largest pan gap.
  std::vector<Footprint> fps(images.size());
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
    const double blend0 =
        std::sqrt(static_cast<double>(pano_w) * canvas.height) * options.blend_strength / 100.0;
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
  progress.Advance();

  // Low resolution: warps for gains and seams.
  const double scale =
      std::min(1.0, std::sqrt(options.seam_megapix * 1e6 / (static_cast<double>(intr.width) * intr.height)));
  std::vector<cv::Rect> low_rects(pieces.size());
  std::vector<cv::Mat> low_images(pieces.size()), low_masks(pieces.size()), low_doubtful(pieces.size());
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    const cv::Rect& r = pieces[p].roi;
    const int x0 = static_cast<int>(std::floor(r.x * scale));
    const int y0 = static_cast<int>(std::floor(r.y * scale));
    const int x1 = std::max(x0 + 1, static_cast<int>(std::ceil((r.x + r.width) * scale)));
    const int y1 = std::max(y0 + 1, static_cast<int>(std::ceil((r.y + r.height) * scale)));
    low_rects[p] = cv::Rect(x0, y0, x1 - x0, y1 - y0);
    const int v = pieces[p].view;
    WarpToCanvas(bgr[static_cast<std::size_t>(v)], poses[static_cast<std::size_t>(v)], intr, canvas,
                 low_rects[p], scale, cv::INTER_LINEAR, &low_images[p], &low_masks[p]);
    if (!doubtful.empty() && !doubtful[static_cast<std::size_t>(v)].empty()) {
      // Linear: a low-resolution pixel touching a doubtful one is doubtful.
      cv::Mat unused;
      WarpToCanvas(doubtful[static_cast<std::size_t>(v)], poses[static_cast<std::size_t>(v)], intr, canvas,
                   low_rects[p], scale, cv::INTER_LINEAR, &low_doubtful[p], &unused);
      low_doubtful[p] = low_doubtful[p] > 0;
    }
    progress.Advance();
  }
  // Gains from the overlaps of pieces of different views.
  report.gains.assign(images.size(), 1.0);
  if (options.gain_compensation && n > 1) {
    std::vector<std::vector<double>> count(images.size(), std::vector<double>(images.size(), 0.0));
    std::vector<std::vector<double>> sum(count);
    for (std::size_t p = 0; p < pieces.size(); ++p) {
      for (std::size_t q = 0; q < pieces.size(); ++q) {
        const int i = pieces[p].view, j = pieces[q].view;
        if (i == j)
          continue;
        const cv::Rect overlap = low_rects[p] & low_rects[q];
        if (overlap.empty())
          continue;
        const cv::Rect rp = overlap - low_rects[p].tl(), rq = overlap - low_rects[q].tl();
        for (int y = 0; y < overlap.height; ++y) {
          const cv::Vec3b* ip = low_images[p].ptr<cv::Vec3b>(rp.y + y) + rp.x;
          const std::uint8_t* mp = low_masks[p].ptr<std::uint8_t>(rp.y + y) + rp.x;
          const std::uint8_t* mq = low_masks[q].ptr<std::uint8_t>(rq.y + y) + rq.x;
          for (int x = 0; x < overlap.width; ++x) {
            if (mp[x] == 0 || mq[x] == 0)
              continue;
            count[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] += 1.0;
            sum[static_cast<std::size_t>(i)][static_cast<std::size_t>(j)] +=
                (ip[x][0] + ip[x][1] + ip[x][2]) / 3.0;
          }
        }
      }
    }
    std::vector<std::vector<double>> mean(count);
    for (std::size_t i = 0; i < count.size(); ++i) {
      for (std::size_t j = 0; j < count.size(); ++j)
        mean[i][j] = count[i][j] > 0.0 ? sum[i][j] / count[i][j] : 0.0;
    }
    report.gains = SolveGains(count, mean);
  }
  // Seams on the gain-compensated low-resolution warps.
  std::vector<cv::UMat> seam_masks(pieces.size());
  const std::vector<cv::Mat> domains = SeamDomains(pieces, low_rects, low_masks, low_doubtful);
  for (std::size_t p = 0; p < pieces.size(); ++p)
    domains[p].copyTo(seam_masks[p]);
  if (options.seams != PanoramaOptions::Seams::kNone && pieces.size() > 1) {
    std::vector<cv::UMat> sources(pieces.size());
    std::vector<cv::Point> corners(pieces.size());
    for (std::size_t p = 0; p < pieces.size(); ++p) {
      low_images[p].convertTo(sources[p], CV_32F, report.gains[static_cast<std::size_t>(pieces[p].view)]);
      corners[p] = low_rects[p].tl();
    }
    if (options.seams == PanoramaOptions::Seams::kGraphCut) {
      cv::detail::GraphCutSeamFinder finder(cv::detail::GraphCutSeamFinderBase::COST_COLOR_GRAD);
      finder.find(sources, corners, seam_masks);
    } else {
      cv::detail::VoronoiSeamFinder finder;
      finder.find(sources, corners, seam_masks);
    }
  }
  progress.Advance();

  // Full resolution: warp, gain, seam mask, blend, one view at a time.
  const cv::Rect canvas_rect(0, 0, canvas.width, canvas.height);
  const double blend_width =
      std::sqrt(static_cast<double>(canvas.width) * canvas.height) * options.blend_strength / 100.0;
  cv::Ptr<cv::detail::Blender> blender;
  if (blend_width < 1.0) {
    blender = cv::detail::Blender::createDefault(cv::detail::Blender::NO);
  } else if (options.blend == PanoramaOptions::Blend::kMultiBand) {
    const int bands = std::max(1, static_cast<int>(std::ceil(std::log(blend_width) / std::log(2.0))) - 1);
    blender = cv::makePtr<cv::detail::MultiBandBlender>(false, bands);
  } else {
    blender = cv::makePtr<cv::detail::FeatherBlender>(static_cast<float>(1.0 / blend_width));
  }
  blender->prepare(canvas_rect);
  std::vector<bool> used(images.size(), false);
  for (std::size_t p = 0; p < pieces.size(); ++p) {
    const int v = pieces[p].view;
    cv::Mat warped, mask;
    WarpToCanvas(bgr[static_cast<std::size_t>(v)], poses[static_cast<std::size_t>(v)], intr, canvas,
                 pieces[p].roi, 1.0, options.interpolation, &warped, &mask);
    if (report.gains[static_cast<std::size_t>(v)] != 1.0)
      warped.convertTo(warped, CV_8UC3, report.gains[static_cast<std::size_t>(v)]);
    // The low-resolution seam mask, dilated by a low-resolution pixel (so no seen pixel is lost to
    // the coarser grid) and looked up per full-resolution pixel.
    cv::Mat seam, dilated;
    seam_masks[p].copyTo(seam);
    cv::dilate(seam, dilated, cv::Mat());
    const cv::Rect& r = pieces[p].roi;
    const cv::Rect& lr = low_rects[p];
    for (int y = 0; y < r.height; ++y) {
      const int ly =
          std::clamp(static_cast<int>(std::floor((r.y + y + 0.5) * scale)) - lr.y, 0, lr.height - 1);
      const std::uint8_t* s = dilated.ptr<std::uint8_t>(ly);
      std::uint8_t* m = mask.ptr<std::uint8_t>(y);
      for (int x = 0; x < r.width; ++x) {
        const int lx =
            std::clamp(static_cast<int>(std::floor((r.x + x + 0.5) * scale)) - lr.x, 0, lr.width - 1);
        if (s[lx] == 0)
          m[x] = 0;
      }
    }
    if (cv::countNonZero(mask) > 0) {
      if (options.blend == PanoramaOptions::Blend::kMultiBand)
        FillOutsideMask(mask, &warped);
      used[static_cast<std::size_t>(v)] = true;
      cv::Mat warped_s;
      warped.convertTo(warped_s, CV_16SC3);
      blender->feed(warped_s, mask, r.tl());
    }
    progress.Advance();
  }
  for (int i = 0; i < n; ++i) {
    if (!used[static_cast<std::size_t>(i)])
      report.unused_views.push_back(i);
  }
  cv::Mat blended, blended_mask;
  blender->blend(blended, blended_mask);
  cv::Mat blended8;
  blended.convertTo(blended8, CV_8UC3);

  // Into the full sphere (columns modulo the width), alpha from the blend mask.
  report.panorama = cv::Mat::zeros(pano_h, pano_w, CV_8UC4);
  for (int y = 0; y < canvas.height; ++y) {
    const cv::Vec3b* src = blended8.ptr<cv::Vec3b>(y);
    const std::uint8_t* m = blended_mask.ptr<std::uint8_t>(y);
    cv::Vec4b* dst = report.panorama.ptr<cv::Vec4b>(y + canvas.row0);
    for (int x = canvas.margin; x < canvas.width - canvas.margin; ++x) {
      if (m[x] == 0)
        continue;
      const cv::Vec3b& c = src[x];
      dst[(x + canvas.col0) % pano_w] = cv::Vec4b(c[0], c[1], c[2], 255);
    }
  }
  cv::Mat alpha;
  cv::extractChannel(report.panorama, alpha, 3);
  report.covered = cv::boundingRect(alpha);
  progress.Advance();
  report.success = report.unused_views.size() < images.size();
  return report;
}

} // namespace ptzmr
