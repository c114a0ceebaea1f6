// Global bundle adjustment of the views of a rotating (PTZ) camera: every view's (pan, tilt, focal),
// optionally one lens distortion (k1, k2) and one fixed mount roll shared by all views, from matched
// pixels of view pairs. As OpenCV's detail::BundleAdjusterRay it minimises the distance between the
// two rays of each match (no 3-D points: a rotating camera has no parallax), but with analytic
// Jacobians, a robust loss and the camera model of CONVENTIONS §1:
//
//   ray_in_mount = R_y(pan) · R_x(tilt) · R_z(roll) · normalize(undistort((x − c) / f), 1)
//   residual     = s · (ray_a − ray_b),   s = √2 f_a f_b / √(f_a² + f_b²)
//
// |ray_a − ray_b| = 2 sin(angle / 2); s converts the angle to the pixel noise it corresponds to in
// both images (equal to f when f_a = f_b), so the loss scale is in pixels and larger focal lengths
// do not lower the cost (OpenCV's ray adjuster weights by √(f_a f_b) for the same reason). Focal
// lengths are optimised as log f, which keeps them positive and makes steps relative.
#pragma once

#include "ptzmr/estimators/robust_loss.h"
#include "ptzmr/geometry/camera.h"

#include <Eigen/Core>
#include <ceres/sized_cost_function.h>
#include <optional>
#include <string>
#include <vector>

namespace ptzmr {

// One correspondence: pixel_a in view_a and pixel_b in view_b see the same scene direction.
struct RayMatch {
  int view_a = 0;
  int view_b = 0;
  Eigen::Vector2d pixel_a = Eigen::Vector2d::Zero();
  Eigen::Vector2d pixel_b = Eigen::Vector2d::Zero();
};

// RobustLoss: ptzmr/estimators/robust_loss.h

struct BundleOptions {
  bool refine_focal = true;
  bool refine_distortion = false; // shared k1, k2 (p1, p2, k3 stay as in the intrinsics)
  bool refine_roll = false;       // shared roll of the camera about its optical axis
  RobustLoss loss = RobustLoss::kCauchy;
  double loss_scale_px = 1.0;
  // After each round, matches whose final residual exceeds this are removed and the problem solved
  // again (rounds ≥ 1). The robust loss already tames them; removing them sharpens the optimum.
  int rounds = 2;
  double outlier_threshold_px = 3.0;
  int max_iterations = 100;
  int num_threads = 1;
  // Pan gauge: the view whose pan stays fixed during the solve (its initial value). After the
  // solve, if pan_readings_deg has any value, all pans are turned by one offset so that the median
  // of (pan − reading) is 0: poses come out in the camera's own coordinates (CONVENTIONS §6).
  int anchor_view = 0;
  bool fix_anchor_tilt = false; // also fix the anchor's tilt (tilt is observable, but weakly so)
  // Empirical-Bayes prior on ln f (a sweep is taken at one zoom). After the first round: μ = median
  // ln f and σ = max(1.4826 · MAD, min_focal_prior_sigma) over the views at the sweep's zoom; from
  // the second round on, each of them gets the residual w_v · (ln f_v − μ) / σ. A view is at the sweep's
  // zoom when it has a focal reading that agrees with the median reading (FocalReadingAgrees,
  // focal_statistics.h: within focal_agreement × the readings' noise, the robust spread of
  // ln(reading / estimate) floored at min_reading_noise). A view without a reading gets no prior:
  // nothing tells it was not zoomed (with no readings at all there is no prior). w_v is the per-axis
  // noise of the view's own ray residuals (robust, first round's inliers; of all matches if it has
  // < 5): the cost is then the negative log posterior (data / σ_px² + prior / σ²) times σ_px², a
  // Gaussian prior in the pixel units of the matches that fix f_v. A view's shift towards μ is
  // (w²/σ²) / (I_v + w²/σ²) of its offset, with I_v its matches' information on ln f (≈ Σ r² over
  // matches at radius r, less what pan and tilt absorb): negligible for hundreds of matches, most of
  // the offset for a few matches along one edge. Needs rounds ≥ 2.
  bool focal_prior = true;
  double focal_agreement = 3.0;
  double min_reading_noise = 0.002;    // relative
  double min_focal_prior_sigma = 5e-4; // relative (0.05 %)
  int min_focal_prior_views = 5;       // fewer views at the sweep's zoom: no prior

  void Check() const;
};

struct BundleReport {
  bool success = false;
  int rounds = 0;
  int iterations = 0;
  int num_matches = 0; // matches given
  int num_inliers = 0; // matches kept in the last round
  double initial_rms_px = 0.0;
  double final_rms_px = 0.0;          // over the inliers of the last round
  double final_median_px = 0.0;       // over the inliers of the last round
  double pan_offset_deg = 0.0;        // turn applied to follow the readings (0 when none)
  int num_focal_priors = 0;           // views that got the focal prior (0: none applied)
  double focal_prior_px = 0.0;        // exp μ
  double focal_prior_sigma = 0.0;     // σ of ln f
  double focal_prior_weight_px = 0.0; // w from all matches (each view's own w_v is used)
  std::vector<PtzPose> poses;
  LensDistortion distortion;
  double roll_rad = 0.0;
  std::vector<bool> inlier;          // per match, after the last round
  std::vector<bool> has_focal_prior; // per view
  std::string message;               // Ceres' termination message of the last round
};

// Refines `initial_poses` (one per view) from the matches. Views that appear in no match keep their
// initial pose. initial_distortion / initial_roll_rad start the shared parameters.
// pan_readings_deg, focal_readings_px: empty or one entry per view (see BundleOptions).
BundleReport BundleAdjust(const std::vector<PtzPose>& initial_poses, const CameraIntrinsics& intrinsics,
                          const std::vector<RayMatch>& matches, const BundleOptions& options,
                          const std::vector<std::optional<double>>& pan_readings_deg = {},
                          double initial_roll_rad = 0.0,
                          const std::vector<std::optional<double>>& focal_readings_px = {});

// Ray in the mount frame of a pixel and its Jacobians, the building block of the cost below.
// view = (pan_rad, tilt_rad, log_focal), dist = (k1, k2), roll = (roll_rad). Returns false where
// the distortion cannot be inverted. Jacobians are row-major 3×3, 3×2, 3×1 (any may be null).
bool PixelRayWithJacobians(const Eigen::Vector2d& pixel, const CameraIntrinsics& intrinsics,
                           const double* view, const double* dist, const double* roll, Eigen::Vector3d* ray,
                           double* d_view, double* d_dist, double* d_roll);

// residual (3) = s · (ray_a − ray_b); parameter blocks view_a (3), view_b (3), dist (2), roll (1).
class RayMatchCost : public ceres::SizedCostFunction<3, 3, 3, 2, 1> {
public:
  RayMatchCost(const Eigen::Vector2d& pixel_a, const Eigen::Vector2d& pixel_b,
               const CameraIntrinsics& intrinsics)
      : pixel_a_(pixel_a), pixel_b_(pixel_b), intrinsics_(intrinsics) {}

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

private:
  Eigen::Vector2d pixel_a_, pixel_b_;
  CameraIntrinsics intrinsics_;
};

// residual (1) = weight · (ln f − ln_mean) / sigma; parameter block view (3): the focal prior.
class FocalPriorCost : public ceres::SizedCostFunction<1, 3> {
public:
  FocalPriorCost(double ln_mean, double sigma, double weight) : ln_mean_(ln_mean), scale_(weight / sigma) {}

  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

private:
  double ln_mean_, scale_;
};

} // namespace ptzmr
