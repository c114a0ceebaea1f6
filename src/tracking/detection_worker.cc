#include "detection_worker.h"

#include "anchor_rays.h"
#include "detection_plan.h"
#include "point_follower.h"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <numeric>
#include <opencv2/video/tracking.hpp>

namespace ptzmr::tracking_internal {

void MatchVisible(const KeyRayMap& map, const FeatureSet& features, const PtzPose& pose,
                  const CameraIntrinsics& intrinsics, double margin_px, const GatedMatchOptions& gated,
                  std::vector<int>* visible, std::vector<Eigen::Vector2d>* predicted_px, Correspondences* out,
                  const std::vector<cv::Rect>& within) {
  out->clear();
  map.QueryVisible(pose, intrinsics, margin_px, visible);
  if (visible->empty() || features.empty())
    return;
  predicted_px->resize(visible->size());
  std::size_t n = 0;
  const double grow = gated.gate_radius_px;
  for (std::size_t i = 0; i < visible->size(); ++i) {
    const int id = (*visible)[i];
    const Eigen::Vector2d p =
        ProjectRayInMount(map[static_cast<std::size_t>(id)].ray_in_mount.cast<double>(), pose, intrinsics)
            .pixel;
    bool inside = within.empty();
    for (std::size_t k = 0; k < within.size() && !inside; ++k) {
      const cv::Rect& r = within[k];
      inside =
          p.x() >= r.x - grow && p.x() <= r.br().x + grow && p.y() >= r.y - grow && p.y() <= r.br().y + grow;
    }
    if (!inside)
      continue;
    (*visible)[n] = id;
    (*predicted_px)[n++] = p;
  }
  visible->resize(n);
  predicted_px->resize(n);
  if (n == 0)
    return;
  const cv::Mat train = map.DescriptorsFloat(*visible);
  for (const Match& m : MatchGated(features, train, *predicted_px, gated)) {
    const int id = (*visible)[static_cast<std::size_t>(m.train)];
    const std::size_t q = static_cast<std::size_t>(m.query);
    out->Append(features.Pixel(q), map[static_cast<std::size_t>(id)].ray_in_mount.cast<double>(), id,
                std::abs(features.keypoints[q].response));
  }
}

std::unique_ptr<VocabularyIndex> BuildRelocalizationIndex(const KeyRayMap& map,
                                                          const TrackerOptions& options) {
  std::vector<int> ids(map.size());
  std::iota(ids.begin(), ids.end(), 0);
  const auto key_strength = [&](int i) {
    const KeyRay& k = map[static_cast<std::size_t>(i)];
    return std::make_pair(static_cast<int>(k.num_views), k.response);
  };
  if (static_cast<int>(ids.size()) > options.relocalize_max_keyrays) {
    std::nth_element(ids.begin(), ids.begin() + options.relocalize_max_keyrays, ids.end(),
                     [&](int a, int b) { return key_strength(a) > key_strength(b); });
    ids.resize(static_cast<std::size_t>(options.relocalize_max_keyrays));
    std::sort(ids.begin(), ids.end());
  }
  return std::make_unique<VocabularyIndex>(map, ids, options.relocalize_index);
}

void MatchGlobal(const KeyRayMap& map, const VocabularyIndex& index, const FeatureSet& features,
                 Correspondences* out) {
  out->clear();
  if (features.empty() || map.empty())
    return;
  for (const Match& m : index.Query(features.descriptors)) {
    const std::size_t q = static_cast<std::size_t>(m.query);
    out->Append(features.Pixel(q), map[static_cast<std::size_t>(m.train)].ray_in_mount.cast<double>(),
                m.train, std::abs(features.keypoints[q].response));
  }
}

DetectionWorker::DetectionWorker(const KeyRayMap& map, const TrackerOptions& options)
    : map_(map), options_(options), detector_(options.sift), thread_([this] { Run(); }) {}

DetectionWorker::~DetectionWorker() {
  {
    const std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void DetectionWorker::Submit(DetectionJob job) {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [&] { return !has_job_; }); // a discarded job may still run
  (job.kind == DetectionKind::kFull ? counts_.full : counts_.strips) += 1;
  job_ = std::move(job);
  has_job_ = true;
  has_result_ = false;
  pending_ = true;
  lock.unlock();
  cv_.notify_all();
}

bool DetectionWorker::Ready() const {
  const std::lock_guard<std::mutex> lock(mutex_);
  return pending_ && has_result_;
}

DetectionResult DetectionWorker::Take() {
  std::unique_lock<std::mutex> lock(mutex_);
  cv_.wait(lock, [&] { return has_result_ || !has_job_; });
  pending_ = false;
  if (!has_result_)
    return {};
  has_result_ = false;
  return std::move(result_);
}

void DetectionWorker::Discard() {
  const std::lock_guard<std::mutex> lock(mutex_);
  pending_ = false;
  has_result_ = false;
}

void DetectionWorker::Run() {
  std::unique_lock<std::mutex> lock(mutex_);
  for (;;) {
    cv_.wait(lock, [&] { return stop_ || (has_job_ && !has_result_); });
    if (stop_)
      return;
    const DetectionJob job = std::move(job_);
    lock.unlock();
    DetectionResult result;
    try {
      result = Detect(job);
    } catch (const std::exception&) { // a failed detection is no result, never a stop
      result = DetectionResult{};
      result.frame = job.frame;
    }
    lock.lock();
    busy_seconds_ += result.seconds;
    has_job_ = false;
    if (pending_) {
      result_ = std::move(result);
      has_result_ = true;
    }
    cv_.notify_all();
  }
}

namespace {
// Border around an entering strip for SIFT's blur and descriptor support (a descriptor of a keypoint
// of size s spans about 5 s; keypoints too close to a cut side are dropped, detection_plan.h).
constexpr int kStripBorderPx = 48;

double ThreadCpuSeconds() { // this thread's CPU time: what the second core spends, whatever the load
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
} // namespace

DetectionResult DetectionWorker::Detect(const DetectionJob& job) {
  const double start = ThreadCpuSeconds();
  DetectionResult r;
  r.frame = job.frame;
  r.gray = job.gray;
  r.pose = job.pose;
  r.job_pose = job.pose;
  // The new SIFT matches (the whole frame, or the entering strips only), then the followed points of
  // the job's frame with them: all are solved together and the inliers become the next anchor set.
  Correspondences matches;
  const FeatureSet features = job.kind == DetectionKind::kFull
                                  ? detector_.Detect(job.gray)
                                  : DetectRegions(detector_, job.gray, job.strips, kStripBorderPx);
  MatchVisible(map_, features, job.pose, job.intrinsics, options_.visible_margin_px, options_.gated,
               &visible_, &predicted_px_, &matches,
               job.kind == DetectionKind::kStrips ? job.strips : std::vector<cv::Rect>{});
  // A key-ray both followed and matched takes the fresh SIFT position (its own error, not one carried
  // through the frames it was followed in).
  r.inliers = std::move(matches);
  std::vector<int> matched_ids = r.inliers.ids;
  std::sort(matched_ids.begin(), matched_ids.end());
  const Correspondences& f = job.followed;
  for (std::size_t i = 0; i < f.size(); ++i) {
    if (!std::binary_search(matched_ids.begin(), matched_ids.end(), f.ids[i]))
      r.inliers.Append(f.pixels[i], f.rays[i], f.ids[i], f.Strength(i));
  }
  if (static_cast<int>(r.inliers.size()) >= options_.min_inliers) {
    const PtzPoseEstimateReport e = EstimatePtzPose(r.inliers.pixels, r.inliers.rays, job.intrinsics,
                                                    options_.estimate, job.pose.focal_px);
    r.ok = e.success && e.ransac.num_inliers >= options_.min_inliers;
    if (r.ok) {
      r.rays_pose =
          options_.klt_fix_anchor_rays
              ? FollowablePose(job.gray, options_, r.inliers, e.ransac.inlier_mask, e.pose, job.intrinsics)
              : e.pose;
      std::vector<char> mask = e.ransac.inlier_mask;
      KeepFollowable(job.gray, options_, r.inliers, &mask);
      KeepSpread(mask, options_.max_klt_points, job.gray.size(), &r.inliers);
      r.pose = e.pose; // the anchors' frame pose (for the warp), from all inliers
    }
  }
  if (!r.ok)
    r.inliers.clear();
  else
    cv::buildOpticalFlowPyramid(job.gray, r.pyramid, cv::Size(options_.klt_window_px, options_.klt_window_px),
                                options_.klt_levels,
                                options_.klt_patch_window_px == 0); // cv LK's derivatives
  r.seconds = ThreadCpuSeconds() - start;
  return r;
}

} // namespace ptzmr::tracking_internal
