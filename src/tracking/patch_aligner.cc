#include "patch_aligner.h"

#include "ptzmr/util/error.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>

namespace ptzmr::tracking_internal {

void PatchAlignOptions::Check() const {
  Require(window_px >= 3 && window_px <= 101 && window_px % 2 == 1,
          "patch aligner: window_px must be odd, 3..101");
  Require(coarse_window_px == 0 ||
              (coarse_window_px >= 3 && coarse_window_px <= 101 && coarse_window_px % 2 == 1),
          "patch aligner: coarse_window_px must be 0 or odd, 3..101");
  Require(levels >= 1 && levels <= 8, "patch aligner: levels must be 1..8");
  Require(std::isfinite(window_sigma) && window_sigma >= 0.0, "patch aligner: window_sigma must be >= 0");
  Require(iterations >= 1 && iterations <= 1000, "patch aligner: iterations must be 1..1000");
  Require(std::isfinite(stop_step_px) && stop_step_px > 0.0, "patch aligner: stop_step_px must be > 0");
  Require(std::isfinite(min_eigenvalue) && min_eigenvalue >= 0.0,
          "patch aligner: min_eigenvalue must be >= 0");
}

namespace {

constexpr int kLanes = 8; // row width is padded to a multiple of this (zero weights): fixed-width sums

// Level l of a cv::buildOpticalFlowPyramid pyramid (every second entry when derivatives interleave).
int PyramidStep(const std::vector<cv::Mat>& pyramid) {
  return pyramid.size() > 1 && pyramid[1].type() != pyramid[0].type() ? 2 : 1;
}
int PyramidLevels(const std::vector<cv::Mat>& pyramid) {
  const int step = PyramidStep(pyramid);
  return (static_cast<int>(pyramid.size()) + step - 1) / step;
}

// Bilinear value of an 8-bit image at (x, y), the coordinates clamped to the image (float arithmetic).
float SampleClamped(const cv::Mat& image, double x, double y) {
  const double max_x = image.cols - 1, max_y = image.rows - 1;
  x = std::clamp(x, 0.0, max_x);
  y = std::clamp(y, 0.0, max_y);
  const int ix = std::min(static_cast<int>(x), image.cols - 2 < 0 ? 0 : image.cols - 2);
  const int iy = std::min(static_cast<int>(y), image.rows - 2 < 0 ? 0 : image.rows - 2);
  const float fx = static_cast<float>(x - ix), fy = static_cast<float>(y - iy);
  const int ix1 = std::min(ix + 1, image.cols - 1), iy1 = std::min(iy + 1, image.rows - 1);
  const std::uint8_t* r0 = image.ptr<std::uint8_t>(iy);
  const std::uint8_t* r1 = image.ptr<std::uint8_t>(iy1);
  const float top = static_cast<float>(r0[ix]) + fx * static_cast<float>(r0[ix1] - r0[ix]);
  const float bottom = static_cast<float>(r1[ix]) + fx * static_cast<float>(r1[ix1] - r1[ix]);
  return top + fy * (bottom - top);
}

// Σ a·b over the padded window with kLanes independent partial sums (fixed-width: vectorised without
// reassociating a single float sum).
double Dot(const float* a, const float* b, std::size_t n) {
  std::array<float, kLanes> acc{};
  for (std::size_t i = 0; i < n; i += kLanes)
    for (int k = 0; k < kLanes; ++k)
      acc[static_cast<std::size_t>(k)] +=
          a[i + static_cast<std::size_t>(k)] * b[i + static_cast<std::size_t>(k)];
  double s = 0;
  for (float v : acc)
    s += static_cast<double>(v);
  return s;
}

} // namespace

// Per-point work buffers (rows of width `padded`, kLanes-aligned widths).
struct PatchAlignWorkspace {
  int window = 0, half = 0, padded = 0;
  std::vector<float> weight;              // w(u), zero in the padding
  std::vector<float> anchor_weight;       // w(u) where the anchor level holds the template pixel
  std::vector<float> used;                // anchor_weight where the frame level holds it too, else 0
  double weight_total = 0;                // Σ w(u)
  std::vector<float> raw;                 // template with a one-pixel margin: (window + 2)^2
  std::vector<float> raw_inside;          // 1 where its source lies inside the anchor level, else 0
  std::vector<double> source_x, source_y; // one row's source coordinates in the anchor level
  std::vector<float> gx, gy;              // ∇T
  std::vector<float> ones;                // 1 (sums through Dot)
  std::vector<float> templ;               // T(u)
  std::vector<float> wgx, wgy;            // w ∇T
  std::vector<float> wt;                  // w T (gain and offset)
  std::vector<float> image;               // I(g + u)

  void Init(const PatchAlignOptions& o, int window_px) {
    window = window_px;
    half = window / 2;
    padded = (window + kLanes - 1) / kLanes * kLanes;
    const std::size_t n = static_cast<std::size_t>(window * padded);
    weight.assign(n, 0.0f);
    for (int j = 0; j < window; ++j)
      for (int i = 0; i < window; ++i) {
        const double dx = i - half, dy = j - half;
        weight[static_cast<std::size_t>(j * padded + i)] =
            o.window_sigma > 0.0
                ? static_cast<float>(std::exp(-(dx * dx + dy * dy) / (2.0 * o.window_sigma * o.window_sigma)))
                : 1.0f;
      }
    raw.assign(static_cast<std::size_t>((window + 2) * (window + 2)), 0.0f);
    raw_inside.assign(raw.size(), 0.0f);
    source_x.assign(static_cast<std::size_t>(window + 2), 0.0);
    source_y.assign(static_cast<std::size_t>(window + 2), 0.0);
    gx.assign(n, 0.0f);
    gy.assign(n, 0.0f);
    ones.assign(n, 1.0f);
    used.assign(n, 0.0f);
    anchor_weight.assign(n, 0.0f);
    weight_total = 0;
    for (float w : weight)
      weight_total += static_cast<double>(w);
    templ.assign(n, 0.0f);
    wgx.assign(n, 0.0f);
    wgy.assign(n, 0.0f);
    wt.assign(n, 0.0f);
    image.assign(n, 0.0f);
  }
};

namespace {

using Workspace = PatchAlignWorkspace;

// The template of one level: T(u) = A_l(Hinv_l (c_l + u)), its weighted gradients and Hessian.
struct LevelTemplate {
  double hxx = 0, hxy = 0, hyy = 0, weight_sum = 0;
  double t_sum = 0, tt_sum = 0; // Σ w T, Σ w T² (gain and offset)
  double MinEigenvalue() const {
    const double mean = 0.5 * (hxx + hyy), d = 0.5 * (hxx - hyy);
    return (mean - std::sqrt(d * d + hxy * hxy)) / weight_sum;
  }
};

// Samples the template T, its gradients (with a one-pixel margin) through frame_to_anchor about centre,
// and ws->anchor_weight: w(u) where the template's source and its gradient neighbours lie inside the
// anchor level (what lies outside is no evidence: a clamped border would bias the point). False when
// the template falls behind the anchor camera.
bool SampleTemplate(const cv::Mat& anchor_level, const cv::Matx33d& frame_to_anchor, cv::Point2d centre,
                    Workspace* ws) {
  const int n = ws->window + 2, r = ws->half + 1;
  const double max_x = anchor_level.cols - 1, max_y = anchor_level.rows - 1;
  const cv::Matx33d& m = frame_to_anchor;
  double* xs = ws->source_x.data();
  double* ys = ws->source_y.data();
  for (int j = 0; j < n; ++j) {
    // Numerator and denominator of the projective map are linear in x along the row: exact per pixel,
    // the divisions in one vectorisable loop, then the gathers.
    const double x0 = centre.x - r, y = centre.y + (j - r);
    const double px = m(0, 0) * x0 + m(0, 1) * y + m(0, 2), py = m(1, 0) * x0 + m(1, 1) * y + m(1, 2);
    const double pw = m(2, 0) * x0 + m(2, 1) * y + m(2, 2);
    if (!(pw > 1e-12) || !(pw + (n - 1) * m(2, 0) > 1e-12))
      return false; // behind the anchor camera (pw is linear along the row: its ends decide)
    for (int i = 0; i < n; ++i) {
      const double inv_w = 1.0 / (pw + i * m(2, 0));
      xs[i] = (px + i * m(0, 0)) * inv_w;
      ys[i] = (py + i * m(1, 0)) * inv_w;
    }
    float* row = &ws->raw[static_cast<std::size_t>(j * n)];
    float* inside = &ws->raw_inside[static_cast<std::size_t>(j * n)];
    for (int i = 0; i < n; ++i) {
      const double ax = xs[i], ay = ys[i];
      if (ax >= 0.0 && ay >= 0.0 && ax < max_x && ay < max_y) {
        const int ix = static_cast<int>(ax), iy = static_cast<int>(ay);
        const float fx = static_cast<float>(ax - ix), fy = static_cast<float>(ay - iy);
        const std::uint8_t* r0 = anchor_level.ptr<std::uint8_t>(iy) + ix;
        const std::uint8_t* r1 = r0 + anchor_level.step[0];
        const float top = static_cast<float>(r0[0]) + fx * static_cast<float>(r0[1] - r0[0]);
        const float bottom = static_cast<float>(r1[0]) + fx * static_cast<float>(r1[1] - r1[0]);
        row[i] = top + fy * (bottom - top);
        inside[i] = 1.0f;
      } else {
        row[i] = SampleClamped(anchor_level, ax, ay);
        inside[i] = 0.0f;
      }
    }
  }
  for (int j = 0; j < ws->window; ++j) {
    const std::size_t up_at = static_cast<std::size_t>(j * n + 1),
                      o = static_cast<std::size_t>(j * ws->padded);
    const float* up = &ws->raw[up_at];
    const float* mid = up + n;
    const float* down = mid + n;
    const float* in_up = &ws->raw_inside[up_at];
    const float* in_mid = in_up + n;
    const float* in_down = in_mid + n;
    float* templ = &ws->templ[o];
    float* gx = &ws->gx[o];
    float* gy = &ws->gy[o];
    float* anchor_weight = &ws->anchor_weight[o];
    const float* weight = &ws->weight[o];
    for (int i = 0; i < ws->window; ++i) {
      templ[i] = mid[i];
      gx[i] = 0.5f * (mid[i + 1] - mid[i - 1]);
      gy[i] = 0.5f * (down[i] - up[i]);
      anchor_weight[i] = weight[i] * in_mid[i] * in_mid[i - 1] * in_mid[i + 1] * in_up[i] * in_down[i];
    }
  }
  return true;
}

// The weights of the level's template at the start estimate g: anchor_weight where the window pixel
// lies inside the frame level too; the weighted gradients and the Hessian (B&M eq. 41), once per level.
void WeighTemplate(cv::Size frame_size, cv::Point2d g, Workspace* ws, LevelTemplate* t) {
  // The window pixels inside the frame level at g: a range of rows and columns.
  const int first_x = std::clamp(static_cast<int>(std::ceil(ws->half - g.x)), 0, ws->window);
  const int end_x =
      std::clamp(static_cast<int>(std::floor(frame_size.width - 1 - g.x + ws->half)) + 1, 0, ws->window);
  const int first_y = std::clamp(static_cast<int>(std::ceil(ws->half - g.y)), 0, ws->window);
  const int end_y =
      std::clamp(static_cast<int>(std::floor(frame_size.height - 1 - g.y + ws->half)) + 1, 0, ws->window);
  std::fill(ws->used.begin(), ws->used.end(), 0.0f);
  for (int j = first_y; j < end_y; ++j) {
    const std::size_t o = static_cast<std::size_t>(j * ws->padded);
    std::copy(ws->anchor_weight.begin() + static_cast<std::ptrdiff_t>(o) + first_x,
              ws->anchor_weight.begin() + static_cast<std::ptrdiff_t>(o) + end_x,
              ws->used.begin() + static_cast<std::ptrdiff_t>(o) + first_x);
  }
  const std::size_t size = ws->templ.size();
  for (std::size_t q = 0; q < size; ++q) {
    ws->wgx[q] = ws->used[q] * ws->gx[q];
    ws->wgy[q] = ws->used[q] * ws->gy[q];
    ws->wt[q] = ws->used[q] * ws->templ[q];
  }
  t->hxx = Dot(ws->wgx.data(), ws->gx.data(), size);
  t->hxy = Dot(ws->wgx.data(), ws->gy.data(), size);
  t->hyy = Dot(ws->wgy.data(), ws->gy.data(), size);
  t->weight_sum = Dot(ws->used.data(), ws->ones.data(), size);
  t->t_sum = Dot(ws->wt.data(), ws->ones.data(), size);
  t->tt_sum = Dot(ws->wt.data(), ws->templ.data(), size);
}

// I(g + u) for the window about g (level pixels) into ws->image. All pixels share g's fraction: one set
// of bilinear weights; rows are contiguous (the inner loop vectorises). Clamped near the borders.
void SampleWindow(const cv::Mat& level, cv::Point2d g, Workspace* ws) {
  const int h = ws->half, p = ws->padded;
  const double gx = g.x - h, gy = g.y - h;
  const int ix = static_cast<int>(std::floor(gx)), iy = static_cast<int>(std::floor(gy));
  const float fx = static_cast<float>(gx - ix), fy = static_cast<float>(gy - iy);
  const float w00 = (1 - fx) * (1 - fy), w01 = fx * (1 - fy), w10 = (1 - fx) * fy, w11 = fx * fy;
  if (ix >= 0 && iy >= 0 && ix + p + 1 <= level.cols && iy + ws->window + 1 <= level.rows) {
    for (int j = 0; j < ws->window; ++j) {
      const std::uint8_t* r0 = level.ptr<std::uint8_t>(iy + j) + ix;
      const std::uint8_t* r1 = level.ptr<std::uint8_t>(iy + j + 1) + ix;
      float* out = &ws->image[static_cast<std::size_t>(j * p)];
      for (int i = 0; i < p; ++i)
        out[i] = w00 * static_cast<float>(r0[i]) + w01 * static_cast<float>(r0[i + 1]) +
                 w10 * static_cast<float>(r1[i]) + w11 * static_cast<float>(r1[i + 1]);
    }
    return;
  }
  for (int j = 0; j < ws->window; ++j)
    for (int i = 0; i < ws->window; ++i)
      ws->image[static_cast<std::size_t>(j * p + i)] = SampleClamped(level, gx + i, gy + j);
}

// One point through the levels, coarse to fine, from start (level-0 pixels) in the frame pyramid;
// sample(l, ws) fills ws's template of level l (SampleTemplate; false when there is none).
template <class Sampler>
PatchAlignResult AlignPoint(const Sampler& sample, cv::Point2f start,
                            const std::vector<cv::Mat>& frame_pyramid, const PatchAlignOptions& options,
                            Workspace* fine, Workspace* coarse, std::vector<float>* residual_buffer) {
  PatchAlignResult result;
  result.position = start;
  const int frame_step = PyramidStep(frame_pyramid);
  const cv::Mat& frame0 = frame_pyramid[0];
  std::vector<float>& residual = *residual_buffer;
  cv::Point2d g(start.x, start.y); // the estimate, level-0 pixels
  bool ok = std::isfinite(g.x) && std::isfinite(g.y);
  double last_rms = 0.0;
  int iterations = 0;
  for (int l = options.levels - 1; ok && l >= 0; --l) {
    const double s = std::ldexp(1.0, -l);
    const cv::Mat& level = frame_pyramid[static_cast<std::size_t>(l * frame_step)];
    cv::Point2d gl(s * g.x, s * g.y);
    Workspace& ws = l == 0 ? *fine : *coarse;
    const std::size_t n = ws.templ.size();
    if (!sample(l, &ws)) {
      ok = false;
      break;
    }
    LevelTemplate t;
    WeighTemplate(level.size(), gl, &ws, &t);
    // Too little of the window in both frames, or too flat: no evidence at this level (the finer
    // levels align it); at level 0 the point fails.
    const bool enough = t.weight_sum >= 0.5 * ws.weight_total;
    const double min_eig = enough ? t.MinEigenvalue() : 0.0;
    const double det = t.hxx * t.hyy - t.hxy * t.hxy;
    if (l == 0) {
      result.min_eigenvalue = static_cast<float>(min_eig);
      if (!enough || min_eig < options.min_eigenvalue) {
        ok = false;
        break;
      }
    }
    if (!enough || !(det > 1e-9 * t.weight_sum * t.weight_sum) || !(min_eig > 1e-6))
      continue;
    // Coarse levels only start the next one: 0.01 level pixels are enough there.
    const double stop = l == 0 ? options.stop_step_px : std::max(options.stop_step_px * s, 0.01);
    for (int it = 0; it < options.iterations; ++it) {
      ++iterations;
      SampleWindow(level, gl, &ws);
      // Residual I - T, or (I - β)/α - T with the gain and offset fitted to this window (weighted LS).
      float alpha = 1.0f, beta = 0.0f;
      if (options.gain_offset) {
        const double i_sum = Dot(ws.used.data(), ws.image.data(), n);
        const double ti_sum = Dot(ws.wt.data(), ws.image.data(), n);
        const double var_t = t.tt_sum - t.t_sum * t.t_sum / t.weight_sum;
        if (var_t > 1e-6 * t.weight_sum) {
          const double a_fit = (ti_sum - t.t_sum * i_sum / t.weight_sum) / var_t;
          if (a_fit > 0.2 && a_fit < 5.0) {
            alpha = static_cast<float>(a_fit);
            beta = static_cast<float>((i_sum - a_fit * t.t_sum) / t.weight_sum);
          }
        }
      }
      const float inv_alpha = 1.0f / alpha;
      for (std::size_t q = 0; q < n; ++q)
        residual[q] = (ws.image[q] - beta) * inv_alpha - ws.templ[q];
      const double bx = Dot(ws.wgx.data(), residual.data(), n);
      const double by = Dot(ws.wgy.data(), residual.data(), n);
      const double dx = (t.hyy * bx - t.hxy * by) / det, dy = (t.hxx * by - t.hxy * bx) / det;
      gl.x -= dx; // B&M eq. 36: compose with the inverted increment
      gl.y -= dy;
      if (!std::isfinite(gl.x) || !std::isfinite(gl.y) || std::abs(gl.x) > 4.0 * level.cols ||
          std::abs(gl.y) > 4.0 * level.rows) {
        ok = false;
        break;
      }
      const bool last = std::hypot(dx, dy) < stop || it + 1 == options.iterations;
      if (l == 0 && last) {
        for (std::size_t q = 0; q < n; ++q)
          residual[q] *= residual[q];
        last_rms = std::sqrt(Dot(ws.used.data(), residual.data(), n) / t.weight_sum);
      }
      if (last)
        break;
    }
    g = cv::Point2d(gl.x / s, gl.y / s);
  }
  result.iterations = iterations;
  result.position = cv::Point2f(static_cast<float>(g.x), static_cast<float>(g.y));
  result.residual = static_cast<float>(last_rms);
  result.ok = ok && g.x >= 0.0 && g.y >= 0.0 && g.x <= frame0.cols - 1 && g.y <= frame0.rows - 1;
  return result;
}

} // namespace

void AlignPatches(const std::vector<cv::Mat>& anchor_pyramid, const std::vector<cv::Point2f>& anchor_px,
                  const cv::Matx33d& anchor_to_frame, const std::vector<cv::Point2f>& start_px,
                  const std::vector<cv::Mat>& frame_pyramid, const PatchAlignOptions& options,
                  std::vector<PatchAlignResult>* results) {
  PatchTemplates templates;
  templates.Build(anchor_pyramid, anchor_px, anchor_to_frame, options, /*keep=*/false);
  templates.Align(start_px, frame_pyramid, results);
}

void PatchTemplates::Build(const std::vector<cv::Mat>& anchor_pyramid,
                           const std::vector<cv::Point2f>& anchor_px, const cv::Matx33d& anchor_to_frame,
                           const PatchAlignOptions& options, bool keep) {
  options_ = options;
  anchor_to_frame_ = anchor_to_frame;
  anchor_px_ = anchor_px;
  centres_.assign(anchor_px.size(), cv::Point2d(NAN, NAN));
  store_.clear();
  stored_.clear();
  anchor_pyramid_ = anchor_pyramid; // shallow copies of the levels (cv::Mat shares the pixels)
  valid_ = PyramidLevels(anchor_pyramid) >= options.levels && anchor_pyramid[0].type() == CV_8UC1 &&
           std::isfinite(cv::determinant(anchor_to_frame)) && cv::determinant(anchor_to_frame) != 0.0;
  if (!valid_)
    return;
  frame_to_anchor_ = anchor_to_frame.inv();
  for (std::size_t k = 0; k < anchor_px.size(); ++k) {
    const cv::Vec3d c = anchor_to_frame * cv::Vec3d(anchor_px[k].x, anchor_px[k].y, 1.0);
    if (std::abs(c[2]) > 1e-12 && std::isfinite(c[0] / c[2]) && std::isfinite(c[1] / c[2]))
      centres_[k] = cv::Point2d(c[0] / c[2], c[1] / c[2]);
  }
  if (!keep)
    return;
  // Sample every point's templates now and keep them (4 arrays per level: T, ∇T, anchor weights).
  Workspace fine, coarse;
  fine.Init(options, options.window_px);
  coarse.Init(options, options.coarse_window_px > 0 ? options.coarse_window_px : options.window_px);
  stride_ = 0;
  for (int l = 0; l < options.levels; ++l)
    stride_ += 4 * (l == 0 ? fine : coarse).templ.size();
  store_.assign(stride_ * anchor_px.size(), 0.0f);
  stored_.assign(static_cast<std::size_t>(options.levels) * anchor_px.size(), 0);
  for (std::size_t k = 0; k < anchor_px.size(); ++k) {
    std::size_t at = k * stride_;
    for (int l = 0; l < options.levels; ++l) {
      Workspace& ws = l == 0 ? fine : coarse;
      const std::size_t n = ws.templ.size();
      const bool sampled = SampleLevel(k, l, &ws);
      stored_[k * static_cast<std::size_t>(options.levels) + static_cast<std::size_t>(l)] = sampled ? 1 : 0;
      for (const std::vector<float>* a : {&ws.templ, &ws.gx, &ws.gy, &ws.anchor_weight}) {
        if (sampled)
          std::copy(a->begin(), a->end(), store_.begin() + static_cast<std::ptrdiff_t>(at));
        at += n;
      }
    }
  }
}

bool PatchTemplates::SampleLevel(std::size_t k, int l, PatchAlignWorkspace* ws) const {
  const cv::Point2d c = centres_[k];
  if (!std::isfinite(c.x) || !std::isfinite(c.y))
    return false;
  const double s = std::ldexp(1.0, -l);
  // H_l^-1 = S H^-1 S^-1 with S = diag(s, s, 1).
  cv::Matx33d f2a = frame_to_anchor_;
  f2a(0, 2) *= s, f2a(1, 2) *= s, f2a(2, 0) /= s, f2a(2, 1) /= s;
  return SampleTemplate(anchor_pyramid_[static_cast<std::size_t>(l * PyramidStep(anchor_pyramid_))], f2a,
                        cv::Point2d(s * c.x, s * c.y), ws);
}

void PatchTemplates::Align(const std::vector<cv::Point2f>& start_px,
                           const std::vector<cv::Mat>& frame_pyramid,
                           std::vector<PatchAlignResult>* results) const {
  std::vector<int> all(anchor_px_.size());
  std::iota(all.begin(), all.end(), 0);
  Align(all, start_px, frame_pyramid, results);
}

void PatchTemplates::Align(const std::vector<int>& which, const std::vector<cv::Point2f>& start_px,
                           const std::vector<cv::Mat>& frame_pyramid,
                           std::vector<PatchAlignResult>* results) const {
  results->assign(which.size(), PatchAlignResult{});
  if (!valid_ || start_px.size() != which.size() || PyramidLevels(frame_pyramid) < options_.levels ||
      frame_pyramid[0].type() != CV_8UC1)
    return;
  for (const int k : which) {
    if (k < 0 || static_cast<std::size_t>(k) >= anchor_px_.size())
      return;
  }
  Workspace fine, coarse;
  fine.Init(options_, options_.window_px);
  coarse.Init(options_, options_.coarse_window_px > 0 ? options_.coarse_window_px : options_.window_px);
  std::vector<float> residual(std::max(fine.templ.size(), coarse.templ.size()));
  const std::size_t levels = static_cast<std::size_t>(options_.levels);
  for (std::size_t j = 0; j < which.size(); ++j) {
    const std::size_t k = static_cast<std::size_t>(which[j]);
    const auto sample = [&](int l, Workspace* ws) {
      if (store_.empty())
        return SampleLevel(k, l, ws); // built without keeping: sample now
      if (!stored_[k * levels + static_cast<std::size_t>(l)])
        return false;
      std::size_t at = k * stride_;
      for (int m = 0; m < l; ++m)
        at += 4 * (m == 0 ? fine : coarse).templ.size();
      const std::ptrdiff_t n = static_cast<std::ptrdiff_t>(ws->templ.size());
      for (std::vector<float>* a : {&ws->templ, &ws->gx, &ws->gy, &ws->anchor_weight}) {
        std::copy(store_.begin() + static_cast<std::ptrdiff_t>(at),
                  store_.begin() + static_cast<std::ptrdiff_t>(at) + n, a->begin());
        at += static_cast<std::size_t>(n);
      }
      return true;
    };
    (*results)[j] = AlignPoint(sample, start_px[j], frame_pyramid, options_, &fine, &coarse, &residual);
  }
}

double PatchTemplates::Drift(const cv::Matx33d& anchor_to_frame) const {
  if (!valid_)
    return std::numeric_limits<double>::infinity();
  const cv::Matx33d inverse = anchor_to_frame.inv();
  const double h = options_.window_px / 2;
  double worst = 0.0;
  const auto apply = [](const cv::Matx33d& m, cv::Point2d p) {
    const cv::Vec3d q = m * cv::Vec3d(p.x, p.y, 1.0);
    return cv::Point2d(q[0] / q[2], q[1] / q[2]);
  };
  for (std::size_t k = 0; k < anchor_px_.size(); ++k) {
    if (!std::isfinite(centres_[k].x))
      continue;
    const cv::Point2d now = apply(anchor_to_frame, cv::Point2d(anchor_px_[k].x, anchor_px_[k].y));
    for (const cv::Point2d u :
         {cv::Point2d(-h, -h), cv::Point2d(h, -h), cv::Point2d(-h, h), cv::Point2d(h, h)}) {
      const cv::Point2d d = apply(inverse, now + u) - apply(frame_to_anchor_, centres_[k] + u);
      worst = std::max(worst, std::hypot(d.x, d.y));
    }
  }
  return std::isfinite(worst) ? worst : std::numeric_limits<double>::infinity();
}

std::size_t PatchTemplates::Bytes() const {
  return store_.capacity() * sizeof(float) + stored_.capacity() +
         anchor_px_.capacity() * sizeof(cv::Point2f) + centres_.capacity() * sizeof(cv::Point2d);
}

} // namespace ptzmr::tracking_internal
