#include "anchor_rays.h"

#include "point_follower.h"
#include "ptzmr/estimators/refine.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/camera.h"

#include <algorithm>
#include <cmath>

namespace ptzmr::tracking_internal {

PoseDelta PoseDelta::Between(const PtzPose& a, const PtzPose& b) {
  return {WrapRad(a.pan_rad - b.pan_rad), a.tilt_rad - b.tilt_rad, std::log(a.focal_px / b.focal_px)};
}

PtzPose PoseDelta::AddedTo(const PtzPose& p) const {
  return {WrapRad(p.pan_rad + pan_rad), p.tilt_rad + tilt_rad, p.focal_px * std::exp(log_focal)};
}

double PoseDelta::Pixels(double focal_px, int width) const {
  // A focal change scales about the centre: the frame's edge moves by width/2 ln(f'/f).
  return std::max(
      {std::abs(pan_rad) * focal_px, std::abs(tilt_rad) * focal_px, 0.5 * width * std::abs(log_focal)});
}

PtzPose FollowablePose(const cv::Mat& gray, const TrackerOptions& options, const Correspondences& c,
                       const std::vector<char>& inlier_mask, const PtzPose& pose,
                       const CameraIntrinsics& intrinsics) {
  if (options.klt_patch_window_px == 0) // (cv LK follows other points)
    return pose;
  // Only the inliers are tested (a SIFT frame's matches are several times its inliers).
  std::vector<Eigen::Vector2d> inlier_px;
  std::vector<std::size_t> index;
  for (std::size_t i = 0; i < c.size() && i < inlier_mask.size(); ++i) {
    if (inlier_mask[i]) {
      inlier_px.push_back(c.pixels[i]);
      index.push_back(i);
    }
  }
  std::vector<char> followable;
  FollowableMask(gray, inlier_px, AnchorAlignOptions(options), &followable);
  std::vector<char> mask(c.size(), 0);
  int n = 0;
  for (std::size_t k = 0; k < index.size(); ++k) {
    mask[index[k]] = followable[k];
    n += followable[k] ? 1 : 0;
  }
  if (n < options.min_inliers)
    return pose;
  const RefineReport r = RefinePtzPose(c.pixels, c.rays, intrinsics, pose, options.estimate.refine, mask);
  return r.success ? r.pose : pose;
}

void AnchorRays::Fix(const Correspondences& anchors, const PtzPose& pose,
                     const CameraIntrinsics& intrinsics) {
  rays_.clear();
  for (std::size_t i = 0; i < anchors.size(); ++i)
    rays_.emplace_back(anchors.ids[i], PixelToRayInMount(anchors.pixels[i], pose, intrinsics));
  std::sort(rays_.begin(), rays_.end(), [](const auto& a, const auto& b) { return a.first < b.first; });
  std::size_t kept = 0;
  for (std::size_t i = 0; i < rays_.size(); ++i) {
    const bool repeated = (i > 0 && rays_[i - 1].first == rays_[i].first) ||
                          (i + 1 < rays_.size() && rays_[i + 1].first == rays_[i].first);
    if (!repeated)
      rays_[kept++] = rays_[i];
  }
  rays_.resize(kept);
}

void AnchorRays::Substitute(Correspondences* followed) const {
  if (rays_.empty())
    return;
  for (std::size_t i = 0; i < followed->size(); ++i) {
    const int id = followed->ids[i];
    const auto it =
        std::lower_bound(rays_.begin(), rays_.end(), id,
                         [](const std::pair<int, Eigen::Vector3d>& a, int k) { return a.first < k; });
    if (it != rays_.end() && it->first == id)
      followed->rays[i] = it->second;
  }
}

} // namespace ptzmr::tracking_internal
