#include "ptzmr/tracking/tracker.h"
#include "ptzmr/util/error.h"

namespace ptzmr {

void TrackerOptions::Check() const {
  sift.Check();
  gated.Check();
  estimate.Check();
  relocalize_index.Check();
  Require(visible_margin_px >= 0, "tracker: visible margin must be >= 0");
  Require(lost_gate_radius_px >= gated.gate_radius_px,
          "tracker: lost gate radius must be >= the gate radius");
  Require(min_inliers >= 3, "tracker: min inliers must be at least 3");
  Require(min_inlier_ratio >= 0 && min_inlier_ratio <= 1, "tracker: min inlier ratio must be in [0, 1]");
  Require(klt_window_px >= 5 && klt_window_px % 2 == 1, "tracker: KLT window must be odd and >= 5");
  Require(klt_patch_window_px == 0 ||
              (klt_patch_window_px >= 5 && klt_patch_window_px <= 101 && klt_patch_window_px % 2 == 1),
          "tracker: the patch aligner's window must be 0 (off) or odd in [5, 101]");
  Require(klt_template_drift_px > 0, "tracker: template drift must be > 0");
  Require(klt_levels >= 0 && klt_levels <= 8, "tracker: KLT levels must be in [0, 8]");
  Require(klt_max_scale_change > 0 && klt_max_anchor_scale >= klt_max_scale_change,
          "tracker: KLT scale changes must be positive, the anchors' at least the detection's");
  Require(klt_reanchor_min_points >= min_inliers, "tracker: re-anchoring needs at least min_inliers points");
  Require(klt_detection_weight > 0 && klt_detection_weight <= 1,
          "tracker: the detection weight must be in (0, 1]");
  Require(klt_max_gap_s > 0, "tracker: KLT time gap must be positive");
  Require(klt_warp_tolerance >= 0, "tracker: KLT warp tolerance must be >= 0");
  Require(klt_loss_scale_px >= 0, "tracker: the followed frames' loss scale must be >= 0");
  Require(klt_iterations >= 1, "tracker: KLT iterations must be positive");
  Require(klt_max_fb_error_px > 0, "tracker: KLT forward-backward error must be positive");
  Require(sift_after_travel_fov >= 0, "tracker: sift_after_travel_fov must be >= 0");
  Require(sift_every_frames >= 1 && thread_sift_every_frames >= 1,
          "tracker: SIFT every N frames needs N >= 1");
  Require(strip_trigger > 0 && strip_trigger < 1, "tracker: strip trigger must be in (0, 1)");
  Require(max_strip_area > 0 && max_strip_area <= 1, "tracker: max strip area must be in (0, 1]");
  Require(min_klt_points >= min_inliers && max_klt_points >= min_klt_points,
          "tracker: need min_inliers <= min_klt_points <= max_klt_points");
  Require(lost_after_frames >= 0, "tracker: lost-after frames must be >= 0");
  Require(relocalize_max_keyrays >= 10, "tracker: relocalisation needs at least 10 key-rays");
  Require(detection_lag_frames >= 1, "tracker: detection lag must be at least one frame");
  Require(min_frame_stddev >= 0, "tracker: min frame stddev must be >= 0");
  Require(max_focal_change_log > 0 && max_axis_change_fov > 0,
          "tracker: plausibility bounds must be positive");
}

} // namespace ptzmr
