// Tracker internals: SIFT matching of a frame against the key-rays visible from a pose (used on the
// tracker's own thread for SIFT frames, and by the detection thread), and the detection thread itself.
//
// The detection thread (issue 4: "use the second core"): the tracker hands it a copy of a grey frame and
// that frame's pose; it runs SIFT, gated matching against the visible key-rays and two-point RANSAC, and
// hands back the inlier pixels of that frame with their key-rays and the frame's KLT pyramid. The tracker
// follows them with KLT from that frame into its current one, a few frames later, and adds them to the points
// it follows; the pose is still solved against the map on every frame.
#pragma once

#include "ptzmr/tracking/tracker.h"

#include <condition_variable>
#include <memory>
#include <mutex>
#include <thread>

namespace ptzmr::tracking_internal {

// Correspondences of one frame: pixel i sees key-ray ids[i]; strength = |SIFT response| (missing counts
// as 0).
struct Correspondences {
  std::vector<Eigen::Vector2d> pixels;
  std::vector<Eigen::Vector3d> rays;
  std::vector<int> ids;
  std::vector<float> strength;
  void clear() {
    pixels.clear();
    rays.clear();
    ids.clear();
    strength.clear();
  }
  std::size_t size() const { return pixels.size(); }
  float Strength(std::size_t i) const { return i < strength.size() ? strength[i] : 0.0f; }
  void Append(const Eigen::Vector2d& pixel, const Eigen::Vector3d& ray, int id, float s) {
    strength.resize(pixels.size(), 0.0f); // keep the optional column aligned before appending to it
    pixels.push_back(pixel);
    rays.push_back(ray);
    ids.push_back(id);
    strength.push_back(s);
  }
  // The entries at `order` (indices into this), in that order.
  Correspondences Subset(const std::vector<int>& order) const {
    Correspondences kept;
    for (int i : order) {
      const std::size_t k = static_cast<std::size_t>(i);
      kept.Append(pixels[k], rays[k], ids[k], Strength(k));
    }
    return kept;
  }
};

// SIFT features of a frame matched to the key-rays visible from pose (gated around their projections).
// within: when not empty, only key-rays projected inside these regions (grown by the gate) compete
// (the features were detected there). visible, predicted_px: scratch buffers.
void MatchVisible(const KeyRayMap& map, const FeatureSet& features, const PtzPose& pose,
                  const CameraIntrinsics& intrinsics, double margin_px, const GatedMatchOptions& gated,
                  std::vector<int>* visible, std::vector<Eigen::Vector2d>* predicted_px, Correspondences* out,
                  const std::vector<cv::Rect>& within = {});

// Relocalisation: a vocabulary index over the strongest key-rays (at most relocalize_max_keyrays, by
// views then response), and SIFT features matched against it with no prior (into *out).
std::unique_ptr<VocabularyIndex> BuildRelocalizationIndex(const KeyRayMap& map,
                                                          const TrackerOptions& options);
void MatchGlobal(const KeyRayMap& map, const VocabularyIndex& index, const FeatureSet& features,
                 Correspondences* out);

// What a job detects (detection_plan.h).
enum class DetectionKind { kFull, kStrips };

struct DetectionJob {
  long long frame = 0; // tracker frame number
  cv::Mat gray;        // owned copy
  PtzPose pose;
  CameraIntrinsics intrinsics;
  DetectionKind kind = DetectionKind::kFull;
  std::vector<cv::Rect> strips; // kStrips: SIFT only there
  Correspondences followed;     // kStrips: the tracker's inliers in this frame, re-anchored with the matches
};

// Jobs submitted, by kind.
struct DetectionCounts {
  int full = 0, strips = 0;
};

struct DetectionResult {
  long long frame = -1;
  bool ok = false;
  cv::Mat gray;
  std::vector<cv::Mat> pyramid; // KLT pyramid of gray (built here, off the tracker's thread)
  Correspondences inliers;      // pixels of the job's frame
  PtzPose pose;                 // the job's frame posed by the detection (all its inliers)
  PtzPose job_pose;             // ... and by the tracker when it submitted the job
  PtzPose rays_pose;            // ... and on its followable inliers, to fix the rays at (anchor_rays.h)
  double seconds = 0.0;         // detection thread CPU time
};

class DetectionWorker {
public:
  DetectionWorker(const KeyRayMap& map, const TrackerOptions& options);
  ~DetectionWorker();
  DetectionWorker(const DetectionWorker&) = delete;
  DetectionWorker& operator=(const DetectionWorker&) = delete;

  bool pending() const { return pending_; } // a job submitted and its result not taken yet
  // Waits for the previous job to finish if it is still running (its result is dropped).
  void Submit(DetectionJob job);
  bool Ready() const; // the pending job's result is available
  // Blocks until the pending job is done; takes its result.
  DetectionResult Take();
  // Forgets the pending job (its result is dropped when it arrives).
  void Discard();
  double busy_seconds() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return busy_seconds_;
  }
  DetectionCounts counts() const {
    const std::lock_guard<std::mutex> lock(mutex_);
    return counts_;
  }

private:
  void Run();
  DetectionResult Detect(const DetectionJob& job);

  const KeyRayMap& map_;
  TrackerOptions options_;
  SiftDetector detector_;
  std::vector<int> visible_;
  std::vector<Eigen::Vector2d> predicted_px_;

  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  bool has_job_ = false; // a job waits for the thread or runs
  bool has_result_ = false;
  bool pending_ = false; // tracker side: a result to take
  DetectionJob job_;
  DetectionResult result_;
  double busy_seconds_ = 0.0;
  DetectionCounts counts_;
  std::thread thread_;
};

} // namespace ptzmr::tracking_internal
