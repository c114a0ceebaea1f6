#include "ptzmr/tracking/tracker.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace ptzmr {

void TrackerOptions::Check() const {
  sift.Check();
  gated.Check();
  estimate.Check();
  global_match.Check();
  Require(visible_margin_px >= 0, "tracker: visible margin must be >= 0");
  Require(lost_gate_radius_px >= gated.gate_radius_px,
          "tracker: lost gate radius must be >= the gate radius");
  Require(min_inliers >= 3, "tracker: min inliers must be at least 3");
  Require(min_inlier_ratio >= 0 && min_inlier_ratio <= 1, "tracker: min inlier ratio must be in [0, 1]");
  Require(klt_window_px >= 5 && klt_window_px % 2 == 1, "tracker: KLT window must be odd and >= 5");
  Require(klt_levels >= 0 && klt_levels <= 8, "tracker: KLT levels must be in [0, 8]");
  Require(klt_max_fb_error_px > 0, "tracker: KLT forward-backward error must be positive");
  Require(sift_every_frames >= 1, "tracker: SIFT every N frames needs N >= 1");
  Require(min_klt_points >= min_inliers && max_klt_points >= min_klt_points,
          "tracker: need min_inliers <= min_klt_points <= max_klt_points");
  Require(lost_after_frames >= 0, "tracker: lost-after frames must be >= 0");
  Require(relocalize_max_keyrays >= 10, "tracker: relocalisation needs at least 10 key-rays");
  Require(min_frame_stddev >= 0, "tracker: min frame stddev must be >= 0");
  Require(max_focal_change_log > 0 && max_axis_change_fov > 0,
          "tracker: plausibility bounds must be positive");
}

namespace {

using Clock = std::chrono::steady_clock;

struct StampedPose {
  PtzPose pose;
  double t_s = 0.0;
};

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
  int frames_since_sift = 0;

  // KLT state: points of the previous frame, each with its key-ray.
  cv::Mat prev_gray;
  std::vector<cv::Point2f> track_px;
  std::vector<int> track_ids;

  // Relocalisation index over the strongest key-rays (built on first need).
  std::unique_ptr<DescriptorIndex> global_index;
  std::vector<int> global_ids;

  // Buffers reused per frame.
  std::vector<int> visible;
  std::vector<Eigen::Vector2d> pixels, predicted_px;
  std::vector<Eigen::Vector3d> rays;
  std::vector<int> ids;
  std::vector<float> strength; // |response| of the SIFT feature of each correspondence

  Impl(const KeyRayMap& m, const CameraIntrinsics& cam, const TrackerOptions& o,
       std::optional<MotionModel> mm)
      : map(m), map_camera(cam), options(o), motion(std::move(mm)), detector(o.sift) {}

  void SetGeometry(cv::Size size) {
    frame_size = size;
    track_px.clear();
    track_ids.clear();
    prev_gray.release();
    geometry_ok = false;
    if (map_camera.width <= 0 || map_camera.height <= 0) {
      geometry_note = "map has no camera size";
      return;
    }
    const double s = static_cast<double>(size.width) / map_camera.width;
    if (std::abs(map_camera.height * s - size.height) > 1.0) {
      geometry_note = "frame " + std::to_string(size.width) + "x" + std::to_string(size.height) +
                      " has another aspect ratio than the map's camera " + std::to_string(map_camera.width) +
                      "x" + std::to_string(map_camera.height);
      return;
    }
    intrinsics = map_camera;
    intrinsics.width = size.width;
    intrinsics.height = size.height;
    intrinsics.cx = (map_camera.cx + 0.5) * s - 0.5;
    intrinsics.cy = (map_camera.cy + 0.5) * s - 0.5;
    geometry_ok = true;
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
    const Eigen::Vector3d a = MountFromCam(pose.pan_rad, pose.tilt_rad).col(2);
    const Eigen::Vector3d b = MountFromCam(prediction->pan_rad, prediction->tilt_rad).col(2);
    const double half_fov = std::atan(0.5 * width / prediction->focal_px);
    return AngleBetween(a, b) <= options.max_axis_change_fov * half_fov;
  }

  // RANSAC + LM on pixels ↔ rays (the member buffers).
  Solve SolvePose(const std::optional<PtzPose>& prediction) const {
    Solve out;
    if (static_cast<int>(pixels.size()) < options.min_inliers)
      return out;
    const double focal_guess = prediction ? prediction->focal_px : 0.0;
    const PtzPoseEstimateReport r = EstimatePtzPose(pixels, rays, intrinsics, options.estimate, focal_guess);
    if (!r.success || !std::isfinite(r.pose.focal_px) || r.pose.focal_px <= 0)
      return out;
    out.inliers = r.ransac.num_inliers;
    out.inlier_mask = r.ransac.inlier_mask;
    out.pose = r.pose;
    out.covariance = r.refine.covariance;
    out.ok = out.inliers >= options.min_inliers &&
             out.inliers >= options.min_inlier_ratio * static_cast<double>(pixels.size()) &&
             Plausible(out.pose, prediction);
    return out;
  }

  // Keeps the inliers (strongest first as given) as the points to follow.
  void SeedTracks(const Solve& s, bool by_strength) {
    std::vector<int> order;
    for (std::size_t i = 0; i < pixels.size(); ++i) {
      if (s.inlier_mask[i])
        order.push_back(static_cast<int>(i));
    }
    if (by_strength && strength.size() == pixels.size()) {
      std::stable_sort(order.begin(), order.end(), [&](int a, int b) {
        return strength[static_cast<std::size_t>(a)] > strength[static_cast<std::size_t>(b)];
      });
    }
    if (static_cast<int>(order.size()) > options.max_klt_points)
      order.resize(static_cast<std::size_t>(options.max_klt_points));
    track_px.clear();
    track_ids.clear();
    for (int i : order) {
      const Eigen::Vector2d& p = pixels[static_cast<std::size_t>(i)];
      track_px.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
      track_ids.push_back(ids[static_cast<std::size_t>(i)]);
    }
  }

  // Follows the previous frame's points into gray; fills pixels/rays/ids with the survivors.
  bool FollowKlt(const cv::Mat& gray, const std::optional<PtzPose>& prediction) {
    pixels.clear();
    rays.clear();
    ids.clear();
    strength.clear();
    if (prev_gray.empty() || track_px.size() < static_cast<std::size_t>(options.min_inliers) ||
        prev_gray.size() != gray.size()) {
      return false;
    }
    std::vector<cv::Point2f> next(track_px.size()), back;
    for (std::size_t i = 0; i < track_px.size(); ++i) {
      next[i] = track_px[i];
      if (prediction) {
        const Projection p = ProjectRayInMount(Ray(track_ids[i]), *prediction, intrinsics);
        if (p.in_front)
          next[i] = cv::Point2f(static_cast<float>(p.pixel.x()), static_cast<float>(p.pixel.y()));
      }
    }
    std::vector<uchar> status, back_status;
    std::vector<float> error;
    const cv::Size window(options.klt_window_px, options.klt_window_px);
    const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
    try {
      cv::calcOpticalFlowPyrLK(prev_gray, gray, track_px, next, status, error, window, options.klt_levels,
                               criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
      back = track_px;
      cv::calcOpticalFlowPyrLK(gray, prev_gray, next, back, back_status, error, window, options.klt_levels,
                               criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
    } catch (const cv::Exception&) {
      return false;
    }
    const double max_fb2 = options.klt_max_fb_error_px * options.klt_max_fb_error_px;
    for (std::size_t i = 0; i < track_px.size(); ++i) {
      if (!status[i] || !back_status[i])
        continue;
      const cv::Point2f d = back[i] - track_px[i];
      if (static_cast<double>(d.dot(d)) > max_fb2)
        continue;
      const Eigen::Vector2d p(next[i].x, next[i].y);
      if (!intrinsics.Contains(p))
        continue;
      pixels.push_back(p);
      rays.push_back(Ray(track_ids[i]));
      ids.push_back(track_ids[i]);
    }
    return static_cast<int>(pixels.size()) >= options.min_inliers;
  }

  // SIFT matched against the key-rays visible from the prediction (gated) into pixels/rays/ids.
  void MatchLocal(const FeatureSet& features, const PtzPose& prediction, double gate_radius_px) {
    pixels.clear();
    rays.clear();
    ids.clear();
    strength.clear();
    map.QueryVisible(prediction, intrinsics, options.visible_margin_px, &visible);
    if (visible.empty() || features.empty())
      return;
    predicted_px.resize(visible.size());
    for (std::size_t i = 0; i < visible.size(); ++i) {
      predicted_px[i] = ProjectRayInMount(Ray(visible[i]), prediction, intrinsics).pixel;
    }
    GatedMatchOptions gated = options.gated;
    gated.gate_radius_px = gate_radius_px;
    const cv::Mat train = map.DescriptorsFloat(visible);
    for (const Match& m : MatchGated(features, train, predicted_px, gated)) {
      pixels.push_back(features.Pixel(static_cast<std::size_t>(m.query)));
      strength.push_back(std::abs(features.keypoints[static_cast<std::size_t>(m.query)].response));
      const int id = visible[static_cast<std::size_t>(m.train)];
      rays.push_back(Ray(id));
      ids.push_back(id);
    }
  }

  // SIFT matched against the whole map (the strongest key-rays).
  void MatchGlobal(const FeatureSet& features) {
    pixels.clear();
    rays.clear();
    ids.clear();
    strength.clear();
    if (features.empty() || map.empty())
      return;
    if (!global_index) {
      global_ids.resize(map.size());
      std::iota(global_ids.begin(), global_ids.end(), 0);
      const auto key_strength = [&](int i) {
        const KeyRay& k = map[static_cast<std::size_t>(i)];
        return std::make_pair(static_cast<int>(k.num_views), k.response);
      };
      if (static_cast<int>(global_ids.size()) > options.relocalize_max_keyrays) {
        std::nth_element(global_ids.begin(), global_ids.begin() + options.relocalize_max_keyrays,
                         global_ids.end(), [&](int a, int b) { return key_strength(a) > key_strength(b); });
        global_ids.resize(static_cast<std::size_t>(options.relocalize_max_keyrays));
        std::sort(global_ids.begin(), global_ids.end());
      }
      global_index =
          std::make_unique<DescriptorIndex>(map.DescriptorsFloat(global_ids), options.global_match);
    }
    for (const Match& m : global_index->Query(features.descriptors)) {
      pixels.push_back(features.Pixel(static_cast<std::size_t>(m.query)));
      strength.push_back(std::abs(features.keypoints[static_cast<std::size_t>(m.query)].response));
      const int id = global_ids[static_cast<std::size_t>(m.train)];
      rays.push_back(Ray(id));
      ids.push_back(id);
    }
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

  TrackerFrameResult Succeed(const Solve& s, double t_s, bool sift_frame, bool relocalized) {
    TrackerFrameResult r;
    r.pose = s.pose;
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

  TrackerFrameResult TrackFrame(const cv::Mat& image, double t_s) {
    const std::optional<PtzPose> prediction = Predict(t_s);
    if (image.empty() || image.depth() != CV_8U || (image.channels() != 1 && image.channels() != 3)) {
      track_px.clear();
      return Fail(prediction, t_s, "bad frame (empty or not 8-bit grey/BGR)");
    }
    if (image.size() != frame_size)
      SetGeometry(image.size());
    if (!geometry_ok)
      return Fail(prediction, t_s, geometry_note);
    cv::Mat gray;
    if (image.channels() == 3) {
      cv::cvtColor(image, gray, cv::COLOR_BGR2GRAY);
    } else {
      gray = image.clone();
    }
    cv::Scalar mean, stddev;
    cv::meanStdDev(gray, mean, stddev);
    if (stddev[0] < options.min_frame_stddev) {
      track_px.clear();
      track_ids.clear();
      prev_gray.release();
      return Fail(prediction, t_s, "featureless frame");
    }

    // Fast path: follow the previous inliers.
    const bool sift_due = !options.use_klt || frames_since_sift + 1 >= options.sift_every_frames ||
                          static_cast<int>(track_px.size()) < options.min_klt_points || failures > 0;
    if (!sift_due && FollowKlt(gray, prediction)) {
      const Solve s = SolvePose(prediction);
      if (s.ok) {
        SeedTracks(s, false);
        prev_gray = gray;
        ++frames_since_sift;
        return Succeed(s, t_s, false, false);
      }
    }

    // SIFT frame: local matching around the prediction, then the whole map if that fails.
    frames_since_sift = 0;
    const FeatureSet features = detector.Detect(gray);
    if (features.empty()) {
      track_px.clear();
      prev_gray = gray;
      return Fail(prediction, t_s, "no features");
    }
    if (prediction) {
      MatchLocal(features, *prediction,
                 failures > 0 ? options.lost_gate_radius_px : options.gated.gate_radius_px);
      const Solve s = SolvePose(prediction);
      if (s.ok) {
        SeedTracks(s, true);
        prev_gray = gray;
        return Succeed(s, t_s, true, false);
      }
    }
    // Relocalise: no pose yet, or failed twice in a row (a single bad match set is more likely than a
    // prediction far off).
    if (!prediction || failures >= 1 || !last) {
      MatchGlobal(features);
      const Solve s = SolvePose(std::nullopt);
      if (s.ok) {
        SeedTracks(s, true);
        prev_gray = gray;
        return Succeed(s, t_s, true, true);
      }
    }
    track_px.clear();
    prev_gray = gray;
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

void Tracker::SetInitialPose(const PtzPose& pose, double t_s) {
  impl_->last_output = StampedPose{pose, t_s};
}

std::size_t Tracker::MemoryBytes() const {
  const Impl& m = *impl_;
  std::size_t bytes = sizeof(Impl);
  bytes += m.global_ids.capacity() * sizeof(int);
  if (m.global_index)
    bytes += static_cast<std::size_t>(m.global_index->size()) * KeyRayMap::kDescriptorDim * sizeof(float) * 2;
  bytes += m.prev_gray.total() * m.prev_gray.elemSize();
  bytes += m.track_px.capacity() * sizeof(cv::Point2f) + m.track_ids.capacity() * sizeof(int);
  bytes += m.visible.capacity() * sizeof(int) + m.ids.capacity() * sizeof(int);
  bytes += (m.pixels.capacity() + m.predicted_px.capacity()) * sizeof(Eigen::Vector2d);
  bytes += m.rays.capacity() * sizeof(Eigen::Vector3d);
  return bytes;
}

} // namespace ptzmr
