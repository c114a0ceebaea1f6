// Sub-pixel refinement of the matches of a view pair by direct image alignment under the exact model
// of a rotating camera.
//
// Why: SIFT keypoints are blob centres of the DoG pyramid, and a blob that a view sees off its centre
// is stretched by the perspective (gnomonic) projection, by the resampling of the image and by blur
// that differs between views; its detected centre moves by a fraction of its scale, in a direction
// that depends on where it lies in the image. Between two views these shifts do not cancel: in
// bundle adjustment they look like a relative roll of horizontally adjacent views, which is what fixes
// the absolute tilt of a pan-tilt camera (a roll of 1e-4 rad over a 20° pan step moves every tilt by
// 0.02°), so they come out as a common tilt bias that the pan-aligned errors of CONVENTIONS §6 do
// not remove. (Measured on exact renders of the built-in scene: +0.016–0.025° in every view.)
//
// What: for each match (x_a, x_b), the patch of image a on the integer pixels around x_a is
// compared with image b warped into a's frame by the pair's homography H_ba = K_b R_abᵀ K_a⁻¹ (from
// the pairwise rotation and focal lengths, so the perspective is modelled exactly), and a
// translation δ, a gain and an offset are found by Gauss–Newton (Lucas & Kanade 1981) on a Gaussian
// window. The refined match is (x₀, H_ba(x₀ + δ)) with x₀ the patch's integer centre: no interpolation
// of image a, bilinear samples of image b (OpenCV's pixel-centre convention, CONVENTIONS §1).
#pragma once

#include "ptzmr/estimators/rotation_pair.h"
#include "ptzmr/geometry/camera.h"

#include <Eigen/Core>
#include <opencv2/core.hpp>
#include <utility>
#include <vector>

namespace ptzmr {

struct MatchRefineOptions {
  int half_size = 7;             // patch of (2h + 1)² pixels
  double window_sigma_px = 4.0;  // Gaussian weight of the patch pixels
  int max_iterations = 10;       // Gauss–Newton steps
  double max_shift_px = 2.0;     // a refined point that moves farther from the SIFT match is rejected
  double min_correlation = 0.85; // normalised cross-correlation of the aligned patches
  double min_gradient = 0.1;     // smallest eigenvalue of the weighted gradient matrix (per weight)
  // Smallest over largest eigenvalue: an edge (aperture problem) is located along one direction only.
  double min_isotropy = 0.03;

  void Check() const; // throws Error
};

struct RefinedMatch {
  bool success = false;
  Eigen::Vector2d pixel_a = Eigen::Vector2d::Zero();
  Eigen::Vector2d pixel_b = Eigen::Vector2d::Zero();
  double correlation = 0.0;
};

// What RefineMatch expects: CV_32FC3 of (grey value 0..255, d/dx, d/dy by central differences), so
// that one bilinear lookup gives a sample and its gradient. Colour is converted, 16-bit scaled.
cv::Mat RefinementImage(const cv::Mat& image);

// Refines one match under the pair's model (view a = camera 1: ray_in_cam_a ∝ cam1_from_cam2 ·
// ray_in_cam_b). image_a, image_b: RefinementImage()s of the two views (same intrinsics, no lens
// distortion: with distortion the homography is not the model, and the match is returned unrefined
// with success = false). Never throws.
RefinedMatch RefineMatch(const cv::Mat& image_a, const cv::Mat& image_b, const CameraIntrinsics& intrinsics,
                         const RotationPairModel& pair, const Eigen::Vector2d& pixel_a,
                         const Eigen::Vector2d& pixel_b, const MatchRefineOptions& options);

} // namespace ptzmr
