// Stage 1 of the map builder: one background image per camera position from several frames of it,
// without the people and cars that passed.
//
// Per pixel and channel the frames' values are sorted and their median m taken (a moving object
// present in fewer than half the frames cannot be the median). The median of N noisy samples is
// ~25 % noisier than their mean (efficiency 2/π), so the result is refined: a frame's pixel is an
// inlier when its largest channel difference to m is within `inlier_threshold` (an absolute level, or
// `inlier_sigmas` times the frames' noise σ estimated robustly from all pixels, whichever is larger),
// and the inliers' mean is returned. Pixels where some frame was rejected are "moving".
#pragma once

#include <opencv2/core.hpp>
#include <vector>

namespace ptzmr {

struct MedianBackgroundOptions {
  // Average the inliers around the median (true) or return the plain median (false).
  bool average_inliers = true;
  // Inlier test |frame − median| ≤ max(inlier_threshold, inlier_sigmas · σ). inlier_threshold is in
  // 8-bit grey levels, scaled to the frames' depth (× 257 for 16-bit, ÷ 255 for float frames, which
  // are taken to be in [0, 1]). σ = 1.4826 · median over all pixels and frames of |frame − median|
  // (the MAD of the residuals), which moving objects, being rare, do not inflate.
  double inlier_threshold = 6.0;
  double inlier_sigmas = 4.0;

  void Check() const; // throws Error
};

// Background of frames of one view. Frames must be non-empty, of one size and one type, with depth
// CV_8U, CV_16U or CV_32F and 1–4 channels (Error otherwise). One frame is returned as it is (a copy).
// With two frames the median is their mean and nothing can be rejected: at least three are needed
// to remove an object. If moving_mask is given it receives a CV_8U mask of the frames' size, 255
// where at least one frame's pixel was rejected (something passed there), 0 elsewhere.
cv::Mat MedianBackground(const std::vector<cv::Mat>& frames, const MedianBackgroundOptions& options = {},
                         cv::Mat* moving_mask = nullptr);

} // namespace ptzmr
