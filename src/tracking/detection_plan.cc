#include "detection_plan.h"

#include <algorithm>
#include <cmath>

namespace ptzmr::tracking_internal {

namespace {
// The k-th smallest of v (k from 0), or fallback when v has fewer.
double KthSmallest(std::vector<double>* v, std::size_t k, double fallback) {
  if (v->empty())
    return fallback;
  k = std::min(k, v->size() - 1);
  std::nth_element(v->begin(), v->begin() + static_cast<std::ptrdiff_t>(k), v->end());
  return std::max(0.0, (*v)[k]);
}
} // namespace

Margins PointMargins(const std::vector<Eigen::Vector2d>& pixels, cv::Size size) {
  // The third point from each side: one or two stray points (a survivor at the edge) do not count
  // as coverage.
  constexpr std::size_t kRobust = 2;
  const double w = size.width, h = size.height;
  std::vector<double> left, right, top, bottom;
  for (const Eigen::Vector2d& p : pixels) {
    left.push_back(p.x());
    right.push_back(w - 1.0 - p.x());
    top.push_back(p.y());
    bottom.push_back(h - 1.0 - p.y());
  }
  Margins m;
  m.left = KthSmallest(&left, kRobust, w);
  m.right = KthSmallest(&right, kRobust, w);
  m.top = KthSmallest(&top, kRobust, h);
  m.bottom = KthSmallest(&bottom, kRobust, h);
  return m;
}

Margins Min(const Margins& a, const Margins& b) {
  return {std::min(a.left, b.left), std::min(a.right, b.right), std::min(a.top, b.top),
          std::min(a.bottom, b.bottom)};
}

std::vector<cv::Rect> EnteringStrips(const Margins& now, const Margins& baseline, cv::Size size,
                                     double trigger_fraction, int overlap_px) {
  const int w = size.width, h = size.height;
  const auto extent = [&](double margin, int full) {
    return std::clamp(static_cast<int>(std::ceil(margin)) + overlap_px, 0, full);
  };
  const bool left = now.left - baseline.left >= trigger_fraction * w;
  const bool right = now.right - baseline.right >= trigger_fraction * w;
  const bool top = now.top - baseline.top >= trigger_fraction * h;
  const bool bottom = now.bottom - baseline.bottom >= trigger_fraction * h;
  std::vector<cv::Rect> strips;
  int x0 = 0, x1 = w;
  if (left) {
    x0 = extent(now.left, w);
    strips.emplace_back(0, 0, x0, h);
  }
  if (right) {
    x1 = std::max(x0, w - extent(now.right, w));
    if (x1 < w)
      strips.emplace_back(x1, 0, w - x1, h);
  }
  if (x1 > x0) {
    int y0 = 0;
    if (top) {
      y0 = extent(now.top, h);
      strips.emplace_back(x0, 0, x1 - x0, y0);
    }
    if (bottom) {
      const int y1 = std::max(y0, h - extent(now.bottom, h));
      if (y1 < h)
        strips.emplace_back(x0, y1, x1 - x0, h - y1);
    }
  }
  return strips;
}

FeatureSet DetectRegions(SiftDetector& detector, const cv::Mat& gray, const std::vector<cv::Rect>& regions,
                         int border_px) {
  FeatureSet out;
  const cv::Rect frame(0, 0, gray.cols, gray.rows);
  std::vector<cv::Mat> rows;
  for (const cv::Rect& region : regions) {
    const cv::Rect r = region & frame;
    if (r.empty())
      continue;
    const cv::Rect crop =
        cv::Rect(r.x - border_px, r.y - border_px, r.width + 2 * border_px, r.height + 2 * border_px) & frame;
    const FeatureSet f = detector.Detect(gray(crop));
    // Distances to the crop's sides that lie inside the frame (at the frame's own sides the crop cuts
    // nothing a full-frame detection would have).
    const bool cut_left = crop.x > 0, cut_top = crop.y > 0;
    const bool cut_right = crop.br().x < frame.width, cut_bottom = crop.br().y < frame.height;
    for (std::size_t i = 0; i < f.size(); ++i) {
      cv::KeyPoint k = f.keypoints[i];
      k.pt.x += static_cast<float>(crop.x);
      k.pt.y += static_cast<float>(crop.y);
      if (!r.contains(cv::Point(static_cast<int>(std::floor(k.pt.x)), static_cast<int>(std::floor(k.pt.y)))))
        continue;
      const double need = std::max(0.25 * border_px, 2.5 * static_cast<double>(k.size));
      const double x = k.pt.x, y = k.pt.y;
      if ((cut_left && x - crop.x < need) || (cut_top && y - crop.y < need) ||
          (cut_right && crop.br().x - 1 - x < need) || (cut_bottom && crop.br().y - 1 - y < need)) {
        continue;
      }
      out.keypoints.push_back(k);
      rows.push_back(f.descriptors.row(static_cast<int>(i)));
    }
  }
  if (!rows.empty())
    cv::vconcat(rows, out.descriptors);
  return out;
}

void KeepSpread(const std::vector<char>& mask, int max_count, cv::Size size, Correspondences* c) {
  constexpr int kCellsX = 8, kCellsY = 6;
  std::vector<std::vector<int>> cells(kCellsX * kCellsY);
  for (std::size_t i = 0; i < c->size() && i < mask.size(); ++i) {
    if (!mask[i])
      continue;
    const Eigen::Vector2d& p = c->pixels[i];
    const int cx = std::clamp(static_cast<int>(p.x() * kCellsX / std::max(1, size.width)), 0, kCellsX - 1);
    const int cy = std::clamp(static_cast<int>(p.y() * kCellsY / std::max(1, size.height)), 0, kCellsY - 1);
    cells[static_cast<std::size_t>(cy * kCellsX + cx)].push_back(static_cast<int>(i));
  }
  const auto strength = [&](int i) {
    const std::size_t k = static_cast<std::size_t>(i);
    return k < c->strength.size() ? c->strength[k] : 0.0f;
  };
  std::size_t longest = 0;
  for (std::vector<int>& cell : cells) {
    std::stable_sort(cell.begin(), cell.end(), [&](int a, int b) { return strength(a) > strength(b); });
    longest = std::max(longest, cell.size());
  }
  std::vector<int> order;
  for (std::size_t round = 0; round < longest && static_cast<int>(order.size()) < max_count; ++round) {
    for (const std::vector<int>& cell : cells) {
      if (round < cell.size() && static_cast<int>(order.size()) < max_count)
        order.push_back(cell[round]);
    }
  }
  std::sort(order.begin(), order.end()); // the input's order (deterministic, cache friendly)
  *c = c->Subset(order);
}

} // namespace ptzmr::tracking_internal
