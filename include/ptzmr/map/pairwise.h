// Pairwise step of the map builder (stage 2): putative matches between the SIFT features of two
// background views (Lowe's ratio test), then their relative rotation and both focal lengths. A
// rotating camera has no translation, so a pair is fully described by cam_a_from_cam_b and the two
// focal lengths.
//
// The minimal solver inside RANSAC (estimators/ransac.h, MSAC) is the two-point rotation of known
// focal lengths (estimators/rotation_pair.h, SolveRotationPairKnownFocals), run at the focal readings — or,
// without readings, at a sweep of zoom levels (one focal length for both views), keeping the hypothesis with
// most inliers. Its threshold is widened by focal_search_threshold_factor so that a reading a few
// per cent off still finds the inliers; the rotation and both focal lengths are then refined by
// least squares (Ceres, Cauchy loss) on the inliers, which are re-selected at the final threshold.
#pragma once

#include "ptzmr/estimators/ransac.h"
#include "ptzmr/features/matching.h"
#include "ptzmr/features/sift.h"
#include "ptzmr/geometry/camera.h"

#include <Eigen/Core>
#include <optional>
#include <utility>
#include <vector>

namespace ptzmr {

struct PairwiseOptions {
  // Ratio test (0.8), exact brute-force matching: on the few hundred features of a predicted overlap
  // it is faster than building a FLANN index per pair (measured: 0.30 s against 0.47 s of CPU for the
  // 41 pairs of 10 views at 640×360, detected at half scale).
  MatchOptions match;
  // Inlier threshold on the angle between the two rays, in pixels (after the refinement).
  double inlier_threshold_px = 3.0;
  // RANSAC's threshold is inlier_threshold_px times this (focal readings may be a few per cent off).
  double focal_search_threshold_factor = 4.0;
  int max_trials = 2000;
  double confidence = 0.9999;
  // A pair is accepted with at least this many inliers and n_inliers ≥ min_inliers_base +
  // min_inlier_ratio · n_putative (Brown & Lowe 2007's probabilistic verification, α = 8, β = 0.3).
  // The floor was 20: views with little texture (13–18 inliers of 16–19 matches, in pairs that overlap by 60
  // % in truth) were dropped though the probabilistic test accepts them.
  int min_inliers = 12;
  double min_inliers_base = 8.0;
  double min_inlier_ratio = 0.3;
  // Focal lengths outside [min, max] × image width are degenerate solutions.
  double min_focal_width_ratio = 0.2;
  double max_focal_width_ratio = 20.0;
  // With full readings (pan, tilt, focal) of both views, matching is gated (features/matching.h
  // MatchGated): a feature of b is compared only with the features of a near where the readings
  // predict it, within gate_deg (reading error) · f_a + gate_focal_fraction · half diagonal (focal
  // reading error). Fewer comparisons and fewer ambiguous matches; if the gated pair fails
  // verification, the pair is matched again without the gate. Off by default: measured on `ptzmr synth`
  // data it is faster but less accurate (aligned pan median 0.0048° against 0.0016° ungated).
  bool gate_with_readings = false;
  // With full readings of both views (and no gate), only the features that the readings put inside
  // the other view, grown by overlap_margin_deg · f + overlap_focal_fraction · half diagonal (reading
  // errors), are matched: a view pair overlaps by 20–60 %, so this matches a fraction of the features
  // at a fraction of the cost, with fewer ambiguous matches. Readings off by more than the margin lose
  // matches near the edge of the overlap only.
  bool restrict_to_overlap = true;
  double overlap_margin_deg = 3.0;
  double overlap_focal_fraction = 0.1;
  double gate_deg = 2.5;
  double gate_focal_fraction = 0.08;
  std::uint64_t seed = 0;

  void Check() const;
};

struct PairwiseResult {
  bool success = false;
  int num_putative = 0;
  int num_inliers = 0;
  Eigen::Matrix3d cam_a_from_cam_b = Eigen::Matrix3d::Identity(); // ray_in_cam_a ∝ R · ray_in_cam_b
  double focal_a_px = 0.0;
  double focal_b_px = 0.0;
  // Inlier correspondences as (feature index in a, feature index in b).
  std::vector<std::pair<int, int>> inliers;
};

// Matches features a against b and estimates their relative rotation. focal_*_guess_px: the
// camera's readings where it gives them (one stands for both when the other is missing); without
// any, the zoom sweep above. Never throws on data (bad options do throw).
// reading_a, reading_b: full pose readings of the views, when the camera gives them (for the gate).
PairwiseResult EstimatePairwise(const FeatureSet& a, const FeatureSet& b, const CameraIntrinsics& intrinsics,
                                std::optional<double> focal_a_guess_px,
                                std::optional<double> focal_b_guess_px, const PairwiseOptions& options,
                                const std::optional<PtzPose>& reading_a = {},
                                const std::optional<PtzPose>& reading_b = {});

} // namespace ptzmr
