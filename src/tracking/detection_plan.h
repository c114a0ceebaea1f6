// Tracker internals: where and when to detect (issue 4: "detect when needed, only where needed").
//
// SIFT at 1280 × 720 costs ~115 ms of CPU, ten times the tracker's per-frame budget, so the tracker
// detects only when its followed points need it, and only where they do:
//  - the followed points' empty margins: how far from each side of the frame the nearest followed
//    points are (a robust k-th extreme). While panning, new content enters on one side and that side's
//    margin grows; after a zoom out, all four grow. A margin that has grown by strip_trigger of the
//    frame's size since the last detection asks for SIFT on that side's strip only (plus a border for
//    SIFT's support), whose features are matched to the key-rays seen there;
//  - a full-frame detection only when the followed set is weak (fewer than min_klt_points), after a
//    zoom of klt_max_scale_change that re-anchoring on the followed points cannot serve (fewer than
//    klt_reanchor_min_points; tracker.h), when the camera has come to
//    rest after a move (a still view is then posed on fresh SIFT positions, not on LK errors frozen
//    while moving), on the long safety schedule (sift_every_frames), or when the strips would cover
//    most of the frame.
// A strip job carries the followed inliers of its frame: the detection thread solves them with the
// strip's SIFT matches and returns the union as the next anchor set (one anchor frame, so one warp);
// a full-frame job returns its own SIFT inliers only.
#pragma once

#include "detection_worker.h"

#include <opencv2/core.hpp>
#include <vector>

namespace ptzmr::tracking_internal {

// Empty margins of a point set in a frame, px from each side (the whole size when there are no points).
struct Margins {
  double left = 0, right = 0, top = 0, bottom = 0;
};
Margins PointMargins(const std::vector<Eigen::Vector2d>& pixels, cv::Size size);
// Per side, the smaller of the two (coverage only improves by a detection or by content moving in).
Margins Min(const Margins& a, const Margins& b);

// The strips of a frame whose margin has grown by at least trigger_fraction of the frame's size since
// `baseline`; each reaches overlap_px into the covered part. Non-overlapping (top and bottom strips
// lie between the left and right ones).
std::vector<cv::Rect> EnteringStrips(const Margins& now, const Margins& baseline, cv::Size size,
                                     double trigger_fraction, int overlap_px);

// SIFT on the regions of gray (each cropped with border_px more on its sides inside the frame), in
// frame pixels. A keypoint closer than max(border_px / 4, 2.5 × size) to a crop side inside the frame
// is dropped (its blur and descriptor support were cut by the crop).
FeatureSet DetectRegions(SiftDetector& detector, const cv::Mat& gray, const std::vector<cv::Rect>& regions,
                         int border_px);

// Indices (into c) of the correspondences of mask kept for following: at most max_count, spread over a
// grid of cells_x × cells_y cells of the frame (strongest first in each cell, cells taken in turns), so
// that pan, tilt and focal length are all constrained by points across the whole frame, not only by
// the most textured part.
void KeepSpread(const std::vector<char>& mask, int max_count, cv::Size size, Correspondences* c);

} // namespace ptzmr::tracking_internal
