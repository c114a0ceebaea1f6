// Tracker internals: the rays an anchor set is posed on.
//
// A followed frame is posed from the anchors still followed into it, each against a ray. On its
// key-ray, each anchor carries the map's error of that key-ray, and its pixel the detection's SIFT
// error, so the pose from a set carries the set's mean of them; as anchors are lost, the mean moves
// and the pose walks with it. In a weak view whose textured part leaves the frame that is large:
// ptzmr_tracker_bench seed 12, one thread, 199 inliers down to 64 across an 8 % zoom, pan from -1.3
// to -8.7 millidegrees in eight frames (per-frame SIFT: within ±3.8), held until the next detection.
// So a set's rays are fixed once, when it is made: anchor i's ray is its pixel in the anchor frame
// back-projected at one pose of that frame, r_i = R(pose)^T K^-1 x_i (camera.h PixelToRayInMount).
// Every r_i agrees with that pose, so any subset of the anchors gives the same pose to the following's
// own error: the set keeps the error of the pose it was fixed at, whichever anchors survive.
// (Holding the pose by differencing two solves on the surviving subset, pose_t(S) - pose_anchor(S),
// cancels the errors only while S covers the same part of both frames; after a turn it does not, and
// measured worse.)
// Which pose (tracker.cc):
//  - a detection's (SIFT frame or job): its solve refined on the inliers the aligner can follow
//    (FollowablePose), moved back towards the old set's pose of the same frame by 1 - w
//    (klt_detection_weight; PoseDelta): an exponentially weighted mean of successive detections'
//    errors, their variance w / (2 - w) of one's when independent;
//  - a set re-anchored after a zoom: its frame's pose, which the old set's fixed rays gave, so the pose
//    carries on unchanged.
// A followed point takes the fixed ray of its key-ray, whether it is followed as an anchor or, lost as
// one, in the chain; points of other key-rays keep theirs.
#pragma once

#include "detection_worker.h"

#include <opencv2/core.hpp>
#include <utility>
#include <vector>

namespace ptzmr::tracking_internal {

// A small pose difference a - b: pan (wrapped), tilt, ln of the focal ratio.
struct PoseDelta {
  double pan_rad = 0.0, tilt_rad = 0.0, log_focal = 0.0;
  static PoseDelta Between(const PtzPose& a, const PtzPose& b);
  PoseDelta Scaled(double k) const { return {k * pan_rad, k * tilt_rad, k * log_focal}; }
  PtzPose AddedTo(const PtzPose& p) const;
  // The largest image shift it makes at focal_px in a frame `width` wide, px.
  double Pixels(double focal_px, int width) const;
};

// A detection's pose to fix its anchors' rays at: pose (the solve on all inliers) refined on the
// inliers the patch aligner can follow (FollowableMask), which are the anchors that will be followed.
// The others are mostly large smooth blobs: on ptzmr_tracker_bench's 18 sequences, rays fixed at the
// all-inlier pose give a tilt median of 0.0012 deg, against 0.0007 deg at this one (per-frame SIFT,
// which poses every frame on all its inliers: 0.00086). pose itself when fewer than min_inliers of them
// or the refinement fails.
PtzPose FollowablePose(const cv::Mat& gray, const TrackerOptions& options, const Correspondences& c,
                       const std::vector<char>& inlier_mask, const PtzPose& pose,
                       const CameraIntrinsics& intrinsics);

class AnchorRays {
public:
  // Forgets the anchor set's rays (its points keep their key-rays).
  void Reset() { rays_.clear(); }
  // A new anchor set: anchors' pixels in their frame, back-projected at pose.
  void Fix(const Correspondences& anchors, const PtzPose& pose, const CameraIntrinsics& intrinsics);
  // Before a followed frame's solve: the fixed rays replace the key-rays of their points in *followed.
  void Substitute(Correspondences* followed) const;
  std::size_t size() const { return rays_.size(); }

private:
  // (key-ray id, fixed ray), sorted by id; a key-ray matched twice in the set has no single pixel to
  // fix its ray from and keeps its key-ray.
  std::vector<std::pair<int, Eigen::Vector3d>> rays_;
};

} // namespace ptzmr::tracking_internal
