// Splitting a panorama into texture tiles when it exceeds GL_MAX_TEXTURE_SIZE (llvmpipe: 16384).
// Every tile is stored with a margin of neighbouring texels (wrapping in pan, replicated at the poles)
// so that bilinear and mipmapped lookups near a tile's edge read real neighbours.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace ptzmr::render {

struct PanoramaTiling {
  int cols = 1;
  int rows = 1;
  int tile_width = 0; // panorama texels per tile (the last column/row may hold fewer)
  int tile_height = 0;
  int margin = 0;
  int texture_width() const { return tile_width + 2 * margin; }
  int texture_height() const { return tile_height + 2 * margin; }
  int count() const { return cols * rows; }
};

// The fewest tiles whose textures (with margins) fit max_texture_size. Throws Error if even
// one-texel tiles would not fit (max_texture_size <= 2 · margin).
PanoramaTiling ComputePanoramaTiling(const cv::Size& panorama_size, int max_texture_size, int margin);

// The tile images, row-major (layer = row · cols + col), each texture_width × texture_height.
std::vector<cv::Mat> CutPanoramaTiles(const cv::Mat& panorama, const PanoramaTiling& tiling);

} // namespace ptzmr::render
