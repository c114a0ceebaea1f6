// Tracker internals: a precise per-point patch aligner, to follow anchors (features of a detection's
// frame) into a later frame whose view has turned and zoomed since.
//
// Inverse compositional Lucas–Kanade (Baker & Matthews 2004, "Lucas-Kanade 20 Years On: A Unifying
// Framework", IJCV 56(3), Sec. 3.2) with a translation-only warp, coarse to fine:
//  - the template of a point is sampled from the anchor frame's OWN pyramid level THROUGH the
//    homography H (anchor -> predicted frame, x' ~ K' R'^T R K^-1 x for a rotating, zooming camera):
//    template pixel u (about the point's predicted position c = H(p)) takes the anchor level's value at
//    H_l^-1(c_l + u) (float bilinear, exact per pixel). This replaces warping the whole anchor frame
//    (4.9 ms at 1280 x 720 plus its pyramid) by a cost proportional to window² per point;
//  - its gradients (central differences of the sampled template, i.e. of the warped image), Gaussian
//    window weights w(u) and the 2x2 Hessian sum w ∇T ∇T^T are computed once per point and level
//    (B&M eq. 40-41: the inverse compositional Hessian does not depend on the estimate);
//  - Gauss–Newton on the current frame's level: Δ = Hess^-1 sum w ∇T (I(g + u) - T(u)), g <- g - Δ
//    (B&M eq. 35-36, the composition with the inverted increment of a translation); every window pixel
//    of I(g + u) shares g's sub-pixel fraction, so one set of four bilinear weights serves the whole
//    window (contiguous rows, vectorisable);
//  - optionally a gain and offset per point (I ≈ α T + β, solved in closed form from the window each
//    iteration and divided out of the residual), for frames whose exposure changed;
//  - window pixels outside either frame get no weight (a clamped or mirrored border is no evidence and
//    biases points near the frame's edge); the mask is fixed per level, at the level's start estimate;
//  - stop when |Δ| < stop_step_px at level 0 (0.01 level pixels at coarser levels, which only start
//    the next); a point fails (ok = false) when its template's smallest Hessian eigenvalue per unit
//    weight is below min_eigenvalue (featureless), when less than half its window lies in both frames,
//    when its template falls behind the camera, or when the result is not finite or leaves the frame.
//  Measured (ptzmr_patch_align_bench, 1280 x 720, exact truth): with the defaults, 0.28x the rms and
//  0.32x the coherent error of cv LK 15/4 with the warp, at 0.64-0.77x its cost per point counting the warp
//  (runs vary).
//
// Pyramids: the layout of cv::buildOpticalFlowPyramid (8-bit single-channel levels, with or without
// the interleaved derivative images, which are skipped), so the tracker's existing anchor and frame
// pyramids serve unchanged; the levels' borders are not used (samples are clamped to the level).
// Level l holds the frame at scale 2^-l (x_l = 2^-l x_0, the convention of OpenCV's pyramidal LK).
#pragma once

#include "patch_sampling.h"

#include <Eigen/Core>
#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

namespace ptzmr::tracking_internal {

struct PatchAlignOptions {
  // Defaults from ptzmr_patch_align_bench: window 31 at level 0 (a large window averages the
  // interpolation and quantisation error of more pixels: a third of cv LK 15's rms and coherent error);
  // 15 at the coarser levels, which only bring the point within reach of the next (same accuracy, 2/3
  // of the cost: the template is most of it); 3 levels hold 83 % of the points when the prediction is
  // 13 px off (2 levels: 53 %) for 1.2x the cost of 2.
  int window_px = 31;         // odd side of the square window at level 0
  int levels = 3;             // pyramid levels used (1 = full resolution only)
  int coarse_window_px = 15;  // the same at the coarser levels (0 = window_px)
  double window_sigma = 0.0;  // Gaussian weight's σ in level pixels; 0 = uniform weights
  int iterations = 20;        // Gauss–Newton iterations per level at most
  double stop_step_px = 1e-3; // stop a level when the step is below this (level-0 pixels)
  // Smallest eigenvalue of the template's weighted mean ∇T ∇T^T, (grey levels per pixel)², at level 0.
  double min_eigenvalue = 4.0;
  bool gain_offset = false; // estimate I ≈ α T + β per point

  void Check() const; // throws ptzmr::Error on a bad value
};

// Which points of a frame the aligner can follow from it: their level-0 template in that frame passes
// AlignPoint's tests (at least half the window inside, smallest eigenvalue of the weighted mean ∇T ∇T^T
// at least options.min_eigenvalue). A SIFT feature of a large, smooth blob is detected and matched but
// fails them; choosing anchors among the points that pass keeps the anchor set the pose was solved with
// (a set that loses a fifth of its points at the next frame shifts the pose by their share of the map's
// errors).
void FollowableMask(const cv::Mat& gray, const std::vector<Eigen::Vector2d>& px,
                    const PatchAlignOptions& options, std::vector<char>* mask);

struct PatchAlignResult {
  cv::Point2f position; // in the current frame (level-0 pixels)
  bool ok = false;
  float min_eigenvalue = 0.0f; // of the level-0 template, as min_eigenvalue
  float residual = 0.0f;       // weighted rms of I - T at the end, grey levels
  int iterations = 0;          // Gauss–Newton iterations over all levels
};

// Aligns each anchor_px[i] (anchor frame) into the current frame from start_px[i]; anchor_to_frame maps
// anchor pixels to the current (predicted) frame. Both pyramids in cv::buildOpticalFlowPyramid layout,
// with at least options.levels levels. *results is resized to anchor_px.size(); no exceptions (options
// are checked by the caller: Check()). Mismatched inputs yield all points not ok.
void AlignPatches(const std::vector<cv::Mat>& anchor_pyramid, const std::vector<cv::Point2f>& anchor_px,
                  const cv::Matx33d& anchor_to_frame, const std::vector<cv::Point2f>& start_px,
                  const std::vector<cv::Mat>& frame_pyramid, const PatchAlignOptions& options,
                  std::vector<PatchAlignResult>* results);

// The templates of an anchor set, sampled once and aligned into many frames: the template of anchor p,
// T(u) = A(H^-1(H(p) + u)), does not change when H gains a translation (H' = T_d H gives the same T), so
// a template sampled for one predicted pose serves later frames while the rest of the warp holds (Drift).
// Each anchor keeps the homography its template was sampled with: Refresh samples again only the anchors
// whose own template has drifted (the perspective part of a turn moves the frame's edges first).
// Each level of a template is sampled when Align first needs it. AlignPatches is Build(keep = false) +
// Align. Memory: 4 floats per window pixel per level and anchor (≈ 20 KB per anchor with the defaults).
class PatchTemplates {
public:
  // keep = false only records the inputs (Align then samples each template as it goes). The anchor
  // pyramid's levels are shared (cv::Mat), not copied: keep its pixels unchanged while in use.
  void Build(const std::vector<cv::Mat>& anchor_pyramid, const std::vector<cv::Point2f>& anchor_px,
             const cv::Matx33d& anchor_to_frame, const PatchAlignOptions& options, bool keep = true);
  // As AlignPatches, for the anchors of Build, start_px in their order.
  void Align(const std::vector<cv::Point2f>& start_px, const std::vector<cv::Mat>& frame_pyramid,
             std::vector<PatchAlignResult>* results);
  // The same for the anchors at indices `which` only (into Build's anchors); start_px and *results in
  // the order of `which` (an index out of range: all not ok). levels: the pyramid levels to go through
  // (at most the options', 0 = the options'): 1 when the starts are already within a pixel or so.
  void Align(const std::vector<int>& which, const std::vector<cv::Point2f>& start_px,
             const std::vector<cv::Mat>& frame_pyramid, std::vector<PatchAlignResult>* results,
             int levels = 0);
  // How far the template pixels' sources move if anchor_to_frame replaced the homographies the templates
  // were sampled with, translation aside: the largest shift of a window corner's source over the
  // anchors, anchor pixels (infinite when unusable). Sample again above about 0.1 px
  // (ptzmr_patch_align_bench's table of kept templates: up to 0.14 px costs nothing on the real
  // panorama, 0.28 px doubles the rms error).
  double Drift(const cv::Matx33d& anchor_to_frame) const;
  // The templates of the anchors at `which` whose own drift (as Drift, for that anchor) exceeds
  // max_drift_px, and those that had none, are sampled again through anchor_to_frame (each level when
  // Align next needs it); returns how many.
  int Refresh(const std::vector<int>& which, const cv::Matx33d& anchor_to_frame, double max_drift_px);
  std::size_t size() const { return anchor_px_.size(); }
  std::size_t Bytes() const;

private:
  // Anchor k's template is to be sampled through this homography (when Align next needs each level).
  void SetHomography(std::size_t k, const cv::Matx33d& anchor_to_frame, const cv::Matx33d& frame_to_anchor);
  bool SampleLevel(std::size_t k, int level, PatchAlignWorkspace* ws) const;
  double AnchorDrift(std::size_t k, const cv::Matx33d& anchor_to_frame,
                     const cv::Matx33d& frame_to_anchor) const;

  PatchAlignOptions options_;
  std::vector<cv::Mat> anchor_pyramid_;
  std::vector<cv::Point2f> anchor_px_;
  std::vector<cv::Matx33d> frame_to_anchor_; // per anchor: H^-1 of its template's sampling
  std::vector<cv::Point2d> centres_;         // per anchor: H(p), NaN when unusable
  bool valid_ = false;
  PatchAlignWorkspace fine_, coarse_;     // work buffers (level 0, coarser levels)
  std::vector<std::size_t> level_offset_; // floats into an anchor's block where level l starts
  std::size_t stride_ = 0;                // floats per anchor in store_
  std::vector<float> store_;              // per anchor and level: T, ∂T/∂x, ∂T/∂y, anchor weights
  // Per anchor and level: sampled, none (behind the camera), or stale (to sample at first use).
  enum : std::uint8_t { kStale = 0, kSampled = 1, kNone = 2 };
  std::vector<std::uint8_t> stored_;
};

} // namespace ptzmr::tracking_internal
