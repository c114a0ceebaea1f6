// Tracker internals: following features between detections with Lucas–Kanade.
//
// Two sources of followed points, each keeping its key-ray:
//  - the anchor set: the inliers of the last detection (SIFT on the detection thread, or a SIFT frame on
//    the tracker's thread), followed from THEIR OWN frame straight into each later frame, so they do
//    not drift (no frame-to-frame chain). The view may have zoomed or turned since the anchors' frame:
//    by default (klt_patch_window_px > 0) each anchor's template is sampled from that frame through the
//    homography of a rotating and zooming camera to the predicted pose, x' ~ K' R'^T R K^-1 x (Hartley &
//    Zisserman, Sec. 8.4), and aligned by inverse compositional LK with a gain and offset
//    (patch_aligner.h; the templates kept until the homography drifts by klt_template_drift_px).
//    Otherwise the whole anchor frame is warped to the predicted pose and cv::calcOpticalFlowPyrLK
//    (Bouguet 2000) follows from it. Either way the motion left to find is the prediction's error, a
//    near translation. The aligner's window of 31 px at full resolution has a third of cv LK 15's
//    per-point error on rendered pairs (ptzmr_patch_align_bench) and brings the tracker's p95 near
//    per-frame SIFT's (ptzmr_tracker_bench);
//  - the chain: the previous frame's inliers that the anchors did not give (anchors lost on the way, an
//    older anchor set's points), followed frame to frame with cv::calcOpticalFlowPyrLK.
// An anchor followed by the aligner starts where the homography puts it (AlignFromProbes: a spread
// subset of probes goes through every level; when their shifts fit a similarity within a pixel, the
// others start moved by it and are aligned at full resolution only). A chained point, and an anchor
// followed by cv LK, starts at its key-ray's projection at the predicted pose (forward–backward checked
// with klt_forward_backward).
#pragma once

#include "detection_worker.h"
#include "patch_aligner.h"

#include <opencv2/core.hpp>
#include <optional>
#include <vector>

namespace ptzmr::tracking_internal {

// A pyramid as cv::buildOpticalFlowPyramid makes it for this window, with each level's derivatives
// (needed where LK follows FROM the pyramid) or without (a frame LK only follows into: 2.5x cheaper).
void BuildKltPyramid(const cv::Mat& gray, const TrackerOptions& options, std::vector<cv::Mat>* out,
                     bool with_derivatives = true);

// The patch aligner's options for the tracker's anchors.
PatchAlignOptions AnchorAlignOptions(const TrackerOptions& options);
// Clears mask[i] where the aligner cannot follow c.pixels[i] from gray (FollowableMask; nothing unless
// klt_followable_anchors, or when the anchors are followed by cv LK): the inliers an anchor set is
// chosen from.
void KeepFollowable(const cv::Mat& gray, const TrackerOptions& options, const Correspondences& c,
                    std::vector<char>* mask);

class PointFollower {
public:
  PointFollower(const KeyRayMap& map, const TrackerOptions& options);

  // Forgets every followed point and pyramid (a gap in time, a bad frame, a new frame size).
  void Reset();
  // Builds the current frame's pyramid (call once per frame before Follow).
  void BeginFrame(const cv::Mat& gray);
  // The end of a frame: its pyramid becomes the previous one (keep), or nothing is chained from it.
  void EndFrame(bool keep);

  // A new anchor set: inlier pixels of the frame of (gray, pyramid) seen at pose; replaces the old one.
  void SetAnchors(cv::Mat gray, std::vector<cv::Mat> pyramid, const Correspondences& inliers,
                  const PtzPose& pose);
  // The same for inliers of the current frame (a SIFT frame on the tracker's thread).
  void SetAnchorsFromCurrent(const cv::Mat& gray, const Correspondences& inliers, const PtzPose& pose);
  // The points followed frame to frame from this frame on: the current solve's inliers.
  void SetTracks(const Correspondences& inliers);

  // Anchors, then chained points not among them, followed into the current frame (appended to *out).
  // Anchors that fail are dropped for good; an anchor set older than klt_max_anchor_scale goes. The
  // chain is followed only while fewer than half of max_klt_points anchors are found (LK is the costly
  // part, and a chained point drifts where an anchor does not).
  void Follow(const std::optional<PtzPose>& prediction, const CameraIntrinsics& intrinsics,
              Correspondences* out);

  bool empty() const { return anchor_px_.empty() && track_px_.empty(); }
  std::size_t num_tracks() const { return track_px_.size(); }
  double anchor_focal_px() const { return anchor_px_.empty() ? 0.0 : anchor_pose_.focal_px; }
  std::size_t FrameBufferBytes() const;
  std::size_t OtherBytes() const;

private:
  // Follows from_px (of from_pyramid; each started at its key-ray's projection at the prediction) into the
  // current pyramid with cv LK; appends survivors to *out, marks them in kept_mask.
  void FollowKlt(const std::vector<cv::Mat>& from_pyramid, const std::vector<cv::Point2f>& from_px,
                 const std::vector<int>& ids, const std::vector<float>& strength,
                 const std::optional<PtzPose>& prediction, const CameraIntrinsics& intrinsics,
                 Correspondences* out, std::vector<char>* kept_mask);
  // Anchors followed by the patch aligner (patch_aligner.h; klt_patch_window_px > 0): their templates
  // sampled through the anchor-to-prediction homography, again when it drifts by klt_template_drift_px.
  void AlignAnchors(const std::optional<PtzPose>& prediction, const CameraIntrinsics& intrinsics,
                    Correspondences* out);
  // The anchors (anchor_slot_, started at next_) aligned into aligned_: a spread subset of probes first,
  // through every level; the others at level 0 alone when the probes show the prediction is good.
  void AlignFromProbes();
  // Where each of `ids` is started in the current frame: its key-ray projected at the prediction, else
  // `fallback` (the point's own position), into *starts.
  void StartPositions(const std::vector<int>& ids, const std::vector<cv::Point2f>& fallback,
                      const std::optional<PtzPose>& prediction, const CameraIntrinsics& intrinsics,
                      std::vector<cv::Point2f>* starts) const;
  // The anchor pyramid warped to the predicted pose (cached while the warp's linear part stays within
  // 1 %); nullptr when the anchor frame serves as it is.
  const std::vector<cv::Mat>* WarpedAnchors(const std::optional<PtzPose>& prediction,
                                            const CameraIntrinsics& intrinsics);

  const KeyRayMap& map_;
  TrackerOptions options_;

  std::vector<cv::Mat> pyramid_, prev_pyramid_;
  // Anchor set: the detection's frame, its pyramid, its pose, and the pyramid warped by warp_.
  cv::Mat anchor_gray_, warped_gray_;
  std::vector<cv::Mat> anchor_pyramid_, warped_pyramid_;
  cv::Matx33d warp_; // anchor frame -> warped pyramid
  bool warped_valid_ = false;
  PtzPose anchor_pose_;
  std::vector<cv::Point2f> anchor_px_;
  std::vector<int> anchor_ids_;
  std::vector<float> anchor_strength_; // |SIFT response| of the detection (to keep the strongest)
  PatchAlignOptions align_options_;
  PatchTemplates templates_;
  bool templates_built_ = false;
  std::vector<int> anchor_slot_; // each anchor's index in templates_
  std::vector<PatchAlignResult> aligned_;
  static constexpr std::size_t kProbes = 24, kMinProbes = 8;
  static constexpr double kOneLevelPx = 0.75, kTwoLevelsPx = 1.5, kMaxShortcutShiftPx = 2.0;
  std::vector<int> probe_which_, rest_which_;
  std::vector<cv::Point2f> probe_start_, rest_start_;
  std::vector<PatchAlignResult> probe_result_, rest_result_;
  std::vector<char> is_probe_;
  // Chain: the previous frame's inliers.
  std::vector<cv::Point2f> track_px_;
  std::vector<int> track_ids_;
  std::vector<float> track_strength_;

  // Buffers reused per frame.
  std::vector<int> anchor_found_;
  std::vector<char> kept_;
  std::vector<cv::Point2f> from_px_, next_, back_, chain_px_;
  std::vector<int> chain_ids_;
  std::vector<float> chain_strength_;
  std::vector<uchar> status_, back_status_;
  std::vector<float> error_;
};

} // namespace ptzmr::tracking_internal
