#include "ptzmr/tracking/tracker.h"

#include "anchor_rays.h"
#include "detection_plan.h"
#include "detection_worker.h"
#include "frame_checks.h"
#include "point_follower.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace ptzmr {

namespace {

using Clock = std::chrono::steady_clock;
using tracking_internal::Correspondences;

struct StampedPose {
  PtzPose pose;
  double t_s = 0.0;
};

// A followed frame's estimate: estimate's, with the tighter loss when one is set (klt_loss_scale_px).
PtzPoseEstimateOptions FollowedEstimate(const TrackerOptions& options) {
  PtzPoseEstimateOptions estimate = options.estimate;
  if (options.klt_loss_scale_px > 0) {
    estimate.refine.loss = RobustLoss::kCauchy;
    estimate.refine.loss_scale_px = options.klt_loss_scale_px;
  }
  return estimate;
}

// The angle between two poses' optical axes (rad).
double AxisAngle(const PtzPose& a, const PtzPose& b) {
  return AngleBetween(MountFromCam(a.pan_rad, a.tilt_rad).col(2), MountFromCam(b.pan_rad, b.tilt_rad).col(2));
}

struct Solve {
  bool ok = false;
  PtzPose pose;
  int inliers = 0;
  std::vector<char> inlier_mask;
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
};

} // namespace

struct Tracker::Impl {
  const KeyRayMap& map;
  CameraIntrinsics map_camera;
  TrackerOptions options;
  PtzPoseEstimateOptions followed_estimate; // FollowedEstimate(options)
  std::optional<MotionModel> motion;
  SiftDetector detector;

  // Frame geometry (set from the first frame's size).
  cv::Size frame_size;
  CameraIntrinsics intrinsics;
  bool geometry_ok = false;
  std::string geometry_note;

  // History.
  std::optional<StampedPose> last, before_last; // tracked poses
  std::optional<StampedPose> last_output;       // whatever was reported last
  int failures = 0;                             // failed frames in a row
  long long frame_number = 0;                   // frames seen
  std::optional<double> last_frame_t_s;         // time of the last frame given to Track
  long long last_detection = -1000000;          // frame of the last detection (SIFT frame or job)
  long long last_full_detection = -1000000;     // ... of the last full-frame one
  // The followed points' empty margins at their best since the last detection (detection_plan.h).
  tracking_internal::Margins coverage;
  // New anchors: the points first followed from them set `coverage` afresh (anchors the follower cannot
  // follow, featureless to the patch aligner, do not count as covering their part of the frame).
  bool coverage_from_next = true;
  int rest_frames = 0;           // tracked frames in a row without motion
  bool moved_since_full = false; // the camera moved since the last full-frame detection

  // KLT: anchors (the last detection's inliers, followed from their own frame) and the chain
  // (point_follower.h).
  cv::Mat gray_buffer;
  tracking_internal::PointFollower follower;
  double detection_focal_px = 0.0;  // focal length at the last detection (SIFT frame or job)
  std::optional<PtzPose> sift_pose; // the last SIFT frame's pose (one thread: sift_after_travel_fov)
  // The rays the anchor set is posed on, fixed when it is made (anchor_rays.h).
  tracking_internal::AnchorRays anchor_rays;

  // Detection thread and the frame its job was submitted at.
  std::unique_ptr<tracking_internal::DetectionWorker> worker;
  long long job_frame = -1;

  // Relocalisation index over the strongest key-rays (built on first need).
  std::unique_ptr<VocabularyIndex> global_index;

  // Buffers reused per frame.
  std::vector<int> visible;
  std::vector<Eigen::Vector2d> predicted_px;
  Correspondences current;

  Impl(const KeyRayMap& m, const CameraIntrinsics& cam, const TrackerOptions& o,
       std::optional<MotionModel> mm)
      : map(m), map_camera(cam), options(o), followed_estimate(FollowedEstimate(o)), motion(std::move(mm)),
        detector(o.sift), follower(m, o) {
    if (options.use_klt && options.detection_thread)
      worker = std::make_unique<tracking_internal::DetectionWorker>(map, options);
  }

  // A detection farther than this from the old anchors' pose of its frame is not fused with it (Fused):
  // 10x per-frame SIFT's p95 error on ptzmr_tracker_bench (0.002 deg at f = 1300 px is 0.045 px).
  static constexpr double kMaxLinkPx = 0.5;

  void ResetTracks() {
    follower.Reset();
    anchor_rays.Reset();
    if (worker)
      worker->Discard();
  }

  // Forgets the pose and everything derived from it (a reconnected stream may show any view): no
  // prediction is left, so the next frame is relocalised against the whole map. A match gated around
  // a stale pose can lock onto a repeated structure (a facade's windows) one period off.
  void ForgetPose() {
    ResetTracks();
    last.reset();
    before_last.reset();
    last_output.reset();
    failures = 0;
    last_frame_t_s.reset();
    detection_focal_px = 0.0;
    sift_pose.reset();
  }

  void SetGeometry(cv::Size size) {
    frame_size = size;
    ResetTracks();
    geometry_note.clear();
    geometry_ok = tracking_internal::FrameIntrinsics(map_camera, size, &intrinsics, &geometry_note);
  }

  std::optional<PtzPose> Predict(double t_s) const {
    if (last) {
      if (motion)
        return motion->Predict(last->pose, last->t_s, t_s);
      // Constant velocity only over short gaps (a stale velocity is worse than none).
      if (before_last && t_s - last->t_s < 1.0 && last->t_s - before_last->t_s < 1.0) {
        return PredictConstantVelocity(before_last->pose, before_last->t_s, last->pose, last->t_s, t_s);
      }
      return last->pose;
    }
    if (last_output)
      return last_output->pose;
    return std::nullopt;
  }

  Eigen::Vector3d Ray(int id) const { return map[static_cast<std::size_t>(id)].ray_in_mount.cast<double>(); }

  // A solve far from the prediction is a wrong consensus, not a fast move: the prediction's error
  // is a fraction of the field of view, and the focal length changes by a few percent per frame.
  // Angular residuals in px scale with the focal length, so a degenerate solve with a tiny focal
  // length would make every match an inlier: bound it to a plausible field of view too.
  bool Plausible(const PtzPose& pose, const std::optional<PtzPose>& prediction) const {
    const double width = static_cast<double>(intrinsics.width);
    if (pose.focal_px < 0.1 * width || pose.focal_px > 200.0 * width)
      return false;
    if (!prediction)
      return true;
    if (std::abs(std::log(pose.focal_px / prediction->focal_px)) > options.max_focal_change_log)
      return false;
    const double half_fov = std::atan(0.5 * width / prediction->focal_px);
    return AxisAngle(pose, *prediction) <= options.max_axis_change_fov * half_fov;
  }

  // RANSAC + LM on the correspondences in `current`; followed: they are a KLT frame's followed points,
  // refined with the tighter loss (klt_loss_scale_px).
  Solve SolvePose(const std::optional<PtzPose>& prediction, bool followed = false) const {
    Solve out;
    if (static_cast<int>(current.size()) < options.min_inliers)
      return out;
    const double focal_guess = prediction ? prediction->focal_px : 0.0;
    const PtzPoseEstimateReport r =
        EstimatePtzPose(current.pixels, current.rays, intrinsics,
                        followed ? followed_estimate : options.estimate, focal_guess);
    if (!r.success || !std::isfinite(r.pose.focal_px) || r.pose.focal_px <= 0)
      return out;
    out.inliers = r.ransac.num_inliers;
    out.inlier_mask = r.ransac.inlier_mask;
    out.pose = r.pose;
    out.covariance = r.refine.covariance;
    out.ok = out.inliers >= options.min_inliers &&
             out.inliers >= options.min_inlier_ratio * static_cast<double>(current.size()) &&
             Plausible(out.pose, prediction);
    return out;
  }

  // Keeps the inliers of `current` (spread over the frame, detection_plan.h): followed frame to frame
  // next.
  void SeedTracks(const Solve& s) {
    tracking_internal::KeepSpread(s.inlier_mask, options.max_klt_points, frame_size, &current);
    follower.SetTracks(current);
  }

  // The detection thread's result, when due, becomes the anchor set (point_follower.h). Deterministic:
  // taken exactly detection_lag_frames after its frame (waiting for it), whatever the load.
  void TakeDetection() {
    if (!worker || !worker->pending())
      return;
    const bool due = frame_number >= job_frame + options.detection_lag_frames;
    if (options.deterministic ? !due : !worker->Ready())
      return;
    tracking_internal::DetectionResult r = worker->Take();
    if (r.ok && r.gray.size() == frame_size) {
      coverage_from_next = true;
      FixRays(r.inliers, Fused(r.job_pose, r.rays_pose).AddedTo(r.rays_pose));
      follower.SetAnchors(std::move(r.gray), std::move(r.pyramid), r.inliers, r.pose);
    }
  }

  // |ln f ratio| between pose and the anchors' frame: LK's anchors are warped by it, and beyond
  // klt_max_scale_change they are sampled again at the frame's scale (CanReanchor) or a fresh detection
  // is wanted (the detection's SIFT scales fit the frame again).
  bool Zoomed(const PtzPose& pose) const {
    return detection_focal_px > 0 &&
           std::abs(std::log(pose.focal_px / detection_focal_px)) > options.klt_max_scale_change;
  }
  // The view has turned by more than sift_after_travel_fov of its width since the last SIFT frame.
  bool Travelled(const PtzPose& pose) const {
    if (!sift_pose || options.sift_after_travel_fov <= 0)
      return false;
    const double fov = 2.0 * std::atan(0.5 * static_cast<double>(intrinsics.width) / pose.focal_px);
    return AxisAngle(pose, *sift_pose) > options.sift_after_travel_fov * fov;
  }
  bool CanReanchor(std::size_t followed_inliers) const { // (on the KLT path only)
    return options.klt_reanchor_on_zoom &&
           static_cast<int>(followed_inliers) >= options.klt_reanchor_min_points;
  }
  // A new anchor set's rays: its pixels back-projected at pose (anchor_rays.h).
  void FixRays(const Correspondences& anchors, const PtzPose& pose) {
    if (options.klt_fix_anchor_rays)
      anchor_rays.Fix(anchors, pose, intrinsics);
  }
  // A detection's anchors replace a set that posed the same frame at old: the shift from the detection's
  // pose that holds the new set a fraction 1 - klt_detection_weight of the way back to old. None when
  // they disagree by more than kMaxLinkPx (a wrong lock on either side would be spread).
  tracking_internal::PoseDelta Fused(const PtzPose& old, const PtzPose& detected) const {
    const tracking_internal::PoseDelta d = tracking_internal::PoseDelta::Between(old, detected);
    if (!(d.Pixels(detected.focal_px, frame_size.width) <= kMaxLinkPx))
      return {};
    return d.Scaled(1.0 - options.klt_detection_weight);
  }
  // After a zoom: this frame's followed inliers (`current`, kept by SeedTracks) become the anchor set.
  void ReanchorAfterZoom(const cv::Mat& gray, const PtzPose& pose) {
    if (!Zoomed(pose) || !CanReanchor(current.size()))
      return;
    FixRays(current, pose);
    follower.SetAnchorsFromCurrent(gray, current, pose);
    detection_focal_px = pose.focal_px; // (not the strips' coverage: no new content came with it)
  }

  // Hands this frame to the detection thread when the followed points (`current`, this frame's
  // inliers) need it (detection_plan.h): the whole frame when they are weak or on the safety schedule,
  // the entering strips when a side's margin has grown, a re-anchoring after a zoom.
  void MaybeSubmitDetection(const cv::Mat& gray, const PtzPose& pose) {
    using tracking_internal::DetectionKind;
    if (!worker)
      return; // detections are SIFT frames on this thread: none of this state is read
    const tracking_internal::Margins now = tracking_internal::PointMargins(current.pixels, frame_size);
    coverage = coverage_from_next ? now : tracking_internal::Min(coverage, now);
    coverage_from_next = false;
    // At rest: the image moved less than kRestPx since the last tracked frame.
    constexpr double kRestPx = 0.2;
    const bool at_rest = last && std::abs(pose.pan_rad - last->pose.pan_rad) * pose.focal_px < kRestPx &&
                         std::abs(pose.tilt_rad - last->pose.tilt_rad) * pose.focal_px < kRestPx &&
                         std::abs(std::log(pose.focal_px / last->pose.focal_px)) * intrinsics.width < kRestPx;
    rest_frames = at_rest ? rest_frames + 1 : 0;
    moved_since_full = moved_since_full || !at_rest;
    if (worker->pending())
      return;
    const bool weak = static_cast<int>(current.size()) < options.min_klt_points;
    const bool safety = frame_number - last_full_detection >= options.thread_sift_every_frames;
    // Come to rest after a move: the points followed through it (re-anchored with the strips, warped
    // across the zoom) are replaced by a fresh detection, so a still camera is posed on SIFT positions
    // of its own view as per-frame SIFT would be, not on errors frozen while moving.
    const bool settled = moved_since_full && rest_frames >= 3;
    std::vector<cv::Rect> strips = tracking_internal::EnteringStrips(
        now, coverage, frame_size, options.strip_trigger, static_cast<int>(options.gated.gate_radius_px));
    const bool zoomed = Zoomed(pose);
    if (!weak && !safety && !settled && !zoomed && strips.empty())
      return;
    double strip_area = 0.0;
    for (const cv::Rect& r : strips)
      strip_area += r.area();
    tracking_internal::DetectionJob job;
    // (No strips here means one of the others holds.)
    const bool full =
        weak || safety || settled || zoomed || strip_area > options.max_strip_area * frame_size.area();
    job.kind = full ? DetectionKind::kFull : DetectionKind::kStrips;
    if (job.kind == DetectionKind::kStrips) {
      job.strips = std::move(strips);
      job.followed = current;
    }
    job.frame = frame_number;
    job.gray = gray.clone();
    job.pose = pose;
    job.intrinsics = intrinsics;
    worker->Submit(std::move(job));
    job_frame = frame_number;
    last_detection = frame_number;
    if (full) {
      last_full_detection = frame_number;
      moved_since_full = false;
    }
    detection_focal_px = pose.focal_px;
  }

  TrackerFrameResult Fail(const std::optional<PtzPose>& prediction, double t_s, const std::string& note) {
    TrackerFrameResult r;
    ++failures;
    r.status =
        failures > options.lost_after_frames || !prediction ? PoseStatus::kLost : PoseStatus::kPredicted;
    r.pose = prediction ? *prediction : PtzPose{};
    if (!prediction)
      r.pose.focal_px = map_camera.width > 0 ? map_camera.width : 1.0;
    r.note = note;
    last_output = StampedPose{r.pose, t_s};
    return r;
  }

  // reported: the pose to report instead of s.pose (a SIFT frame's: the one its anchors' rays are fixed
  // at).
  TrackerFrameResult Succeed(const Solve& s, double t_s, bool sift_frame, bool relocalized,
                             const std::optional<PtzPose>& reported = std::nullopt) {
    TrackerFrameResult r;
    r.pose = reported.value_or(s.pose);
    r.status = PoseStatus::kTracked;
    r.inliers = s.inliers;
    r.covariance = s.covariance;
    r.sift_frame = sift_frame;
    r.relocalized = relocalized;
    failures = 0;
    before_last = last;
    last = StampedPose{s.pose, t_s};
    last_output = last;
    return r;
  }

  // A tracked SIFT frame: its inliers become the anchor set and the points followed frame to frame.
  // old_anchors_pose: this frame posed by the old anchors, when they could (fused with s: Fused).
  TrackerFrameResult SucceedSift(const Solve& s, const cv::Mat& gray, double t_s, bool relocalized,
                                 const std::optional<PtzPose>& old_anchors_pose) {
    // The pose its anchors' rays are fixed at, and reported (anchor_rays.h).
    PtzPose fixed = s.pose;
    if (options.use_klt && options.klt_fix_anchor_rays) {
      fixed = tracking_internal::FollowablePose(gray, options, current, s.inlier_mask, s.pose, intrinsics);
      if (old_anchors_pose && !relocalized)
        fixed = Fused(*old_anchors_pose, fixed).AddedTo(fixed);
    }
    Solve followed = s; // the anchors: inliers the aligner can follow (point_follower.h)
    tracking_internal::KeepFollowable(gray, options, current, &followed.inlier_mask);
    SeedTracks(followed);
    detection_focal_px = s.pose.focal_px;
    sift_pose = s.pose;
    last_full_detection = frame_number;
    moved_since_full = false;
    coverage_from_next = true;
    if (options.use_klt) {
      FixRays(current, fixed);
      follower.SetAnchorsFromCurrent(gray, current, s.pose);
      follower.EndFrame(true);
    }
    return Succeed(s, t_s, true, relocalized, fixed);
  }

  TrackerFrameResult TrackFrame(const cv::Mat& image, double t_s) {
    const std::optional<PtzPose> prediction = Predict(t_s);
    ++frame_number;
    if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
      ResetTracks();
      return Fail(prediction, t_s, "bad frame (empty or not 8-bit grey/BGR)");
    }
    if (image.size() != frame_size)
      SetGeometry(image.size());
    if (!geometry_ok)
      return Fail(prediction, t_s, geometry_note);
    if (image.channels() == 3)
      cv::cvtColor(image, gray_buffer, cv::COLOR_BGR2GRAY);
    const cv::Mat gray = image.channels() == 3 ? gray_buffer : image;
    if (tracking_internal::LatticeStddev(gray) < options.min_frame_stddev) {
      ResetTracks();
      return Fail(prediction, t_s, "featureless frame");
    }
    // Nothing is followed across a gap in time (or time going back): the view may have jumped.
    const bool gap =
        last_frame_t_s && (t_s - *last_frame_t_s > options.klt_max_gap_s || t_s < *last_frame_t_s);
    last_frame_t_s = t_s;
    if (gap)
      ResetTracks();

    // Fast path: follow the anchors and the previous inliers. SIFT on this thread only when nothing
    // else can pose the frame (nothing to follow, or the followed points give no pose), or as the
    // scheduled detection without a detection thread (the anchors are then followed still, for their
    // pose of the frame to fuse with the SIFT frame's: Fused).
    std::optional<PtzPose> old_anchors_pose;
    if (options.use_klt) {
      follower.BeginFrame(gray);
      TakeDetection();
      const bool sift_due =
          follower.empty() ||
          (!worker && (frame_number - last_detection >= options.sift_every_frames ||
                       static_cast<int>(follower.num_tracks()) < options.min_klt_points ||
                       (prediction && Zoomed(*prediction) && !CanReanchor(follower.num_tracks())) ||
                       (prediction && Travelled(*prediction))));
      if (!follower.empty() && (!sift_due || options.klt_fix_anchor_rays)) {
        current.clear();
        follower.Follow(prediction, intrinsics, &current);
        anchor_rays.Substitute(&current);
        const Solve s = SolvePose(prediction, true);
        if (s.ok && sift_due)
          old_anchors_pose = s.pose;
        if (s.ok && !sift_due) {
          SeedTracks(s);
          ReanchorAfterZoom(gray, s.pose);
          MaybeSubmitDetection(gray, s.pose);
          follower.EndFrame(true);
          return Succeed(s, t_s, false, false);
        }
      }
    }

    // SIFT frame: local matching around the prediction, then the whole map if that fails.
    last_detection = frame_number;
    if (worker)
      worker->Discard();
    const FeatureSet features = detector.Detect(gray);
    if (features.empty()) {
      follower.EndFrame(false);
      return Fail(prediction, t_s, "no features");
    }
    // After a gap the prediction is stale: the view may have moved anywhere the camera can go in that
    // time (0.4-1 s between frames under load at 5 deg/s is 55-100 px off, beyond the gate), and a gate
    // around it can leave the ratio test one candidate per feature on a repeated structure, a wrong
    // offset that passes. Relocalise against the whole map instead: its ratio test sees every repeat.
    if (prediction && !gap) {
      GatedMatchOptions gated = options.gated;
      gated.gate_radius_px = failures > 0 ? options.lost_gate_radius_px : options.gated.gate_radius_px;
      tracking_internal::MatchVisible(map, features, *prediction, intrinsics, options.visible_margin_px,
                                      gated, &visible, &predicted_px, &current);
      const Solve s = SolvePose(prediction);
      if (s.ok)
        return SucceedSift(s, gray, t_s, false, old_anchors_pose);
    }
    // Relocalise: no pose yet, after a gap, or failed twice in a row (a single bad match set is more
    // likely than a prediction far off).
    if (!prediction || gap || failures >= 1 || !last) {
      if (!global_index)
        global_index = tracking_internal::BuildRelocalizationIndex(map, options);
      tracking_internal::MatchGlobal(map, *global_index, features, &current);
      const Solve s = SolvePose(std::nullopt);
      if (s.ok && options.relocalize_rematch) {
        // Matched again, gated around the pose found (relocalize_rematch).
        Correspondences global = std::move(current);
        tracking_internal::MatchVisible(map, features, s.pose, intrinsics, options.visible_margin_px,
                                        options.gated, &visible, &predicted_px, &current);
        const Solve gated = SolvePose(s.pose);
        if (gated.ok && gated.inliers > s.inliers)
          return SucceedSift(gated, gray, t_s, true, std::nullopt);
        current = std::move(global);
      }
      if (s.ok)
        return SucceedSift(s, gray, t_s, true, std::nullopt);
    }
    follower.EndFrame(false);
    return Fail(prediction, t_s, "too few consistent matches");
  }
};

Tracker::Tracker(const KeyRayMap& map, const CameraIntrinsics& map_camera, const TrackerOptions& options,
                 std::optional<MotionModel> motion) {
  options.Check();
  Require(!map.empty(), "tracker: the map has no key-rays");
  impl_ = std::make_unique<Impl>(map, map_camera, options, std::move(motion));
}

Tracker::~Tracker() = default;

TrackerFrameResult Tracker::Track(const cv::Mat& image, double t_s) {
  const Clock::time_point start = Clock::now();
  TrackerFrameResult r;
  try {
    r = impl_->TrackFrame(image, t_s);
  } catch (const std::exception& e) {
    // Never stop on a frame: anything unexpected from a library is a failed frame.
    r = impl_->Fail(impl_->Predict(t_s), t_s, std::string("error: ") + e.what());
  }
  r.seconds = std::chrono::duration<double>(Clock::now() - start).count();
  return r;
}

TrackerFrameResult Tracker::Skip(double t_s) {
  const std::optional<PtzPose> prediction = impl_->Predict(t_s);
  TrackerFrameResult r;
  r.status = prediction ? PoseStatus::kPredicted : PoseStatus::kLost;
  r.pose = prediction ? *prediction : PtzPose{};
  r.note = "dropped";
  return r;
}

void Tracker::Reset() {
  impl_->ForgetPose();
}

void Tracker::SetInitialPose(const PtzPose& pose, double t_s) {
  impl_->last_output = StampedPose{pose, t_s};
}

TrackerMemory Tracker::Memory() const {
  const Impl& m = *impl_;
  TrackerMemory out;
  if (m.global_index)
    out.relocalization_index = m.global_index->MemoryBytes();
  out.frame_buffers =
      m.gray_buffer.empty() ? 0 : static_cast<std::size_t>(m.gray_buffer.dataend - m.gray_buffer.datastart);
  out.frame_buffers += m.follower.FrameBufferBytes();
  out.other = sizeof(Impl) + m.follower.OtherBytes();
  out.other += m.visible.capacity() * sizeof(int) + m.predicted_px.capacity() * sizeof(Eigen::Vector2d);
  const Correspondences& c = m.current;
  out.other += c.pixels.capacity() * sizeof(Eigen::Vector2d) + c.rays.capacity() * sizeof(Eigen::Vector3d) +
               c.ids.capacity() * sizeof(int) + c.strength.capacity() * sizeof(float);
  return out;
}

double Tracker::DetectionThreadSeconds() const {
  return impl_->worker ? impl_->worker->busy_seconds() : 0.0;
}

TrackerDetections Tracker::Detections() const {
  TrackerDetections out;
  if (impl_->worker) {
    const tracking_internal::DetectionCounts c = impl_->worker->counts();
    out.full = c.full;
    out.strips = c.strips;
  }
  return out;
}

} // namespace ptzmr
