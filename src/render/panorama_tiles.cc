#include "ptzmr/render/panorama_tiles.h"

#include "ptzmr/util/error.h"

#include <opencv2/core.hpp>

namespace ptzmr::render {

namespace {
int CeilDiv(int a, int b) {
  return (a + b - 1) / b;
}
} // namespace

PanoramaTiling ComputePanoramaTiling(const cv::Size& panorama_size, int max_texture_size, int margin) {
  Require(panorama_size.width > 0 && panorama_size.height > 0, "empty panorama");
  Require(margin >= 0, "tile margin must not be negative");
  const int usable = max_texture_size - 2 * margin;
  Require(usable > 0, "maximum texture size " + std::to_string(max_texture_size) +
                          " leaves no room for tiles with a margin of " + std::to_string(margin));
  PanoramaTiling tiling;
  tiling.margin = margin;
  tiling.cols = CeilDiv(panorama_size.width, usable);
  tiling.rows = CeilDiv(panorama_size.height, usable);
  tiling.tile_width = CeilDiv(panorama_size.width, tiling.cols);
  tiling.tile_height = CeilDiv(panorama_size.height, tiling.rows);
  return tiling;
}

std::vector<cv::Mat> CutPanoramaTiles(const cv::Mat& panorama, const PanoramaTiling& tiling) {
  Require(!panorama.empty(), "empty panorama");
  const int m = tiling.margin;
  // Pad the whole panorama once: wrapped in pan (column −1 is column W − 1), replicated at the poles,
  // and far enough right/down that the last tiles are complete.
  const int extra_right = tiling.cols * tiling.tile_width - panorama.cols;
  const int extra_bottom = tiling.rows * tiling.tile_height - panorama.rows;
  cv::Mat wrapped;
  cv::copyMakeBorder(panorama, wrapped, 0, 0, m, m + extra_right, cv::BORDER_WRAP);
  cv::Mat padded;
  cv::copyMakeBorder(wrapped, padded, m, m + extra_bottom, 0, 0, cv::BORDER_REPLICATE);
  std::vector<cv::Mat> tiles;
  tiles.reserve(static_cast<std::size_t>(tiling.count()));
  for (int r = 0; r < tiling.rows; ++r) {
    for (int c = 0; c < tiling.cols; ++c) {
      const cv::Rect rect(c * tiling.tile_width, r * tiling.tile_height, tiling.texture_width(),
                          tiling.texture_height());
      tiles.push_back(padded(rect).clone());
    }
  }
  return tiles;
}

} // namespace ptzmr::render
