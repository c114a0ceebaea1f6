#include "ptzmr/map/match_refine.h"

#include "bilinear3.h"
#include "ptzmr/util/error.h"

#include <Eigen/Dense>
#include <cmath>
#include <opencv2/imgproc.hpp>

namespace ptzmr {
namespace {

using map_detail::Bilinear3;

// Pixel of view b of the point of view a at pixel_a (and the 2×2 Jacobian of that map).
struct Homography {
  Eigen::Matrix3d h; // centred homogeneous a → centred homogeneous b
  double cx, cy;
  Eigen::Vector2d Map(const Eigen::Vector2d& pa, Eigen::Matrix2d* jacobian = nullptr) const {
    const Eigen::Vector3d q = h * Eigen::Vector3d(pa.x() - cx, pa.y() - cy, 1.0);
    const double w = q.z();
    if (jacobian != nullptr) {
      for (int c = 0; c < 2; ++c) {
        jacobian->coeffRef(0, c) = (h(0, c) * w - q.x() * h(2, c)) / (w * w);
        jacobian->coeffRef(1, c) = (h(1, c) * w - q.y() * h(2, c)) / (w * w);
      }
    }
    return {q.x() / w + cx, q.y() / w + cy};
  }
};

} // namespace

void MatchRefineOptions::Check() const {
  Require(half_size >= 2 && half_size <= 32, "match refinement: half_size must be 2..32");
  Require(window_sigma_px > 0.0, "match refinement: window_sigma_px must be positive");
  Require(max_iterations >= 1, "match refinement: max_iterations must be at least 1");
  Require(max_shift_px > 0.0, "match refinement: max_shift_px must be positive");
  Require(min_correlation >= -1.0 && min_correlation <= 1.0, "match refinement: min_correlation in [-1, 1]");
  Require(min_gradient >= 0.0, "match refinement: min_gradient must not be negative");
  Require(min_isotropy >= 0.0 && min_isotropy <= 1.0, "match refinement: min_isotropy must lie in [0, 1]");
}

cv::Mat RefinementImage(const cv::Mat& image) {
  Require(!image.empty(), "match refinement: empty image");
  cv::Mat grey;
  if (image.channels() == 3)
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  else if (image.channels() == 4)
    cv::cvtColor(image, grey, cv::COLOR_BGRA2GRAY);
  else
    grey = image;
  cv::Mat value, gx, gy, out;
  grey.convertTo(value, CV_32F, grey.depth() == CV_16U ? 1.0 / 257.0 : 1.0);
  // Central differences (the gradient of the bilinear interpolant at the pixel centres).
  const cv::Mat kernel = (cv::Mat_<float>(1, 3) << -0.5f, 0.0f, 0.5f);
  cv::filter2D(value, gx, CV_32F, kernel, cv::Point(-1, -1), 0.0, cv::BORDER_REPLICATE);
  cv::filter2D(value, gy, CV_32F, kernel.t(), cv::Point(-1, -1), 0.0, cv::BORDER_REPLICATE);
  cv::merge(std::vector<cv::Mat>{value, gx, gy}, out);
  return out;
}

RefinedMatch RefineMatch(const cv::Mat& image_a, const cv::Mat& image_b, const CameraIntrinsics& intrinsics,
                         const RotationPairModel& pair, const Eigen::Vector2d& pixel_a,
                         const Eigen::Vector2d& pixel_b, const MatchRefineOptions& options) {
  RefinedMatch out;
  out.pixel_a = pixel_a;
  out.pixel_b = pixel_b;
  if (!intrinsics.distortion.IsZero() || image_a.type() != CV_32FC3 || image_b.type() != CV_32FC3)
    return out;
  const int h = options.half_size;
  const int n = (2 * h + 1) * (2 * h + 1);
  const int x0 = static_cast<int>(std::lround(pixel_a.x())), y0 = static_cast<int>(std::lround(pixel_a.y()));
  if (x0 - h - 1 < 0 || y0 - h - 1 < 0 || x0 + h + 1 >= image_a.cols || y0 + h + 1 >= image_a.rows)
    return out;

  // x_b ∝ K_b R_abᵀ K_a⁻¹ x_a in centred coordinates.
  Eigen::Matrix3d ka_inv = Eigen::Matrix3d::Identity(), kb = Eigen::Matrix3d::Identity();
  ka_inv(0, 0) = ka_inv(1, 1) = 1.0 / pair.focal1_px;
  kb(0, 0) = kb(1, 1) = pair.focal2_px;
  const Homography b_from_a{kb * pair.cam1_from_cam2.transpose() * ka_inv, intrinsics.cx, intrinsics.cy};
  Eigen::Matrix3d kb_inv = Eigen::Matrix3d::Identity(), ka = Eigen::Matrix3d::Identity();
  kb_inv(0, 0) = kb_inv(1, 1) = 1.0 / pair.focal2_px;
  ka(0, 0) = ka(1, 1) = pair.focal1_px;
  const Homography a_from_b{ka * pair.cam1_from_cam2 * kb_inv, intrinsics.cx, intrinsics.cy};

  // Template: image a on integer pixels, Gaussian weights, and its gradient for the texture check.
  std::vector<double> tmpl(static_cast<std::size_t>(n)), weight(static_cast<std::size_t>(n));
  Eigen::Matrix2d structure = Eigen::Matrix2d::Zero();
  double weight_sum = 0.0;
  const double inv_2s2 = 0.5 / (options.window_sigma_px * options.window_sigma_px);
  for (int v = -h, k = 0; v <= h; ++v) {
    const float* row = image_a.ptr<float>(y0 + v) + 3 * (x0 - h);
    for (int u = -h; u <= h; ++u, ++k, row += 3) {
      tmpl[static_cast<std::size_t>(k)] = double(row[0]);
      const double w = std::exp(-(u * u + v * v) * inv_2s2);
      weight[static_cast<std::size_t>(k)] = w;
      const Eigen::Vector2d g(static_cast<double>(row[1]), static_cast<double>(row[2]));
      structure += w * g * g.transpose();
      weight_sum += w;
    }
  }
  structure /= weight_sum;
  const double spread =
      std::sqrt(std::pow(structure(0, 0) - structure(1, 1), 2) + 4.0 * structure(0, 1) * structure(0, 1));
  const double min_eigen = 0.5 * (structure.trace() - spread), max_eigen = 0.5 * (structure.trace() + spread);
  if (!(min_eigen >= options.min_gradient && min_eigen >= options.min_isotropy * max_eigen))
    return out;

  const Eigen::Vector2d centre(x0, y0);
  const Eigen::Vector2d delta0 = a_from_b.Map(pixel_b) - centre; // puts b's keypoint at the centre
  Eigen::Vector2d delta = delta0;
  double gain = 1.0, offset = 0.0;
  std::vector<double> warped(static_cast<std::size_t>(n));
  bool converged = false;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    Eigen::Matrix2d jh;
    b_from_a.Map(centre + delta, &jh); // the warp is locally affine over the patch
    Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
    Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
    for (int v = -h, k = 0; v <= h; ++v) {
      for (int u = -h; u <= h; ++u, ++k) {
        const Eigen::Vector2d pb = b_from_a.Map(centre + Eigen::Vector2d(u, v) + delta);
        Eigen::Vector3d sample;
        if (!Bilinear3(image_b, pb.x(), pb.y(), &sample))
          return out;
        const double value = sample[0];
        warped[static_cast<std::size_t>(k)] = value;
        const Eigen::RowVector2d dw = sample.tail<2>().transpose() * jh; // d warped / d delta
        Eigen::Vector4d j;
        j << gain * dw.x(), gain * dw.y(), value, 1.0; // of the model gain·W + offset
        const double w = weight[static_cast<std::size_t>(k)];
        const double r = tmpl[static_cast<std::size_t>(k)] - (gain * value + offset);
        normal += w * j * j.transpose();
        rhs += w * r * j;
      }
    }
    const Eigen::Vector4d step = normal.ldlt().solve(rhs);
    if (!step.allFinite())
      return out;
    delta += step.head<2>();
    gain += step[2];
    offset += step[3];
    if ((delta - delta0).norm() > options.max_shift_px || !(gain > 0.2 && gain < 5.0))
      return out;
    if (step.head<2>().norm() < 1e-3) {
      converged = true;
      break;
    }
  }
  if (!converged)
    return out;

  // Normalised cross-correlation of the aligned patches (weighted).
  double ma = 0.0, mb = 0.0;
  for (int k = 0; k < n; ++k) {
    ma += weight[static_cast<std::size_t>(k)] * tmpl[static_cast<std::size_t>(k)];
    mb += weight[static_cast<std::size_t>(k)] * warped[static_cast<std::size_t>(k)];
  }
  ma /= weight_sum, mb /= weight_sum;
  double sab = 0.0, saa = 0.0, sbb = 0.0;
  for (int k = 0; k < n; ++k) {
    const double w = weight[static_cast<std::size_t>(k)];
    const double da = tmpl[static_cast<std::size_t>(k)] - ma, db = warped[static_cast<std::size_t>(k)] - mb;
    sab += w * da * db, saa += w * da * da, sbb += w * db * db;
  }
  out.correlation = saa > 0.0 && sbb > 0.0 ? sab / std::sqrt(saa * sbb) : 0.0;
  if (out.correlation < options.min_correlation)
    return out;
  out.pixel_a = centre;
  out.pixel_b = b_from_a.Map(centre + delta);
  out.success = true;
  return out;
}

} // namespace ptzmr
