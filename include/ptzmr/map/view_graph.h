// Stage 2 of the map builder: the poses of the background views.
//
//  1. Pair candidates: with readings (pan, tilt, focal of views.csv), only pairs whose fields of view
//     can overlap — the angle between the optical axes below the sum of the half-diagonal fields of
//     view plus a margin for reading errors; without readings, every pair.
//  2. Each candidate: ratio-test matches (with readings, only of the features the readings put inside
//     the other view) and the relative rotation + focal lengths (pairwise.h). The map builder detects
//     these features at half scale (MapBuildOptions::pose_detection_scale); step 5 restores the
//     full-resolution accuracy.
//  3. The view graph keeps the verified pairs; its largest connected component is posed, every other
//     view is reported by name with the reason (no features, no verified pair, another component).
//  4. Initial poses: the readings where a view has pan and tilt, chained along a maximum spanning tree
//     of the strongest pairs (most inliers) elsewhere; focal lengths from the readings or the median
//     of the pairwise estimates.
//  5. Where the views' images are given, the inlier matches (up to max_refined_per_pair, spread over
//     the image) are refined by direct alignment of full-resolution image patches under the pair's
//     homography (match_refine.h): SIFT's perspective-dependent keypoint shifts would otherwise show
//     as a common tilt bias.
//  6. Global bundle adjustment (bundle.h) over all inlier matches, gauge from the readings.
#pragma once

#include "ptzmr/features/sift.h"
#include "ptzmr/geometry/camera.h"
#include "ptzmr/map/bundle.h"
#include "ptzmr/map/match_refine.h"
#include "ptzmr/map/pairwise.h"

#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ptzmr {

// One background view: its features and the camera's approximate readings (any may be missing).
struct ViewFeatures {
  std::string name;
  FeatureSet features;
  std::optional<double> pan_deg, tilt_deg, focal_px;
  cv::Mat image; // optional: RefinementImage() of the view, for the match refinement (step 5)
};

struct ViewPosesOptions {
  PairwiseOptions pairwise;
  BundleOptions bundle;
  // Extra angle allowed between optical axes of a candidate pair beyond the sum of the half-diagonal
  // fields of view (reading errors), degrees; and the relative focal error assumed of the readings.
  double overlap_margin_deg = 8.0;
  double focal_reading_tolerance = 0.2;
  // Fewer features than this: the view is reported as featureless and left out.
  int min_features = 30;
  // Pairs are matched on the strongest this many features of each view (0 = all); the refinement
  // (step 5) makes the poses as accurate with 1500 as with 4000 (measured: aligned pan median
  // 0.0006° with 4000, 0.0010° with 1500 on 10 views), at a third of the matching time. Key-rays
  // keep all.
  int max_matching_features = 1500;
  // Step 5 (only where every view has an image and the lens has no distortion).
  bool refine_matches = true;
  MatchRefineOptions refine;
  // At most this many inliers of a pair are refined (0 = all), spread over the image of view a (a
  // grid of refine_grid_cols × refine_grid_rows cells, taken in turn); the bundle then uses the refined
  // ones only. Bounds the refinement's cost on large sets; on views detected at half scale (100–300
  // inliers a pair) 300 gives the poses of refining all, 100 raised the common tilt error of 8 Puy de
  // Sancy views from 0.002° to 0.005° (ptzmr_map_bench --max-refined).
  int max_refined_per_pair = 300;
  int refine_grid_cols = 8, refine_grid_rows = 6;
  // A pair keeps its SIFT positions when fewer than this fraction of its (chosen) inliers refine,
  // or fewer than min_refined_matches (a handful of sub-pixel matches fix a pair better
  // than its SIFT positions, which carry the perspective bias above).
  double min_refined_fraction = 0.3;
  int min_refined_matches = 6;
  int num_threads = 0; // pairwise matching threads; 0 = hardware concurrency
  bool quiet = true;   // no progress bar

  void Check() const;
};

struct PairEdge {
  int view_a = 0, view_b = 0;
  PairwiseResult result;
  // Refined pixels of the refined inliers (a spread subset of result.inliers, see
  // max_refined_per_pair; empty where the pair was not refined).
  std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> refined;
};

struct DroppedView {
  int view = 0;
  std::string name;
  std::string reason;
};

struct ViewPosesReport {
  bool success = false;
  std::vector<PtzPose> poses; // one per input view (meaningful only where kept)
  std::vector<bool> kept;     // posed views
  std::vector<DroppedView> dropped;
  std::vector<PtzPose> initial_poses; // before bundle adjustment
  int num_candidate_pairs = 0;
  int num_verified_pairs = 0;
  std::vector<PairEdge> pairs; // verified pairs
  BundleReport bundle;
  int num_refined_pairs = 0;
  int num_refined_matches = 0; // inlier matches replaced by refined ones
  double pairwise_seconds = 0.0;
  double refine_seconds = 0.0;
  double bundle_seconds = 0.0;
};

// Candidate pairs (a < b) by the overlap test above.
std::vector<std::pair<int, int>> CandidatePairs(const std::vector<ViewFeatures>& views,
                                                const CameraIntrinsics& intrinsics,
                                                const ViewPosesOptions& options);

// Stages 2.1–2.5. Throws Error on bad options or when fewer than two views can be posed together
// (the message names the views and why).
ViewPosesReport EstimateViewPoses(const std::vector<ViewFeatures>& views, const CameraIntrinsics& intrinsics,
                                  const ViewPosesOptions& options);

} // namespace ptzmr
