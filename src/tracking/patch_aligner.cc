#include "patch_aligner.h"

#include "ptzmr/util/error.h"

#include <Eigen/Core>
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

using Workspace = PatchAlignWorkspace;

// Level l of a cv::buildOpticalFlowPyramid pyramid (every second entry when derivatives interleave).
int PyramidStep(const std::vector<cv::Mat>& pyramid) {
  return pyramid.size() > 1 && pyramid[1].type() != pyramid[0].type() ? 2 : 1;
}
int PyramidLevels(const std::vector<cv::Mat>& pyramid) {
  const int step = PyramidStep(pyramid);
  return (static_cast<int>(pyramid.size()) + step - 1) / step;
}

// Σ_q a_m[q] b_m[q] for every m < M in one pass over a padded window of n floats, with kPatchLanes
// partial sums each (fixed-width blocks kept in registers: vectorised without reassociating a single
// float sum).
template <std::size_t M>
std::array<double, M> Dots(const std::array<const float*, M>& a, const std::array<const float*, M>& b,
                           std::size_t n) {
  using Lanes = Eigen::Array<float, kPatchLanes, 1>;
  std::array<Lanes, M> acc;
  for (Lanes& l : acc)
    l.setZero();
  for (std::size_t i = 0; i < n; i += kPatchLanes)
    for (std::size_t m = 0; m < M; ++m)
      acc[m] += Eigen::Map<const Lanes>(a[m] + i) * Eigen::Map<const Lanes>(b[m] + i);
  std::array<double, M> sums{};
  for (std::size_t m = 0; m < M; ++m)
    sums[m] = static_cast<double>(acc[m].sum());
  return sums;
}

// A level's template once the frame's border has masked it (weights w = ws->used): the Hessian
// Σ w ∇T ∇T^T (B&M eq. 41, fixed per level), and the sums that turn each iteration's four window sums
// into the gain and offset fit and the steepest-descent vector Σ w ∇T ((I - β)/α - T).
struct LevelTemplate {
  double hxx = 0, hxy = 0, hyy = 0, weight_sum = 0;
  double t_sum = 0, tt_sum = 0;    // Σ w T, Σ w T²
  double gx_sum = 0, gy_sum = 0;   // Σ w ∇T
  double gxt_sum = 0, gyt_sum = 0; // Σ w ∇T T
  double MinEigenvalue() const {
    const double mean = 0.5 * (hxx + hyy), d = 0.5 * (hxx - hyy);
    return (mean - std::sqrt(d * d + hxy * hxy)) / weight_sum;
  }
};

// The weights of the level's template at the start estimate g: anchor_weight where the window pixel
// lies inside the frame level too (ws->used, and ws->wgx, wgy, wt = w ∇T, w T); once per level.
void WeighTemplate(cv::Size frame_size, cv::Point2d g, const TemplateView& v, Workspace* ws,
                   LevelTemplate* t) {
  // The window pixels inside the frame level at g: a range of rows and columns.
  const int first_x = std::clamp(static_cast<int>(std::ceil(ws->half - g.x)), 0, ws->window);
  const int end_x =
      std::clamp(static_cast<int>(std::floor(frame_size.width - 1 - g.x + ws->half)) + 1, 0, ws->window);
  const int first_y = std::clamp(static_cast<int>(std::ceil(ws->half - g.y)), 0, ws->window);
  const int end_y =
      std::clamp(static_cast<int>(std::floor(frame_size.height - 1 - g.y + ws->half)) + 1, 0, ws->window);
  const std::size_t size = ws->size();
  float* used = ws->used.data();
  if (first_x == 0 && first_y == 0 && end_x == ws->window && end_y == ws->window) {
    std::copy(v.anchor_weight, v.anchor_weight + size, used);
  } else {
    std::fill(ws->used.begin(), ws->used.end(), 0.0f);
    for (int j = first_y; j < end_y; ++j) {
      const std::size_t o = static_cast<std::size_t>(j * ws->padded);
      std::copy(v.anchor_weight + o + first_x, v.anchor_weight + o + end_x, used + o + first_x);
    }
  }
  float *wgx = ws->wgx.data(), *wgy = ws->wgy.data(), *wt = ws->wt.data();
  using Window = Eigen::Map<Eigen::ArrayXf>;
  using ConstWindow = Eigen::Map<const Eigen::ArrayXf>;
  const Eigen::Index count = static_cast<Eigen::Index>(size);
  const ConstWindow w(used, count);
  Window(wgx, count) = w * ConstWindow(v.gx, count);
  Window(wgy, count) = w * ConstWindow(v.gy, count);
  Window(wt, count) = w * ConstWindow(v.templ, count);
  const float* ones = ws->ones.data();
  const std::array<double, 5> a = Dots<5>({wgx, wgx, wgy, wt, wt}, {v.gx, v.gy, v.gy, v.templ, ones}, size);
  const std::array<double, 5> b =
      Dots<5>({used, wgx, wgy, wgx, wgy}, {ones, ones, ones, v.templ, v.templ}, size);
  t->hxx = a[0];
  t->hxy = a[1];
  t->hyy = a[2];
  t->tt_sum = a[3];
  t->t_sum = a[4];
  t->weight_sum = b[0];
  t->gx_sum = b[1];
  t->gy_sum = b[2];
  t->gxt_sum = b[3];
  t->gyt_sum = b[4];
}

// One point through the levels, coarse to fine, from start (level-0 pixels) in the frame pyramid;
// sample(l, ws, view) points *view at the template of level l (false when there is none).
template <class Sampler>
PatchAlignResult AlignPoint(const Sampler& sample, cv::Point2f start,
                            const std::vector<cv::Mat>& frame_pyramid, const PatchAlignOptions& options,
                            int levels, Workspace* fine, Workspace* coarse) {
  PatchAlignResult result;
  result.position = start;
  const int frame_step = PyramidStep(frame_pyramid);
  const cv::Mat& frame0 = frame_pyramid[0];
  cv::Point2d g(start.x, start.y); // the estimate, level-0 pixels
  bool ok = std::isfinite(g.x) && std::isfinite(g.y);
  double last_rms = 0.0;
  int iterations = 0;
  for (int l = levels - 1; ok && l >= 0; --l) {
    const double s = std::ldexp(1.0, -l);
    const cv::Mat& level = frame_pyramid[static_cast<std::size_t>(l * frame_step)];
    cv::Point2d gl(s * g.x, s * g.y);
    Workspace& ws = l == 0 ? *fine : *coarse;
    const std::size_t n = ws.size();
    TemplateView view;
    if (!sample(l, &ws, &view)) {
      ok = false;
      break;
    }
    LevelTemplate t;
    WeighTemplate(level.size(), gl, view, &ws, &t);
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
    const float* image = ws.image.data();
    for (int it = 0; it < options.iterations; ++it) {
      ++iterations;
      SampleWindow(level, gl, &ws);
      // The residual is (I - β)/α - T (α = 1, β = 0 without the gain and offset, else their weighted
      // least-squares fit to this window): its sums follow from four sums of I, in one pass.
      const std::array<double, 4> w = Dots<4>({ws.used.data(), ws.wt.data(), ws.wgx.data(), ws.wgy.data()},
                                              {image, image, image, image}, n);
      const double i_sum = w[0], ti_sum = w[1];
      double alpha = 1.0, beta = 0.0;
      if (options.gain_offset) {
        const double var_t = t.tt_sum - t.t_sum * t.t_sum / t.weight_sum;
        if (var_t > 1e-6 * t.weight_sum) {
          const double a_fit = (ti_sum - t.t_sum * i_sum / t.weight_sum) / var_t;
          if (a_fit > 0.2 && a_fit < 5.0) {
            alpha = a_fit;
            beta = (i_sum - a_fit * t.t_sum) / t.weight_sum;
          }
        }
      }
      const double bx = (w[2] - beta * t.gx_sum) / alpha - t.gxt_sum;
      const double by = (w[3] - beta * t.gy_sum) / alpha - t.gyt_sum;
      const double dx = (t.hyy * bx - t.hxy * by) / det, dy = (t.hxx * by - t.hxy * bx) / det;
      gl.x -= dx; // B&M eq. 36: compose with the inverted increment
      gl.y -= dy;
      if (!std::isfinite(gl.x) || !std::isfinite(gl.y) || std::abs(gl.x) > 4.0 * level.cols ||
          std::abs(gl.y) > 4.0 * level.rows) {
        ok = false;
        break;
      }
      const bool last = std::hypot(dx, dy) < stop || it + 1 == options.iterations;
      if (l == 0 && last) { // the rms residual of this (last sampled) window
        const float a = static_cast<float>(1.0 / alpha), b = static_cast<float>(beta);
        float* r = ws.residual.data();
        for (std::size_t q = 0; q < n; ++q) {
          const float e = (image[q] - b) * a - view.templ[q];
          r[q] = e * e;
        }
        last_rms = std::sqrt(Dots<1>({ws.used.data()}, {r}, n)[0] / t.weight_sum);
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

cv::Point2d Apply(const cv::Matx33d& m, cv::Point2d p) {
  const cv::Vec3d q = m * cv::Vec3d(p.x, p.y, 1.0);
  return {q[0] / q[2], q[1] / q[2]};
}

} // namespace

void FollowableMask(const cv::Mat& gray, const std::vector<Eigen::Vector2d>& px,
                    const PatchAlignOptions& options, std::vector<char>* mask) {
  mask->assign(px.size(), 0);
  if (gray.empty() || gray.type() != CV_8UC1)
    return;
  Workspace ws;
  ws.Init(options, options.window_px);
  for (std::size_t i = 0; i < px.size(); ++i) {
    const cv::Point2d c(px[i].x(), px[i].y());
    if (!std::isfinite(c.x) || !std::isfinite(c.y) || !SampleTemplate(gray, cv::Matx33d::eye(), c, &ws))
      continue;
    LevelTemplate t;
    WeighTemplate(gray.size(), c, ws.Own(), &ws, &t);
    (*mask)[i] = t.weight_sum >= 0.5 * ws.weight_total && t.MinEigenvalue() >= options.min_eigenvalue ? 1 : 0;
  }
}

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
  anchor_px_ = anchor_px;
  store_.clear();
  stored_.clear();
  frame_to_anchor_.assign(anchor_px.size(), cv::Matx33d::eye());
  centres_.assign(anchor_px.size(), cv::Point2d(NAN, NAN));
  anchor_pyramid_ = anchor_pyramid; // shallow copies of the levels (cv::Mat shares the pixels)
  fine_.Init(options, options.window_px);
  coarse_.Init(options, options.coarse_window_px > 0 ? options.coarse_window_px : options.window_px);
  level_offset_.assign(static_cast<std::size_t>(options.levels) + 1, 0);
  for (int l = 0; l < options.levels; ++l)
    level_offset_[static_cast<std::size_t>(l) + 1] =
        level_offset_[static_cast<std::size_t>(l)] + 4 * (l == 0 ? fine_ : coarse_).size();
  stride_ = level_offset_.back();
  valid_ = PyramidLevels(anchor_pyramid) >= options.levels && anchor_pyramid[0].type() == CV_8UC1;
  if (!valid_)
    return;
  if (keep) {
    store_.assign(stride_ * anchor_px.size(), 0.0f);
    stored_.assign(static_cast<std::size_t>(options.levels) * anchor_px.size(), kStale);
  }
  const cv::Matx33d frame_to_anchor = anchor_to_frame.inv();
  for (std::size_t k = 0; k < anchor_px.size(); ++k)
    SetHomography(k, anchor_to_frame, frame_to_anchor);
}

void PatchTemplates::SetHomography(std::size_t k, const cv::Matx33d& anchor_to_frame,
                                   const cv::Matx33d& frame_to_anchor) {
  centres_[k] = cv::Point2d(NAN, NAN);
  const double det = cv::determinant(anchor_to_frame);
  const cv::Vec3d c = anchor_to_frame * cv::Vec3d(anchor_px_[k].x, anchor_px_[k].y, 1.0);
  if (std::isfinite(det) && det != 0.0 && std::abs(c[2]) > 1e-12 && std::isfinite(c[0] / c[2]) &&
      std::isfinite(c[1] / c[2])) {
    centres_[k] = cv::Point2d(c[0] / c[2], c[1] / c[2]);
    frame_to_anchor_[k] = frame_to_anchor;
  }
  // The templates are sampled when Align first needs each level (most frames align at level 0 only).
  if (!store_.empty()) {
    const std::size_t levels = static_cast<std::size_t>(options_.levels);
    std::fill(stored_.begin() + static_cast<std::ptrdiff_t>(k * levels),
              stored_.begin() + static_cast<std::ptrdiff_t>((k + 1) * levels), kStale);
  }
}

bool PatchTemplates::SampleLevel(std::size_t k, int l, PatchAlignWorkspace* ws) const {
  const cv::Point2d c = centres_[k];
  if (!std::isfinite(c.x) || !std::isfinite(c.y))
    return false;
  const double s = std::ldexp(1.0, -l);
  // H_l^-1 = S H^-1 S^-1 with S = diag(s, s, 1).
  cv::Matx33d f2a = frame_to_anchor_[k];
  f2a(0, 2) *= s, f2a(1, 2) *= s, f2a(2, 0) /= s, f2a(2, 1) /= s;
  return SampleTemplate(anchor_pyramid_[static_cast<std::size_t>(l * PyramidStep(anchor_pyramid_))], f2a,
                        cv::Point2d(s * c.x, s * c.y), ws);
}

void PatchTemplates::Align(const std::vector<cv::Point2f>& start_px,
                           const std::vector<cv::Mat>& frame_pyramid,
                           std::vector<PatchAlignResult>* results) {
  std::vector<int> all(anchor_px_.size());
  std::iota(all.begin(), all.end(), 0);
  Align(all, start_px, frame_pyramid, results);
}

void PatchTemplates::Align(const std::vector<int>& which, const std::vector<cv::Point2f>& start_px,
                           const std::vector<cv::Mat>& frame_pyramid, std::vector<PatchAlignResult>* results,
                           int levels) {
  results->assign(which.size(), PatchAlignResult{});
  levels = levels <= 0 ? options_.levels : std::min(levels, options_.levels);
  if (!valid_ || start_px.size() != which.size() || PyramidLevels(frame_pyramid) < levels ||
      frame_pyramid[0].type() != CV_8UC1)
    return;
  for (const int k : which) {
    if (k < 0 || static_cast<std::size_t>(k) >= anchor_px_.size())
      return;
  }
  for (std::size_t j = 0; j < which.size(); ++j) {
    const std::size_t k = static_cast<std::size_t>(which[j]);
    const auto sample = [&](int l, Workspace* ws, TemplateView* view) {
      if (store_.empty()) { // built without keeping: sample now
        *view = ws->Own();
        return SampleLevel(k, l, ws);
      }
      std::uint8_t& state =
          stored_[k * static_cast<std::size_t>(options_.levels) + static_cast<std::size_t>(l)];
      float* at = store_.data() + k * stride_ + level_offset_[static_cast<std::size_t>(l)];
      const std::size_t n = ws->size();
      if (state == kStale) { // first use of this level since the anchor's homography was set
        state = SampleLevel(k, l, ws) ? kSampled : kNone;
        if (state == kSampled) {
          float* to = at;
          for (const std::vector<float>* a : {&ws->templ, &ws->gx, &ws->gy, &ws->anchor_weight})
            to = std::copy(a->begin(), a->end(), to);
        }
      }
      if (state != kSampled)
        return false;
      *view = TemplateView{at, at + n, at + 2 * n, at + 3 * n};
      return true;
    };
    (*results)[j] = AlignPoint(sample, start_px[j], frame_pyramid, options_, levels, &fine_, &coarse_);
  }
}

double PatchTemplates::AnchorDrift(std::size_t k, const cv::Matx33d& anchor_to_frame,
                                   const cv::Matx33d& frame_to_anchor) const {
  if (!std::isfinite(centres_[k].x))
    return 0.0; // no template (behind the camera when built): nothing to drift
  const double h = options_.window_px / 2;
  const cv::Point2d now = Apply(anchor_to_frame, cv::Point2d(anchor_px_[k].x, anchor_px_[k].y));
  double worst = 0.0;
  for (const cv::Point2d u :
       {cv::Point2d(-h, -h), cv::Point2d(h, -h), cv::Point2d(-h, h), cv::Point2d(h, h)}) {
    const cv::Point2d d = Apply(frame_to_anchor, now + u) - Apply(frame_to_anchor_[k], centres_[k] + u);
    worst = std::max(worst, std::hypot(d.x, d.y));
  }
  return std::isfinite(worst) ? worst : std::numeric_limits<double>::infinity();
}

double PatchTemplates::Drift(const cv::Matx33d& anchor_to_frame) const {
  if (!valid_)
    return std::numeric_limits<double>::infinity();
  const cv::Matx33d inverse = anchor_to_frame.inv();
  double worst = 0.0;
  bool any = anchor_px_.empty();
  for (std::size_t k = 0; k < anchor_px_.size(); ++k) {
    worst = std::max(worst, AnchorDrift(k, anchor_to_frame, inverse));
    any = any || std::isfinite(centres_[k].x);
  }
  return any ? worst : std::numeric_limits<double>::infinity(); // no template at all: unusable
}

int PatchTemplates::Refresh(const std::vector<int>& which, const cv::Matx33d& anchor_to_frame,
                            double max_drift_px) {
  if (!valid_)
    return 0;
  const double det = cv::determinant(anchor_to_frame);
  if (!std::isfinite(det) || det == 0.0)
    return 0;
  const cv::Matx33d inverse = anchor_to_frame.inv();
  int count = 0;
  for (const int i : which) {
    if (i < 0 || static_cast<std::size_t>(i) >= anchor_px_.size())
      continue;
    const std::size_t k = static_cast<std::size_t>(i);
    // A template lost behind the camera is tried again too (the view may have turned back).
    if (!std::isfinite(centres_[k].x) || AnchorDrift(k, anchor_to_frame, inverse) > max_drift_px) {
      SetHomography(k, anchor_to_frame, inverse);
      ++count;
    }
  }
  return count;
}

std::size_t PatchTemplates::Bytes() const {
  return store_.capacity() * sizeof(float) + stored_.capacity() +
         anchor_px_.capacity() * sizeof(cv::Point2f) + centres_.capacity() * sizeof(cv::Point2d) +
         frame_to_anchor_.capacity() * sizeof(cv::Matx33d);
}

} // namespace ptzmr::tracking_internal
