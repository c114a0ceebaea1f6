// Backgrounds by consensus across views, once the poses are known (between stages 2 and 3).
//
// The per-view median (background.h) removes an object present in fewer than half of one view's
// frames; people and cars crowd the ground strip at the bottom of low views, so two of three frames
// often have one at the same pixel, or all three frames have different ones there, and the median
// keeps one of them or a mix of their colours. Every frame of every view that sees a pixel's ray is a
// sample of it (other views' frames warped in by the known rotation: the exact camera model):
//  1. Per pixel, the consensus is the mode of the samples: the sample agreeing (largest channel
//     difference ≤ threshold) with the most others, own frames first on ties. Where at least two
//     samples agree, the view's pixel is the mean of its own frames that agree with the mode (own
//     frames keep the view sharp: warped neighbours are interpolated), or the mean of the agreeing
//     warped samples where no own frame does. The mode is then taken again with each own frame
//     weighted down where its own outliers are dense around the pixel (inside its own object), so
//     two objects agreeing by chance (the black wheels of two cars) do not outvote the scene.
//  2. Where no two samples agree (the ray had a different occluder in every frame that saw it), the
//     region is decided as a whole rather than per pixel (the region reasoning of deghosting:
//     Uyttendaele, Eden & Szeliski, CVPR 2001, "Eliminating ghosting and exposure artifacts in image
//     mosaics"): each source (own frame or warped image) scores by how often its colour occurs among
//     the agreed pixels around, summed over a window of the region, and the best source is taken.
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
