// Backgrounds by consensus across views, once the poses are known (between stages 2 and 3).
//
// The per-view median (background.h) removes an object present in fewer than half of one view's
// frames; people and cars crowd the ground strip at the bottom of low views, so two of three frames
// often have one at the same pixel, or all three frames have different ones there, and the median
// keeps one of them or a mix of their colours. Every frame of every view that sees a pixel's ray is a
// sample of it (other views' frames warped in by the known rotation: the exact camera model).
//  1. Where every own frame agrees with the mode of the samples (the sample agreeing, largest
//     channel difference ≤ threshold, with the most others), the view's pixel is their mean.
//  2. A majority alone is not the scene: two occluders agree by chance (every car's wheels are black)
//     and outvote the one clean frame there, or no two frames agree. Each own frame gets a foreground
//     mask by seeded region growing (hysteresis): seeds where agreeing samples outvote it, grown
//     through its own colour where it disagrees with another own frame, parts of other colours
//     (wheels) joined; seeds whose outvoting frames are foreground themselves are dropped.
//  3. Elsewhere each pixel takes one source, an own frame or the consensus of the warped samples, by
//     a labelling (α-expansion) that minimises a data cost (disagreement_cost per disagreeing
//     sample, foreground_cost inside the frame's mask) plus photomontage's seam cost (Agarwala et
//     al., SIGGRAPH 2004): among the frames not masked, the clean one continues the agreed
//     background without a seam (the region reasoning of deghosting: Uyttendaele, Eden & Szeliski,
//     CVPR 2001). The pixel is the mean of the own frames agreeing with the chosen source.
// Pixels decided without an own frame that agrees with another sample are "doubtful": the panorama keeps its
// seams away from them where another view saw the ray with confidence (panorama.h).
#pragma once

#include "ptzmr/geometry/camera.h"

#include <cstddef>
#include <functional>
#include <opencv2/core.hpp>
#include <vector>

namespace ptzmr {

struct ConsensusOptions {
  // Largest channel difference (8-bit levels) of two samples to count as agreeing. Occluders differ
  // from the scene by tens of levels; noise, JPEG and interpolation of textured neighbours by less.
  double threshold = 25.0;
  int min_frames = 3; // views with fewer frames keep their per-view background (still samples for others)
  // Frames kept in memory between views (MB): neighbours' frames are read once while they are needed.
  double cache_mb = 512.0;
  // Data cost of the labelling per sample that disagrees with a pixel's chosen source, in the units of
  // the seam cost (8-bit levels of difference on each side of a seam). Small: the majority breaks
  // ties between seamless choices, while a place where occluders agree by chance (tens of pixels
  // across, tens of levels of contrast around it) is not worth a seam around it.
  double disagreement_cost = 8.0;
  // Data cost of taking an own frame where its foreground mask (seeded region growing) has it.
  double foreground_cost = 100.0;

  void Check() const; // throws Error
};

// `image` (CV_8UC3) seen at pose `from`, resampled (bilinear) into the view at pose `to` with the same
// intrinsics (lens distortion included). *valid: CV_8U, 255 where the ray fell inside `image`.
void WarpBetweenViews(const cv::Mat& image, const PtzPose& from, const PtzPose& to,
                      const CameraIntrinsics& intrinsics, cv::Mat* warped, cv::Mat* valid);

// One view's background from its own frames (CV_8UC3, ≥ 1) and the other samples of its rays: frames
// (or backgrounds) of other views warped into it (CV_8UC3, with their valid masks). If `doubtful` is
// given it receives a CV_8U mask, 255 where the pixel was decided without an own frame agreeing with
// another sample (by warped samples only, or by the region reasoning). Throws Error on sizes or types that
// disagree.
cv::Mat ConsensusBackground(const std::vector<cv::Mat>& frames, const std::vector<cv::Mat>& others,
                            const std::vector<cv::Mat>& other_valid, const ConsensusOptions& options,
                            cv::Mat* doubtful = nullptr);

// The stage for all views: frames_of(v) returns view v's frames (CV_8UC3, the camera's size); views
// with use[v] false take no part; views with fewer than min_frames frames are not recomputed (their
// entries stay empty) but their frames are samples for the others. The other samples of a view are
// the frames of every used view whose field of view can overlap it. backgrounds and doubtful are
// resized to poses.size(); empty entries mean "keep the per-view background, nothing doubtful".
void ConsensusBackgrounds(const std::function<std::vector<cv::Mat>(std::size_t)>& frames_of,
                          const std::vector<PtzPose>& poses, const std::vector<bool>& use,
                          const std::vector<int>& num_frames, const CameraIntrinsics& camera,
                          const ConsensusOptions& options, bool quiet, std::vector<cv::Mat>* backgrounds,
                          std::vector<cv::Mat>* doubtful);

} // namespace ptzmr
