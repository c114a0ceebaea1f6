#include "point_follower.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <numeric>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

namespace ptzmr::tracking_internal {

namespace {

std::size_t MatBytes(const cv::Mat& a) {
  return a.empty() ? 0 : static_cast<std::size_t>(a.dataend - a.datastart);
}
std::size_t PyramidBytes(const std::vector<cv::Mat>& pyramid) {
  std::size_t n = 0;
  for (const cv::Mat& level : pyramid)
    n += MatBytes(level);
  return n;
}
} // namespace

void BuildKltPyramid(const cv::Mat& gray, const TrackerOptions& options, std::vector<cv::Mat>* out,
                     bool with_derivatives) {
  cv::buildOpticalFlowPyramid(gray, *out, cv::Size(options.klt_window_px, options.klt_window_px),
                              options.klt_levels, with_derivatives);
}

PatchAlignOptions AnchorAlignOptions(const TrackerOptions& options) {
  PatchAlignOptions o;
  o.window_px = std::max(options.klt_patch_window_px, 3);
  o.levels = std::min(options.klt_levels + 1, 8); // cv LK's reach on the same pyramid
  // Frames of a live camera change exposure (the end-to-end sequence drifts in gain): a gain and offset
  // per point (end_to_end_test: pan p95 0.0023 deg with, 0.0029 without; the bench, same either way).
  o.gain_offset = true;
  return o;
}

void KeepFollowable(const cv::Mat& gray, const TrackerOptions& options, const Correspondences& c,
                    std::vector<char>* mask) {
  if (!options.klt_followable_anchors || options.klt_patch_window_px == 0 || !options.use_klt)
    return;
  std::vector<char> followable;
  FollowableMask(gray, c.pixels, AnchorAlignOptions(options), &followable);
  for (std::size_t i = 0; i < mask->size() && i < followable.size(); ++i)
    (*mask)[i] = (*mask)[i] && followable[i];
}

PointFollower::PointFollower(const KeyRayMap& map, const TrackerOptions& options)
    : map_(map), options_(options), align_options_(AnchorAlignOptions(options)) {}

void PointFollower::Reset() {
  templates_ = PatchTemplates{}; // releases the old anchor pyramid it shares
  templates_built_ = false;
  prev_pyramid_.clear();
  anchor_px_.clear();
  anchor_ids_.clear();
  anchor_strength_.clear();
  track_px_.clear();
  track_ids_.clear();
  track_strength_.clear();
  warped_valid_ = false;
}

void PointFollower::BeginFrame(const cv::Mat& gray) {
  // Without forward-backward, LK follows from this frame only for the chain of the next frame, which
  // is rarely followed (Follow): cv::calcOpticalFlowPyrLK then takes the derivatives itself.
  BuildKltPyramid(gray, options_, &pyramid_, options_.klt_forward_backward);
}

void PointFollower::EndFrame(bool keep) {
  if (keep) {
    std::swap(prev_pyramid_, pyramid_);
  } else {
    prev_pyramid_.clear();
    track_px_.clear();
    track_ids_.clear();
    track_strength_.clear();
  }
}

void PointFollower::SetAnchors(cv::Mat gray, std::vector<cv::Mat> pyramid, const Correspondences& inliers,
                               const PtzPose& pose) {
  anchor_gray_ = std::move(gray);
  anchor_pyramid_ = std::move(pyramid);
  anchor_pose_ = pose;
  warped_valid_ = false;
  templates_built_ = false;
  anchor_px_.clear();
  for (const Eigen::Vector2d& p : inliers.pixels)
    anchor_px_.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  anchor_ids_ = inliers.ids;
  anchor_strength_ = inliers.strength;
  anchor_strength_.resize(anchor_ids_.size(), 0.0f);
}

void PointFollower::SetAnchorsFromCurrent(const cv::Mat& gray, const Correspondences& inliers,
                                          const PtzPose& pose) {
  // A pyramid of its own (the current one's buffers are reused by the next frames).
  std::vector<cv::Mat> pyramid; // derivatives only for cv LK (the aligner takes its template's own)
  BuildKltPyramid(gray, options_, &pyramid, options_.klt_patch_window_px == 0);
  SetAnchors(gray.clone(), std::move(pyramid), inliers, pose);
}

void PointFollower::SetTracks(const Correspondences& inliers) {
  track_px_.clear();
  for (const Eigen::Vector2d& p : inliers.pixels)
    track_px_.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()));
  track_ids_ = inliers.ids;
  track_strength_ = inliers.strength;
  track_strength_.resize(track_ids_.size(), 0.0f);
}

namespace {
// The homography from the anchor frame (pose a) to a frame at pose b, from four points on a circle of
// half the frame's height about the principal point (exact without distortion: both frames share the
// camera centre, x_b ~ K R_b^T R_a K^-1 x_a). Zero when a point falls behind the camera.
cv::Matx33d AnchorToFrame(const PtzPose& a, const PtzPose& b, const CameraIntrinsics& intrinsics) {
  const double r = 0.5 * intrinsics.height;
  cv::Point2f from[4], to[4];
  for (int k = 0; k < 4; ++k) {
    const Eigen::Vector2d p(intrinsics.cx + r * (k == 0   ? 1
                                                 : k == 2 ? -1
                                                          : 0),
                            intrinsics.cy + r * (k == 1   ? 1
                                                 : k == 3 ? -1
                                                          : 0));
    const Projection q = ProjectRayInMount(PixelToRayInMount(p, a, intrinsics), b, intrinsics);
    if (!q.in_front)
      return cv::Matx33d::zeros();
    from[k] = cv::Point2f(static_cast<float>(p.x()), static_cast<float>(p.y()));
    to[k] = cv::Point2f(static_cast<float>(q.pixel.x()), static_cast<float>(q.pixel.y()));
  }
  return cv::Matx33d(cv::getPerspectiveTransform(from, to));
}

cv::Point2f Apply(const cv::Matx33d& h, cv::Point2f p) {
  const cv::Vec3d q = h * cv::Vec3d(p.x, p.y, 1.0);
  return {static_cast<float>(q[0] / q[2]), static_cast<float>(q[1] / q[2])};
}

// How far the linear parts of two warps differ over the frame: the largest change of the offset of a
// frame corner from the principal point, relative to that offset (translation does not count: LK
// finds it).
double LinearDifference(const cv::Matx33d& g, const cv::Matx33d& h, const CameraIntrinsics& intrinsics) {
  const cv::Point2f c(static_cast<float>(intrinsics.cx), static_cast<float>(intrinsics.cy));
  const cv::Point2f gc = Apply(g, c), hc = Apply(h, c);
  const float w = static_cast<float>(intrinsics.width), ht = static_cast<float>(intrinsics.height);
  double worst = 0.0;
  for (const cv::Point2f corner :
       {cv::Point2f(0, 0), cv::Point2f(w, 0), cv::Point2f(0, ht), cv::Point2f(w, ht)}) {
    const cv::Point2f d = (Apply(g, corner) - gc) - (Apply(h, corner) - hc);
    worst = std::max(
        worst, std::hypot(static_cast<double>(d.x), static_cast<double>(d.y)) /
                   std::hypot(static_cast<double>(corner.x - c.x), static_cast<double>(corner.y - c.y)));
  }
  return worst;
}

} // namespace

const std::vector<cv::Mat>* PointFollower::WarpedAnchors(const std::optional<PtzPose>& prediction,
                                                         const CameraIntrinsics& intrinsics) {
  if (!prediction || anchor_gray_.empty())
    return nullptr;
  const cv::Matx33d h = AnchorToFrame(anchor_pose_, *prediction, intrinsics);
  if (h(2, 2) == 0.0)
    return nullptr;
  if (LinearDifference(h, cv::Matx33d::eye(), intrinsics) < options_.klt_warp_tolerance)
    return nullptr; // close enough to a translation: the anchor frame as it is
  if (warped_valid_ && LinearDifference(h, warp_, intrinsics) < options_.klt_warp_tolerance)
    return &warped_pyramid_;
  cv::warpPerspective(anchor_gray_, warped_gray_, h, anchor_gray_.size(), cv::INTER_LINEAR,
                      cv::BORDER_REPLICATE);
  BuildKltPyramid(warped_gray_, options_, &warped_pyramid_);
  warp_ = h;
  warped_valid_ = true;
  return &warped_pyramid_;
}

void PointFollower::Follow(const std::optional<PtzPose>& prediction, const CameraIntrinsics& intrinsics,
                           Correspondences* out) {
  anchor_found_.clear();
  if (!anchor_px_.empty()) {
    const double s = prediction ? prediction->focal_px / anchor_pose_.focal_px : 1.0;
    if (std::abs(std::log(s)) > options_.klt_max_anchor_scale) {
      anchor_px_.clear(); // far into a zoom: the detection's SIFT scales no longer fit; wait for the next
      anchor_ids_.clear();
      anchor_strength_.clear();
    }
  }
  if (!anchor_px_.empty() && options_.klt_patch_window_px > 0) {
    AlignAnchors(prediction, intrinsics, out);
  } else if (!anchor_px_.empty()) {
    const std::vector<cv::Mat>* warped = WarpedAnchors(prediction, intrinsics);
    const std::vector<cv::Mat>& from = warped != nullptr ? *warped : anchor_pyramid_;
    from_px_.resize(anchor_px_.size());
    for (std::size_t i = 0; i < anchor_px_.size(); ++i)
      from_px_[i] = warped != nullptr ? Apply(warp_, anchor_px_[i]) : anchor_px_[i];
    FollowKlt(from, from_px_, anchor_ids_, anchor_strength_, prediction, intrinsics, out, &kept_);
  }
  if (!anchor_px_.empty()) {
    // Anchors that failed are dropped for good.
    std::size_t n = 0;
    for (std::size_t i = 0; i < anchor_px_.size(); ++i) {
      if (!kept_[i])
        continue;
      anchor_found_.push_back(anchor_ids_[i]);
      anchor_px_[n] = anchor_px_[i];
      anchor_strength_[n] = anchor_strength_[i];
      if (anchor_slot_.size() == anchor_px_.size())
        anchor_slot_[n] = anchor_slot_[i];
      anchor_ids_[n++] = anchor_ids_[i];
    }
    if (anchor_slot_.size() == anchor_px_.size())
      anchor_slot_.resize(n);
    anchor_px_.resize(n);
    anchor_ids_.resize(n);
    anchor_strength_.resize(n);
  }
  // Frame to frame only for the points the anchors did not give, and only while the anchors are few.
  std::sort(anchor_found_.begin(), anchor_found_.end());
  chain_px_.clear();
  chain_ids_.clear();
  chain_strength_.clear();
  const bool chain = 2 * static_cast<int>(anchor_found_.size()) < options_.max_klt_points;
  for (std::size_t i = 0; chain && i < track_px_.size(); ++i) {
    if (!std::binary_search(anchor_found_.begin(), anchor_found_.end(), track_ids_[i])) {
      chain_px_.push_back(track_px_[i]);
      chain_ids_.push_back(track_ids_[i]);
      chain_strength_.push_back(track_strength_[i]);
    }
  }
  FollowKlt(prev_pyramid_, chain_px_, chain_ids_, chain_strength_, prediction, intrinsics, out, &kept_);
}

void PointFollower::StartPositions(const std::vector<int>& ids, const std::vector<cv::Point2f>& fallback,
                                   const std::optional<PtzPose>& prediction,
                                   const CameraIntrinsics& intrinsics,
                                   std::vector<cv::Point2f>* starts) const {
  starts->assign(fallback.begin(), fallback.end());
  if (!prediction)
    return;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const Projection p = ProjectRayInMount(map_[static_cast<std::size_t>(ids[i])].ray_in_mount.cast<double>(),
                                           *prediction, intrinsics);
    if (p.in_front && std::isfinite(p.pixel.x()) && std::isfinite(p.pixel.y()))
      (*starts)[i] = cv::Point2f(static_cast<float>(p.pixel.x()), static_cast<float>(p.pixel.y()));
  }
}

void PointFollower::AlignAnchors(const std::optional<PtzPose>& prediction, const CameraIntrinsics& intrinsics,
                                 Correspondences* out) {
  kept_.assign(anchor_px_.size(), 0);
  if (pyramid_.empty() || anchor_pyramid_.empty())
    return;
  cv::Matx33d h = prediction ? AnchorToFrame(anchor_pose_, *prediction, intrinsics) : cv::Matx33d::eye();
  if (h(2, 2) == 0.0)
    h = cv::Matx33d::eye(); // the prediction looks away from the anchors' frame: try them as they are
  if (!templates_built_ || anchor_slot_.size() != anchor_px_.size()) {
    templates_.Build(anchor_pyramid_, anchor_px_, h, align_options_, true);
    anchor_slot_.resize(anchor_px_.size());
    std::iota(anchor_slot_.begin(), anchor_slot_.end(), 0);
    templates_built_ = true;
  } else {
    templates_.Refresh(anchor_slot_, h, options_.klt_template_drift_px); // the live anchors only
  }
  from_px_.resize(anchor_px_.size());
  for (std::size_t i = 0; i < anchor_px_.size(); ++i)
    from_px_[i] = Apply(h, anchor_px_[i]);
  // Started where the homography puts them: unlike their key-rays' projections (0.5 px rms off the
  // frame's content: the map's own error), the prediction's error moves them all alike.
  next_ = from_px_;
  AlignFromProbes();
  for (std::size_t i = 0; i < anchor_px_.size(); ++i) {
    const PatchAlignResult& a = aligned_[i];
    const Eigen::Vector2d p(a.position.x, a.position.y);
    if (!a.ok || !intrinsics.Contains(p))
      continue;
    kept_[i] = 1;
    out->Append(p, map_[static_cast<std::size_t>(anchor_ids_[i])].ray_in_mount.cast<double>(), anchor_ids_[i],
                anchor_strength_[i]);
  }
}

void PointFollower::AlignFromProbes() {
  const std::size_t n = anchor_slot_.size();
  aligned_.assign(n, PatchAlignResult{});
  // Probes: every k-th anchor (KeepSpread left them spread over the frame), through every level.
  const std::size_t probes = std::min(n, kProbes);
  probe_which_.clear();
  probe_start_.clear();
  is_probe_.assign(n, 0);
  for (std::size_t j = 0; j < probes; ++j) {
    const std::size_t i = j * n / probes;
    is_probe_[i] = 1;
    probe_which_.push_back(anchor_slot_[i]);
    probe_start_.push_back(next_[i]);
  }
  templates_.Align(probe_which_, probe_start_, pyramid_, &probe_result_);
  // Their shifts from the starts, fitted by a similarity about the frame's centre (the prediction's
  // errors: a turn shifts every point alike, a zoom radially, a roll about the centre): when every probe
  // lies within kOneLevelPx (kTwoLevelsPx) of the fit, level 0 (0 and 1) reaches each point from its
  // start moved by the fit, and the coarse levels' iterations and templates are skipped.
  Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
  Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
  // Unknowns: shift x, y, and scale and rotation per 1000 px from the centre (a balanced system).
  const double cx = 0.5 * pyramid_[0].cols, cy = 0.5 * pyramid_[0].rows;
  const auto row_x = [&](cv::Point2f p) {
    return Eigen::Vector4d(1, 0, (static_cast<double>(p.x) - cx) * 1e-3,
                           -(static_cast<double>(p.y) - cy) * 1e-3);
  };
  const auto row_y = [&](cv::Point2f p) {
    return Eigen::Vector4d(0, 1, (static_cast<double>(p.y) - cy) * 1e-3,
                           (static_cast<double>(p.x) - cx) * 1e-3);
  };
  std::size_t used = 0;
  for (std::size_t j = 0; j < probes; ++j) {
    if (!probe_result_[j].ok)
      continue;
    const cv::Point2f d = probe_result_[j].position - probe_start_[j];
    const Eigen::Vector4d rx = row_x(probe_start_[j]), ry = row_y(probe_start_[j]);
    normal += rx * rx.transpose() + ry * ry.transpose();
    rhs += rx * static_cast<double>(d.x) + ry * static_cast<double>(d.y);
    ++used;
  }
  int levels = 0; // all
  Eigen::Vector4d fit = Eigen::Vector4d::Zero();
  if (used >= kMinProbes) {
    fit = normal.ldlt().solve(rhs);
    double worst = 0.0, moved = 0.0;
    for (std::size_t j = 0; j < probes; ++j) {
      if (!probe_result_[j].ok)
        continue;
      const cv::Point2f d = probe_result_[j].position - probe_start_[j];
      const double fx = row_x(probe_start_[j]).dot(fit), fy = row_y(probe_start_[j]).dot(fit);
      worst = std::max(worst, std::hypot(static_cast<double>(d.x) - fx, static_cast<double>(d.y) - fy));
      moved = std::max(moved, std::hypot(fx, fy));
    }
    // A prediction off by more than kMaxShortcutShiftPx (frames dropped or late, a sudden move) is where
    // a view of repeated structure can hold a consistent wrong shift: every anchor then goes through
    // every level from its own start, as the probes did.
    if (!std::isfinite(worst) || !std::isfinite(moved) || moved > kMaxShortcutShiftPx)
      worst = kTwoLevelsPx;
    levels = worst < kOneLevelPx ? 1 : worst < kTwoLevelsPx ? 2 : 0;
  }
  if (levels == 0)
    fit.setZero();
  rest_which_.clear();
  rest_start_.clear();
  for (std::size_t i = 0; i < n; ++i) {
    if (!is_probe_[i]) {
      rest_which_.push_back(anchor_slot_[i]);
      rest_start_.push_back(next_[i] + cv::Point2f(static_cast<float>(row_x(next_[i]).dot(fit)),
                                                   static_cast<float>(row_y(next_[i]).dot(fit))));
    }
  }
  templates_.Align(rest_which_, rest_start_, pyramid_, &rest_result_, levels);
  for (std::size_t i = 0, p = 0, r = 0; i < n; ++i)
    aligned_[i] = is_probe_[i] ? probe_result_[p++] : rest_result_[r++];
}

void PointFollower::FollowKlt(const std::vector<cv::Mat>& from_pyramid,
                              const std::vector<cv::Point2f>& from_px, const std::vector<int>& ids,
                              const std::vector<float>& strength, const std::optional<PtzPose>& prediction,
                              const CameraIntrinsics& intrinsics, Correspondences* out,
                              std::vector<char>* kept_mask) {
  kept_mask->assign(from_px.size(), 0);
  if (from_pyramid.empty() || from_px.empty() || pyramid_.empty())
    return;
  StartPositions(ids, from_px, prediction, intrinsics, &next_);
  const cv::Size window(options_.klt_window_px, options_.klt_window_px);
  const cv::TermCriteria criteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, options_.klt_iterations,
                                  0.01);
  try {
    cv::calcOpticalFlowPyrLK(from_pyramid, pyramid_, from_px, next_, status_, error_, window,
                             options_.klt_levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
    if (options_.klt_forward_backward) {
      back_.assign(from_px.begin(), from_px.end());
      cv::calcOpticalFlowPyrLK(pyramid_, from_pyramid, next_, back_, back_status_, error_, window,
                               options_.klt_levels, criteria, cv::OPTFLOW_USE_INITIAL_FLOW);
    }
  } catch (const cv::Exception&) {
    return; // nothing followed: the tracker falls back to a detection
  }
  const double max_fb2 = options_.klt_max_fb_error_px * options_.klt_max_fb_error_px;
  for (std::size_t i = 0; i < from_px.size(); ++i) {
    if (!status_[i])
      continue;
    if (options_.klt_forward_backward) {
      const cv::Point2f d = back_[i] - from_px[i];
      if (!back_status_[i] || static_cast<double>(d.dot(d)) > max_fb2)
        continue;
    }
    const Eigen::Vector2d p(next_[i].x, next_[i].y);
    if (!intrinsics.Contains(p))
      continue;
    (*kept_mask)[i] = 1;
    out->Append(p, map_[static_cast<std::size_t>(ids[i])].ray_in_mount.cast<double>(), ids[i], strength[i]);
  }
}

std::size_t PointFollower::FrameBufferBytes() const {
  return templates_.Bytes() + PyramidBytes(pyramid_) + PyramidBytes(prev_pyramid_) +
         PyramidBytes(anchor_pyramid_) + PyramidBytes(warped_pyramid_) + MatBytes(anchor_gray_) +
         MatBytes(warped_gray_);
}

std::size_t PointFollower::OtherBytes() const {
  return (anchor_px_.capacity() + track_px_.capacity() + from_px_.capacity() + next_.capacity() +
          back_.capacity() + chain_px_.capacity()) *
             sizeof(cv::Point2f) +
         (anchor_ids_.capacity() + track_ids_.capacity() + anchor_found_.capacity() + chain_ids_.capacity()) *
             sizeof(int) +
         kept_.capacity() + status_.capacity() + back_status_.capacity() + error_.capacity() * sizeof(float);
}

} // namespace ptzmr::tracking_internal
