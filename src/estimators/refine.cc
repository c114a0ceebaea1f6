#include "ptzmr/estimators/refine.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/distortion.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <limits>

namespace ptzmr {

void RefineOptions::Check() const {
  Require(max_iterations >= 0, "refine: max_iterations must be >= 0");
  Require(loss_scale_px > 0.0, "refine: loss_scale_px must be positive");
  Require(initial_lambda > 0.0, "refine: initial_lambda must be positive");
  Require(function_tolerance >= 0.0 && parameter_tolerance >= 0.0, "refine: tolerances must be >= 0");
  Require(min_focal_px > 0.0, "refine: min_focal_px must be positive");
}

namespace {

// ρ(s) and ρ'(s) of the squared residual norm s (Ceres' convention).
struct LossValue {
  double rho = 0.0;
  double weight = 1.0; // ρ'(s)
};

LossValue EvaluateLoss(RobustLoss loss, double scale, double s) {
  const double d2 = scale * scale;
  switch (loss) {
  case RobustLoss::kHuber:
    if (s <= d2)
      return {s, 1.0};
    {
      const double r = std::sqrt(s);
      return {2.0 * scale * r - d2, scale / r};
    }
  case RobustLoss::kCauchy:
    return {d2 * std::log1p(s / d2), 1.0 / (1.0 + s / d2)};
  case RobustLoss::kTrivial:
    break;
  }
  return {s, 1.0};
}

// Residual and Jacobian given the rotation's pieces (shared by the public function and the loop).
[[gnu::always_inline]] inline bool ResidualAt(const Eigen::Vector2d& pixel, const Eigen::Vector3d& m,
                                              const CameraIntrinsics& intr, double cos_pan, double sin_pan,
                                              double cos_tilt, double sin_tilt, double focal,
                                              Eigen::Vector2d* residual,
                                              Eigen::Matrix<double, 2, 3>* jacobian) {
  // q = R_y(θ)ᵀ m, p = R_x(φ)ᵀ q.
  const Eigen::Vector3d q(cos_pan * m.x() - sin_pan * m.z(), m.y(), sin_pan * m.x() + cos_pan * m.z());
  const Eigen::Vector3d p(q.x(), cos_tilt * q.y() + sin_tilt * q.z(), -sin_tilt * q.y() + cos_tilt * q.z());
  if (!(p.z() > 1e-9))
    return false;
  const double inv_z = 1.0 / p.z();
  const Eigen::Vector2d n(p.x() * inv_z, p.y() * inv_z);
  const bool distorted = !intr.distortion.IsZero();
  const Eigen::Vector2d nd = distorted ? Distort(intr.distortion, n) : n;
  // (JᵀJ accumulation below dominates the refinement's time; keep this path free of temporaries.)
  *residual = focal * nd + Eigen::Vector2d(intr.cx, intr.cy) - pixel;
  if (jacobian == nullptr)
    return true;
  // dq/dθ = (−q_z, 0, q_x); dp/dθ = R_x(φ)ᵀ dq/dθ; dp/dφ = (0, p_z, −p_y).
  const Eigen::Vector3d dp_dpan(-q.z(), sin_tilt * q.x(), cos_tilt * q.x());
  const Eigen::Vector3d dp_dtilt(0.0, p.z(), -p.y());
  Eigen::Matrix<double, 2, 3> dn_dp;
  dn_dp << inv_z, 0.0, -n.x() * inv_z, 0.0, inv_z, -n.y() * inv_z;
  Eigen::Matrix2d scale = focal * Eigen::Matrix2d::Identity();
  if (distorted)
    scale = focal * DistortJacobian(intr.distortion, n);
  const Eigen::Matrix<double, 2, 3> d = scale * dn_dp;
  jacobian->col(0) = d * dp_dpan;
  jacobian->col(1) = d * dp_dtilt;
  jacobian->col(2) = nd;
  return true;
}

struct Accumulated {
  Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
  Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
  double cost = 0.0;        // ½ Σ ρ
  double weighted_sq = 0.0; // Σ w s
  int num_used = 0;
};

template <class IndexFn>
Accumulated Accumulate(std::span<const Eigen::Vector2d> pixels, std::span<const Eigen::Vector3d> rays,
                       const CameraIntrinsics& intr, const PtzPose& pose, const RefineOptions& options,
                       int count, const IndexFn& index_of, bool with_jacobian) {
  Accumulated acc;
  const double cp = std::cos(pose.pan_rad), sp = std::sin(pose.pan_rad);
  const double ct = std::cos(pose.tilt_rad), st = std::sin(pose.tilt_rad);
  Eigen::Vector2d r;
  Eigen::Matrix<double, 2, 3> j;
  for (int k = 0; k < count; ++k) {
    const size_t i = static_cast<size_t>(index_of(k));
    if (!ResidualAt(pixels[i], rays[i], intr, cp, sp, ct, st, pose.focal_px, &r,
                    with_jacobian ? &j : nullptr))
      continue;
    const double s = r.squaredNorm();
    const LossValue loss = EvaluateLoss(options.loss, options.loss_scale_px, s);
    acc.cost += 0.5 * loss.rho;
    acc.weighted_sq += loss.weight * s;
    ++acc.num_used;
    if (with_jacobian) {
      acc.jtj.noalias() += loss.weight * j.transpose() * j;
      acc.jtr.noalias() += loss.weight * j.transpose() * r;
    }
  }
  return acc;
}

template <class IndexFn>
RefineReport RefineImpl(std::span<const Eigen::Vector2d> pixels, std::span<const Eigen::Vector3d> rays,
                        const CameraIntrinsics& intr, const PtzPose& initial, const RefineOptions& options,
                        int count, const IndexFn& index_of) {
  RefineReport report;
  report.pose = initial;
  const int num_params = options.refine_focal ? 3 : 2;
  Accumulated acc = Accumulate(pixels, rays, intr, initial, options, count, index_of, true);
  report.initial_cost = report.final_cost = acc.cost;
  report.num_used = acc.num_used;
  if (2 * acc.num_used <= num_params || !std::isfinite(acc.cost))
    return report;

  PtzPose pose = initial;
  double lambda = options.initial_lambda;
  int iteration = 0;
  for (; iteration < options.max_iterations; ++iteration) {
    // Solve (JᵀWJ + λ diag(JᵀWJ)) δ = −JᵀWr (Marquardt's scaling: pan/tilt in rad, focal in px).
    bool accepted = false;
    bool converged = false;
    for (int attempt = 0; attempt < 10 && !accepted; ++attempt) {
      Eigen::Vector3d delta = Eigen::Vector3d::Zero();
      if (num_params == 3) {
        Eigen::Matrix3d a = acc.jtj;
        a.diagonal() += lambda * acc.jtj.diagonal().cwiseMax(1e-12);
        delta = a.ldlt().solve(-acc.jtr);
      } else {
        Eigen::Matrix2d a = acc.jtj.topLeftCorner<2, 2>();
        a.diagonal() += lambda * acc.jtj.diagonal().head<2>().cwiseMax(1e-12);
        delta.head<2>() = a.ldlt().solve(-acc.jtr.head<2>());
      }
      if (!delta.allFinite())
        break;
      PtzPose candidate{pose.pan_rad + delta.x(), pose.tilt_rad + delta.y(),
                        std::max(pose.focal_px + delta.z(), options.min_focal_px)};
      const Accumulated next = Accumulate(pixels, rays, intr, candidate, options, count, index_of, true);
      // A step that loses correspondences behind the camera is not comparable: reject it.
      if (next.num_used == acc.num_used && next.cost <= acc.cost && std::isfinite(next.cost)) {
        const double decrease = acc.cost - next.cost;
        const double step = std::abs(delta.x()) + std::abs(delta.y()) + std::abs(delta.z()) / pose.focal_px;
        converged = decrease <= options.function_tolerance * acc.cost || step <= options.parameter_tolerance;
        pose = candidate;
        acc = next;
        lambda = std::max(lambda / 10.0, 1e-12);
        accepted = true;
      } else {
        lambda *= 10.0;
      }
    }
    if (!accepted || converged) {
      ++iteration;
      break;
    }
  }
  pose.pan_rad = WrapRad(pose.pan_rad);
  report.pose = pose;
  report.iterations = iteration;
  report.final_cost = acc.cost;
  report.num_used = acc.num_used;

  // Covariance σ² (JᵀWJ)⁻¹, σ² = Σ w s / (2n − p).
  const double dof = 2.0 * acc.num_used - num_params;
  const double sigma2 = acc.weighted_sq / dof;
  report.sigma_px = std::sqrt(sigma2);
  if (num_params == 3) {
    const Eigen::LDLT<Eigen::Matrix3d> ldlt(acc.jtj);
    if (ldlt.info() == Eigen::Success && ldlt.isPositive() && ldlt.vectorD().minCoeff() > 0.0)
      report.covariance = sigma2 * ldlt.solve(Eigen::Matrix3d::Identity());
  } else {
    const Eigen::Matrix2d h = acc.jtj.topLeftCorner<2, 2>();
    if (h.determinant() > 0.0)
      report.covariance.topLeftCorner<2, 2>() = sigma2 * h.inverse();
  }
  report.success = std::isfinite(report.final_cost) && report.final_cost <= report.initial_cost &&
                   report.pose.focal_px > 0.0;
  return report;
}

} // namespace

bool PtzReprojectionResidual(const Eigen::Vector2d& pixel, const Eigen::Vector3d& ray_in_mount,
                             const CameraIntrinsics& intrinsics, const PtzPose& pose,
                             Eigen::Vector2d* residual, Eigen::Matrix<double, 2, 3>* jacobian) {
  return ResidualAt(pixel, ray_in_mount, intrinsics, std::cos(pose.pan_rad), std::sin(pose.pan_rad),
                    std::cos(pose.tilt_rad), std::sin(pose.tilt_rad), pose.focal_px, residual, jacobian);
}

RefineReport RefinePtzPose(std::span<const Eigen::Vector2d> pixels,
                           std::span<const Eigen::Vector3d> rays_in_mount, const CameraIntrinsics& intrinsics,
                           const PtzPose& initial, const RefineOptions& options,
                           std::span<const char> inlier_mask) {
  const int n = static_cast<int>(std::min(pixels.size(), rays_in_mount.size()));
  if (inlier_mask.empty()) {
    return RefineImpl(pixels, rays_in_mount, intrinsics, initial, options, n, [](int k) { return k; });
  }
  std::vector<int> indices;
  indices.reserve(static_cast<size_t>(n));
  for (int i = 0; i < n && static_cast<size_t>(i) < inlier_mask.size(); ++i)
    if (inlier_mask[static_cast<size_t>(i)])
      indices.push_back(i);
  return RefinePtzPoseOnIndices(pixels, rays_in_mount, intrinsics, initial, options, indices);
}

RefineReport RefinePtzPoseOnIndices(std::span<const Eigen::Vector2d> pixels,
                                    std::span<const Eigen::Vector3d> rays_in_mount,
                                    const CameraIntrinsics& intrinsics, const PtzPose& initial,
                                    const RefineOptions& options, std::span<const int> indices) {
  return RefineImpl(pixels, rays_in_mount, intrinsics, initial, options, static_cast<int>(indices.size()),
                    [indices](int k) { return indices[static_cast<size_t>(k)]; });
}

} // namespace ptzmr
