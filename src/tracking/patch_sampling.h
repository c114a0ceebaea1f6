// Tracker internals: the sampling half of the patch aligner (patch_aligner.h): a point's template drawn
// from the anchor level through a homography, the current frame's window at a sub-pixel position, and the
// per-point work buffers both fill. Rows are `padded` floats wide (a multiple of kPatchLanes, zero weight
// in the padding), so the aligner's sums run over fixed-width blocks.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace ptzmr::tracking_internal {

struct PatchAlignOptions;

inline constexpr int kPatchLanes = 8;

// One level's template as the aligner reads it (kept in PatchTemplates' store, or in a workspace):
// T(u), ∂T/∂x, ∂T/∂y, and w(u) where the anchor level holds T(u) and its gradient neighbours.
struct TemplateView {
  const float* templ = nullptr;
  const float* gx = nullptr;
  const float* gy = nullptr;
  const float* anchor_weight = nullptr;
};

// Per-point work buffers of one window size.
struct PatchAlignWorkspace {
  int window = 0, half = 0, padded = 0;
  std::vector<float> weight;              // w(u), zero in the padding
  double weight_total = 0;                // Σ w(u)
  std::vector<float> raw;                 // template with a one-pixel margin: (window + 2)^2
  std::vector<float> raw_inside;          // 1 where its source lies inside the anchor level, else 0
  std::vector<double> source_x, source_y; // one row's source coordinates in the anchor level
  std::vector<float> templ, gx, gy;       // T, ∇T (SampleTemplate)
  std::vector<float> anchor_weight;       // w(u) where the anchor level holds the template pixel
  std::vector<float> used;                // anchor_weight where the frame level holds it too, else 0
  std::vector<float> wgx, wgy, wt;        // used ∇T, used T
  std::vector<float> image;               // I(g + u) (SampleWindow)
  std::vector<float> ones;                // 1 (sums of one array through Dots)
  std::vector<float> residual;            // scratch

  void Init(const PatchAlignOptions& options, int window_px);
  std::size_t size() const { return templ.size(); } // floats per window (rows padded)
  TemplateView Own() const { return {templ.data(), gx.data(), gy.data(), anchor_weight.data()}; }
};

// Bilinear value of an 8-bit image at (x, y), the coordinates clamped to the image.
float SampleClamped(const cv::Mat& image, double x, double y);

// Samples the template T(u) = A(frame_to_anchor (centre + u)) and its central-difference gradients (with
// a one-pixel margin) into ws->templ, gx, gy, and ws->anchor_weight: w(u) where the source and its
// gradient neighbours lie inside the anchor level (a clamped border is no evidence and biases the point).
// False when the template falls behind the anchor camera.
bool SampleTemplate(const cv::Mat& anchor_level, const cv::Matx33d& frame_to_anchor, cv::Point2d centre,
                    PatchAlignWorkspace* ws);

// I(g + u) for the window about g (level pixels) into ws->image. All pixels share g's fraction: one set
// of bilinear weights, contiguous rows (the inner loop vectorises). Clamped near the borders. Inline:
// the aligner's innermost step.
inline void SampleWindow(const cv::Mat& level, cv::Point2d g, PatchAlignWorkspace* ws) {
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

} // namespace ptzmr::tracking_internal
