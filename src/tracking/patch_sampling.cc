#include "patch_sampling.h"

#include "patch_aligner.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace ptzmr::tracking_internal {

void PatchAlignWorkspace::Init(const PatchAlignOptions& options, int window_px) {
  window = window_px;
  half = window / 2;
  padded = (window + kPatchLanes - 1) / kPatchLanes * kPatchLanes;
  const std::size_t n = static_cast<std::size_t>(window * padded);
  weight.assign(n, 0.0f);
  for (int j = 0; j < window; ++j)
    for (int i = 0; i < window; ++i) {
      const double dx = i - half, dy = j - half, sigma = options.window_sigma;
      weight[static_cast<std::size_t>(j * padded + i)] =
          sigma > 0.0 ? static_cast<float>(std::exp(-(dx * dx + dy * dy) / (2.0 * sigma * sigma))) : 1.0f;
    }
  weight_total = 0;
  for (float w : weight)
    weight_total += static_cast<double>(w);
  raw.assign(static_cast<std::size_t>((window + 2) * (window + 2)), 0.0f);
  raw_inside.assign(raw.size(), 0.0f);
  source_x.assign(static_cast<std::size_t>(window + 2), 0.0);
  source_y.assign(static_cast<std::size_t>(window + 2), 0.0);
  for (std::vector<float>* a : {&templ, &gx, &gy, &anchor_weight, &used, &wgx, &wgy, &wt, &image, &residual})
    a->assign(n, 0.0f);
  ones.assign(n, 1.0f);
}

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

bool SampleTemplate(const cv::Mat& anchor_level, const cv::Matx33d& frame_to_anchor, cv::Point2d centre,
                    PatchAlignWorkspace* ws) {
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

} // namespace ptzmr::tracking_internal
