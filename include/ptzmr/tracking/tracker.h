// The live tracker (seed paper Sec. IV-B; issue 4): poses every frame (pan, tilt, focal) against a
// key-ray map.
//
// Per frame:
//  1. predict the pose: the motion model from the commands (motion_model.h) anchored at the last
//     tracked pose; without commands, constant velocity from the last two tracked poses;
//  2. KLT frames (the fast path): the last detection's inliers (the anchor set), each carrying its
//     key-ray, are followed with Lucas–Kanade from THEIR OWN frame straight into this one (no
//     frame-to-frame chain, so no drift; each anchor's template is sampled through the rotation-and-zoom
//     homography to the predicted pose, as LK follows translation only: patch_aligner.h); while the
//     anchors are few, the previous frame's other inliers frame to frame (point_follower.h). Each is started
//     at its key-ray's projection at the predicted pose. The pose is solved from these pixels, each
//     against a ray: an anchor's ray is fixed when its set is made, its pixel back-projected at the
//     detection's pose (anchor_rays.h: so the pose does not walk as anchors are lost), a chained
//     point's is its key-ray. So it is solved against the map at every detection (every
//     thread_sift_every_frames, or sift_every_frames on one thread, at most), between them against
//     rays fixed from it, and cannot drift far;
//  3. detections: SIFT, key-rays visible from the frame's pose plus a margin, spatially gated
//     ratio-test matching, RANSAC. When needed (src/tracking/detection_plan.h): on the whole frame
//     when the followed points thin out, after a zoom of klt_max_scale_change that re-anchoring on the
//     frame's own followed points (klt_reanchor_on_zoom) cannot serve, when the camera comes
//     to rest after a move, or on a safety schedule (thread_sift_every_frames, sift_every_frames); on the
//     entering strips only when new content comes into view (panning, zooming out). They run on the detection
//     thread (the second core; detection_worker.h); its inliers become the next anchor set (a strip
//     detection's together with the followed points re-anchored in its frame). SIFT frames on the
//     tracker's thread only when nothing else can pose the frame (nothing followed, or the followed
//     points give no pose: the first frame, after a bad frame or a gap, when lost), or without the
//     detection thread; their inliers become the anchor set too;
//  4. solve: two-point RANSAC and LM refinement (estimators layer, EstimatePtzPose); a followed
//     frame's LM with a tight robust loss (klt_loss_scale_px);
//  5. status (CONVENTIONS §4): `tracked` when the solve has at least min_inliers inliers; otherwise
//     `predicted` (the prediction) for up to lost_after_frames frames, then `lost`. While lost, with
//     no pose yet, or after a gap in time (klt_max_gap_s), SIFT frames match against the whole map
//     (vocabulary_index.h: a coarse vocabulary on the map's 8-bit descriptors, ≈ 7 bytes per
//     key-ray) with no prior: relocalisation; the frame is then matched again gated around the pose
//     found (relocalize_rematch).
// Determinism: with `deterministic` (the default) a detection submitted at frame k is used exactly at
// frame k + detection_lag_frames (the tracker waits for it if needed), so a file gives the same poses
// on every run whatever the load; without it, at the first frame it is ready (live streams).
// A bad frame (empty, black, featureless) yields `predicted`/`lost`, never an exception.
//
// Frame size: poses are in the frame's own pixels. A frame of another size than the map's camera uses
// the map's principal point and distortion scaled by width ratio (distortion coefficients act on
// normalized coordinates, so they do not change). A frame of another aspect ratio (a cropped stream) is
// tracked with its own centre as principal point when the map's camera has its principal point at the
// centre and no distortion; otherwise its frames are `lost` with a note saying why (the map's principal
// point and distortion would not apply to it).
#pragma once

#include "ptzmr/estimators/ptz_pose_estimator.h"
#include "ptzmr/features/matching.h"
#include "ptzmr/features/sift.h"
#include "ptzmr/io/dataset.h"
#include "ptzmr/map/keyray_map.h"
#include "ptzmr/tracking/motion_model.h"
#include "ptzmr/tracking/vocabulary_index.h"

#include <memory>
#include <opencv2/core.hpp>
#include <optional>
#include <string>
#include <vector>

namespace ptzmr {

// The tracker's SIFT: the strongest 2000 keypoints of a frame (the map keeps 4000 per view). On
// ptzmr_tracker_bench's six sequences they give the same anchors and poses as 4000, for a cheaper
// detection (fewer descriptors).
inline SiftOptions TrackerSiftOptions() {
  SiftOptions o;
  o.max_features = 2000;
  return o;
}

struct TrackerOptions {
  SiftOptions sift = TrackerSiftOptions(); // detection on SIFT frames
  GatedMatchOptions gated;                 // local matching around the prediction
  double visible_margin_px = 40.0;         // key-rays projected up to this far outside the frame
  double lost_gate_radius_px = 80.0;       // gate after a failed frame (the prediction is less certain)
  PtzPoseEstimateOptions estimate;         // RANSAC (max_error px), two-point solver, LM refinement
  int min_inliers = 12;                    // a solve with fewer inliers is not `tracked`
  double min_inlier_ratio = 0.25;

  // The fast path. use_klt = false runs SIFT on every frame (the paper's method; for benchmarks).
  bool use_klt = true;
  // cv::calcOpticalFlowPyrLK's window, levels and iterations: for the chain, and for the anchors when
  // klt_patch_window_px = 0 (the patch aligner uses klt_levels + 1 levels too, 20 iterations per
  // level, a 1e-3 px stop: patch_aligner.h).
  int klt_window_px = 15;
  int klt_levels = 3;
  int klt_iterations = 30; // LK iterations per level (stop earlier at 0.01 px steps)
  // Follow back and drop points that do not return (klt_max_fb_error_px). Off by default: RANSAC
  // against the key-rays rejects what it would, and it doubles LK's cost (ptzmr_tracker_bench
  // --forward-backward 1 measures it).
  bool klt_forward_backward = false;
  double klt_max_fb_error_px = 0.5;
  // LK follows translation only: across a zoom or turn the anchors' templates (or their frame) are
  // warped to the predicted pose (point_follower.h). Once the focal length has changed by
  // klt_max_scale_change (|ln f ratio|) since the anchors' frame they are re-anchored (below) or a
  // detection is asked for; anchors go beyond klt_max_anchor_scale.
  double klt_max_scale_change = 0.1;
  double klt_max_anchor_scale = 0.4;
  // Re-anchoring across a zoom: at klt_max_scale_change, the frame's followed inliers become the anchor
  // set instead (their templates sampled from this frame, at its scale; their positions the followed
  // ones, so each keeps its detection's SIFT error plus the aligner's small one). It costs one pyramid
  // where a detection costs a SIFT of the frame (~150 ms at 1280 x 720): on the bench's 18 sequences
  // 77 SIFT frames become 42 on one thread, with p95 errors no worse (ptzmr_tracker_bench --reanchor).
  // Only with at least klt_reanchor_min_points inliers: a set from fewer carries a larger error into
  // every later frame, and a weak view needs new points anyway, so it asks for a detection.
  bool klt_reanchor_on_zoom = true;
  int klt_reanchor_min_points = 100;
  // Pose an anchor set on rays fixed when it is made, each anchor's pixel back-projected at one pose of
  // its frame (src/tracking/anchor_rays.h), not on its key-ray: the pose then keeps the error of the
  // set's making instead of walking as anchors are lost (in a weak view, by up to 8 millidegrees on
  // ptzmr_tracker_bench). A detection's set is fixed at its pose refined on the inliers the aligner can
  // follow, moved back towards the old set's pose of that frame by 1 - klt_detection_weight (an
  // exponentially weighted mean of successive detections' errors; 1 = each detection's own). On
  // ptzmr_tracker_bench's 2 x 18 sequences (own start poses) p95 errors fell in 7 of 8 figures (tilt
  // 0.0034-0.0037 -> 0.0027-0.0030 deg, pan by up to a third), one-thread pan on one set rose 14 %;
  // weight 0.33 did worse than 0.5.
  bool klt_fix_anchor_rays = true;
  double klt_detection_weight = 0.5;
  // With klt_patch_window_px = 0, the anchor frame is warped only when the warp's linear part (scale,
  // shear from the rotation, ...) differs by more than this from identity, or from the last warp: over a
  // 15 px window 1 % moves the window's edge by 0.07 px, well inside what translation-only LK absorbs.
  double klt_warp_tolerance = 0.01;
  // Anchors are followed by the patch aligner (src/tracking/patch_aligner.h: inverse compositional LK,
  // each template sampled from the anchor's frame through the anchor-to-prediction homography, no
  // whole-frame warp) with this window at full resolution; 0: cv::calcOpticalFlowPyrLK on the warped
  // frame (klt_window_px, klt_warp_tolerance). The templates are sampled again once the homography has
  // moved their sources by klt_template_drift_px (translation aside).
  int klt_patch_window_px = 31;
  double klt_template_drift_px = 0.1;
  // Choose each anchor set among the inliers the aligner can follow (FollowableMask, patch_aligner.h),
  // so the set the pose is solved with is the set followed. Off: it was measured before the fixed rays
  // (klt_fix_anchor_rays), which took away what it mended (lost points moving the pose); with them, on
  // ptzmr_tracker_bench's 18 sequences of set A it does not help (p95 pan / tilt: detection thread
  // 0.00164 / 0.00269 -> 0.00190 / 0.00264 deg, one thread 0.00284 / 0.00300 -> 0.00296 / 0.00279, 53
  // SIFT frames instead of 47). (Its wrong locks in the RTSP reconnection test, 3 of 23 runs under load,
  // were on live frames stamped by arrival, which the wrong locks found since came from:
  // src/io/stream_time.h; not measured again.)
  bool klt_followable_anchors = false;
  // Followed frames are refined with a Cauchy loss of this scale (px) instead of estimate.refine's
  // (Huber, 2 px, for a SIFT frame's matches against key-rays): on fixed rays an anchor's residual is
  // the aligner's error alone (0.02-0.07 px), and the few anchors it leaves 1-2 px off on another
  // compression of the same view (along an edge, on a smooth blob) moved the whole pose while inside
  // RANSAC's 2 px (ptzmr_tracker_bench, seed 25's still start: tilt -2.0 millidegrees on the SIFT
  // frame, -3.4 on the frames after it, -2.3 with this loss). On its 2 x 18 sequences, p95 pan / tilt
  // pooled: detection thread 0.00161 / 0.00256 -> 0.00135 / 0.00253 deg, one thread (detecting every
  // 50 frames) 0.00189 / 0.00288 -> 0.00174 / 0.00270; focal median 0.0051-0.0070 -> 0.0047-0.0062 %;
  // 0.25 px did as well. 0: estimate.refine's loss.
  double klt_loss_scale_px = 0.5;
  // A relocalised frame (matched against the whole map, whose ratio test keeps fewer matches: its
  // nearest neighbours come from everywhere) is matched again gated around the pose found, as a tracked
  // SIFT frame is, and kept when that gives more inliers. A sequence's first detection is held until
  // the next (one thread: until the view turns or sift_every_frames): on ptzmr_tracker_bench seed 18's
  // still start was held at -3.3 millidegrees of tilt, -2.2 once matched again (per-frame SIFT: -0.7).
  bool relocalize_rematch = true;
  // KLT follows only between frames this close in time: across a longer gap (a stream that stopped
  // and came back, a paused file, frames late under load) the view may have jumped, and LK on a
  // repetitive scene can lock onto a consistent but wrong shift. The next frame is then a SIFT frame
  // relocalised against the whole map (a gate around the stale pose could lock one period off too).
  double klt_max_gap_s = 0.5;
  // Detections when needed, where needed (src/tracking/detection_plan.h): a full-frame detection when
  // fewer than min_klt_points are followed, or at least every sift_every_frames (a safety schedule;
  // thread_sift_every_frames with the detection thread, where a detection costs the tracker's thread
  // nothing and each one, fused into the anchors' rays (klt_detection_weight), averages their error
  // down: on ptzmr_tracker_bench's 2 x 18 sequences 25 instead of 50 takes the detection thread's pan
  // p95 from 0.93-1.03x per-frame SIFT's to 0.80-0.86x, tilt p95 from 1.03-1.09x to 1.00-1.01x; on one
  // thread 35 instead of 50, with the followed frames' loss and the relocalisations matched again,
  // takes pooled p95 pan / tilt from 0.00157 / 0.00271 deg to 0.00151 / 0.00242, per-frame SIFT's
  // 0.00195 / 0.00255, for 128 SIFT frames in 3600 instead of 100; 25 gave 0.00137 / 0.00243 at about
  // 100 frames/s of one core);
  // SIFT on a side's strip only once that side's margin without followed points has grown by
  // strip_trigger of the frame's size (new content entering while panning or zooming out), the whole
  // frame instead when the strips would cover more than max_strip_area of it.
  int sift_every_frames = 35;
  // On one thread also once the view has turned by this fraction of its width since the last SIFT frame
  // (0: never). A followed pose walks with the pan after a detection, not with time (seed 7: -0.9 to
  // -3.6 millidegrees over a 22 deg pan; about -e x pan for the detection's focal error e, as rays
  // fixed at a focal length off by e predict, though refining that focal length did not help:
  // README); the detection thread's strip detections hold it. At 0.4 on ptzmr_tracker_bench's 2 x 18
  // sequences, one thread (sift_every_frames then 50): pan p95 0.00284 -> 0.00193 deg (set A, where 0.4
  // and 0.25 were tried) and 0.00201 -> 0.00171 (set B, held out), tilt p95 0.00300 -> 0.00302 and
  // 0.00290 -> 0.00279; 47 -> 53 and 47 -> 47 SIFT frames.
  double sift_after_travel_fov = 0.4;
  int thread_sift_every_frames = 25;
  int min_klt_points = 40;
  int max_klt_points = 300; // inliers kept for following (spread over the frame, strongest first)
  double strip_trigger = 0.08;
  double max_strip_area = 0.5;

  // Detection on a second thread: SIFT of frame k runs there while the tracker follows frames k+1, ...
  // with KLT; its matches are followed from frame k into frame k + detection_lag_frames and added to
  // the followed points. deterministic: the result is taken exactly at that frame (waiting for it if
  // needed), so a file gives the same poses on every run; otherwise at the first frame after k where
  // it is ready (live streams). detection_thread = false: detections are SIFT frames on the tracker's
  // thread (whole frames only).
  bool detection_thread = true;
  // 5, not 10: a zoom's anchors then come from a frame nearer in scale (ptzmr_tracker_bench: tilt p95
  // 0.0025 deg against 0.0037 at 10 on its sequence); it costs wall time only when a full-frame SIFT
  // (~115 ms at 1280 x 720) is not done within 5 frames.
  int detection_lag_frames = 5;
  bool deterministic = true;

  // Loss and relocalisation.
  int lost_after_frames = 5;               // failed frames in a row before `lost`
  int relocalize_max_keyrays = 200000;     // size of the global index (strongest key-rays)
  VocabularyIndexOptions relocalize_index; // vocabulary_index.h

  // A solve against a prediction is accepted only near it: |ln(f / f_pred)| at most this, and the
  // optical axis within this many half fields of view of the predicted one.
  double max_focal_change_log = 0.3;
  double max_axis_change_fov = 1.0;

  // A frame whose grey-level standard deviation is below this is featureless: `predicted` at once.
  double min_frame_stddev = 2.0;

  void Check() const; // throws Error
};

struct TrackerFrameResult {
  PtzPose pose;
  PoseStatus status = PoseStatus::kLost;
  int inliers = 0;
  bool sift_frame = false;                              // SIFT ran (else KLT only)
  bool relocalized = false;                             // matched against the whole map
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero(); // of (pan_rad, tilt_rad, focal_px)
  double seconds = 0.0;                                 // tracking time of this frame (decode excluded)
  std::string note; // why a frame was not tracked ("black frame", "too few matches", ...)
};

// Detection jobs given to the detection thread, by kind (detection_plan.h).
struct TrackerDetections {
  int full = 0;   // SIFT on the whole frame
  int strips = 0; // SIFT on the entering strips only
};

// Memory the tracker holds beyond the map.
struct TrackerMemory {
  std::size_t relocalization_index = 0; // vocabulary index (scales with the map; built on first need)
  std::size_t frame_buffers = 0;        // grey frame and KLT pyramids (scale with the frame size)
  std::size_t other = 0;                // followed points, per-frame buffers
  std::size_t total() const { return relocalization_index + frame_buffers + other; }
};

class Tracker {
public:
  // map_camera: the camera the map was built with (its size, principal point, distortion). The map
  // must outlive the tracker. motion: the motion model of this run (its commands), or nullopt.
  Tracker(const KeyRayMap& map, const CameraIntrinsics& map_camera, const TrackerOptions& options,
          std::optional<MotionModel> motion = std::nullopt);
  ~Tracker();
  Tracker(const Tracker&) = delete;
  Tracker& operator=(const Tracker&) = delete;

  // Poses one frame (8-bit, 1 or 3 channels) taken at t_s. Never throws on the frame's content.
  TrackerFrameResult Track(const cv::Mat& image, double t_s);

  // A frame that was never seen (dropped in live mode): the predicted pose, status predicted/lost.
  TrackerFrameResult Skip(double t_s);

  // Optional start pose (e.g. the camera's reading) used as the first prediction.
  void SetInitialPose(const PtzPose& pose, double t_s);

  // The input was interrupted (a reconnected stream): the pose and everything followed from before are
  // forgotten (last poses, failures, followed points, anchors, pending detection), so the next frame is
  // relocalised against the whole map. The relocalisation index and frame buffers are kept.
  void Reset();

  // Bytes the tracker holds beyond the map (relocalisation index, KLT state, buffers).
  std::size_t MemoryBytes() const { return Memory().total(); }
  TrackerMemory Memory() const;
  // CPU seconds the detection thread has spent detecting (0 without it).
  double DetectionThreadSeconds() const;
  TrackerDetections Detections() const;

private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

} // namespace ptzmr
