#include "ptzmr/map/pairwise.h"

#include "ptzmr/estimators/rotation_pair.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"

#include <Eigen/Geometry>
#include <ceres/ceres.h>
#include <cmath>

namespace ptzmr {
namespace {

// Pixel relative to the principal point, with the lens distortion removed (at focal_px).
Eigen::Vector2d CenteredUndistorted(const Eigen::Vector2d& pixel, const CameraIntrinsics& intrinsics,
                                    double focal_px) {
  const Eigen::Vector2d centered(pixel.x() - intrinsics.cx, pixel.y() - intrinsics.cy);
  if (intrinsics.distortion.IsZero())
    return centered;
  Eigen::Vector2d normalized;
  if (!Undistort(intrinsics.distortion, centered / focal_px, &normalized))
    return centered;
  return normalized * focal_px;
}

// The pixel-equivalent weight of a chord between rays of views with focal lengths fa, fb (bundle.h).
template <typename T> T ChordScale(const T& fa, const T& fb) {
  return T(std::sqrt(2.0)) * fa * fb / sqrt(fa * fa + fb * fb);
}

// Rotation of a camera that only rotates, both focal lengths given: the two-point solver of
// estimators/rotation_pair.h (SolveRotationPairKnownFocals, one implementation for the project), with
// the residual of the bundle adjustment (the chord between the rays in pixel-equivalent units), not
// the transfer error, so that RANSAC, the pair refinement and bundle.h agree on what an inlier is.
struct KnownFocalRotationEstimator {
  static constexpr int kMinSampleSize = 2;
  static constexpr int kMaxNumModels = 1;
  using Model = Eigen::Matrix3d;

  const std::vector<Eigen::Vector2d>* pixels_a = nullptr; // centred, undistorted
  const std::vector<Eigen::Vector2d>* pixels_b = nullptr;
  double focal_a = 1.0, focal_b = 1.0;
  RotationPairOptions solver;                  // degeneracy limits
  std::vector<Eigen::Vector3d> rays_a, rays_b; // unit rays in the cameras
  double scale = 1.0;                          // ChordScale(fa, fb)

  int NumData() const { return static_cast<int>(rays_a.size()); }

  int Estimate(const std::array<int, 2>& sample, std::array<Model, 1>* models) const {
    const auto i = static_cast<std::size_t>(sample[0]), j = static_cast<std::size_t>(sample[1]);
    RotationPairModel model;
    if (SolveRotationPairKnownFocals({(*pixels_a)[i], (*pixels_a)[j]}, {(*pixels_b)[i], (*pixels_b)[j]},
                                     focal_a, focal_b, solver, &model) != 1) {
      return 0;
    }
    (*models)[0] = model.cam1_from_cam2;
    return 1;
  }

  void SquaredResiduals(const Model& r, std::vector<double>* squared) const {
    squared->resize(rays_a.size());
    for (std::size_t k = 0; k < rays_a.size(); ++k) {
      (*squared)[k] = scale * scale * (rays_a[k] - r * rays_b[k]).squaredNorm();
    }
  }

  bool Refine(const std::vector<int>&, Model*) const { return false; }
};

// residual = ChordScale(fa, fb) · (ray_a(fa) − R ray_b(fb)) over (R as a quaternion, log fa, log fb).
struct PairRayCost {
  PairRayCost(const Eigen::Vector2d& a, const Eigen::Vector2d& b) : a_(a), b_(b) {}
  template <typename T> bool operator()(const T* q, const T* log_fa, const T* log_fb, T* residual) const {
    const T fa = exp(log_fa[0]), fb = exp(log_fb[0]);
    Eigen::Matrix<T, 3, 1> ra(T(a_.x()), T(a_.y()), fa), rb(T(b_.x()), T(b_.y()), fb);
    ra.normalize();
    rb.normalize();
    const Eigen::Quaternion<T> rotation(q[3], q[0], q[1], q[2]); // Eigen's storage order x, y, z, w
    const Eigen::Matrix<T, 3, 1> d = ChordScale(fa, fb) * (ra - rotation * rb);
    residual[0] = d[0];
    residual[1] = d[1];
    residual[2] = d[2];
    return true;
  }
  Eigen::Vector2d a_, b_;
};

// Least squares over the rotation and both focal lengths on the given correspondences.
void RefinePair(const std::vector<Eigen::Vector2d>& pa, const std::vector<Eigen::Vector2d>& pb,
                const std::vector<int>& inliers, double loss_scale_px, Eigen::Matrix3d* rotation, double* fa,
                double* fb) {
  Eigen::Quaterniond q(*rotation);
  double log_fa = std::log(*fa), log_fb = std::log(*fb);
  ceres::Problem problem;
  ceres::LossFunction* loss = new ceres::CauchyLoss(loss_scale_px);
  for (const int k : inliers) {
    const auto i = static_cast<std::size_t>(k);
    problem.AddResidualBlock(
        new ceres::AutoDiffCostFunction<PairRayCost, 3, 4, 1, 1>(new PairRayCost(pa[i], pb[i])), loss,
        q.coeffs().data(), &log_fa, &log_fb);
  }
  problem.SetManifold(q.coeffs().data(), new ceres::EigenQuaternionManifold);
  ceres::Solver::Options options;
  options.linear_solver_type = ceres::DENSE_QR;
  options.max_num_iterations = 30;
  options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(options, &problem, &summary);
  if (!summary.IsSolutionUsable())
    return;
  *rotation = q.normalized().toRotationMatrix();
  *fa = std::exp(log_fa);
  *fb = std::exp(log_fb);
}

std::vector<int> Inliers(const std::vector<Eigen::Vector2d>& pa, const std::vector<Eigen::Vector2d>& pb,
                         const Eigen::Matrix3d& rotation, double fa, double fb, double threshold_px) {
  std::vector<int> inliers;
  const double scale = ChordScale(fa, fb);
  for (std::size_t k = 0; k < pa.size(); ++k) {
    const Eigen::Vector3d ra = Eigen::Vector3d(pa[k].x(), pa[k].y(), fa).normalized();
    const Eigen::Vector3d rb = Eigen::Vector3d(pb[k].x(), pb[k].y(), fb).normalized();
    if (scale * (ra - rotation * rb).norm() < threshold_px)
      inliers.push_back(static_cast<int>(k));
  }
  return inliers;
}

} // namespace

void PairwiseOptions::Check() const {
  match.Check();
  Require(inlier_threshold_px > 0.0, "pairwise: inlier_threshold_px must be positive");
  Require(max_trials >= 1, "pairwise: max_trials must be at least 1");
  Require(confidence > 0.0 && confidence < 1.0, "pairwise: confidence must lie in (0, 1)");
  Require(min_inliers >= 3, "pairwise: min_inliers must be at least 3");
  Require(min_inliers_base >= 0.0 && min_inlier_ratio >= 0.0 && min_inlier_ratio < 1.0,
          "pairwise: bad inlier acceptance parameters");
  Require(min_focal_width_ratio > 0.0 && max_focal_width_ratio > min_focal_width_ratio,
          "pairwise: bad focal range");
  Require(gate_deg > 0.0 && gate_focal_fraction >= 0.0, "pairwise: bad gate");
  Require(overlap_margin_deg >= 0.0 && overlap_focal_fraction >= 0.0, "pairwise: bad overlap margin");
  Require(focal_search_threshold_factor >= 1.0, "pairwise: focal_search_threshold_factor must be at least 1");
}

namespace {

// Indices of the features of `from` that the readings put inside view `to`, grown by margin_px.
std::vector<int> InsideOther(const FeatureSet& from, const PtzPose& from_reading, const PtzPose& to_reading,
                             const CameraIntrinsics& intrinsics, double margin_px) {
  std::vector<int> inside;
  const Eigen::Matrix3d to_from = MountFromCam(to_reading.pan_rad, to_reading.tilt_rad).transpose() *
                                  MountFromCam(from_reading.pan_rad, from_reading.tilt_rad);
  for (std::size_t i = 0; i < from.size(); ++i) {
    const Eigen::Vector2d p = from.Pixel(i);
    const Eigen::Vector3d ray =
        to_from * Eigen::Vector3d((p.x() - intrinsics.cx) / from_reading.focal_px,
                                  (p.y() - intrinsics.cy) / from_reading.focal_px, 1.0);
    if (ray.z() <= 0.0)
      continue;
    const double x = intrinsics.cx + to_reading.focal_px * ray.x() / ray.z();
    const double y = intrinsics.cy + to_reading.focal_px * ray.y() / ray.z();
    if (x >= -margin_px && y >= -margin_px && x <= intrinsics.width - 1 + margin_px &&
        y <= intrinsics.height - 1 + margin_px) {
      inside.push_back(static_cast<int>(i));
    }
  }
  return inside;
}

cv::Mat Rows(const cv::Mat& descriptors, const std::vector<int>& rows) {
  cv::Mat out(static_cast<int>(rows.size()), descriptors.cols, descriptors.type());
  for (std::size_t k = 0; k < rows.size(); ++k)
    descriptors.row(rows[k]).copyTo(out.row(static_cast<int>(k)));
  return out;
}

// Ratio-test matches between the features of a and b inside the predicted overlap (restrict_to_overlap).
std::vector<Match> OverlapMatches(const FeatureSet& a, const FeatureSet& b,
                                  const CameraIntrinsics& intrinsics, const PairwiseOptions& options,
                                  const PtzPose& reading_a, const PtzPose& reading_b) {
  const double half_diagonal = 0.5 * std::hypot(intrinsics.width, intrinsics.height);
  auto margin = [&](const PtzPose& to) {
    return to.focal_px * DegToRad(options.overlap_margin_deg) +
           options.overlap_focal_fraction * half_diagonal;
  };
  const std::vector<int> in_a = InsideOther(a, reading_a, reading_b, intrinsics, margin(reading_b));
  const std::vector<int> in_b = InsideOther(b, reading_b, reading_a, intrinsics, margin(reading_a));
  if (in_a.empty() || in_b.empty())
    return {};
  std::vector<Match> matches =
      MatchDescriptors(Rows(a.descriptors, in_a), Rows(b.descriptors, in_b), options.match);
  for (Match& m : matches) {
    m.query = in_a[static_cast<std::size_t>(m.query)];
    m.train = in_b[static_cast<std::size_t>(m.train)];
  }
  return matches;
}

// Putative matches: gated by the readings when given, by the ratio test over all features otherwise.
std::vector<Match> PutativeMatches(const FeatureSet& a, const FeatureSet& b,
                                   const CameraIntrinsics& intrinsics, const PairwiseOptions& options,
                                   const std::optional<PtzPose>& reading_a,
                                   const std::optional<PtzPose>& reading_b) {
  if (!reading_a || !reading_b)
    return MatchDescriptors(a.descriptors, b.descriptors, options.match);
  if (!options.gate_with_readings)
    return OverlapMatches(a, b, intrinsics, options, *reading_a, *reading_b);
  const double half_diagonal = 0.5 * std::hypot(intrinsics.width, intrinsics.height);
  GatedMatchOptions gated;
  gated.gate_radius_px =
      reading_a->focal_px * DegToRad(options.gate_deg) + options.gate_focal_fraction * half_diagonal;
  gated.max_ratio = options.match.max_ratio;
  gated.max_distance = options.match.max_distance;
  // Features of b predicted inside a (grown by the gate); the others cannot match.
  const double r = gated.gate_radius_px;
  std::vector<int> kept;
  std::vector<Eigen::Vector2d> predicted;
  for (std::size_t i = 0; i < b.size(); ++i) {
    const Projection p =
        ProjectRayInMount(PixelToRayInMount(b.Pixel(i), *reading_b, intrinsics), *reading_a, intrinsics);
    if (!p.in_front || p.pixel.x() < -r || p.pixel.y() < -r || p.pixel.x() > intrinsics.width + r ||
        p.pixel.y() > intrinsics.height + r) {
      continue;
    }
    kept.push_back(static_cast<int>(i));
    predicted.push_back(p.pixel);
  }
  if (kept.size() < 3)
    return {};
  cv::Mat train(static_cast<int>(kept.size()), b.descriptors.cols, b.descriptors.type());
  for (std::size_t k = 0; k < kept.size(); ++k)
    b.descriptors.row(kept[k]).copyTo(train.row(static_cast<int>(k)));
  std::vector<Match> matches = MatchGated(a.descriptors, a.Pixels(), train, predicted, gated);
  for (Match& m : matches)
    m.train = kept[static_cast<std::size_t>(m.train)];
  return matches;
}

PairwiseResult EstimateFromMatches(const FeatureSet& a, const FeatureSet& b,
                                   const CameraIntrinsics& intrinsics, std::optional<double> focal_a_guess_px,
                                   std::optional<double> focal_b_guess_px, const PairwiseOptions& options,
                                   const std::vector<Match>& matches);

} // namespace

PairwiseResult EstimatePairwise(const FeatureSet& a, const FeatureSet& b, const CameraIntrinsics& intrinsics,
                                std::optional<double> focal_a_guess_px,
                                std::optional<double> focal_b_guess_px, const PairwiseOptions& options,
                                const std::optional<PtzPose>& reading_a,
                                const std::optional<PtzPose>& reading_b) {
  options.Check();
  if (a.size() < 3 || b.size() < 3)
    return {};
  const bool gate = options.gate_with_readings && reading_a && reading_b;
  const bool restrict = options.restrict_to_overlap && reading_a && reading_b;
  PairwiseResult result = EstimateFromMatches(
      a, b, intrinsics, focal_a_guess_px, focal_b_guess_px, options,
      PutativeMatches(a, b, intrinsics, options, gate || restrict ? reading_a : std::nullopt, reading_b));
  if (result.success || !gate)
    return result;
  return EstimateFromMatches(a, b, intrinsics, focal_a_guess_px, focal_b_guess_px, options,
                             PutativeMatches(a, b, intrinsics, options, std::nullopt, std::nullopt));
}

namespace {

PairwiseResult EstimateFromMatches(const FeatureSet& a, const FeatureSet& b,
                                   const CameraIntrinsics& intrinsics, std::optional<double> focal_a_guess_px,
                                   std::optional<double> focal_b_guess_px, const PairwiseOptions& options,
                                   const std::vector<Match>& matches) {
  PairwiseResult result;
  result.num_putative = static_cast<int>(matches.size());
  if (result.num_putative < options.min_inliers)
    return result;

  // Focal hypotheses: the readings (one reading stands for both), else a sweep over zoom levels
  // with one focal length for both views; the refinement frees both.
  const double width = static_cast<double>(intrinsics.width);
  std::vector<std::pair<double, double>> hypotheses;
  if (focal_a_guess_px || focal_b_guess_px) {
    const double fa = focal_a_guess_px.value_or(*focal_b_guess_px);
    hypotheses.emplace_back(fa, focal_b_guess_px.value_or(fa));
  } else {
    for (const double k : {0.5, 0.7, 1.0, 1.4, 2.0, 2.8, 4.0})
      hypotheses.emplace_back(k * width, k * width);
  }

  std::vector<Eigen::Vector2d> pa, pb;
  pa.reserve(matches.size());
  pb.reserve(matches.size());
  const double f_undistort = hypotheses.front().first;
  for (const Match& m : matches) {
    pa.push_back(CenteredUndistorted(a.Pixel(static_cast<std::size_t>(m.query)), intrinsics, f_undistort));
    pb.push_back(CenteredUndistorted(b.Pixel(static_cast<std::size_t>(m.train)), intrinsics, f_undistort));
  }

  // RANSAC for the rotation at each hypothesis, with a threshold loose enough for the focal error
  // of a reading; the best hypothesis is then refined.
  RansacOptions ransac_options;
  ransac_options.max_error = options.inlier_threshold_px * options.focal_search_threshold_factor;
  ransac_options.max_trials = options.max_trials;
  ransac_options.confidence = options.confidence;
  ransac_options.seed = options.seed;
  int best_inliers = -1;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  double fa = 0.0, fb = 0.0;
  std::vector<int> inliers;
  for (const auto& [ha, hb] : hypotheses) {
    KnownFocalRotationEstimator estimator;
    estimator.pixels_a = &pa;
    estimator.pixels_b = &pb;
    estimator.focal_a = ha;
    estimator.focal_b = hb;
    estimator.scale = ChordScale(ha, hb);
    for (std::size_t k = 0; k < pa.size(); ++k) {
      estimator.rays_a.push_back(Eigen::Vector3d(pa[k].x(), pa[k].y(), ha).normalized());
      estimator.rays_b.push_back(Eigen::Vector3d(pb[k].x(), pb[k].y(), hb).normalized());
    }
    Ransac<KnownFocalRotationEstimator> ransac(ransac_options);
    const RansacReport<Eigen::Matrix3d> report = ransac.Estimate(estimator);
    if (report.num_inliers <= best_inliers || report.num_inliers < 3)
      continue;
    best_inliers = report.num_inliers;
    rotation = report.model;
    fa = ha;
    fb = hb;
    inliers.clear();
    for (std::size_t k = 0; k < report.inlier_mask.size(); ++k) {
      if (report.inlier_mask[k])
        inliers.push_back(static_cast<int>(k));
    }
  }
  if (best_inliers < options.min_inliers)
    return result;

  // Refine on the loose inliers, then twice on the inliers at the final threshold.
  for (int round = 0; round < 3; ++round) {
    RefinePair(pa, pb, inliers, 0.5 * options.inlier_threshold_px, &rotation, &fa, &fb);
    if (!(fa > options.min_focal_width_ratio * width && fa < options.max_focal_width_ratio * width &&
          fb > options.min_focal_width_ratio * width && fb < options.max_focal_width_ratio * width)) {
      return result;
    }
    inliers = Inliers(pa, pb, rotation, fa, fb, options.inlier_threshold_px);
    if (static_cast<int>(inliers.size()) < options.min_inliers)
      return result;
  }

  for (const int k : inliers) {
    const Match& m = matches[static_cast<std::size_t>(k)];
    result.inliers.emplace_back(m.query, m.train);
  }
  result.num_inliers = static_cast<int>(result.inliers.size());
  result.cam_a_from_cam_b = rotation;
  result.focal_a_px = fa;
  result.focal_b_px = fb;
  const double needed = options.min_inliers_base + options.min_inlier_ratio * result.num_putative;
  result.success = result.num_inliers >= options.min_inliers && result.num_inliers >= needed;
  return result;
}

} // namespace

} // namespace ptzmr
