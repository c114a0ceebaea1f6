// Relative rotation and focal lengths between two views of a camera that only rotates (no
// translation), from pixel ↔ pixel matches — the pairwise step of the map builder (issue 3).
//
// A scene point seen at pixel x1 in view 1 and x2 in view 2 (both relative to the principal point,
// undistorted) has the camera rays c1 = (x1, f1), c2 = (x2, f2) with c1 ∝ R c2, R = cam1_from_cam2.
//
// Two-point solver with a known focal ratio k = f2 / f1 (k = 1: one shared focal length, Brown,
// Hartley & Nistér 2007, "Minimal solutions for panoramic stitching"). The angle between the two
// points is the same in both views:
//   (a1 + F)² / ((A1 + F)(B1 + F)) = (a2 + k²F)² / ((A2 + k²F)(B2 + k²F)),   F = f1²,
// a_v = x1_v·x2_v, A_v = |x1_v|², B_v = |x2_v|² in view v (pixel vectors of the two points). Cleared
// of denominators, the F⁴ terms cancel (k⁴ on both sides), leaving a cubic in F; every real root with
// F > 0 and matching signs of the cosines gives f1 = √F, f2 = k f1, then R by aligning the two ray
// pairs (AlignTwoDirections). Up to three solutions.
//
// Two-point solver with both focal lengths known: R alone, from the symmetric triad.
//
// The estimator's residual is the symmetric transfer error in px: view 2's pixel mapped into view 1
// by K1 R K2⁻¹ and view 1's into view 2 by K2 Rᵀ K1⁻¹; SquaredResiduals gives the mean of the two
// squared errors. Pixels, not the angle times a focal length: with the focal lengths free, an angle
// scaled by f would call every match an inlier of a model with a tiny f. Refine (LO and final) is
// Levenberg–Marquardt on those residuals over the rotation (local so(3) increment) and, unless
// fixed, both focal lengths independently — so a wrong ratio guess is corrected on the inliers.
#pragma once

#include "ptzmr/estimators/ransac.h"

#include <Eigen/Core>
#include <array>
#include <span>
#include <vector>

namespace ptzmr {

struct RotationPairModel {
  Eigen::Matrix3d cam1_from_cam2 = Eigen::Matrix3d::Identity();
  double focal1_px = 1.0;
  double focal2_px = 1.0;
};

struct RotationPairOptions {
  // Focal lengths: both known (fixed), or unknown with the ratio focal2 / focal1 = focal_ratio
  // assumed by the minimal solver (1 = same zoom) and both refined freely afterwards.
  bool focals_known = false;
  double focal1_px = 0.0; // used when focals_known
  double focal2_px = 0.0;
  double focal_ratio = 1.0;
  double min_focal_px = 1.0;
  double max_focal_px = 1e6;
  double min_ray_angle_rad = 1e-4;    // degenerate below (or this close to antipodal)
  double min_pixel_distance_px = 2.0; // in either view
  int refine_iterations = 10;         // LM iterations of Refine
  double loss_scale_px = 2.0;         // Huber δ of Refine

  void Check() const; // throws Error
};

// Known focal ratio k (> 0): up to three models. pixels*_centered: the two points in each view.
int SolveRotationPairFocalRatio(const std::array<Eigen::Vector2d, 2>& pixels1_centered,
                                const std::array<Eigen::Vector2d, 2>& pixels2_centered, double focal_ratio,
                                const RotationPairOptions& options, std::array<RotationPairModel, 3>* models);

// Both focal lengths known: the rotation; returns 1, or 0 if the sample is degenerate.
int SolveRotationPairKnownFocals(const std::array<Eigen::Vector2d, 2>& pixels1_centered,
                                 const std::array<Eigen::Vector2d, 2>& pixels2_centered, double focal1_px,
                                 double focal2_px, const RotationPairOptions& options,
                                 RotationPairModel* model);

// Transfer residuals of one match, (forward: view 2 → view 1; backward: view 1 → view 2), px, and
// their 4×5 Jacobian w.r.t. (δ, f1, f2), δ the right so(3) increment of cam1_from_cam2
// (R = R0 · Exp([δ]×)). False if the point is behind either camera. Exposed for tests.
bool RotationPairTransferResidual(const Eigen::Vector2d& x1_centered, const Eigen::Vector2d& x2_centered,
                                  const RotationPairModel& model, Eigen::Vector4d* residual,
                                  Eigen::Matrix<double, 4, 5>* jacobian);

class RotationPairEstimator {
public:
  static constexpr int kMinSampleSize = 2;
  static constexpr int kMaxNumModels = 3;
  using Model = RotationPairModel;

  // Matched pixels (undistorted, minus the principal point) in view 1 and view 2, same length;
  // referenced, not copied.
  RotationPairEstimator(std::span<const Eigen::Vector2d> pixels1_centered,
                        std::span<const Eigen::Vector2d> pixels2_centered,
                        const RotationPairOptions& options);

  int NumData() const { return static_cast<int>(pixels1_.size()); }
  int Estimate(const std::array<int, kMinSampleSize>& sample, std::array<Model, kMaxNumModels>* models) const;
  void SquaredResiduals(const Model& model, std::vector<double>* squared_residuals_px2) const;
  bool Refine(const std::vector<int>& inliers, Model* model) const;

private:
  std::span<const Eigen::Vector2d> pixels1_;
  std::span<const Eigen::Vector2d> pixels2_;
  RotationPairOptions options_;
};

struct RotationPairReport {
  bool success = false;
  RotationPairModel model;                // after the final refinement on all inliers
  RansacReport<RotationPairModel> ransac; // inlier_mask re-evaluated after the refinement
};

// RANSAC (MSAC, LO) with RotationPairEstimator (ransac_options.max_error: px of transfer error),
// then Refine on all inliers (longer), inliers recomputed at the refined model and refined again
// while they change. A focal_ratio guess far from the truth (e.g. 1 for views 30 % apart in zoom)
// still converges through LO but costs many more trials: pass the ratio of the readings if known.
// No exceptions (options must pass Check()).
RotationPairReport EstimateRotationPair(std::span<const Eigen::Vector2d> pixels1_centered,
                                        std::span<const Eigen::Vector2d> pixels2_centered,
                                        const RotationPairOptions& options,
                                        const RansacOptions& ransac_options);

} // namespace ptzmr
