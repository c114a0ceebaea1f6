#include "ptzmr/map/bundle.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/map/focal_statistics.h"
#include "ptzmr/util/error.h"

#include <Eigen/Dense>
#include <algorithm>
#include <array>
#include <ceres/ceres.h>
#include <cmath>
#include <memory>

namespace ptzmr {
namespace {

using RowMajor33 = Eigen::Matrix<double, 3, 3, Eigen::RowMajor>;
using RowMajor32 = Eigen::Matrix<double, 3, 2, Eigen::RowMajor>;

// Derivatives of the elementary rotations of rotation.h with respect to their angle.
Eigen::Matrix3d DRotationY(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d m;
  m << -s, 0, c, 0, 0, 0, -c, 0, -s;
  return m;
}
Eigen::Matrix3d DRotationX(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d m;
  m << 0, 0, 0, 0, -s, -c, 0, c, -s;
  return m;
}
Eigen::Matrix3d DRotationZ(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d m;
  m << -s, -c, 0, c, -s, 0, 0, 0, 0;
  return m;
}

// The empirical-Bayes focal prior of BundleOptions, from the first round's solution.
struct FocalPriorSet {
  std::vector<bool> has_prior;   // per view
  std::vector<double> weight_px; // per view
  int count = 0;
  double ln_mean = 0.0, sigma = 0.0;
  double weight_px_all = 0.0; // from all matches
};

// Per-axis noise of residuals from their norms: the residual s · (ray_a − ray_b) is ≈ 2-D, and for
// per-axis noise σ its norm has the median σ √(2 ln 2) (Rayleigh).
double NoiseFromResidualNorms(const std::vector<double>& norms) {
  return MedianOf(norms) / std::sqrt(2.0 * std::log(2.0));
}

// view_residuals_px: per view, the norms of its inlier matches' residuals after the first round.
FocalPriorSet ComputeFocalPrior(const std::vector<std::array<double, 3>>& params,
                                const std::vector<bool>& used,
                                const std::vector<std::optional<double>>& focal_readings_px,
                                const std::vector<std::vector<double>>& view_residuals_px,
                                const std::vector<double>& residuals_px, const BundleOptions& options) {
  FocalPriorSet prior;
  prior.has_prior.assign(params.size(), false);
  prior.weight_px.assign(params.size(), 0.0);
  // The readings' noise: robust spread of ln(reading / estimate) (a common scale error cancels).
  std::vector<double> ln_readings, reading_errors;
  for (std::size_t v = 0; v < params.size(); ++v) {
    if (!used[v] || !focal_readings_px[v] || !(*focal_readings_px[v] > 0.0))
      continue;
    ln_readings.push_back(std::log(*focal_readings_px[v]));
    reading_errors.push_back(ln_readings.back() - params[v][2]);
  }
  const double reading_noise = FocalReadingNoise(reading_errors, options.min_reading_noise);
  if (!(reading_noise > 0.0) || residuals_px.empty())
    return prior;
  const double median_ln_reading = MedianOf(ln_readings);
  std::vector<double> ln_focals;
  for (std::size_t v = 0; v < params.size(); ++v) {
    if (!used[v] || !focal_readings_px[v] || !(*focal_readings_px[v] > 0.0))
      continue;
    if (FocalReadingAgrees(std::log(*focal_readings_px[v]), median_ln_reading, ln_readings.size(),
                           reading_noise, options.focal_agreement)) {
      prior.has_prior[v] = true;
      ln_focals.push_back(params[v][2]);
    }
  }
  if (static_cast<int>(ln_focals.size()) < options.min_focal_prior_views)
    return prior;
  prior.count = static_cast<int>(ln_focals.size());
  prior.ln_mean = MedianOf(ln_focals);
  prior.sigma = FocalPriorSigma(ln_focals, options.min_focal_prior_sigma);
  // Each view's weight: the noise of its own matches (they alone fix its focal), from all matches
  // where it has too few for a median.
  prior.weight_px_all = NoiseFromResidualNorms(residuals_px);
  for (std::size_t v = 0; v < params.size(); ++v) {
    prior.weight_px[v] =
        view_residuals_px[v].size() >= 5 ? NoiseFromResidualNorms(view_residuals_px[v]) : prior.weight_px_all;
  }
  return prior;
}

} // namespace

void BundleOptions::Check() const {
  Require(loss_scale_px > 0.0, "bundle adjustment: loss_scale_px must be positive");
  Require(rounds >= 1, "bundle adjustment: rounds must be at least 1");
  Require(outlier_threshold_px > 0.0, "bundle adjustment: outlier_threshold_px must be positive");
  Require(max_iterations >= 1, "bundle adjustment: max_iterations must be at least 1");
  Require(num_threads >= 1, "bundle adjustment: num_threads must be at least 1");
  Require(anchor_view >= 0, "bundle adjustment: anchor_view must not be negative");
  Require(focal_agreement > 0.0, "bundle adjustment: focal_agreement must be positive");
  Require(min_reading_noise > 0.0, "bundle adjustment: min_reading_noise must be positive");
  Require(min_focal_prior_sigma > 0.0, "bundle adjustment: min_focal_prior_sigma must be positive");
  Require(min_focal_prior_views >= 3, "bundle adjustment: min_focal_prior_views must be at least 3");
}

bool PixelRayWithJacobians(const Eigen::Vector2d& pixel, const CameraIntrinsics& intrinsics,
                           const double* view, const double* dist, const double* roll, Eigen::Vector3d* ray,
                           double* d_view, double* d_dist, double* d_roll) {
  const double focal = std::exp(view[2]);
  const Eigen::Vector2d distorted((pixel.x() - intrinsics.cx) / focal, (pixel.y() - intrinsics.cy) / focal);
  LensDistortion lens = intrinsics.distortion;
  lens.k1 = dist[0];
  lens.k2 = dist[1];
  Eigen::Vector2d u = distorted;
  if (!lens.IsZero() && !Undistort(lens, distorted, &u))
    return false;
  const Eigen::Vector3d v(u.x(), u.y(), 1.0);
  const double norm_v = v.norm();
  const Eigen::Vector3d n = v / norm_v;
  const Eigen::Matrix3d ry = RotationY(view[0]), rx = RotationX(view[1]), rz = RotationZ(roll[0]);
  const Eigen::Matrix3d mount_from_cam = ry * rx * rz;
  *ray = mount_from_cam * n;
  if (d_view == nullptr && d_dist == nullptr && d_roll == nullptr)
    return true;

  // d n / d u = (I − n nᵀ) / |v| restricted to the first two columns.
  const Eigen::Matrix<double, 3, 2> dn_du =
      ((Eigen::Matrix3d::Identity() - n * n.transpose()) / norm_v).leftCols<2>();
  // Undistortion is implicit: D(u; k) = distorted, so du/dp = J_D⁻¹ and du/dk = −J_D⁻¹ ∂D/∂k.
  const Eigen::Matrix2d jd_inv = DistortJacobian(lens, u).inverse();
  const Eigen::Matrix<double, 3, 2> dray_du = mount_from_cam * dn_du;
  if (d_view != nullptr) {
    Eigen::Map<RowMajor33> j(d_view);
    j.col(0) = DRotationY(view[0]) * rx * rz * n;
    j.col(1) = ry * DRotationX(view[1]) * rz * n;
    j.col(2) = dray_du * (jd_inv * (-distorted)); // dp / d log f = −p
  }
  if (d_dist != nullptr) {
    const double r2 = u.squaredNorm();
    Eigen::Matrix2d dd_dk;
    dd_dk.col(0) = u * r2;
    dd_dk.col(1) = u * (r2 * r2);
    Eigen::Map<RowMajor32> j(d_dist);
    j = dray_du * (-jd_inv * dd_dk);
  }
  if (d_roll != nullptr) {
    Eigen::Map<Eigen::Vector3d> j(d_roll);
    j = ry * rx * DRotationZ(roll[0]) * n;
  }
  return true;
}

bool RayMatchCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  const bool want = jacobians != nullptr;
  std::array<double, 9> va{}, vb{};
  std::array<double, 6> da{}, db{};
  std::array<double, 3> ra{}, rb{};
  Eigen::Vector3d ray_a, ray_b;
  if (!PixelRayWithJacobians(pixel_a_, intrinsics_, parameters[0], parameters[2], parameters[3], &ray_a,
                             want ? va.data() : nullptr, want ? da.data() : nullptr,
                             want ? ra.data() : nullptr) ||
      !PixelRayWithJacobians(pixel_b_, intrinsics_, parameters[1], parameters[2], parameters[3], &ray_b,
                             want ? vb.data() : nullptr, want ? db.data() : nullptr,
                             want ? rb.data() : nullptr)) {
    return false;
  }
  // s = √2 f_a f_b / √(f_a² + f_b²): pixel noise σ in both images gives an angle of standard
  // deviation σ √(1/f_a² + 1/f_b²); s turns it back into pixels, so that growing focal lengths do
  // not shrink the cost (the bias of a fixed scale, which pulls every focal length up).
  const double fa = std::exp(parameters[0][2]), fb = std::exp(parameters[1][2]);
  const double sum_sq = fa * fa + fb * fb;
  const double scale = std::sqrt(2.0) * fa * fb / std::sqrt(sum_sq);
  const Eigen::Vector3d diff = ray_a - ray_b;
  Eigen::Map<Eigen::Vector3d> r(residuals);
  r = scale * diff;
  if (!want)
    return true;
  const double ds_dla = scale * fb * fb / sum_sq, ds_dlb = scale * fa * fa / sum_sq;
  if (jacobians[0] != nullptr) {
    for (std::size_t i = 0; i < 9; ++i)
      jacobians[0][i] = scale * va[i];
    for (int row = 0; row < 3; ++row)
      jacobians[0][row * 3 + 2] += ds_dla * diff[row];
  }
  if (jacobians[1] != nullptr) {
    for (std::size_t i = 0; i < 9; ++i)
      jacobians[1][i] = -scale * vb[i];
    for (int row = 0; row < 3; ++row)
      jacobians[1][row * 3 + 2] += ds_dlb * diff[row];
  }
  if (jacobians[2] != nullptr) {
    for (std::size_t i = 0; i < 6; ++i)
      jacobians[2][i] = scale * (da[i] - db[i]);
  }
  if (jacobians[3] != nullptr) {
    for (std::size_t i = 0; i < 3; ++i)
      jacobians[3][i] = scale * (ra[i] - rb[i]);
  }
  return true;
}

bool FocalPriorCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  residuals[0] = scale_ * (parameters[0][2] - ln_mean_);
  if (jacobians != nullptr && jacobians[0] != nullptr) {
    jacobians[0][0] = 0.0;
    jacobians[0][1] = 0.0;
    jacobians[0][2] = scale_;
  }
  return true;
}

BundleReport BundleAdjust(const std::vector<PtzPose>& initial_poses, const CameraIntrinsics& intrinsics,
                          const std::vector<RayMatch>& matches, const BundleOptions& options,
                          const std::vector<std::optional<double>>& pan_readings_deg, double initial_roll_rad,
                          const std::vector<std::optional<double>>& focal_readings_px) {
  options.Check();
  const int num_views = static_cast<int>(initial_poses.size());
  Require(num_views > 0, "bundle adjustment: no views");
  Require(options.anchor_view < num_views, "bundle adjustment: anchor_view out of range");
  Require(pan_readings_deg.empty() || static_cast<int>(pan_readings_deg.size()) == num_views,
          "bundle adjustment: pan_readings_deg must be empty or have one entry per view");
  Require(focal_readings_px.empty() || static_cast<int>(focal_readings_px.size()) == num_views,
          "bundle adjustment: focal_readings_px must be empty or have one entry per view");
  for (const RayMatch& m : matches) {
    Require(m.view_a >= 0 && m.view_a < num_views && m.view_b >= 0 && m.view_b < num_views &&
                m.view_a != m.view_b,
            "bundle adjustment: a match names a view out of range or the same view twice");
  }
  for (const PtzPose& p : initial_poses) {
    Require(p.focal_px > 0.0 && std::isfinite(p.focal_px),
            "bundle adjustment: focal lengths must be positive");
  }

  std::vector<std::array<double, 3>> params(initial_poses.size());
  for (std::size_t i = 0; i < initial_poses.size(); ++i) {
    params[i] = {initial_poses[i].pan_rad, initial_poses[i].tilt_rad, std::log(initial_poses[i].focal_px)};
  }
  std::array<double, 2> dist = {intrinsics.distortion.k1, intrinsics.distortion.k2};
  std::array<double, 1> roll = {initial_roll_rad};

  BundleReport report;
  report.num_matches = static_cast<int>(matches.size());
  report.inlier.assign(matches.size(), true);
  report.has_focal_prior.assign(initial_poses.size(), false);
  std::vector<bool> used(initial_poses.size(), false);
  for (const RayMatch& m : matches)
    used[static_cast<std::size_t>(m.view_a)] = used[static_cast<std::size_t>(m.view_b)] = true;

  // The view that holds the pan gauge: the requested one, or the first that has matches.
  int anchor = options.anchor_view;
  if (!used[static_cast<std::size_t>(anchor)]) {
    anchor = static_cast<int>(std::find(used.begin(), used.end(), true) - used.begin());
  }

  auto residual_px = [&](const RayMatch& m, double* out) {
    const RayMatchCost cost(m.pixel_a, m.pixel_b, intrinsics);
    const double* blocks[4] = {params[static_cast<std::size_t>(m.view_a)].data(),
                               params[static_cast<std::size_t>(m.view_b)].data(), dist.data(), roll.data()};
    double r[3];
    if (!cost.Evaluate(blocks, r, nullptr))
      return false;
    *out = Eigen::Map<Eigen::Vector3d>(r).norm();
    return true;
  };
  {
    double sum = 0.0;
    int count = 0;
    for (const RayMatch& m : matches) {
      double r = 0.0;
      if (residual_px(m, &r))
        sum += r * r, ++count;
    }
    report.initial_rms_px = count > 0 ? std::sqrt(sum / count) : 0.0;
  }

  ceres::Solver::Options solver_options;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.num_threads = options.num_threads;
  solver_options.linear_solver_type =
      ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::SUITE_SPARSE) ||
              ceres::IsSparseLinearAlgebraLibraryTypeAvailable(ceres::EIGEN_SPARSE)
          ? ceres::SPARSE_NORMAL_CHOLESKY
          : ceres::CGNR;
  solver_options.function_tolerance = 1e-12;
  solver_options.gradient_tolerance = 1e-14;
  solver_options.parameter_tolerance = 1e-12;
  solver_options.logging_type = ceres::SILENT;

  const bool want_focal_prior =
      options.focal_prior && options.refine_focal && options.rounds >= 2 && !focal_readings_px.empty();
  FocalPriorSet focal_prior;
  bool success = true;
  for (int round = 0; round < options.rounds; ++round) {
    ceres::Problem::Options problem_options;
    problem_options.loss_function_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
    ceres::Problem problem(problem_options);
    std::unique_ptr<ceres::LossFunction> loss;
    if (options.loss == RobustLoss::kCauchy)
      loss = std::make_unique<ceres::CauchyLoss>(options.loss_scale_px);
    if (options.loss == RobustLoss::kHuber)
      loss = std::make_unique<ceres::HuberLoss>(options.loss_scale_px);
    int num_blocks = 0;
    for (std::size_t k = 0; k < matches.size(); ++k) {
      if (!report.inlier[k])
        continue;
      const RayMatch& m = matches[k];
      problem.AddResidualBlock(new RayMatchCost(m.pixel_a, m.pixel_b, intrinsics), loss.get(),
                               params[static_cast<std::size_t>(m.view_a)].data(),
                               params[static_cast<std::size_t>(m.view_b)].data(), dist.data(), roll.data());
      ++num_blocks;
    }
    if (num_blocks == 0)
      break;
    if (focal_prior.count > 0) {
      for (int v = 0; v < num_views; ++v) {
        double* block = params[static_cast<std::size_t>(v)].data();
        const double weight_px = focal_prior.weight_px[static_cast<std::size_t>(v)];
        if (focal_prior.has_prior[static_cast<std::size_t>(v)] && weight_px > 0.0 &&
            problem.HasParameterBlock(block)) {
          problem.AddResidualBlock(new FocalPriorCost(focal_prior.ln_mean, focal_prior.sigma, weight_px),
                                   nullptr, block);
        }
      }
    }
    for (int v = 0; v < num_views; ++v) {
      double* block = params[static_cast<std::size_t>(v)].data();
      if (!problem.HasParameterBlock(block))
        continue;
      std::vector<int> fixed;
      if (v == anchor) {
        fixed.push_back(0);
        if (options.fix_anchor_tilt)
          fixed.push_back(1);
      }
      if (!options.refine_focal)
        fixed.push_back(2);
      if (fixed.size() == 3) {
        problem.SetParameterBlockConstant(block);
      } else if (!fixed.empty()) {
        problem.SetManifold(block, new ceres::SubsetManifold(3, fixed));
      }
    }
    if (!options.refine_distortion)
      problem.SetParameterBlockConstant(dist.data());
    if (!options.refine_roll)
      problem.SetParameterBlockConstant(roll.data());

    ceres::Solver::Summary summary;
    ceres::Solve(solver_options, &problem, &summary);
    report.iterations += static_cast<int>(summary.iterations.size());
    report.message = summary.message;
    report.rounds = round + 1;
    success = summary.IsSolutionUsable();
    if (!success)
      break;

    bool changed = false;
    for (std::size_t k = 0; k < matches.size(); ++k) {
      double r = 0.0;
      const bool keep = residual_px(matches[k], &r) && r <= options.outlier_threshold_px;
      if (keep != report.inlier[k])
        changed = true;
      report.inlier[k] = keep;
    }
    if (round == 0 && want_focal_prior) {
      std::vector<double> residuals;
      std::vector<std::vector<double>> view_residuals(params.size());
      for (std::size_t k = 0; k < matches.size(); ++k) {
        double r = 0.0;
        if (report.inlier[k] && residual_px(matches[k], &r)) {
          residuals.push_back(r);
          view_residuals[static_cast<std::size_t>(matches[k].view_a)].push_back(r);
          view_residuals[static_cast<std::size_t>(matches[k].view_b)].push_back(r);
        }
      }
      focal_prior = ComputeFocalPrior(params, used, focal_readings_px, view_residuals, residuals, options);
      if (!(focal_prior.weight_px_all > 0.0))
        focal_prior.count = 0; // exact matches: the data fix every focal, a prior has no weight
      if (focal_prior.count > 0) {
        changed = true; // solve again with the prior
        report.num_focal_priors = focal_prior.count;
        report.focal_prior_px = std::exp(focal_prior.ln_mean);
        report.focal_prior_sigma = focal_prior.sigma;
        report.focal_prior_weight_px = focal_prior.weight_px_all;
        report.has_focal_prior = focal_prior.has_prior;
      }
    }
    if (!changed)
      break;
  }

  std::vector<double> inlier_residuals;
  double sum = 0.0;
  for (std::size_t k = 0; k < matches.size(); ++k) {
    double r = 0.0;
    if (report.inlier[k] && residual_px(matches[k], &r)) {
      inlier_residuals.push_back(r);
      sum += r * r;
    }
  }
  report.num_inliers = static_cast<int>(inlier_residuals.size());
  report.final_rms_px =
      inlier_residuals.empty() ? 0.0 : std::sqrt(sum / static_cast<double>(inlier_residuals.size()));
  report.final_median_px = MedianOf(inlier_residuals);

  // Gauge: turn the whole set so that the median pan difference to the readings is 0.
  std::vector<double> differences;
  for (std::size_t v = 0; v < pan_readings_deg.size(); ++v) {
    if (used[v] && pan_readings_deg[v])
      differences.push_back(WrapRad(params[v][0] - DegToRad(*pan_readings_deg[v])));
  }
  const double offset = MedianOf(differences);
  report.pan_offset_deg = RadToDeg(-offset);
  report.poses.resize(initial_poses.size());
  for (std::size_t v = 0; v < params.size(); ++v) {
    report.poses[v] = {WrapRad(params[v][0] - (used[v] ? offset : 0.0)), params[v][1],
                       std::exp(params[v][2])};
  }
  report.distortion = intrinsics.distortion;
  report.distortion.k1 = dist[0];
  report.distortion.k2 = dist[1];
  report.roll_rad = roll[0];
  report.success = success && report.num_inliers > 0;
  return report;
}

} // namespace ptzmr
