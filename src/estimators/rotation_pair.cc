#include "ptzmr/estimators/rotation_pair.h"

#include "ptzmr/estimators/two_point.h"
#include "ptzmr/geometry/angles.h"
#include "ptzmr/util/error.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>

namespace ptzmr {

void RotationPairOptions::Check() const {
  if (focals_known) {
    Require(focal1_px > 0.0 && focal2_px > 0.0, "rotation pair: known focal lengths must be positive");
  } else {
    Require(focal_ratio > 0.0 && std::isfinite(focal_ratio), "rotation pair: focal_ratio must be positive");
  }
  Require(min_focal_px > 0.0 && max_focal_px > min_focal_px,
          "rotation pair: need 0 < min_focal_px < max_focal_px");
  Require(min_ray_angle_rad >= 0.0, "rotation pair: min_ray_angle_rad must be >= 0");
  Require(min_pixel_distance_px >= 0.0, "rotation pair: min_pixel_distance_px must be >= 0");
  Require(refine_iterations >= 0, "rotation pair: refine_iterations must be >= 0");
  Require(loss_scale_px > 0.0, "rotation pair: loss_scale_px must be positive");
}

namespace {

// Real roots of c3 x³ + c2 x² + c1 x + c0 (falls back to the quadratic when c3 is negligible),
// each polished by Newton steps on the original polynomial. Returns their number.
int SolveCubic(double c3, double c2, double c1, double c0, std::array<double, 3>* roots) {
  const double scale = std::max({std::abs(c3), std::abs(c2), std::abs(c1), std::abs(c0)});
  if (!(scale > 0.0) || !std::isfinite(scale))
    return 0;
  int n = 0;
  if (std::abs(c3) <= 1e-14 * scale) {
    if (std::abs(c2) <= 1e-14 * scale) {
      if (c1 == 0.0)
        return 0;
      (*roots)[0] = -c0 / c1;
      n = 1;
    } else {
      const double disc = c1 * c1 - 4.0 * c2 * c0;
      if (disc < 0.0)
        return 0;
      const double q = -0.5 * (c1 + std::copysign(std::sqrt(disc), c1));
      if (q != 0.0) {
        (*roots)[static_cast<size_t>(n++)] = q / c2;
        (*roots)[static_cast<size_t>(n++)] = c0 / q;
      }
    }
  } else {
    // Monic x³ + a x² + b x + c, depressed by x = t − a/3: t³ + p t + q.
    const double a = c2 / c3, b = c1 / c3, c = c0 / c3;
    const double p = b - a * a / 3.0;
    const double q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c;
    const double shift = -a / 3.0;
    const double disc = q * q / 4.0 + p * p * p / 27.0;
    if (disc > 0.0) {
      // One real root (Cardano).
      const double s = std::sqrt(disc);
      (*roots)[static_cast<size_t>(n++)] = std::cbrt(-q / 2.0 + s) + std::cbrt(-q / 2.0 - s) + shift;
    } else {
      // Three real roots (trigonometric form); p ≤ 0 here.
      const double m = 2.0 * std::sqrt(std::max(-p / 3.0, 0.0));
      if (m == 0.0) {
        (*roots)[static_cast<size_t>(n++)] = shift;
      } else {
        const double arg = std::clamp(3.0 * q / (p * m), -1.0, 1.0);
        const double theta = std::acos(arg) / 3.0;
        for (int k = 0; k < 3; ++k)
          (*roots)[static_cast<size_t>(n++)] = m * std::cos(theta - 2.0 * kPi * k / 3.0) + shift;
      }
    }
  }
  for (int i = 0; i < n; ++i) {
    double& x = (*roots)[static_cast<size_t>(i)];
    for (int it = 0; it < 3; ++it) {
      const double f = ((c3 * x + c2) * x + c1) * x + c0;
      const double df = (3.0 * c3 * x + 2.0 * c2) * x + c1;
      if (df == 0.0)
        break;
      const double step = f / df;
      if (!std::isfinite(step))
        break;
      x -= step;
    }
  }
  return n;
}

Eigen::Vector3d CamRay(const Eigen::Vector2d& pixel, double focal) {
  return Eigen::Vector3d(pixel.x(), pixel.y(), focal).normalized();
}

bool PixelsApart(const std::array<Eigen::Vector2d, 2>& px, double min_distance) {
  const double d2 = (px[0] - px[1]).squaredNorm();
  return d2 >= min_distance * min_distance && d2 > 0.0;
}

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

} // namespace

int SolveRotationPairFocalRatio(const std::array<Eigen::Vector2d, 2>& px1,
                                const std::array<Eigen::Vector2d, 2>& px2, double focal_ratio,
                                const RotationPairOptions& options,
                                std::array<RotationPairModel, 3>* models) {
  if (!PixelsApart(px1, options.min_pixel_distance_px) || !PixelsApart(px2, options.min_pixel_distance_px))
    return 0;
  if (!(focal_ratio > 0.0))
    return 0;
  // Sine form of the equal-angle condition, s² = (F D² + C²) / ((A + F)(B + F)), per view:
  //   (F D1² + C1²)(A2 + k²F)(B2 + k²F) = (k²F D2² + C2²)(A1 + F)(B1 + F)   — a cubic in F = f1².
  const double k2 = focal_ratio * focal_ratio;
  const double a1 = px1[0].dot(px1[1]), a2 = px2[0].dot(px2[1]);
  const double big_a1 = px1[0].squaredNorm(), big_b1 = px1[1].squaredNorm();
  const double big_a2 = px2[0].squaredNorm(), big_b2 = px2[1].squaredNorm();
  const double d1 = (px1[0] - px1[1]).squaredNorm(), d2 = (px2[0] - px2[1]).squaredNorm();
  const double cr1 = px1[0].x() * px1[1].y() - px1[0].y() * px1[1].x();
  const double cr2 = px2[0].x() * px2[1].y() - px2[0].y() * px2[1].x();
  const double e1 = cr1 * cr1, e2 = cr2 * cr2;
  // Scale F by s so the coefficients are O(1): F = s G.
  const double s = std::max(0.25 * (big_a1 + big_b1 + big_a2 + big_b2), 1.0);
  const double k4 = k2 * k2;
  const double c3 = (d1 * k4 - k2 * d2) * s * s * s;
  const double c2 = (d1 * k2 * (big_a2 + big_b2) + e1 * k4 - k2 * d2 * (big_a1 + big_b1) - e2) * s * s;
  const double c1 = (d1 * big_a2 * big_b2 + e1 * k2 * (big_a2 + big_b2) - k2 * d2 * big_a1 * big_b1 -
                     e2 * (big_a1 + big_b1)) *
                    s;
  const double c0 = e1 * big_a2 * big_b2 - e2 * big_a1 * big_b1;
  std::array<double, 3> roots{};
  const int num_roots = SolveCubic(c3, c2, c1, c0, &roots);

  int n = 0;
  for (int r = 0; r < num_roots; ++r) {
    const double big_f = roots[static_cast<size_t>(r)] * s;
    if (!(big_f > 0.0))
      continue;
    const double f1 = std::sqrt(big_f), f2 = focal_ratio * f1;
    if (f1 < options.min_focal_px || f1 > options.max_focal_px || f2 < options.min_focal_px ||
        f2 > options.max_focal_px)
      continue;
    // The squared condition lost the cosines' signs: they must agree.
    if ((a1 + big_f) * (a2 + k2 * big_f) < 0.0)
      continue;
    const Eigen::Vector3d b1a = CamRay(px1[0], f1), b1b = CamRay(px1[1], f1);
    const Eigen::Vector3d b2a = CamRay(px2[0], f2), b2b = CamRay(px2[1], f2);
    const double angle = std::atan2(b1a.cross(b1b).norm(), b1a.dot(b1b));
    if (angle < options.min_ray_angle_rad)
      continue;
    RotationPairModel& model = (*models)[static_cast<size_t>(n)];
    if (!AlignTwoDirections(b2a, b2b, b1a, b1b, &model.cam1_from_cam2))
      continue;
    model.focal1_px = f1;
    model.focal2_px = f2;
    ++n;
  }
  return n;
}

int SolveRotationPairKnownFocals(const std::array<Eigen::Vector2d, 2>& px1,
                                 const std::array<Eigen::Vector2d, 2>& px2, double focal1_px,
                                 double focal2_px, const RotationPairOptions& options,
                                 RotationPairModel* model) {
  if (!PixelsApart(px1, options.min_pixel_distance_px) || !PixelsApart(px2, options.min_pixel_distance_px))
    return 0;
  if (!(focal1_px > 0.0) || !(focal2_px > 0.0))
    return 0;
  const Eigen::Vector3d b1a = CamRay(px1[0], focal1_px), b1b = CamRay(px1[1], focal1_px);
  const Eigen::Vector3d b2a = CamRay(px2[0], focal2_px), b2b = CamRay(px2[1], focal2_px);
  if (std::atan2(b1a.cross(b1b).norm(), b1a.dot(b1b)) < options.min_ray_angle_rad)
    return 0;
  if (!AlignTwoDirections(b2a, b2b, b1a, b1b, &model->cam1_from_cam2))
    return 0;
  model->focal1_px = focal1_px;
  model->focal2_px = focal2_px;
  return 1;
}

RotationPairEstimator::RotationPairEstimator(std::span<const Eigen::Vector2d> pixels1_centered,
                                             std::span<const Eigen::Vector2d> pixels2_centered,
                                             const RotationPairOptions& options)
    : pixels1_(pixels1_centered.first(std::min(pixels1_centered.size(), pixels2_centered.size()))),
      pixels2_(pixels2_centered.first(std::min(pixels1_centered.size(), pixels2_centered.size()))),
      options_(options) {}

int RotationPairEstimator::Estimate(const std::array<int, kMinSampleSize>& sample,
                                    std::array<Model, kMaxNumModels>* models) const {
  const size_t i = static_cast<size_t>(sample[0]), j = static_cast<size_t>(sample[1]);
  const std::array<Eigen::Vector2d, 2> px1 = {pixels1_[i], pixels1_[j]};
  const std::array<Eigen::Vector2d, 2> px2 = {pixels2_[i], pixels2_[j]};
  if (options_.focals_known)
    return SolveRotationPairKnownFocals(px1, px2, options_.focal1_px, options_.focal2_px, options_,
                                        &(*models)[0]);
  return SolveRotationPairFocalRatio(px1, px2, options_.focal_ratio, options_, models);
}

namespace {

// Transfer residual of a view's pixel into the other view: r = f_to · p_xy / p_z − x_to with
// p = rot · (x_from, f_from), and its Jacobian w.r.t. p and f_to. False if p is behind the camera.
bool Transfer(const Eigen::Vector3d& p, double f_to, const Eigen::Vector2d& x_to, Eigen::Vector2d* r,
              Eigen::Matrix<double, 2, 3>* dr_dp, Eigen::Vector2d* dr_dfto) {
  if (!(p.z() > 1e-9))
    return false;
  const double inv_z = 1.0 / p.z();
  const Eigen::Vector2d n(p.x() * inv_z, p.y() * inv_z);
  *r = f_to * n - x_to;
  *dr_dp << f_to * inv_z, 0.0, -f_to * n.x() * inv_z, 0.0, f_to * inv_z, -f_to * n.y() * inv_z;
  *dr_dfto = n;
  return true;
}

struct PairNormalEquations {
  Eigen::Matrix<double, 5, 5> jtj = Eigen::Matrix<double, 5, 5>::Zero();
  Eigen::Matrix<double, 5, 1> jtr = Eigen::Matrix<double, 5, 1>::Zero();
  double cost = 0.0;
  int num_used = 0;
};

} // namespace

bool RotationPairTransferResidual(const Eigen::Vector2d& x1, const Eigen::Vector2d& x2,
                                  const RotationPairModel& m, Eigen::Vector4d* residual,
                                  Eigen::Matrix<double, 4, 5>* jacobian) {
  //   forward  p = R c2, c2 = (x2, f2): ∂p/∂δ = −R [c2]×, ∂p/∂f2 = R e_z
  //   backward q = Rᵀ c1, c1 = (x1, f1): ∂q/∂δ = [q]×,   ∂q/∂f1 = Rᵀ e_z
  const Eigen::Matrix3d& rot = m.cam1_from_cam2;
  const Eigen::Vector3d c1(x1.x(), x1.y(), m.focal1_px), c2(x2.x(), x2.y(), m.focal2_px);
  const Eigen::Vector3d p = rot * c2, q = rot.transpose() * c1;
  Eigen::Vector2d r_fwd, r_bwd, dfwd_df1, dbwd_df2;
  Eigen::Matrix<double, 2, 3> dfwd_dp, dbwd_dq;
  if (!Transfer(p, m.focal1_px, x1, &r_fwd, &dfwd_dp, &dfwd_df1))
    return false;
  if (!Transfer(q, m.focal2_px, x2, &r_bwd, &dbwd_dq, &dbwd_df2))
    return false;
  residual->head<2>() = r_fwd;
  residual->tail<2>() = r_bwd;
  if (jacobian == nullptr)
    return true;
  jacobian->block<2, 3>(0, 0) = -dfwd_dp * rot * Skew(c2);
  jacobian->block<2, 1>(0, 3) = dfwd_df1;
  jacobian->block<2, 1>(0, 4) = dfwd_dp * rot.col(2);
  jacobian->block<2, 3>(2, 0) = dbwd_dq * Skew(q);
  jacobian->block<2, 1>(2, 3) = dbwd_dq * rot.row(2).transpose();
  jacobian->block<2, 1>(2, 4) = dbwd_df2;
  return true;
}

void RotationPairEstimator::SquaredResiduals(const Model& model, std::vector<double>* out) const {
  // Mean of the two squared transfer errors (px²); a match behind either camera is a gross outlier.
  const size_t n = pixels1_.size();
  out->resize(n);
  const Eigen::Matrix3d& rot = model.cam1_from_cam2;
  for (size_t k = 0; k < n; ++k) {
    const Eigen::Vector2d& x1 = pixels1_[k];
    const Eigen::Vector2d& x2 = pixels2_[k];
    const Eigen::Vector3d p = rot * Eigen::Vector3d(x2.x(), x2.y(), model.focal2_px);
    const Eigen::Vector3d q = rot.transpose() * Eigen::Vector3d(x1.x(), x1.y(), model.focal1_px);
    if (!(p.z() > 1e-9) || !(q.z() > 1e-9)) {
      (*out)[k] = 1e30;
      continue;
    }
    const Eigen::Vector2d fwd = model.focal1_px / p.z() * p.head<2>() - x1;
    const Eigen::Vector2d bwd = model.focal2_px / q.z() * q.head<2>() - x2;
    (*out)[k] = 0.5 * (fwd.squaredNorm() + bwd.squaredNorm());
  }
}

bool RotationPairEstimator::Refine(const std::vector<int>& inliers, Model* model) const {
  // LM on the symmetric transfer error (RotationPairTransferResidual), R = R0 Exp([δ]×), parameters
  // (δ, f1, f2). Pixel residuals, unlike the angle times a focal length, have no spurious minimum as
  // the focal lengths run to 0 or ∞. Huber weights per transfer.
  const bool free_focals = !options_.focals_known;
  const int num_params = free_focals ? 5 : 3;
  if (static_cast<int>(inliers.size()) * 2 <= num_params)
    return false;
  const double scale = options_.loss_scale_px;
  const double delta2 = scale * scale;

  auto evaluate = [&](const Model& m) {
    PairNormalEquations ne;
    auto add = [&](const Eigen::Vector2d& r, const Eigen::Matrix<double, 2, 5>& j) {
      const double sq = r.squaredNorm();
      double w = 1.0;
      if (sq <= delta2) {
        ne.cost += 0.5 * sq;
      } else {
        const double norm = std::sqrt(sq);
        ne.cost += 0.5 * (2.0 * scale * norm - delta2);
        w = scale / norm;
      }
      ne.jtj.noalias() += w * j.transpose() * j;
      ne.jtr.noalias() += w * j.transpose() * r;
    };
    Eigen::Vector4d r;
    Eigen::Matrix<double, 4, 5> j;
    for (const int idx : inliers) {
      const size_t i = static_cast<size_t>(idx);
      if (!RotationPairTransferResidual(pixels1_[i], pixels2_[i], m, &r, &j))
        continue;
      if (!free_focals)
        j.rightCols<2>().setZero();
      add(r.head<2>(), j.topRows<2>());
      add(r.tail<2>(), j.bottomRows<2>());
      ++ne.num_used;
    }
    return ne;
  };

  Model current = *model;
  PairNormalEquations ne = evaluate(current);
  if (!std::isfinite(ne.cost) || 2 * ne.num_used <= num_params)
    return false;
  const double initial_cost = ne.cost;
  double lambda = 1e-3;
  for (int it = 0; it < options_.refine_iterations; ++it) {
    bool accepted = false, converged = false;
    for (int attempt = 0; attempt < 8 && !accepted; ++attempt) {
      Eigen::Matrix<double, 5, 1> delta = Eigen::Matrix<double, 5, 1>::Zero();
      if (free_focals) {
        Eigen::Matrix<double, 5, 5> a = ne.jtj;
        a.diagonal() += lambda * ne.jtj.diagonal().cwiseMax(1e-12);
        delta = a.ldlt().solve(-ne.jtr);
      } else {
        Eigen::Matrix3d a = ne.jtj.topLeftCorner<3, 3>();
        a.diagonal() += lambda * ne.jtj.diagonal().head<3>().cwiseMax(1e-12);
        delta.head<3>() = a.ldlt().solve(-ne.jtr.head<3>());
      }
      if (!delta.allFinite())
        return false;
      Model candidate = current;
      const Eigen::Vector3d omega = delta.head<3>();
      const double angle = omega.norm();
      if (angle > 0.0)
        candidate.cam1_from_cam2 =
            current.cam1_from_cam2 * Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix();
      candidate.focal1_px =
          std::clamp(current.focal1_px + delta(3), options_.min_focal_px, options_.max_focal_px);
      candidate.focal2_px =
          std::clamp(current.focal2_px + delta(4), options_.min_focal_px, options_.max_focal_px);
      const PairNormalEquations next = evaluate(candidate);
      // A step that moves matches behind a camera changes the problem: not comparable, rejected.
      if (next.num_used == ne.num_used && std::isfinite(next.cost) && next.cost <= ne.cost) {
        converged = ne.cost - next.cost <= 1e-12 * ne.cost;
        current = candidate;
        ne = next;
        lambda = std::max(lambda / 10.0, 1e-12);
        accepted = true;
      } else {
        lambda *= 10.0;
      }
    }
    if (!accepted || converged)
      break;
  }
  if (!(ne.cost <= initial_cost))
    return false;
  *model = current;
  return true;
}

RotationPairReport EstimateRotationPair(std::span<const Eigen::Vector2d> pixels1_centered,
                                        std::span<const Eigen::Vector2d> pixels2_centered,
                                        const RotationPairOptions& options,
                                        const RansacOptions& ransac_options) {
  RotationPairReport out;
  RotationPairEstimator estimator(pixels1_centered, pixels2_centered, options);
  Ransac<RotationPairEstimator, UniformSampler, MsacScorer, RefineLocalOptimization> ransac(ransac_options);
  ransac.Estimate(estimator, &out.ransac);
  out.model = out.ransac.model;
  if (!out.ransac.success)
    return out;
  // Final refinement on all inliers, longer than the LO steps; the inliers at the result, and again
  // while that set changes (LO stops at max_rounds, often before the set has grown to all inliers).
  RotationPairOptions final_options = options;
  final_options.refine_iterations = std::max(10 * options.refine_iterations, 100);
  RotationPairEstimator final_estimator(pixels1_centered, pixels2_centered, final_options);
  const double t2 = ransac_options.max_error * ransac_options.max_error;
  std::vector<int> inliers;
  std::vector<double> residuals;
  int num_inliers = out.ransac.num_inliers;
  for (int pass = 0; pass < 4; ++pass) {
    inliers.clear();
    for (size_t i = 0; i < out.ransac.inlier_mask.size(); ++i)
      if (out.ransac.inlier_mask[i])
        inliers.push_back(static_cast<int>(i));
    RotationPairModel refined = out.model;
    if (!final_estimator.Refine(inliers, &refined))
      break;
    out.model = refined;
    final_estimator.SquaredResiduals(out.model, &residuals);
    bool changed = false;
    num_inliers = 0;
    for (size_t i = 0; i < residuals.size(); ++i) {
      const char inlier = residuals[i] < t2 ? 1 : 0;
      changed = changed || inlier != out.ransac.inlier_mask[i];
      out.ransac.inlier_mask[i] = inlier;
      num_inliers += inlier;
    }
    if (!changed)
      break;
  }
  out.ransac.num_inliers = num_inliers;
  out.ransac.inlier_ratio =
      residuals.empty() ? 0.0 : static_cast<double>(num_inliers) / static_cast<double>(residuals.size());
  out.ransac.model = out.model;
  out.success =
      num_inliers > RotationPairEstimator::kMinSampleSize && num_inliers >= ransac_options.min_inliers;
  return out;
}

} // namespace ptzmr
