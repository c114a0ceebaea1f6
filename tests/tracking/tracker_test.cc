// The tracker end to end on a synthetic sequence with exact truth: the built-in scene, a key-ray map
// built from views at their exact poses, a commanded move rendered at 640 × 360. Accuracy (aligned
// errors, CONVENTIONS §6) against the issue's targets; recovery after a fully covered second; frames
// of another size; bad input through the command line.
#include "../../src/tracking/detection_plan.h" // tracker internals: where and when to detect
#include "ptzmr/features/sift.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/io/csv.h"
#include "ptzmr/map/map_file.h"
#include "ptzmr/synth/builtin_scene.h"
#include "ptzmr/synth/dataset_synth.h"
#include "ptzmr/synth/view_render.h"
#include "ptzmr/tracking/tracker.h"
#include "testing/exact_view_map.h"
#include "testing/testing.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <gtest/gtest.h>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

namespace ptzmr {
namespace {

constexpr int kWidth = 640, kHeight = 360;
constexpr double kFps = 25.0;

struct Scene {
  cv::Mat panorama;
  CameraIntrinsics camera = CameraIntrinsics::Centered(kWidth, kHeight);
  KeyRayMap map;
  std::vector<PtzPose> truth; // live frames
  std::vector<cv::Mat> frames;
};

// Built once per test executable: panorama, map from exact view poses, a 60-frame commanded move.
const Scene& GetScene() {
  static const Scene scene = [] {
    Scene s;
    s.panorama = MakeBuiltinPanorama(2048, 7);
    SiftOptions sift;
    sift.max_features = 3000;
    s.map = ptzmr::testing::KeyRaysOfExactViews(s.panorama, s.camera, {-60.0, -36.0, -12.0, 12.0, 36.0, 60.0},
                                                {-30.0, -15.0, 0.0, 15.0}, 500.0, sift);
    CommandedMoveOptions law;
    law.start_pan_deg = -10.0;
    law.start_tilt_deg = -8.0;
    law.start_focal_px = 620.0;
    law.pan_min_deg = -35.0;
    law.pan_max_deg = 35.0;
    law.tilt_min_deg = -18.0;
    law.tilt_max_deg = 2.0;
    law.focal_min_px = 550.0;
    law.focal_max_px = 900.0;
    const CommandedMotion motion(law, MakeCommandSchedule(law, 60 / kFps, 5));
    for (int i = 0; i < 60; ++i) {
      const TimedPose p = motion.At(i / kFps);
      s.truth.push_back(PtzPose::FromDegrees(p.pan_deg, p.tilt_deg, p.focal_px));
      s.frames.push_back(RenderView(s.panorama, s.truth.back(), s.camera));
    }
    return s;
  }();
  return scene;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}
double Percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0
                   : v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

struct Accuracy {
  double pan_median = 0, pan_p95 = 0, tilt_median = 0, tilt_p95 = 0, focal_median = 0;
  double tracked_fraction = 0;
};

Accuracy Evaluate(const std::vector<TrackerFrameResult>& results, const std::vector<PtzPose>& truth) {
  std::vector<double> dpan, dtilt, dfocal;
  int tracked = 0;
  for (std::size_t i = 0; i < results.size(); ++i) {
    if (results[i].status != PoseStatus::kTracked)
      continue;
    ++tracked;
    dpan.push_back(WrapDeg(results[i].pose.pan_deg() - truth[i].pan_deg()));
    dtilt.push_back(std::abs(results[i].pose.tilt_deg() - truth[i].tilt_deg()));
    dfocal.push_back(std::abs(results[i].pose.focal_px - truth[i].focal_px) / truth[i].focal_px);
  }
  const double offset = Median(dpan); // the aligned errors of CONVENTIONS §6
  for (double& d : dpan)
    d = std::abs(d - offset);
  Accuracy a;
  a.pan_median = Median(dpan);
  a.pan_p95 = Percentile(dpan, 0.95);
  a.tilt_median = Median(dtilt);
  a.tilt_p95 = Percentile(dtilt, 0.95);
  a.focal_median = Median(dfocal);
  a.tracked_fraction = static_cast<double>(tracked) / static_cast<double>(results.size());
  std::printf(
      "aligned errors (offset %.5f deg): pan median %.5f p95 %.5f deg, tilt median %.5f p95 %.5f deg, "
      "focal median %.4f %%, tracked %.1f %%\n",
      offset, a.pan_median, a.pan_p95, a.tilt_median, a.tilt_p95, 100 * a.focal_median,
      100 * a.tracked_fraction);
  return a;
}

void ExpectIssueTargets(const Accuracy& a) {
  EXPECT_LE(a.pan_median, 0.01);
  EXPECT_LE(a.tilt_median, 0.01);
  EXPECT_LE(a.pan_p95, 0.03);
  EXPECT_LE(a.tilt_p95, 0.03);
  EXPECT_LE(a.focal_median, 0.001);
  EXPECT_GE(a.tracked_fraction, 0.995);
}

TEST(Tracker, MeetsTheAccuracyTargetsWithKltBetweenSiftFrames) {
  const Scene& s = GetScene();
  Tracker tracker(s.map, s.camera, TrackerOptions{});
  std::vector<TrackerFrameResult> results;
  int sift_frames = 0;
  for (std::size_t i = 0; i < s.frames.size(); ++i) {
    results.push_back(tracker.Track(s.frames[i], static_cast<double>(i) / kFps));
    sift_frames += results.back().sift_frame ? 1 : 0;
  }
  EXPECT_LT(sift_frames, static_cast<int>(s.frames.size()) / 2); // the fast path is taken
  ExpectIssueTargets(Evaluate(results, s.truth));
}

// The other way to follow anchors (klt_patch_window_px = 0): cv::calcOpticalFlowPyrLK on the anchor frame
// warped to the predicted pose meets the targets too.
TEST(Tracker, MeetsTheAccuracyTargetsWithCvLkOnTheWarpedAnchorFrame) {
  const Scene& s = GetScene();
  TrackerOptions options;
  options.klt_patch_window_px = 0;
  Tracker tracker(s.map, s.camera, options);
  std::vector<TrackerFrameResult> results;
  for (std::size_t i = 0; i < s.frames.size(); ++i)
    results.push_back(tracker.Track(s.frames[i], static_cast<double>(i) / kFps));
  ExpectIssueTargets(Evaluate(results, s.truth));
}

// With the detection thread, a file gives the same poses on every run (detections are used at a fixed
// frame, however long they take), and the thread does the SIFT work: no SIFT frame on the tracker's
// thread in the steady state.
TEST(Tracker, DetectionThreadIsDeterministic) {
  const Scene& s = GetScene();
  std::vector<std::vector<TrackerFrameResult>> runs;
  for (int run = 0; run < 2; ++run) {
    Tracker tracker(s.map, s.camera, TrackerOptions{});
    runs.emplace_back();
    for (std::size_t i = 0; i < s.frames.size(); ++i) // detections asked for while it pans and zooms
      runs.back().push_back(tracker.Track(s.frames[i], static_cast<double>(i) / kFps));
    EXPECT_GT(tracker.DetectionThreadSeconds(), 0.0);
  }
  int sift_frames = 0;
  for (std::size_t i = 0; i < runs[0].size(); ++i) {
    EXPECT_EQ(runs[0][i].pose.pan_rad, runs[1][i].pose.pan_rad) << i;
    EXPECT_EQ(runs[0][i].pose.tilt_rad, runs[1][i].pose.tilt_rad) << i;
    EXPECT_EQ(runs[0][i].pose.focal_px, runs[1][i].pose.focal_px) << i;
    EXPECT_EQ(runs[0][i].inliers, runs[1][i].inliers) << i;
    sift_frames += runs[0][i].sift_frame ? 1 : 0;
  }
  EXPECT_EQ(sift_frames, 1); // the first frame (relocalisation); the rest on the detection thread
}

// Detect when needed: a still camera asks for no detection after its first frame but the safety
// schedule's (every thread_sift_every_frames: one in 40 frames; the old schedule detected every 10).
TEST(Tracker, StillCameraAsksOnlyForTheSafetyDetections) {
  const Scene& s = GetScene();
  const PtzPose still = PtzPose::FromDegrees(-0.3, -5.6, 638.0);
  const cv::Mat frame = RenderView(s.panorama, still, s.camera);
  for (const int every : {25, 1000}) {
    TrackerOptions options;
    options.thread_sift_every_frames = every;
    Tracker tracker(s.map, s.camera, options);
    for (int i = 0; i < 40; ++i)
      ASSERT_EQ(tracker.Track(frame, i / kFps).status, PoseStatus::kTracked) << i;
    EXPECT_EQ(tracker.Detections().full, every == 25 ? 1 : 0) << every;
    EXPECT_EQ(tracker.Detections().strips, 0) << every;
  }
}

// Detect only where needed: a steady pan brings new content in on one side; it is detected on that
// strip only, never on the whole frame, at the issue's accuracy.
TEST(Tracker, PanIsDetectedOnTheEnteringStripOnly) {
  const Scene& s = GetScene();
  std::vector<PtzPose> truth;
  std::vector<TrackerFrameResult> results;
  TrackerOptions options;
  options.thread_sift_every_frames = 1000; // (the safety schedule aside)
  Tracker tracker(s.map, s.camera, options);
  for (int i = 0; i < 48; ++i) { // 0.5 deg (5.2 px) per frame: 40 % of the width in all
    truth.push_back(PtzPose::FromDegrees(-20.0 + 0.5 * i, -6.0, 600.0));
    results.push_back(tracker.Track(RenderView(s.panorama, truth.back(), s.camera), i / kFps));
    ASSERT_EQ(results.back().status, PoseStatus::kTracked) << i << " " << results.back().note;
  }
  EXPECT_EQ(tracker.Detections().full, 0);
  EXPECT_GE(tracker.Detections().strips, 2);
  ExpectIssueTargets(Evaluate(results, truth));
}

// One thread: a pan of 24 deg, 0.43 of the 56 deg field of view, asks for a SIFT frame once it has gone
// 0.4 of it (sift_after_travel_fov), and for none with the travel trigger off; the issue's accuracy
// either way.
TEST(Tracker, OneThreadDetectsAgainAfterTurningByPartOfTheView) {
  const Scene& s = GetScene();
  for (const double travel : {0.4, 0.0}) {
    SCOPED_TRACE("travel " + std::to_string(travel));
    std::vector<PtzPose> truth;
    std::vector<TrackerFrameResult> results;
    TrackerOptions options;
    options.detection_thread = false;
    options.sift_every_frames = 1000; // (the safety schedule aside)
    options.sift_after_travel_fov = travel;
    Tracker tracker(s.map, s.camera, options);
    int sift_frames = 0, first_after_start = -1;
    for (int i = 0; i < 48; ++i) { // 0.5 deg per frame
      truth.push_back(PtzPose::FromDegrees(-20.0 + 0.5 * i, -6.0, 600.0));
      results.push_back(tracker.Track(RenderView(s.panorama, truth.back(), s.camera), i / kFps));
      ASSERT_EQ(results.back().status, PoseStatus::kTracked) << i << " " << results.back().note;
      sift_frames += results.back().sift_frame ? 1 : 0;
      if (i > 0 && results.back().sift_frame && first_after_start < 0)
        first_after_start = i;
    }
    const double fov_deg = RadToDeg(2.0 * std::atan(0.5 * kWidth / 600.0));
    if (travel > 0) {
      EXPECT_EQ(sift_frames, 2);
      // About where the axis has turned by 0.4 of the field of view from frame 0 (at tilt -6 deg the
      // axis turns by 0.5 cos 6 deg per frame).
      EXPECT_NEAR(first_after_start, 0.4 * fov_deg / (0.5 * std::cos(DegToRad(6.0))), 1.0);
    } else {
      EXPECT_EQ(sift_frames, 1);
    }
    ExpectIssueTargets(Evaluate(results, truth));
  }
}

// A still view whose band of rows 120-159 comes 1.5 px to the right after the first frame (a part of the
// scene that moved, or that the aligner follows along an edge): its followed points stay inliers (RANSAC
// keeps 2 px), and the followed frames' robust loss (klt_loss_scale_px) keeps them from moving the pose.
// Without it (Huber at 2 px, as a SIFT frame's) they pull pan by about the band's share of the
// followed points times 1.5 px.
TEST(Tracker, FollowedPointsOffByAPixelHardlyMoveThePose) {
  const Scene& s = GetScene();
  const PtzPose still = PtzPose::FromDegrees(-0.3, -5.6, 638.0);
  const cv::Mat frame = RenderView(s.panorama, still, s.camera);
  cv::Mat shifted = frame.clone();
  const cv::Rect band(0, 120, kWidth, 40);
  const cv::Mat to_right = (cv::Mat_<double>(2, 3) << 1, 0, 1.5, 0, 1, 0);
  cv::Mat moved;
  cv::warpAffine(frame, moved, to_right, frame.size(), cv::INTER_LINEAR, cv::BORDER_REPLICATE);
  moved(band).copyTo(shifted(band));
  double shift_px[2] = {0, 0};
  for (const double scale : {TrackerOptions{}.klt_loss_scale_px, 0.0}) {
    SCOPED_TRACE("loss scale " + std::to_string(scale));
    TrackerOptions options;
    options.detection_thread = false;
    options.klt_loss_scale_px = scale;
    Tracker tracker(s.map, s.camera, options);
    const TrackerFrameResult first = tracker.Track(frame, 0.0);
    ASSERT_EQ(first.status, PoseStatus::kTracked) << first.note;
    for (int i = 1; i < 5; ++i) {
      const TrackerFrameResult r = tracker.Track(shifted, i / kFps);
      ASSERT_EQ(r.status, PoseStatus::kTracked) << r.note;
      ASSERT_FALSE(r.sift_frame) << i;
      shift_px[scale > 0 ? 0 : 1] = (r.pose.pan_rad - first.pose.pan_rad) * still.focal_px;
    }
  }
  std::printf("pan moved by %.3f px with the followed frames' loss, %.3f px without\n", shift_px[0],
              shift_px[1]);
  EXPECT_LT(std::abs(shift_px[0]), 0.1) << "with the followed frames' loss";
  EXPECT_GT(std::abs(shift_px[1]), 0.25) << "with a SIFT frame's loss (the test's premise)";
}

// SIFT on a strip reports frame pixels, and away from the strip's cut side the keypoints are those of
// the whole frame.
TEST(DetectionPlan, StripKeypointsAreThoseOfTheWholeFrame) {
  const Scene& s = GetScene();
  cv::Mat gray;
  cv::cvtColor(s.frames[0], gray, cv::COLOR_BGR2GRAY);
  SiftDetector detector(SiftOptions{});
  const FeatureSet whole = detector.Detect(gray);
  const cv::Rect strip(kWidth - 160, 0, 160, kHeight); // the crop starts at x = 432, a multiple of 16
  const FeatureSet part = tracking_internal::DetectRegions(detector, gray, {strip}, 48);
  ASSERT_GT(part.size(), 20u);
  int same = 0;
  for (const cv::KeyPoint& k : part.keypoints) {
    EXPECT_GE(k.pt.x, strip.x);
    double best = 1e9;
    for (const cv::KeyPoint& w : whole.keypoints)
      best = std::min(best, static_cast<double>(cv::norm(w.pt - k.pt)));
    same += best < 0.01 ? 1 : 0;
  }
  std::printf("%d of %zu strip keypoints within 0.01 px of a whole-frame one\n", same, part.size());
  EXPECT_GE(same, static_cast<int>(0.9 * static_cast<double>(part.size())));
}

TEST(DetectionPlan, MarginsAndEnteringStrips) {
  using tracking_internal::Margins;
  const cv::Size size(640, 360);
  std::vector<Eigen::Vector2d> px;
  for (int i = 0; i < 50; ++i)
    px.emplace_back(100.0 + 8.0 * i, 20.0 + 6.0 * i); // x in [100, 492], y in [20, 314]
  const Margins m = tracking_internal::PointMargins(px, size);
  EXPECT_NEAR(m.left, 116.0, 1e-9); // the third point from each side
  EXPECT_NEAR(m.right, 639.0 - 476.0, 1e-9);
  EXPECT_NEAR(m.top, 32.0, 1e-9);
  EXPECT_NEAR(m.bottom, 359.0 - 302.0, 1e-9);
  // Only the right margin grew by more than 8 % of the width: one strip there, 20 px into the points.
  Margins baseline = m;
  baseline.right = m.right - 60.0;
  const std::vector<cv::Rect> strips = tracking_internal::EnteringStrips(m, baseline, size, 0.08, 20);
  ASSERT_EQ(strips.size(), 1u);
  EXPECT_EQ(strips[0], cv::Rect(640 - 163 - 20, 0, 163 + 20, 360));
  EXPECT_TRUE(tracking_internal::EnteringStrips(m, m, size, 0.08, 20).empty());
}

TEST(DetectionPlan, KeptPointsAreSpreadOverTheFrame) {
  tracking_internal::Correspondences c;
  for (int i = 0; i < 100; ++i) { // strong points crowded top left, weak ones spread along the bottom
    const bool crowd = i < 80;
    c.pixels.emplace_back(crowd ? 10.0 + 0.5 * i : 8.0 * (i - 80) * 4.0, crowd ? 10.0 : 350.0);
    c.rays.emplace_back(0.0, 0.0, 1.0);
    c.ids.push_back(i);
    c.strength.push_back(crowd ? 10.0f : 1.0f);
  }
  tracking_internal::KeepSpread(std::vector<char>(100, 1), 30, cv::Size(640, 360), &c);
  ASSERT_EQ(c.size(), 30u);
  int bottom = 0;
  for (const Eigen::Vector2d& p : c.pixels)
    bottom += p.y() > 300.0 ? 1 : 0;
  EXPECT_GE(bottom, 8); // every bottom cell is taken before the crowded cell's second point
}

// A zoom of 1.5x in 40 frames while panning, tracked from its first frame: the results and the number
// of SIFT frames on the tracker's thread.
struct ZoomRun {
  std::vector<PtzPose> truth;
  std::vector<TrackerFrameResult> results;
  int sift_frames = 0;
  TrackerDetections detections;
};
ZoomRun TrackZoom(const TrackerOptions& options) {
  const Scene& s = GetScene();
  constexpr int kFrames = 40;
  ZoomRun run;
  Tracker tracker(s.map, s.camera, options);
  for (int i = 0; i < kFrames; ++i) {
    const double u = static_cast<double>(i) / (kFrames - 1);
    run.truth.push_back(PtzPose::FromDegrees(-6.0 + 8.0 * u, -4.0 - 2.0 * u, 560.0 * std::pow(1.5, u)));
    run.results.push_back(tracker.Track(RenderView(s.panorama, run.truth.back(), s.camera), i / kFps));
    EXPECT_EQ(run.results.back().status, PoseStatus::kTracked) << i << " " << run.results.back().note;
    run.sift_frames += run.results.back().sift_frame ? 1 : 0;
  }
  run.detections = tracker.Detections();
  return run;
}

// The anchors are followed through the zoom (their templates sampled through the homography to the
// predicted pose, point_follower.h; re-anchored at each 10 %, or detected on the detection thread), so
// the only SIFT frame on the tracker's thread is the first; and still the issue's accuracy, with the focal
// length followed.
TEST(Tracker, ZoomIsFollowedWithNoSiftFrameOnTheTrackerThread) {
  const ZoomRun run = TrackZoom(TrackerOptions{});
  EXPECT_EQ(run.sift_frames, 1);
  ExpectIssueTargets(Evaluate(run.results, run.truth));
}

// ln 1.5 is four steps of klt_max_scale_change (0.1): without re-anchoring, each is a SIFT frame on one
// thread (or a full-frame detection on the detection thread); re-anchored on the followed points
// instead, the zoom needs none, at the issue's accuracy.
TEST(Tracker, ZoomIsReanchoredOnItsFollowedPointsInsteadOfDetected) {
  for (const bool thread : {false, true}) {
    for (const bool reanchor : {true, false}) {
      SCOPED_TRACE(std::string(thread ? "detection thread" : "one thread") +
                   (reanchor ? ", re-anchoring" : ", detecting"));
      TrackerOptions options;
      options.detection_thread = thread;
      options.klt_reanchor_on_zoom = reanchor;
      options.sift_every_frames = options.thread_sift_every_frames = 1000; // (the safety schedule aside)
      const ZoomRun run = TrackZoom(options);
      const int zoom_detections = thread ? run.detections.full : run.sift_frames - 1;
      if (reanchor)
        EXPECT_EQ(zoom_detections, 0);
      else
        EXPECT_GE(zoom_detections, 3);
      ExpectIssueTargets(Evaluate(run.results, run.truth));
    }
  }
}

TEST(Tracker, PerFrameSiftMeetsTheTargetsToo) {
  const Scene& s = GetScene();
  TrackerOptions options;
  options.use_klt = false;
  Tracker tracker(s.map, s.camera, options);
  std::vector<TrackerFrameResult> results;
  for (std::size_t i = 0; i < s.frames.size(); ++i) {
    results.push_back(tracker.Track(s.frames[i], static_cast<double>(i) / kFps));
    EXPECT_TRUE(results.back().sift_frame);
  }
  ExpectIssueTargets(Evaluate(results, s.truth));
}

TEST(Tracker, BlackSecondGivesPredictedThenRecoversWithinFiveFrames) {
  const Scene& s = GetScene();
  Tracker tracker(s.map, s.camera, TrackerOptions{});
  const cv::Mat black = cv::Mat::zeros(kHeight, kWidth, CV_8UC3);
  const int cover_from = 15, cover_to = 15 + static_cast<int>(kFps); // one second fully covered
  int first_tracked_after = -1;
  for (int i = 0; i < static_cast<int>(s.frames.size()); ++i) {
    const bool covered = i >= cover_from && i < cover_to;
    const TrackerFrameResult r =
        tracker.Track(covered ? black : s.frames[static_cast<std::size_t>(i)], i / kFps);
    if (covered) {
      EXPECT_NE(r.status, PoseStatus::kTracked) << i;
      EXPECT_TRUE(std::isfinite(r.pose.pan_rad) && r.pose.focal_px > 0) << i;
    } else if (i >= cover_to && r.status == PoseStatus::kTracked && first_tracked_after < 0) {
      first_tracked_after = i;
      EXPECT_LT(std::abs(WrapDeg(r.pose.pan_deg() - s.truth[static_cast<std::size_t>(i)].pan_deg())), 0.05);
    }
  }
  ASSERT_GE(first_tracked_after, cover_to);
  EXPECT_LT(first_tracked_after - cover_to, 5);
}

// A stream that stops and comes back at another view (a reconnection): after the gap in time no
// point is followed from before it, so no frame is reported `tracked` at a wrong pose.
std::vector<TrackerFrameResult> TrackAcrossAJump(const TrackerOptions& options) {
  const Scene& s = GetScene();
  Tracker tracker(s.map, s.camera, options);
  std::vector<TrackerFrameResult> after;
  for (int i = 30; i < 60; ++i)
    tracker.Track(s.frames[static_cast<std::size_t>(i)], i / kFps);
  for (int i = 0; i < 20; ++i) // the stream starts again from its first frame, 2 s later
    after.push_back(tracker.Track(s.frames[static_cast<std::size_t>(i)], 60 / kFps + 2.0 + i / kFps));
  return after;
}

TEST(Tracker, NothingFollowedAcrossAGapInTime) {
  const Scene& s = GetScene();
  const std::vector<TrackerFrameResult> after = TrackAcrossAJump(TrackerOptions{});
  int tracked = 0;
  for (std::size_t i = 0; i < after.size(); ++i) {
    if (after[i].status != PoseStatus::kTracked)
      continue;
    ++tracked;
    EXPECT_LT(std::abs(WrapDeg(after[i].pose.pan_deg() - s.truth[i].pan_deg())), 0.05) << i;
    EXPECT_LT(std::abs(after[i].pose.tilt_deg() - s.truth[i].tilt_deg()), 0.05) << i;
    EXPECT_LT(std::abs(after[i].pose.focal_px / s.truth[i].focal_px - 1.0), 0.005) << i;
  }
  EXPECT_GE(tracked, 15); // back within a few frames
}

// The facade's windows repeat every ~4.5 deg of pan: a view one period away from the old pose, matched
// in a gate around that pose, finds the neighbouring windows' key-rays (one candidate per feature, so
// the ratio test passes) and comes out `tracked` one period off, or not at all (issue 4's flake).
const PtzPose kStill = PtzPose::FromDegrees(-0.3, -5.6, 638.0);
const PtzPose kOnePeriodAway = PtzPose::FromDegrees(-6.0, -7.0, 600.0);

// Five frames of the still view at 0 … 4 / kFps, each tracked.
void TrackStill(Tracker* tracker, const Scene& s) {
  const cv::Mat still = RenderView(s.panorama, kStill, s.camera);
  for (int i = 0; i < 5; ++i)
    ASSERT_EQ(tracker->Track(still, i / kFps).status, PoseStatus::kTracked) << i;
}

void ExpectPosedAt(const TrackerFrameResult& r, const PtzPose& truth) {
  ASSERT_EQ(r.status, PoseStatus::kTracked) << r.note;
  EXPECT_LT(std::abs(WrapDeg(r.pose.pan_deg() - truth.pan_deg())), 0.05) << r.pose.pan_deg();
  EXPECT_LT(std::abs(r.pose.tilt_deg() - truth.tilt_deg()), 0.05) << r.pose.tilt_deg();
  EXPECT_LT(std::abs(r.pose.focal_px / truth.focal_px - 1.0), 0.005) << r.pose.focal_px;
}

// Reset() (a reconnected stream) forgets the pose: the next frame, with no gap in time, is relocalised
// against the whole map, not matched around the old pose.
TEST(Tracker, ResetForgetsThePose) {
  const Scene& s = GetScene();
  Tracker tracker(s.map, s.camera, TrackerOptions{});
  ASSERT_NO_FATAL_FAILURE(TrackStill(&tracker, s));
  tracker.Reset();
  EXPECT_EQ(tracker.Skip(5 / kFps).status, PoseStatus::kLost); // no pose to predict from
  const TrackerFrameResult r = tracker.Track(RenderView(s.panorama, kOnePeriodAway, s.camera), 5 / kFps);
  EXPECT_TRUE(r.relocalized);
  ExpectPosedAt(r, kOnePeriodAway);
}

// A relocalised frame is matched again gated around the pose the whole map gave (relocalize_rematch):
// the whole map's ratio test, whose neighbours come from everywhere, keeps fewer of its matches.
TEST(Tracker, RelocalisedFrameIsMatchedAgainAroundItsPose) {
  const Scene& s = GetScene();
  const cv::Mat frame = RenderView(s.panorama, kStill, s.camera);
  int inliers[2] = {0, 0};
  for (const bool rematch : {true, false}) {
    TrackerOptions options;
    options.relocalize_rematch = rematch;
    Tracker tracker(s.map, s.camera, options);
    const TrackerFrameResult r = tracker.Track(frame, 0.0);
    EXPECT_TRUE(r.relocalized);
    ExpectPosedAt(r, kStill);
    inliers[rematch ? 0 : 1] = r.inliers;
  }
  EXPECT_GT(inliers[0], inliers[1]) << "rematched " << inliers[0] << ", whole map " << inliers[1];
}

// Frames late under load (0.8 s apart here) while the view moves ~7 deg/s: the first frame after the gap
// is posed where the view is, not near the stale pose.
TEST(Tracker, FirstFrameAfterAGapInTimeIsPosedRight) {
  const Scene& s = GetScene();
  Tracker tracker(s.map, s.camera, TrackerOptions{});
  ASSERT_NO_FATAL_FAILURE(TrackStill(&tracker, s));
  const TrackerFrameResult r =
      tracker.Track(RenderView(s.panorama, kOnePeriodAway, s.camera), 4 / kFps + 0.8);
  ExpectPosedAt(r, kOnePeriodAway);
}

TEST(Tracker, EmptyAndFeaturelessFramesNeverThrow) {
  const Scene& s = GetScene();
  Tracker tracker(s.map, s.camera, TrackerOptions{});
  EXPECT_EQ(tracker.Track(cv::Mat(), 0.0).status, PoseStatus::kLost); // no pose yet
  EXPECT_EQ(tracker.Track(s.frames[0], 0.04).status, PoseStatus::kTracked);
  EXPECT_EQ(tracker.Track(cv::Mat(kHeight, kWidth, CV_8UC3, cv::Scalar(128, 128, 128)), 0.08).status,
            PoseStatus::kPredicted);
  EXPECT_EQ(tracker.Track(cv::Mat(kHeight, kWidth, CV_16UC1), 0.12).status, PoseStatus::kPredicted);
  EXPECT_EQ(tracker.Track(s.frames[4], 0.16).status, PoseStatus::kTracked);
}

TEST(Tracker, FramesOfTwiceTheMapSizeGivePosesInTheirOwnPixels) {
  const Scene& s = GetScene();
  const CameraIntrinsics big = CameraIntrinsics::Centered(2 * kWidth, 2 * kHeight);
  Tracker tracker(s.map, s.camera, TrackerOptions{});
  for (int i = 0; i < 3; ++i) {
    PtzPose truth = s.truth[static_cast<std::size_t>(10 * i)];
    truth.focal_px *= 2.0;
    const TrackerFrameResult r = tracker.Track(RenderView(s.panorama, truth, big), i / kFps);
    ASSERT_EQ(r.status, PoseStatus::kTracked) << i;
    EXPECT_NEAR(r.pose.focal_px / truth.focal_px, 1.0, 0.002);
    EXPECT_NEAR(WrapDeg(r.pose.pan_deg() - truth.pan_deg()), 0.0, 0.02);
    EXPECT_NEAR(r.pose.tilt_deg(), truth.tilt_deg(), 0.02);
  }
}

TEST(Tracker, FramesOfAnotherAspectRatioUseTheirOwnCentre) {
  const Scene& s = GetScene();
  const CameraIntrinsics cropped = CameraIntrinsics::Centered(kWidth, 300); // the centre 640 x 300
  Tracker tracker(s.map, s.camera, TrackerOptions{});
  for (int i = 0; i < 3; ++i) {
    const PtzPose truth = s.truth[static_cast<std::size_t>(10 * i)];
    const TrackerFrameResult r = tracker.Track(RenderView(s.panorama, truth, cropped), i / kFps);
    ASSERT_EQ(r.status, PoseStatus::kTracked) << i << " " << r.note;
    EXPECT_NEAR(r.pose.focal_px / truth.focal_px, 1.0, 0.002);
    EXPECT_NEAR(WrapDeg(r.pose.pan_deg() - truth.pan_deg()), 0.0, 0.02);
    EXPECT_NEAR(r.pose.tilt_deg(), truth.tilt_deg(), 0.02);
  }
  // With lens distortion the map's camera cannot be carried over to another aspect ratio: a note.
  CameraIntrinsics distorted = s.camera;
  distorted.distortion.k1 = -0.05;
  Tracker refusing(s.map, distorted, TrackerOptions{});
  const TrackerFrameResult r = refusing.Track(RenderView(s.panorama, s.truth[0], cropped), 0.0);
  EXPECT_NE(r.status, PoseStatus::kTracked);
  EXPECT_NE(r.note.find("aspect ratio"), std::string::npos) << r.note;
}

// --- Through the command line -----------------------------------------------------------------------
struct CliFiles {
  ptzmr::testing::TempDir dir;
  std::filesystem::path map, video, frames;
};

void WriteCliFiles(CliFiles* f, int num_frames) {
  const Scene& s = GetScene();
  PtzMap map;
  map.camera = s.camera;
  map.keyrays = s.map;
  f->map = f->dir / "map.db";
  SaveMap(f->map, map);
  f->video = f->dir / "video.avi";
  cv::VideoWriter writer(f->video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), kFps,
                         {kWidth, kHeight});
  ASSERT_TRUE(writer.isOpened());
  std::vector<FrameTimeRow> times;
  for (int i = 0; i < num_frames; ++i) {
    writer.write(s.frames[static_cast<std::size_t>(i)]);
    times.push_back({i, 10.0 + i / kFps});
  }
  writer.release();
  f->frames = f->dir / "frames.csv";
  WriteFrameTimes(f->frames, times);
}

TEST(TrackCli, EveryFrameGetsOneRowInOrderAndJsonLines) {
  CliFiles f;
  WriteCliFiles(&f, 20);
  const auto out = f.dir / "poses.csv";
  const auto r =
      ptzmr::testing::RunPtzmr({"-q", "track", "--map", f.map.string(), "--video", f.video.string(),
                                "--frames", f.frames.string(), "--out", out.string(), "--jsonl"},
                               120.0);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::vector<FramePoseRow> rows = ReadFramePoses(out);
  ASSERT_EQ(rows.size(), 20u);
  for (std::size_t i = 0; i < rows.size(); ++i) {
    EXPECT_EQ(rows[i].frame, static_cast<long long>(i));
    EXPECT_DOUBLE_EQ(rows[i].t_s, 10.0 + static_cast<double>(i) / kFps);
    EXPECT_EQ(rows[i].status, PoseStatus::kTracked) << i;
  }
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 20);
  EXPECT_NE(r.out.find("\"status\":\"tracked\""), std::string::npos);
}

// --one-thread (detections on the tracking thread): every frame tracked too, at the same poses within
// the tracker's own accuracy (its anchor sets differ: SIFT frames instead of detection jobs).
TEST(TrackCli, OneThreadTracksEveryFrameAtTheSamePoses) {
  CliFiles f;
  WriteCliFiles(&f, 20);
  const auto both = f.dir / "both.csv", one = f.dir / "one.csv";
  const std::vector<std::string> args = {"-q",           "track",           "--map",
                                         f.map.string(), "--video",         f.video.string(),
                                         "--frames",     f.frames.string(), "--out"};
  std::vector<std::string> a = args, b = args;
  a.push_back(both.string());
  b.push_back(one.string());
  b.push_back("--one-thread");
  const auto ra = ptzmr::testing::RunPtzmr(a, 120.0), rb = ptzmr::testing::RunPtzmr(b, 120.0);
  ASSERT_EQ(ra.exit_code, 0) << ra.err;
  ASSERT_EQ(rb.exit_code, 0) << rb.err;
  const std::vector<FramePoseRow> pa = ReadFramePoses(both), pb = ReadFramePoses(one);
  ASSERT_EQ(pa.size(), 20u);
  ASSERT_EQ(pb.size(), 20u);
  for (std::size_t i = 0; i < pb.size(); ++i) {
    EXPECT_EQ(pb[i].status, PoseStatus::kTracked) << i;
    EXPECT_NEAR(WrapDeg(pb[i].pan_deg - pa[i].pan_deg), 0.0, 0.01) << i;
    EXPECT_NEAR(pb[i].tilt_deg, pa[i].tilt_deg, 0.01) << i;
    EXPECT_NEAR(pb[i].focal_px / pa[i].focal_px, 1.0, 1e-3) << i;
  }
}

// Frames the map's camera cannot serve (another aspect ratio, lens distortion): no row `tracked`, and
// stderr says why once, not once per frame.
TEST(TrackCli, FramesTheMapCannotServeSayWhyOnce) {
  const Scene& s = GetScene();
  ptzmr::testing::TempDir dir;
  PtzMap map;
  map.camera = s.camera;
  map.camera.distortion.k1 = -0.05;
  map.keyrays = s.map;
  SaveMap(dir / "map.db", map);
  const auto video = dir / "video.avi";
  cv::VideoWriter writer(video.string(), cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), kFps, {kWidth, kWidth});
  ASSERT_TRUE(writer.isOpened());
  for (int i = 0; i < 6; ++i) {
    cv::Mat square;
    cv::resize(s.frames[static_cast<std::size_t>(i)], square, {kWidth, kWidth});
    writer.write(square);
  }
  writer.release();
  const auto out = dir / "poses.csv";
  const auto r = ptzmr::testing::RunPtzmr(
      {"-q", "track", "--map", (dir / "map.db").string(), "--video", video.string(), "--out", out.string()},
      60.0);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  const std::vector<FramePoseRow> rows = ReadFramePoses(out);
  ASSERT_EQ(rows.size(), 6u);
  for (const FramePoseRow& row : rows)
    EXPECT_NE(row.status, PoseStatus::kTracked);
  const std::string reason = "another aspect ratio";
  const std::size_t first = r.err.find(reason);
  ASSERT_NE(first, std::string::npos) << r.err;
  EXPECT_EQ(r.err.find(reason, first + 1), std::string::npos) << r.err;
}

TEST(TrackCli, BadInputGivesOneLineAndNoOutput) {
  CliFiles f;
  WriteCliFiles(&f, 10);
  const auto out = f.dir / "poses.csv";
  std::ofstream(f.dir / "junk.db") << "this is not a map";
  std::ofstream(f.dir / "junk.avi") << std::string(4096, 'x');
  const std::vector<std::vector<std::string>> cases = {
      {"--map", (f.dir / "missing.db").string(), "--video", f.video.string()},
      {"--map", (f.dir / "junk.db").string(), "--video", f.video.string()},
      {"--map", f.map.string(), "--video", (f.dir / "junk.avi").string()},
      {"--map", f.map.string(), "--video", (f.dir / "missing.avi").string()},
  };
  for (auto args : cases) {
    args.insert(args.begin(), {"-q", "track"});
    args.insert(args.end(), {"--out", out.string()});
    const auto r = ptzmr::testing::RunPtzmr(args, 60.0);
    EXPECT_EQ(r.exit_code, 1) << args[3] << " " << args[5];
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_NE(r.err.find("ptzmr track: error:"), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(out));
  }
}

TEST(TrackCli, TruncatedVideoWritesTheFramesReadAndFails) {
  CliFiles f;
  WriteCliFiles(&f, 30);
  std::filesystem::resize_file(f.video, std::filesystem::file_size(f.video) / 2);
  const auto out = f.dir / "poses.csv";
  const auto r =
      ptzmr::testing::RunPtzmr({"-q", "track", "--map", f.map.string(), "--video", f.video.string(),
                                "--frames", f.frames.string(), "--out", out.string()},
                               120.0);
  if (r.exit_code == 1) { // refused at open (the index is gone): a clean error, no output
    EXPECT_FALSE(std::filesystem::exists(out));
    return;
  }
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("truncated"), std::string::npos) << r.err;
  const std::vector<FramePoseRow> rows = ReadFramePoses(out);
  EXPECT_GT(rows.size(), 0u);
  EXPECT_LT(rows.size(), 30u);
}

} // namespace
} // namespace ptzmr
