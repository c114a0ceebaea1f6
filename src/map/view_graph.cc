#include "ptzmr/map/view_graph.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/map/focal_statistics.h"
#include "ptzmr/util/error.h"
#include "ptzmr/util/parallel.h"
#include "ptzmr/util/progress.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <mutex>
#include <numeric>
#include <queue>

namespace ptzmr {
namespace {

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

struct UnionFind {
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  int Find(int i) {
    while (parent[static_cast<std::size_t>(i)] != i) {
      parent[static_cast<std::size_t>(i)] =
          parent[static_cast<std::size_t>(parent[static_cast<std::size_t>(i)])];
      i = parent[static_cast<std::size_t>(i)];
    }
    return i;
  }
  bool Union(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a == b)
      return false;
    parent[static_cast<std::size_t>(a)] = b;
    return true;
  }
  std::vector<int> parent;
};

// Half of the diagonal field of view, conservatively large for a focal reading that may be too long.
double HalfDiagonalFovRad(const ViewFeatures& view, const CameraIntrinsics& intrinsics,
                          const ViewPosesOptions& options) {
  if (!view.focal_px || !(*view.focal_px > 0.0))
    return DegToRad(80.0);
  const double focal = *view.focal_px * (1.0 - options.focal_reading_tolerance);
  const double half_diagonal_px = 0.5 * std::hypot(intrinsics.width, intrinsics.height);
  return std::atan(half_diagonal_px / std::max(focal, 1.0));
}

std::string NameList(const std::vector<ViewFeatures>& views, const std::vector<int>& indices) {
  std::string out;
  for (std::size_t i = 0; i < indices.size(); ++i) {
    if (i == 8 && indices.size() > 9) {
      out += ", … (" + std::to_string(indices.size()) + " in all)";
      break;
    }
    out += (i == 0 ? "" : ", ") + views[static_cast<std::size_t>(indices[i])].name;
  }
  return out;
}

std::optional<PtzPose> Reading(const ViewFeatures& view) {
  if (!view.pan_deg || !view.tilt_deg || !view.focal_px || !(*view.focal_px > 0.0))
    return std::nullopt;
  return PtzPose::FromDegrees(*view.pan_deg, *view.tilt_deg, *view.focal_px);
}

// Up to max_count of the inliers (indices into inliers), spread over a grid of view a's image:
// the cells are visited in turn, each giving its next inlier (inliers come strongest first).
std::vector<std::size_t> SpreadSubset(const std::vector<std::pair<int, int>>& inliers, const FeatureSet& fa,
                                      const CameraIntrinsics& intrinsics, const ViewPosesOptions& options) {
  std::vector<std::size_t> chosen;
  const std::size_t max_count = static_cast<std::size_t>(options.max_refined_per_pair);
  if (max_count == 0 || inliers.size() <= max_count) {
    for (std::size_t k = 0; k < inliers.size(); ++k)
      chosen.push_back(k);
    return chosen;
  }
  const int cols = options.refine_grid_cols, rows = options.refine_grid_rows;
  std::vector<std::vector<std::size_t>> cells(static_cast<std::size_t>(cols * rows));
  for (std::size_t k = 0; k < inliers.size(); ++k) {
    const Eigen::Vector2d p = fa.Pixel(static_cast<std::size_t>(inliers[k].first));
    const int cx = std::clamp(static_cast<int>(p.x() * cols / intrinsics.width), 0, cols - 1);
    const int cy = std::clamp(static_cast<int>(p.y() * rows / intrinsics.height), 0, rows - 1);
    cells[static_cast<std::size_t>(cy * cols + cx)].push_back(k);
  }
  for (std::size_t round = 0; chosen.size() < max_count; ++round) {
    bool any = false;
    for (const auto& cell : cells) {
      if (round < cell.size() && chosen.size() < max_count) {
        chosen.push_back(cell[round]);
        any = true;
      }
    }
    if (!any)
      break;
  }
  return chosen;
}

// Step 5: the inliers of every verified pair (a spread subset, see options) by patch alignment
// (match_refine.h).
void RefinePairs(const std::vector<ViewFeatures>& views, const CameraIntrinsics& intrinsics,
                 const ViewPosesOptions& options, ViewPosesReport* report) {
  if (!options.refine_matches || !intrinsics.distortion.IsZero())
    return;
  for (const ViewFeatures& v : views) {
    if (v.image.empty() || v.image.type() != CV_32FC3)
      return;
  }
  std::vector<int> refined_count(report->pairs.size(), 0);
  ParallelFor(report->pairs.size(), options.num_threads, [&](std::size_t k) {
    PairEdge& e = report->pairs[k];
    const ViewFeatures& va = views[static_cast<std::size_t>(e.view_a)];
    const ViewFeatures& vb = views[static_cast<std::size_t>(e.view_b)];
    const RotationPairModel geometry{e.result.cam_a_from_cam_b, e.result.focal_a_px, e.result.focal_b_px};
    std::vector<std::pair<Eigen::Vector2d, Eigen::Vector2d>> refined;
    const std::vector<std::size_t> subset = SpreadSubset(e.result.inliers, va.features, intrinsics, options);
    refined.reserve(subset.size());
    for (const std::size_t s : subset) {
      const auto& [ia, ib] = e.result.inliers[s];
      const RefinedMatch r = RefineMatch(va.image, vb.image, intrinsics, geometry,
                                         va.features.Pixel(static_cast<std::size_t>(ia)),
                                         vb.features.Pixel(static_cast<std::size_t>(ib)), options.refine);
      if (r.success)
        refined.emplace_back(r.pixel_a, r.pixel_b);
    }
    if (static_cast<double>(refined.size()) >=
            options.min_refined_fraction * static_cast<double>(subset.size()) &&
        static_cast<int>(refined.size()) >= options.min_refined_matches) {
      refined_count[k] = static_cast<int>(refined.size());
      e.refined = std::move(refined);
    }
  });
  for (const int c : refined_count) {
    report->num_refined_pairs += c > 0 ? 1 : 0;
    report->num_refined_matches += c;
  }
}

} // namespace

void ViewPosesOptions::Check() const {
  pairwise.Check();
  bundle.Check();
  refine.Check();
  Require(min_refined_fraction >= 0.0 && min_refined_fraction <= 1.0,
          "view poses: min_refined_fraction must lie in [0, 1]");
  Require(min_refined_matches >= 3, "view poses: min_refined_matches must be at least 3");
  Require(overlap_margin_deg >= 0.0, "view poses: overlap_margin_deg must not be negative");
  Require(focal_reading_tolerance >= 0.0 && focal_reading_tolerance < 1.0,
          "view poses: focal_reading_tolerance must lie in [0, 1)");
  Require(min_features >= 3, "view poses: min_features must be at least 3");
  Require(num_threads >= 0, "view poses: num_threads must not be negative");
  Require(max_matching_features >= 0, "view poses: max_matching_features must not be negative");
  Require(max_refined_per_pair >= 0, "view poses: max_refined_per_pair must not be negative");
  Require(refine_grid_cols >= 1 && refine_grid_rows >= 1, "view poses: the refinement grid needs a cell");
}

std::vector<std::pair<int, int>> CandidatePairs(const std::vector<ViewFeatures>& views,
                                                const CameraIntrinsics& intrinsics,
                                                const ViewPosesOptions& options) {
  std::vector<std::pair<int, int>> pairs;
  const int n = static_cast<int>(views.size());
  for (int a = 0; a < n; ++a) {
    for (int b = a + 1; b < n; ++b) {
      const ViewFeatures& va = views[static_cast<std::size_t>(a)];
      const ViewFeatures& vb = views[static_cast<std::size_t>(b)];
      if (!va.pan_deg || !va.tilt_deg || !vb.pan_deg || !vb.tilt_deg) {
        pairs.emplace_back(a, b);
        continue;
      }
      const Eigen::Vector3d axis_a = MountFromCam(DegToRad(*va.pan_deg), DegToRad(*va.tilt_deg)).col(2);
      const Eigen::Vector3d axis_b = MountFromCam(DegToRad(*vb.pan_deg), DegToRad(*vb.tilt_deg)).col(2);
      const double limit = HalfDiagonalFovRad(va, intrinsics, options) +
                           HalfDiagonalFovRad(vb, intrinsics, options) + DegToRad(options.overlap_margin_deg);
      if (AngleBetween(axis_a, axis_b) <= limit)
        pairs.emplace_back(a, b);
    }
  }
  return pairs;
}

ViewPosesReport EstimateViewPoses(const std::vector<ViewFeatures>& views, const CameraIntrinsics& intrinsics,
                                  const ViewPosesOptions& options) {
  options.Check();
  const std::size_t n = views.size();
  Require(n >= 2, "view poses: at least two views are needed");
  ViewPosesReport report;
  report.poses.assign(n, PtzPose{});
  report.kept.assign(n, false);
  std::vector<bool> dropped(n, false);
  auto drop = [&](int v, const std::string& reason) {
    dropped[static_cast<std::size_t>(v)] = true;
    report.dropped.push_back({v, views[static_cast<std::size_t>(v)].name, reason});
  };
  for (std::size_t v = 0; v < n; ++v) {
    if (static_cast<int>(views[v].features.size()) < options.min_features) {
      drop(static_cast<int>(v), "featureless (" + std::to_string(views[v].features.size()) +
                                    " SIFT features, " + std::to_string(options.min_features) + " needed)");
    }
  }

  // Pairwise matching and verification, in parallel over the candidate pairs.
  const auto pairwise_start = std::chrono::steady_clock::now();
  std::vector<std::pair<int, int>> candidates;
  for (const auto& [a, b] : CandidatePairs(views, intrinsics, options)) {
    if (!dropped[static_cast<std::size_t>(a)] && !dropped[static_cast<std::size_t>(b)])
      candidates.emplace_back(a, b);
  }
  report.num_candidate_pairs = static_cast<int>(candidates.size());
  // The strongest features for matching (a prefix: DetectSift sorts by response, so indices agree).
  std::vector<FeatureSet> strongest(n);
  for (std::size_t v = 0; v < n; ++v) {
    const FeatureSet& all = views[v].features;
    const std::size_t keep =
        options.max_matching_features > 0
            ? std::min(all.size(), static_cast<std::size_t>(options.max_matching_features))
            : all.size();
    strongest[v].keypoints.assign(all.keypoints.begin(),
                                  all.keypoints.begin() + static_cast<std::ptrdiff_t>(keep));
    strongest[v].descriptors = keep > 0 ? all.descriptors.rowRange(0, static_cast<int>(keep)) : cv::Mat();
  }
  std::vector<PairwiseResult> results(candidates.size());
  {
    Progress progress("matching view pairs", candidates.size(), options.quiet);
    std::mutex progress_mutex;
    ParallelFor(candidates.size(), options.num_threads, [&](std::size_t k) {
      const auto& va = views[static_cast<std::size_t>(candidates[k].first)];
      const auto& vb = views[static_cast<std::size_t>(candidates[k].second)];
      PairwiseOptions pair_options = options.pairwise;
      pair_options.seed = options.pairwise.seed + k;
      results[k] = EstimatePairwise(strongest[static_cast<std::size_t>(candidates[k].first)],
                                    strongest[static_cast<std::size_t>(candidates[k].second)], intrinsics,
                                    va.focal_px, vb.focal_px, pair_options, Reading(va), Reading(vb));
      const std::lock_guard<std::mutex> lock(progress_mutex);
      progress.Advance();
    });
  }
  for (std::size_t k = 0; k < candidates.size(); ++k) {
    if (results[k].success)
      report.pairs.push_back({candidates[k].first, candidates[k].second, std::move(results[k]), {}});
  }
  report.num_verified_pairs = static_cast<int>(report.pairs.size());
  report.pairwise_seconds = Seconds(pairwise_start);
  const auto refine_start = std::chrono::steady_clock::now();
  RefinePairs(views, intrinsics, options, &report);
  report.refine_seconds = Seconds(refine_start);

  // Connected components of the verified pairs; the largest is posed.
  UnionFind components(n);
  std::vector<int> degree(n, 0);
  for (const PairEdge& e : report.pairs) {
    components.Union(e.view_a, e.view_b);
    ++degree[static_cast<std::size_t>(e.view_a)];
    ++degree[static_cast<std::size_t>(e.view_b)];
  }
  std::map<int, std::vector<int>> members;
  for (std::size_t v = 0; v < n; ++v) {
    if (!dropped[v] && degree[v] > 0)
      members[components.Find(static_cast<int>(v))].push_back(static_cast<int>(v));
  }
  int main_root = -1;
  std::size_t main_size = 0;
  for (const auto& [root, list] : members) {
    if (list.size() > main_size)
      main_size = list.size(), main_root = root;
  }
  for (std::size_t v = 0; v < n; ++v) {
    if (dropped[v])
      continue;
    if (degree[v] == 0) {
      drop(static_cast<int>(v), "no verified overlap with any other view");
    } else if (components.Find(static_cast<int>(v)) != main_root) {
      const auto& group = members[components.Find(static_cast<int>(v))];
      drop(static_cast<int>(v),
           "not connected to the largest group of views (its group: " + NameList(views, group) + ")");
    }
  }
  if (main_size < 2) {
    std::string reasons;
    for (const DroppedView& d : report.dropped)
      reasons += (reasons.empty() ? "" : "; ") + d.name + ": " + d.reason;
    throw Error("no two views could be matched to each other (" + reasons + ")");
  }
  const std::vector<int>& posed = members[main_root];

  // Compact indices of the posed views.
  std::vector<int> compact(n, -1);
  for (std::size_t i = 0; i < posed.size(); ++i)
    compact[static_cast<std::size_t>(posed[i])] = static_cast<int>(i);
  const std::size_t m = posed.size();

  // Focal lengths: readings, else the median of the pairwise estimates.
  std::vector<std::vector<double>> focal_estimates(m);
  for (const PairEdge& e : report.pairs) {
    const int a = compact[static_cast<std::size_t>(e.view_a)],
              b = compact[static_cast<std::size_t>(e.view_b)];
    if (a < 0 || b < 0)
      continue;
    focal_estimates[static_cast<std::size_t>(a)].push_back(e.result.focal_a_px);
    focal_estimates[static_cast<std::size_t>(b)].push_back(e.result.focal_b_px);
  }
  std::vector<PtzPose> initial(m);
  std::vector<std::optional<double>> pan_readings(m), focal_readings(m);
  for (std::size_t i = 0; i < m; ++i) {
    const ViewFeatures& view = views[static_cast<std::size_t>(posed[i])];
    initial[i].focal_px =
        view.focal_px && *view.focal_px > 0.0 ? *view.focal_px : MedianOf(focal_estimates[i]);
    pan_readings[i] = view.pan_deg;
    if (view.focal_px && *view.focal_px > 0.0)
      focal_readings[i] = view.focal_px; // the bundle's focal prior: which views are at the sweep's zoom
  }

  // Orientations: readings where present, chained along a maximum spanning tree elsewhere.
  std::vector<std::size_t> order(report.pairs.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) {
    return report.pairs[x].result.num_inliers > report.pairs[y].result.num_inliers;
  });
  UnionFind tree(m);
  std::vector<std::vector<std::pair<int, std::size_t>>> adjacency(m); // (neighbour, pair index)
  std::vector<int> strength(m, 0);
  for (std::size_t k : order) {
    const PairEdge& e = report.pairs[k];
    const int a = compact[static_cast<std::size_t>(e.view_a)],
              b = compact[static_cast<std::size_t>(e.view_b)];
    if (a < 0 || b < 0)
      continue;
    strength[static_cast<std::size_t>(a)] += e.result.num_inliers;
    strength[static_cast<std::size_t>(b)] += e.result.num_inliers;
    if (!tree.Union(a, b))
      continue;
    adjacency[static_cast<std::size_t>(a)].emplace_back(b, k);
    adjacency[static_cast<std::size_t>(b)].emplace_back(a, k);
  }
  std::vector<Eigen::Matrix3d> mount_from_cam(m);
  std::vector<bool> placed(m, false);
  std::queue<int> frontier;
  for (std::size_t i = 0; i < m; ++i) {
    const ViewFeatures& view = views[static_cast<std::size_t>(posed[i])];
    if (view.pan_deg && view.tilt_deg) {
      mount_from_cam[i] = MountFromCam(DegToRad(*view.pan_deg), DegToRad(*view.tilt_deg));
      placed[i] = true;
      frontier.push(static_cast<int>(i));
    }
  }
  const int anchor = static_cast<int>(std::max_element(strength.begin(), strength.end()) - strength.begin());
  if (frontier.empty()) {
    mount_from_cam[static_cast<std::size_t>(anchor)] = Eigen::Matrix3d::Identity();
    placed[static_cast<std::size_t>(anchor)] = true;
    frontier.push(anchor);
  }
  while (!frontier.empty()) {
    const int v = frontier.front();
    frontier.pop();
    for (const auto& [w, k] : adjacency[static_cast<std::size_t>(v)]) {
      if (placed[static_cast<std::size_t>(w)])
        continue;
      const PairEdge& e = report.pairs[k];
      // ray_in_cam_a = R_ab · ray_in_cam_b, so mount_from_cam_b = mount_from_cam_a · R_ab.
      const bool v_is_a = compact[static_cast<std::size_t>(e.view_a)] == v;
      mount_from_cam[static_cast<std::size_t>(w)] =
          v_is_a ? Eigen::Matrix3d(mount_from_cam[static_cast<std::size_t>(v)] * e.result.cam_a_from_cam_b)
                 : Eigen::Matrix3d(mount_from_cam[static_cast<std::size_t>(v)] *
                                   e.result.cam_a_from_cam_b.transpose());
      placed[static_cast<std::size_t>(w)] = true;
      frontier.push(w);
    }
  }
  for (std::size_t i = 0; i < m; ++i) {
    const PanTiltRoll ptr = DecomposePanTiltRoll(mount_from_cam[i]);
    initial[i].pan_rad = ptr.pan_rad;
    initial[i].tilt_rad = ptr.tilt_rad;
  }

  // Global bundle adjustment over every inlier match.
  std::vector<RayMatch> matches;
  for (const PairEdge& e : report.pairs) {
    const int a = compact[static_cast<std::size_t>(e.view_a)],
              b = compact[static_cast<std::size_t>(e.view_b)];
    if (a < 0 || b < 0)
      continue;
    if (!e.refined.empty()) {
      for (const auto& [pa, pb] : e.refined)
        matches.push_back({a, b, pa, pb});
      continue;
    }
    const FeatureSet& fa = views[static_cast<std::size_t>(e.view_a)].features;
    const FeatureSet& fb = views[static_cast<std::size_t>(e.view_b)].features;
    for (const auto& [ia, ib] : e.result.inliers) {
      matches.push_back(
          {a, b, fa.Pixel(static_cast<std::size_t>(ia)), fb.Pixel(static_cast<std::size_t>(ib))});
    }
  }
  const auto bundle_start = std::chrono::steady_clock::now();
  BundleOptions bundle_options = options.bundle;
  bundle_options.anchor_view = anchor;
  report.bundle =
      BundleAdjust(initial, intrinsics, matches, bundle_options, pan_readings, 0.0, focal_readings);
  report.bundle_seconds = Seconds(bundle_start);
  if (!report.bundle.success)
    throw Error("bundle adjustment of the view poses failed: " + report.bundle.message);

  report.initial_poses.assign(n, PtzPose{});
  for (std::size_t i = 0; i < m; ++i) {
    const std::size_t v = static_cast<std::size_t>(posed[i]);
    report.poses[v] = report.bundle.poses[i];
    report.initial_poses[v] = initial[i];
    report.kept[v] = true;
  }
  std::sort(report.dropped.begin(), report.dropped.end(),
            [](const DroppedView& x, const DroppedView& y) { return x.view < y.view; });
  report.success = true;
  return report;
}

} // namespace ptzmr
