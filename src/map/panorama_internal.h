// Internal parts of ComposePanorama (panorama.h), one file per responsibility:
//   panorama_canvas.cc    view footprints, the canvas (covered rows, the largest pan gap, wrap margins),
//                         the pieces of each view, and the warp of a view onto the canvas
//   panorama_exposure.cc  one gain per view from the overlaps (Brown & Lowe 2007, §6)
//   panorama_seams.cc     seam domains (doubtful pixels, consensus.h) and the seam search
//   panorama_blend.cc     the push-pull fill outside a view's seam and the blender
//   panorama.cc           input checks and the order of the stages
#pragma once

#include "ptzmr/geometry/camera.h"
#include "ptzmr/map/panorama.h"

#include <opencv2/core.hpp>
#include <opencv2/stitching/detail/blenders.hpp>
#include <utility>
#include <vector>

namespace ptzmr::panorama_detail {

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

struct CanvasLayout {
  Canvas canvas;
  std::vector<Piece> pieces; // in view order
};

int Mod(long a, int n);

// The canvas and the pieces of the views at `poses` on a pano_w × pano_w/2 panorama; the wrap
// margins of a 360° canvas follow blend_strength (panorama.h). Throws Error when no view lands.
CanvasLayout LayOutCanvas(const std::vector<PtzPose>& poses, const CameraIntrinsics& intr, int pano_w,
                          double blend_strength);

// The canvas rectangle at `scale` that covers the full-scale rectangle r.
cv::Rect ScaledRect(const cv::Rect& r, double scale);

// Warps image onto the canvas rectangle `rect` of the canvas at `scale` (rect in scaled pixels):
// scaled pixel (u, v) is full-scale canvas position ((u + 0.5) / scale − 0.5, …). The exact camera
// model per pixel, then cv::remap. mask: 255 where the ray falls inside the image.
void WarpToCanvas(const cv::Mat& image, const PtzPose& pose, const CameraIntrinsics& intr,
                  const Canvas& canvas, const cv::Rect& rect, double scale, int interpolation,
                  cv::Mat* warped, cv::Mat* mask);

// One gain per view (num_views) from the mean intensities of the overlaps of pieces of different
// views at low resolution (CV_8UC3 images, CV_8U masks, rects in low-resolution canvas pixels).
std::vector<double> OverlapGains(const std::vector<Piece>& pieces, const std::vector<cv::Rect>& rects,
                                 const std::vector<cv::Mat>& images, const std::vector<cv::Mat>& masks,
                                 int num_views);

// The seam mask of each piece at low resolution: its warp mask less its doubtful pixels where another
// view saw them with confidence, then cut by the seam finder of options.seams on the gain-compensated
// images.
std::vector<cv::Mat> FindSeams(const std::vector<Piece>& pieces, const std::vector<cv::Rect>& rects,
                               const std::vector<cv::Mat>& images, const std::vector<cv::Mat>& masks,
                               const std::vector<cv::Mat>& doubtful, const std::vector<double>& gains,
                               PanoramaOptions::Seams seams, int num_threads);

// Clears the pixels of a piece's full-resolution warp mask (canvas rect `rect`) outside its
// low-resolution seam mask (canvas rect low_rect at `scale`) dilated by one low-resolution pixel, so
// that no seen pixel is lost to the coarser grid.
void ApplySeamMask(const cv::Mat& low_seam, const cv::Rect& low_rect, const cv::Rect& rect, double scale,
                   cv::Mat* mask);

// Pairs of pieces (in OpenCV's PairwiseSeamFinder order, i < j lexicographic) in rounds: no piece twice
// in a round, each piece's pairs in their order, so cutting the rounds one after the other, the pairs of a
// round in parallel, gives the masks of the sequential loop.
std::vector<std::vector<std::pair<int, int>>> SeamRounds(const std::vector<std::pair<int, int>>& pairs,
                                                         std::size_t num_pieces);

// Replaces the pixels of `image` (CV_8UC3) outside `mask` by a smooth continuation of those inside.
void FillOutsideMask(const cv::Mat& mask, cv::Mat* image);

// The blender of `options` for a canvas of that size, prepared.
cv::Ptr<cv::detail::Blender> MakeBlender(const Canvas& canvas, const PanoramaOptions& options);

} // namespace ptzmr::panorama_detail
