#include "ptzmr/map/photometric_align.h"

#include "bilinear3.h"
#include "fixed_text.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/map/focal_statistics.h"
#include "ptzmr/util/error.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace ptzmr {
namespace {

// d R_y(θ) / dθ and d R_x(φ) / dφ (CONVENTIONS §1).
Eigen::Matrix3d RotationYDerivative(double a) {
  Eigen::Matrix3d d;
  d << -std::sin(a), 0, std::cos(a), 0, 0, 0, -std::cos(a), 0, -std::sin(a);
  return d;
}
Eigen::Matrix3d RotationXDerivative(double a) {
  Eigen::Matrix3d d;
  d << 0, 0, 0, 0, -std::sin(a), -std::cos(a), 0, std::cos(a), -std::sin(a);
  return d;
}

// Projection q (camera frame) → pixel and its 2×3 derivative.
bool Project(const Eigen::Vector3d& q, double focal, double cx, double cy, Eigen::Vector2d* pixel,
             Eigen::Matrix<double, 2, 3>* d_q) {
  if (!(q.z() > 1e-9))
    return false;
  const double iz = 1.0 / q.z();
  *pixel = {focal * q.x() * iz + cx, focal * q.y() * iz + cy};
  if (d_q != nullptr)
    *d_q << focal * iz, 0.0, -focal * q.x() * iz * iz, 0.0, focal * iz, -focal * q.y() * iz * iz;
  return true;
}

// The warp of one (target pose, reference pose) pair with its rotations precomputed: q = M c,
// dq/dpan = A c, dq/dtilt = B c, dq/dln f = M (−c_x, −c_y, 0) with c = ((x − cx)/f, (y − cy)/f, 1).
struct Warp {
  Eigen::Matrix3d m, a, b;
  double focal = 1.0, ref_focal = 1.0, cx = 0.0, cy = 0.0;
  Warp(const PtzPose& target, const PtzPose& reference, const CameraIntrinsics& intrinsics) {
    const Eigen::Matrix3d ry = RotationY(target.pan_rad), rx = RotationX(target.tilt_rad);
    const Eigen::Matrix3d ref_from_mount = MountFromCam(reference.pan_rad, reference.tilt_rad).transpose();
    m = ref_from_mount * ry * rx;
    a = ref_from_mount * RotationYDerivative(target.pan_rad) * rx;
    b = ref_from_mount * ry * RotationXDerivative(target.tilt_rad);
    focal = target.focal_px, ref_focal = reference.focal_px, cx = intrinsics.cx, cy = intrinsics.cy;
  }
  bool Apply(double x, double y, Eigen::Vector2d* pixel, Eigen::Matrix<double, 2, 3>* d_target) const {
    const Eigen::Vector3d c((x - cx) / focal, (y - cy) / focal, 1.0);
    const Eigen::Vector3d q = m * c;
    Eigen::Matrix<double, 2, 3> d_q;
    if (!Project(q, ref_focal, cx, cy, pixel, d_target != nullptr ? &d_q : nullptr))
      return false;
    if (d_target != nullptr) {
      Eigen::Matrix3d d_ray;
      d_ray.col(0) = a * c;
      d_ray.col(1) = b * c;
      d_ray.col(2) = m * Eigen::Vector3d(-c.x(), -c.y(), 0.0);
      *d_target = d_q * d_ray;
    }
    return true;
  }
};

// One pyramid level of a view: CV_32FC3 (value, d/dx, d/dy) and its intrinsics (pixel x of level k is
// x_0 / 2^k: cv::pyrDown's kernel is centred on the even pixels).
struct Level {
  cv::Mat image;
  CameraIntrinsics intrinsics;
  double scale = 1.0;
};

cv::Mat GreyFloat(const cv::Mat& image) {
  Require(!image.empty(), "photometric alignment: empty image");
  cv::Mat grey;
  if (image.type() == CV_32FC3) {
    cv::extractChannel(image, grey, 0);
  } else if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else if (image.channels() == 4) {
    cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  } else {
    grey = image;
  }
  cv::Mat out;
  grey.convertTo(out, CV_32F, grey.depth() == CV_16U ? 1.0 / 257.0 : 1.0);
  return out;
}

cv::Mat WithGradients(const cv::Mat& value) {
  const cv::Mat kernel = (cv::Mat_<float>(1, 3) << -0.5f, 0.0f, 0.5f);
  cv::Mat gx, gy, out;
  cv::filter2D(value, gx, CV_32F, kernel, cv::Point(-1, -1), 0.0, cv::BORDER_REPLICATE);
  cv::filter2D(value, gy, CV_32F, kernel.t(), cv::Point(-1, -1), 0.0, cv::BORDER_REPLICATE);
  cv::merge(std::vector<cv::Mat>{value, gx, gy}, out);
  return out;
}

std::vector<Level> BuildPyramid(const cv::Mat& image, const CameraIntrinsics& intrinsics,
                                const PhotometricAlignOptions& options) {
  cv::Mat value = GreyFloat(image);
  Require(value.cols == intrinsics.width && value.rows == intrinsics.height,
          "photometric alignment: image size differs from the intrinsics");
  cv::GaussianBlur(value, value, cv::Size(), options.blur_sigma_px);
  std::vector<Level> levels;
  double scale = 1.0;
  while (true) {
    Level level;
    level.image = WithGradients(value);
    level.scale = scale;
    level.intrinsics = intrinsics;
    level.intrinsics.width = value.cols, level.intrinsics.height = value.rows;
    level.intrinsics.cx = intrinsics.cx * scale, level.intrinsics.cy = intrinsics.cy * scale;
    levels.push_back(std::move(level));
    if (value.cols / 2 < options.min_level_width || value.rows / 2 < 8)
      break;
    cv::Mat down;
    cv::pyrDown(value, down);
    value = down;
    scale *= 0.5;
  }
  return levels;
}

// Variance of one gradient component that the target's sensor noise alone gives after the
// finest level's blur and the central differences: σ_n² · ‖k‖², with σ_n from the robust form of
// Immerkær's estimator (1996: the mask [1 −2 1; −2 4 −2; 1 −2 1] cancels smooth image content; its
// response to white noise has σ = 6 σ_n; the median keeps edges out) and ‖k‖² of the filter chain
// measured on an impulse. Noise gradients look like texture to the information matrix; this is what
// it subtracts.
double GradientNoiseVariance(const cv::Mat& grey, double blur_sigma_px, double* noise_level) {
  const cv::Mat mask = (cv::Mat_<float>(3, 3) << 1, -2, 1, -2, 4, -2, 1, -2, 1);
  cv::Mat response;
  cv::filter2D(grey, response, CV_32F, mask);
  std::vector<double> magnitudes;
  magnitudes.reserve(static_cast<std::size_t>(grey.total()));
  for (int y = 1; y + 1 < response.rows; ++y)
    for (int x = 1; x + 1 < response.cols; ++x)
      magnitudes.push_back(std::abs(double(response.at<float>(y, x))));
  const double sigma = magnitudes.empty() ? 0.0 : 1.4826 * MedianOf(std::move(magnitudes)) / 6.0;
  *noise_level = sigma;
  const int half = static_cast<int>(std::ceil(4.0 * blur_sigma_px)) + 2;
  cv::Mat impulse = cv::Mat::zeros(2 * half + 1, 2 * half + 1, CV_32F), blurred;
  impulse.at<float>(half, half) = 1.0f;
  cv::GaussianBlur(impulse, blurred, cv::Size(), blur_sigma_px);
  const cv::Mat kernel = (cv::Mat_<float>(1, 3) << -0.5f, 0.0f, 0.5f);
  cv::Mat gradient;
  cv::filter2D(blurred, gradient, CV_32F, kernel);
  return sigma * sigma * cv::norm(gradient, cv::NORM_L2SQR);
}

using map_detail::Bilinear3;

PtzPose Scaled(const PtzPose& pose, double scale) {
  return {pose.pan_rad, pose.tilt_rad, pose.focal_px * scale};
}

// Pixel units of the three parameters (pan, tilt: focal; ln f: half the image width).
Eigen::Vector3d PixelUnits(const PtzPose& pose, const CameraIntrinsics& intrinsics) {
  return {pose.focal_px, pose.focal_px, 0.5 * intrinsics.width};
}

// Pixels over which Gaussian-blurred white noise stays correlated: (Σk)²/Σk² = 4πσ² for a 2-D
// Gaussian kernel of σ (at least one pixel). Sums over blurred pixels count one observation this often.
double BlurCorrelationArea(double blur_sigma_px) {
  return std::max(1.0, 4.0 * 3.14159265358979 * blur_sigma_px * blur_sigma_px);
}

// The residuals of one level at one pose: per (target pixel, reference) the residual and Jacobian.
struct Sample {
  int pixel = 0, reference = 0;
  double residual = 0.0, reference_value = 0.0;
  Eigen::Vector3d d_pose;
};

struct Alignment {
  PtzPose pose;
  std::vector<double> gain, offset;
  int iterations = 0;
  bool converged = false;
  double noise = 0.0;
};

class Aligner {
public:
  Aligner(const std::vector<Level>& target, const std::vector<std::vector<Level>>& references,
          const std::vector<PtzPose>& reference_poses, const PhotometricAlignOptions& options,
          const FocalPrior& focal_prior)
      : target_(target), references_(references), reference_poses_(reference_poses), options_(options),
        focal_prior_(focal_prior) {}

  // Residuals of level k at (pose, gains, offsets); `seen` (optional) counts target pixels seen.
  std::vector<Sample> Residuals(std::size_t k, const Alignment& a, std::vector<char>* seen) const {
    const Level& t = target_[k];
    const PtzPose pose = Scaled(a.pose, t.scale);
    std::vector<Sample> samples;
    const int w = t.image.cols, h = t.image.rows;
    if (seen != nullptr)
      seen->assign(static_cast<std::size_t>(w * h), 0);
    for (std::size_t j = 0; j < references_.size(); ++j) {
      const Level& r = references_[j][k];
      const Warp warp(pose, Scaled(reference_poses_[j], r.scale), t.intrinsics);
      const int b = options_.border_px;
      for (int y = b; y + b < h; ++y) {
        const float* row = t.image.ptr<float>(y);
        for (int x = b; x + b < w; ++x) {
          Eigen::Vector2d u;
          Eigen::Matrix<double, 2, 3> d_u;
          if (!warp.Apply(x, y, &u, nullptr))
            continue;
          Eigen::Vector3d v;
          if (u.x() < b || u.y() < b || u.x() > r.image.cols - 1.0 - b || u.y() > r.image.rows - 1.0 - b ||
              !Bilinear3(r.image, u.x(), u.y(), &v))
            continue;
          warp.Apply(x, y, &u, &d_u);
          Sample s;
          s.pixel = y * w + x;
          s.reference = static_cast<int>(j);
          s.reference_value = v[0];
          s.residual = a.gain[j] * v[0] + a.offset[j] - double(row[3 * x]);
          s.d_pose = a.gain[j] * (d_u.transpose() * Eigen::Vector2d(v[1], v[2]));
          samples.push_back(s);
          if (seen != nullptr)
            (*seen)[static_cast<std::size_t>(s.pixel)] = 1;
        }
      }
    }
    return samples;
  }

  double RobustScale(const std::vector<Sample>& samples) const {
    std::vector<double> abs_residuals;
    abs_residuals.reserve(samples.size());
    for (const Sample& s : samples)
      abs_residuals.push_back(std::abs(s.residual));
    const double mad = abs_residuals.empty() ? 0.0 : 1.4826 * MedianOf(std::move(abs_residuals));
    return std::max(mad, options_.min_noise_level);
  }

  // Gauss–Newton on level k until the step is below `tolerance_px`.
  void SolveLevel(std::size_t k, double tolerance_px, Alignment* a) const {
    const std::size_t m = references_.size(), n = 3 + 2 * m;
    const Level& t = target_[k];
    a->converged = false;
    for (int it = 0; it < options_.max_iterations; ++it) {
      const std::vector<Sample> samples = Residuals(k, *a, nullptr);
      if (samples.size() < 20)
        return;
      a->noise = RobustScale(samples);
      const double threshold = options_.huber_k * a->noise;
      Eigen::MatrixXd hessian =
          Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
      Eigen::VectorXd gradient = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(n));
      for (const Sample& s : samples) {
        const double weight = std::abs(s.residual) <= threshold ? 1.0 : threshold / std::abs(s.residual);
        const Eigen::Index g = 3 + 2 * s.reference;
        double jac[5] = {s.d_pose[0], s.d_pose[1], s.d_pose[2], s.reference_value, 1.0};
        const Eigen::Index index[5] = {0, 1, 2, g, g + 1};
        for (int p = 0; p < 5; ++p) {
          gradient[index[p]] += weight * jac[p] * s.residual;
          for (int q = 0; q < 5; ++q)
            hessian(index[p], index[q]) += weight * jac[p] * jac[q];
        }
      }
      // The focal prior, in the data term's units (its cost scaled by the residual variance) and
      // counted as often as the data term counts each independent observation: the blur makes
      // neighbouring residuals one observation (BlurCorrelationArea) and a pixel seen by several
      // references repeats its own noise; without this the prior is outweighed by far.
      if (focal_prior_.active) {
        std::vector<char> seen(static_cast<std::size_t>(t.image.cols * t.image.rows), 0);
        double distinct = 0.0;
        for (const Sample& s : samples)
          distinct +=
              seen[static_cast<std::size_t>(s.pixel)] ? 0.0 : (seen[static_cast<std::size_t>(s.pixel)] = 1);
        const double repeats = BlurCorrelationArea(options_.blur_sigma_px) *
                               static_cast<double>(samples.size()) / std::max(distinct, 1.0);
        const double weight = repeats * a->noise * a->noise / (focal_prior_.sigma * focal_prior_.sigma);
        hessian(2, 2) += weight;
        gradient[2] += weight * std::log(a->pose.focal_px / focal_prior_.focal_px);
      }
      // A little damping keeps a reference without samples, or a textureless target, solvable.
      for (Eigen::Index d = 0; d < hessian.rows(); ++d)
        hessian(d, d) = hessian(d, d) * (1.0 + 1e-6) + 1e-9;
      const Eigen::VectorXd step = -hessian.ldlt().solve(gradient);
      if (!step.allFinite())
        return;
      const PtzPose level_pose = Scaled(a->pose, t.scale);
      const Eigen::Vector3d units = PixelUnits(level_pose, t.intrinsics);
      const double step_px = (step.head<3>().cwiseProduct(units)).cwiseAbs().maxCoeff();
      const double shrink = step_px > options_.max_step_px ? options_.max_step_px / step_px : 1.0;
      a->pose.pan_rad += shrink * step[0];
      a->pose.tilt_rad += shrink * step[1];
      a->pose.focal_px *= std::exp(shrink * step[2]);
      for (std::size_t j = 0; j < m; ++j) {
        a->gain[j] += shrink * step[static_cast<Eigen::Index>(3 + 2 * j)];
        a->offset[j] += shrink * step[static_cast<Eigen::Index>(4 + 2 * j)];
      }
      ++a->iterations;
      if (shrink * step_px < tolerance_px) {
        a->converged = true;
        return;
      }
    }
  }

  Alignment Run(const PtzPose& start) const {
    Alignment a;
    a.pose = start;
    a.gain.assign(references_.size(), 1.0);
    a.offset.assign(references_.size(), 0.0);
    for (std::size_t k = target_.size(); k-- > 0;) {
      SolveLevel(k, k == 0 ? options_.convergence_px : 10.0 * options_.convergence_px, &a);
      if (!a.converged && k == 0)
        break;
    }
    return a;
  }

private:
  const std::vector<Level>& target_;
  const std::vector<std::vector<Level>>& references_;
  const std::vector<PtzPose>& reference_poses_;
  const PhotometricAlignOptions& options_;
  const FocalPrior& focal_prior_;
};

using map_detail::Fixed;

// The target's own information Λ (pixel units) over its pixels (where `mask` is set, or all but the
// border), less the share of its sensor noise, clamped positive semi-definite; and what follows from
// it with residual scale `noise`.
struct Texture {
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero();
  double isotropy = 0.0;
  Eigen::Vector3d std_px = Eigen::Vector3d::Zero();
};
Texture TargetTexture(const Level& t, const PtzPose& pose, const CameraIntrinsics& intrinsics,
                      const std::vector<char>* mask, int border, double gradient_noise, double noise,
                      const FocalPrior& focal_prior, double blur_area) {
  Eigen::Matrix3d information = Eigen::Matrix3d::Zero(), noise_information = Eigen::Matrix3d::Zero();
  const Eigen::Matrix3d mount_from_cam = MountFromCam(pose.pan_rad, pose.tilt_rad);
  for (int y = border; y + border < t.image.rows; ++y) {
    for (int x = border; x + border < t.image.cols; ++x) {
      if (mask != nullptr && !(*mask)[static_cast<std::size_t>(y * t.image.cols + x)])
        continue;
      const float* px = t.image.ptr<float>(y) + 3 * x;
      const Eigen::Vector3d ray = mount_from_cam * Eigen::Vector3d((x - intrinsics.cx) / pose.focal_px,
                                                                   (y - intrinsics.cy) / pose.focal_px, 1.0);
      Eigen::Vector2d pixel;
      Eigen::Matrix<double, 2, 3> d_pixel;
      if (PixelOfRay(ray, pose, intrinsics, &pixel, &d_pixel)) {
        const Eigen::Vector3d j = d_pixel.transpose() * Eigen::Vector2d(px[1], px[2]);
        information += j * j.transpose();
        noise_information += d_pixel.transpose() * d_pixel;
      }
    }
  }
  const Eigen::Matrix3d unit_inverse = PixelUnits(pose, intrinsics).cwiseInverse().asDiagonal();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(
      unit_inverse * (information - gradient_noise * noise_information) * unit_inverse);
  const Eigen::Vector3d clamped = eigen.eigenvalues().cwiseMax(0.0);
  Texture texture;
  texture.information = eigen.eigenvectors() * clamped.asDiagonal() * eigen.eigenvectors().transpose();
  // The prior's information on ln f in pixel units: σ²Λ⁻¹ then gives σ·W/2 for focal from it alone.
  if (focal_prior.active) {
    const double sigma_px = focal_prior.sigma * PixelUnits(pose, intrinsics)[2];
    texture.information(2, 2) += blur_area * noise * noise / (sigma_px * sigma_px);
  }
  const Eigen::Vector3d lambda =
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(texture.information).eigenvalues().cwiseMax(0.0);
  texture.isotropy = lambda[2] > 0.0 ? lambda[0] / lambda[2] : 0.0;
  if (lambda[0] > 1e-12 * std::max(lambda[2], 1e-300)) {
    const Eigen::Matrix3d covariance = noise * noise * texture.information.inverse();
    texture.std_px = covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
  } else {
    texture.std_px = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  }
  return texture;
}

bool NoTexture(const Texture& texture, const PhotometricAlignOptions& options, std::string* reason) {
  const double weakest = texture.std_px.maxCoeff();
  if (texture.isotropy >= options.min_isotropy && weakest <= options.max_std_px)
    return false;
  *reason = "no texture to align (information isotropy " + Fixed(texture.isotropy, 4) +
            ", weakest direction sigma " + (std::isfinite(weakest) ? Fixed(weakest, 3) : "inf") + " px)";
  return true;
}

} // namespace

void PhotometricAlignOptions::Check() const {
  Require(min_level_width >= 8, "photometric alignment: min_level_width must be at least 8");
  Require(max_iterations >= 1, "photometric alignment: max_iterations must be at least 1");
  Require(blur_sigma_px > 0.0, "photometric alignment: blur_sigma_px must be positive");
  Require(convergence_px > 0.0 && max_step_px > 0.0, "photometric alignment: step sizes must be positive");
  Require(huber_k > 0.0 && min_noise_level > 0.0, "photometric alignment: huber_k, min_noise_level > 0");
  Require(max_references >= 1, "photometric alignment: max_references must be at least 1");
  Require(min_overlap > 0.0 && min_overlap <= 1.0, "photometric alignment: min_overlap must lie in (0, 1]");
  Require(min_correlation >= -1.0 && min_correlation <= 1.0,
          "photometric alignment: min_correlation in [-1, 1]");
  Require(min_isotropy >= 0.0 && min_isotropy <= 1.0, "photometric alignment: min_isotropy in [0, 1]");
  Require(max_std_px > 0.0 && start_offset_px >= 0.0 && max_start_spread_px > 0.0,
          "photometric alignment: max_std_px, max_start_spread_px must be positive");
  Require(border_px >= 1 && border_px <= 16, "photometric alignment: border_px must be 1..16");
  Require(num_threads >= 0, "photometric alignment: num_threads must not be negative");
  Require(
      focal_agreement > 0.0 && min_reading_noise > 0.0 && min_focal_prior_sigma > 0.0,
      "photometric alignment: focal_agreement, min_reading_noise, min_focal_prior_sigma must be positive");
}

bool WarpToReference(const Eigen::Vector2d& target_pixel, const PtzPose& target, const PtzPose& reference,
                     const CameraIntrinsics& intrinsics, Eigen::Vector2d* reference_pixel,
                     Eigen::Matrix<double, 2, 3>* d_target) {
  return Warp(target, reference, intrinsics)
      .Apply(target_pixel.x(), target_pixel.y(), reference_pixel, d_target);
}

bool PixelOfRay(const Eigen::Vector3d& ray_in_mount, const PtzPose& target,
                const CameraIntrinsics& intrinsics, Eigen::Vector2d* pixel,
                Eigen::Matrix<double, 2, 3>* d_target) {
  const Eigen::Matrix3d ry = RotationY(target.pan_rad), rx = RotationX(target.tilt_rad);
  const Eigen::Vector3d q = rx.transpose() * (ry.transpose() * ray_in_mount);
  Eigen::Matrix<double, 2, 3> d_q;
  if (!Project(q, target.focal_px, intrinsics.cx, intrinsics.cy, pixel, &d_q))
    return false;
  if (d_target != nullptr) {
    d_target->col(0) =
        d_q * (rx.transpose() * (RotationYDerivative(target.pan_rad).transpose() * ray_in_mount));
    d_target->col(1) =
        d_q * (RotationXDerivative(target.tilt_rad).transpose() * (ry.transpose() * ray_in_mount));
    d_target->col(2) = *pixel - Eigen::Vector2d(intrinsics.cx, intrinsics.cy); // x − c scales with f
  }
  return true;
}

PhotometricAlignResult AlignPhotometric(const cv::Mat& target, const PtzPose& prior,
                                        const std::vector<PhotometricReference>& references,
                                        const CameraIntrinsics& intrinsics,
                                        const PhotometricAlignOptions& options,
                                        const FocalPrior& focal_prior) {
  options.Check();
  Require(!focal_prior.active || (focal_prior.focal_px > 0.0 && focal_prior.sigma > 0.0),
          "photometric alignment: an active focal prior needs a positive focal and sigma");
  PhotometricAlignResult result;
  result.pose = prior;
  result.focal_prior_used = focal_prior.active;
  if (!intrinsics.distortion.IsZero()) {
    result.reason = "lens distortion is not modelled by the alignment";
    return result;
  }
  if (references.empty()) {
    result.reason = "no posed view overlaps its reading";
    return result;
  }
  const std::vector<Level> target_levels = BuildPyramid(target, intrinsics, options);
  // A target without texture of its own (a wall, a clear sky) is left out before any alignment.
  const double gradient_noise =
      GradientNoiseVariance(GreyFloat(target), options.blur_sigma_px, &result.image_noise);
  const double expected_noise = std::max(std::sqrt(2.0) * result.image_noise, options.min_noise_level);
  {
    const Texture texture =
        TargetTexture(target_levels[0], prior, intrinsics, nullptr, options.border_px, gradient_noise,
                      expected_noise, focal_prior, BlurCorrelationArea(options.blur_sigma_px));
    result.information = texture.information, result.isotropy = texture.isotropy;
    result.std_px = texture.std_px;
    if (NoTexture(texture, options, &result.reason))
      return result;
  }
  std::vector<std::vector<Level>> reference_levels;
  std::vector<PtzPose> reference_poses;
  for (const PhotometricReference& r : references) {
    reference_levels.push_back(BuildPyramid(r.image, intrinsics, options));
    reference_levels.back().resize(target_levels.size());
    reference_poses.push_back(r.pose);
  }
  const Aligner aligner(target_levels, reference_levels, reference_poses, options, focal_prior);
  const Alignment a = aligner.Run(prior);
  result.pose = a.pose;
  result.iterations = a.iterations;
  result.noise_level = a.noise;

  // Overlap, correlation and the target's own information at the finest level.
  std::vector<char> seen;
  const std::vector<Sample> samples = aligner.Residuals(0, a, &seen);
  const Level& t = target_levels[0];
  const int w = t.image.cols;
  std::vector<double> synthesised(seen.size(), 0.0), count(seen.size(), 0.0);
  for (const Sample& s : samples) {
    const std::size_t p = static_cast<std::size_t>(s.pixel);
    synthesised[p] += a.gain[static_cast<std::size_t>(s.reference)] * s.reference_value +
                      a.offset[static_cast<std::size_t>(s.reference)];
    count[p] += 1.0;
  }
  double n = 0, st = 0, ss = 0, stt = 0, sss = 0, sts = 0;
  for (std::size_t p = 0; p < seen.size(); ++p) {
    if (!seen[p])
      continue;
    const double tv = t.image.ptr<float>(static_cast<int>(p) / w)[3 * (static_cast<int>(p) % w)];
    const double sv = synthesised[p] / count[p];
    n += 1, st += tv, ss += sv, stt += tv * tv, sss += sv * sv, sts += tv * sv;
  }
  const int border = options.border_px;
  result.overlap = n / static_cast<double>((t.image.cols - 2 * border) * (t.image.rows - 2 * border));
  const double var_t = stt - st * st / std::max(n, 1.0), var_s = sss - ss * ss / std::max(n, 1.0);
  result.correlation = var_t > 1e-9 && var_s > 1e-9 ? (sts - st * ss / n) / std::sqrt(var_t * var_s) : 0.0;
  // The texture where the target overlaps the posed views.
  const Texture texture = TargetTexture(t, a.pose, intrinsics, &seen, border, gradient_noise, a.noise,
                                        focal_prior, BlurCorrelationArea(options.blur_sigma_px));
  result.information = texture.information, result.isotropy = texture.isotropy;
  result.std_px = texture.std_px;
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d units = PixelUnits(a.pose, intrinsics);

  if (result.overlap < options.min_overlap) {
    result.reason = "overlaps the posed views on " + Fixed(100.0 * result.overlap, 0) + " % of its pixels";
  } else if (NoTexture(texture, options, &result.reason)) {
    // the reason is set
  } else if (!a.converged) {
    result.reason = "the alignment did not converge";
  } else if (result.correlation < options.min_correlation) {
    result.reason = "aligned images correlate at " + Fixed(result.correlation, 2) + " only";
  }
  if (!result.reason.empty())
    return result;

  // Starts a few pixels away in pan and tilt must converge to the same pose.
  const double offset_rad = options.start_offset_px / prior.focal_px;
  for (const double sign : {1.0, -1.0}) {
    PtzPose start = prior;
    start.pan_rad += sign * offset_rad;
    start.tilt_rad += sign * offset_rad;
    const Alignment other = aligner.Run(start);
    const double spread = other.converged ? Eigen::Vector3d(other.pose.pan_rad - a.pose.pan_rad,
                                                            other.pose.tilt_rad - a.pose.tilt_rad,
                                                            std::log(other.pose.focal_px / a.pose.focal_px))
                                                .cwiseProduct(units)
                                                .cwiseAbs()
                                                .maxCoeff()
                                          : inf;
    result.start_spread_px = std::max(result.start_spread_px, spread);
  }
  if (result.start_spread_px > options.max_start_spread_px) {
    result.reason =
        "starts " + Fixed(options.start_offset_px, 1) + " px apart end " +
        (std::isfinite(result.start_spread_px) ? Fixed(result.start_spread_px, 3) + " px" : "unconverged") +
        " apart";
    return result;
  }
  result.success = true;
  return result;
}

} // namespace ptzmr
