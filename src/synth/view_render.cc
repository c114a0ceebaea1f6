#include "ptzmr/synth/view_render.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/equirect.h"
#include "ptzmr/geometry/rotation.h"
#include "ptzmr/util/error.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/core/utility.hpp>
#include <string>
#include <vector>

namespace ptzmr {
namespace {

// atan2 to ~1e-15 rad, several times faster than libm's on the sample path (it has no special
// cases: y, x finite, not both zero). The argument is reduced to a = min/max ∈ [0, 1], then by
// atan(a) = π/6 + atan((√3·a − 1)/(a + √3)) to |a| ≤ tan(π/12) ≈ 0.268, where the odd Taylor series
// to a²³ is below 1e-15 (0.268^25 / 25).
inline double FastAtan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const bool steep = ay > ax;
  double a = steep ? ax / ay : ay / ax;
  if (!(a == a))
    a = 0.0; // 0 / 0
  double base = 0.0;
  constexpr double kTan15 = 0.26794919243112270; // tan(π/12)
  constexpr double kSqrt3 = 1.7320508075688772;
  if (a > kTan15) {
    a = (kSqrt3 * a - 1.0) / (a + kSqrt3);
    base = kPi / 6.0;
  }
  const double a2 = a * a;
  // Horner form of 1 − a²/3 + a⁴/5 − … − a²²/23.
  double series = -1.0 / 23.0;
  series = 1.0 / 21.0 + a2 * series;
  series = -1.0 / 19.0 + a2 * series;
  series = 1.0 / 17.0 + a2 * series;
  series = -1.0 / 15.0 + a2 * series;
  series = 1.0 / 13.0 + a2 * series;
  series = -1.0 / 11.0 + a2 * series;
  series = 1.0 / 9.0 + a2 * series;
  series = -1.0 / 7.0 + a2 * series;
  series = 1.0 / 5.0 + a2 * series;
  series = -1.0 / 3.0 + a2 * series;
  series = 1.0 + a2 * series;
  double r = base + a * series;
  if (steep)
    r = 0.5 * kPi - r;
  if (x < 0.0)
    r = kPi - r;
  return y < 0.0 ? -r : r;
}

// The camera model of CONVENTIONS §1 and the mapping of §2 for one view, evaluated per sample.
// It repeats PixelToRayInMount + EquirectMapping::PixelFromRay without normalizing the ray (atan2 is
// scale-invariant), which is what makes per-sample evaluation cheap enough.
class SampleGeometry {
public:
  SampleGeometry(const PtzPose& pose, const CameraIntrinsics& intr, const cv::Size& pano)
      : mount_from_cam_(MountFromCam(pose.pan_rad, pose.tilt_rad)), inv_focal_(1.0 / pose.focal_px),
        cx_(intr.cx), cy_(intr.cy), distortion_(intr.distortion), distorted_(!intr.distortion.IsZero()),
        width_p_(pano.width), height_p_(pano.height) {}

  // Panorama (col, row) of view pixel (x, y); false where the distortion cannot be inverted.
  bool PanoramaPixel(double x, double y, double* col, double* row) const {
    Eigen::Vector2d n((x - cx_) * inv_focal_, (y - cy_) * inv_focal_);
    if (distorted_) {
      Eigen::Vector2d undistorted;
      if (!Undistort(distortion_, n, &undistorted))
        return false;
      n = undistorted;
    }
    const Eigen::Vector3d d = mount_from_cam_ * Eigen::Vector3d(n.x(), n.y(), 1.0);
    const double pan = FastAtan2(d.x(), d.z());
    const double tilt = FastAtan2(-d.y(), std::sqrt(d.x() * d.x() + d.z() * d.z()));
    *col = (pan / (2.0 * kPi) + 0.5) * width_p_ - 0.5;
    *row = (0.5 - tilt / kPi) * height_p_ - 0.5;
    return true;
  }

  // Sample positions of `count` sample rows starting at sample row y0 (s samples per pixel per axis).
  void FillRows(int sample_y0, int count, int samples_x, int s, float* map_x, float* map_y,
                std::size_t stride) const {
    const double inv_s = 1.0 / s;
    for (int r = 0; r < count; ++r) {
      const double y = (sample_y0 + r + 0.5) * inv_s - 0.5;
      float* mx = map_x + static_cast<std::size_t>(r) * stride;
      float* my = map_y + static_cast<std::size_t>(r) * stride;
      for (int c = 0; c < samples_x; ++c) {
        const double x = (c + 0.5) * inv_s - 0.5;
        double col = 0.0, row = 0.0;
        if (PanoramaPixel(x, y, &col, &row)) {
          mx[c] = static_cast<float>(col);
          my[c] = static_cast<float>(row);
        } else {
          mx[c] = my[c] = std::numeric_limits<float>::quiet_NaN();
        }
      }
    }
  }

private:
  Eigen::Matrix3d mount_from_cam_;
  double inv_focal_, cx_, cy_;
  LensDistortion distortion_;
  bool distorted_;
  double width_p_, height_p_;
};

void CheckPanorama(const cv::Mat& panorama) {
  Require(!panorama.empty(), "the panorama is empty");
  Require(panorama.cols == 2 * panorama.rows,
          "the panorama is " + std::to_string(panorama.cols) + "x" + std::to_string(panorama.rows) +
              ", an equirectangular panorama must be twice as wide as high");
  const int type = panorama.type();
  Require(type == CV_8UC1 || type == CV_8UC3 || type == CV_8UC4 || type == CV_32FC1 || type == CV_32FC3,
          "unsupported panorama pixel type (8-bit gray/BGR/BGRA or 32-bit float gray/BGR expected)");
}

void CheckView(const PtzPose& pose, const CameraIntrinsics& intr) {
  Require(intr.width > 0 && intr.height > 0, "the view size must be positive");
  Require(std::isfinite(intr.cx) && std::isfinite(intr.cy), "the principal point must be finite");
  Require(std::isfinite(pose.focal_px) && pose.focal_px > 0.0, "the focal length must be positive");
  Require(std::isfinite(pose.pan_rad) && std::isfinite(pose.tilt_rad), "pan and tilt must be finite");
}

// Bilinear lookup with the wrap of the sphere: columns modulo W; a row above the top (below the
// bottom) is the mirrored row on the other side of the pole, half a turn away in pan.
template <typename T, int C> class EquirectLookup {
public:
  explicit EquirectLookup(const cv::Mat& pano) : pano_(pano), w_(pano.cols), h_(pano.rows) {}

  void Add(float col, float row, float* acc) const {
    const float x0f = std::floor(col), y0f = std::floor(row);
    const float fx = col - x0f, fy = row - y0f;
    const int x0 = static_cast<int>(x0f), y0 = static_cast<int>(y0f);
    const float w00 = (1.0f - fx) * (1.0f - fy), w10 = fx * (1.0f - fy);
    const float w01 = (1.0f - fx) * fy, w11 = fx * fy;
    if (x0 >= 0 && y0 >= 0 && x0 < w_ - 1 && y0 < h_ - 1) { // the common case: no wrap
      const T* p0 = pano_.ptr<T>(y0) + static_cast<std::ptrdiff_t>(x0) * C;
      const T* p1 = pano_.ptr<T>(y0 + 1) + static_cast<std::ptrdiff_t>(x0) * C;
      for (int c = 0; c < C; ++c) {
        acc[c] += w00 * static_cast<float>(p0[c]) + w10 * static_cast<float>(p0[c + C]) +
                  w01 * static_cast<float>(p1[c]) + w11 * static_cast<float>(p1[c + C]);
      }
      return;
    }
    Accumulate(x0, y0, w00, acc);
    Accumulate(x0 + 1, y0, w10, acc);
    Accumulate(x0, y0 + 1, w01, acc);
    Accumulate(x0 + 1, y0 + 1, w11, acc);
  }

private:
  void Accumulate(int x, int y, float w, float* acc) const {
    if (y < 0) {
      y = -1 - y;
      x += w_ / 2;
    } else if (y >= h_) {
      y = 2 * h_ - 1 - y;
      x += w_ / 2;
    }
    y = std::clamp(y, 0, h_ - 1); // only for coordinates beyond a full pole crossing
    x %= w_;
    if (x < 0)
      x += w_;
    const T* p = pano_.ptr<T>(y) + static_cast<std::ptrdiff_t>(x) * C;
    for (int c = 0; c < C; ++c)
      acc[c] += w * static_cast<float>(p[c]);
  }

  const cv::Mat& pano_;
  int w_, h_;
};

// Samples output rows [y_begin, y_end) of a view: each row computes its s sample rows of maps (from
// the geometry, or copies them from precomputed maps) and averages each s × s block.
template <typename T, int C>
void SampleRows(const cv::Mat& pano, const SampleGeometry* geometry, const ViewMaps* maps, int s, int y_begin,
                int y_end, cv::Mat* out) {
  const EquirectLookup<T, C> lookup(pano);
  const int samples_x = out->cols * s;
  cv::Mat buf_x, buf_y; // this row's s sample rows when computed on the fly
  if (geometry) {
    buf_x.create(s, samples_x, CV_32FC1);
    buf_y.create(s, samples_x, CV_32FC1);
  }
  for (int y = y_begin; y < y_end; ++y) {
    const float* mx = nullptr;
    const float* my = nullptr;
    std::size_t stride = 0;
    if (geometry) {
      geometry->FillRows(y * s, s, samples_x, s, buf_x.ptr<float>(), buf_y.ptr<float>(), buf_x.step1());
      mx = buf_x.ptr<float>();
      my = buf_y.ptr<float>();
      stride = buf_x.step1();
    } else {
      mx = maps->map_x.ptr<float>(y * s);
      my = maps->map_y.ptr<float>(y * s);
      stride = maps->map_x.step1();
    }
    T* dst = out->ptr<T>(y);
    for (int x = 0; x < out->cols; ++x) {
      float acc[C] = {};
      int count = 0;
      for (int j = 0; j < s; ++j) {
        const float* rx = mx + static_cast<std::size_t>(j) * stride + static_cast<std::size_t>(x) * s;
        const float* ry = my + static_cast<std::size_t>(j) * stride + static_cast<std::size_t>(x) * s;
        for (int i = 0; i < s; ++i) {
          if (std::isnan(rx[i]) || std::isnan(ry[i]))
            continue;
          lookup.Add(rx[i], ry[i], acc);
          ++count;
        }
      }
      const float inv = count > 0 ? 1.0f / static_cast<float>(count) : 0.0f;
      for (int c = 0; c < C; ++c)
        dst[x * C + c] = cv::saturate_cast<T>(acc[c] * inv);
    }
  }
}

void Sample(const cv::Mat& pano, const SampleGeometry* geometry, const ViewMaps* maps, int s, cv::Mat* out) {
  const auto body = [&](const cv::Range& range) {
    switch (pano.type()) {
    case CV_8UC1:
      SampleRows<uchar, 1>(pano, geometry, maps, s, range.start, range.end, out);
      break;
    case CV_8UC3:
      SampleRows<uchar, 3>(pano, geometry, maps, s, range.start, range.end, out);
      break;
    case CV_8UC4:
      SampleRows<uchar, 4>(pano, geometry, maps, s, range.start, range.end, out);
      break;
    case CV_32FC1:
      SampleRows<float, 1>(pano, geometry, maps, s, range.start, range.end, out);
      break;
    case CV_32FC3:
      SampleRows<float, 3>(pano, geometry, maps, s, range.start, range.end, out);
      break;
    default:
      break;
    }
  };
  cv::parallel_for_(cv::Range(0, out->rows), body, std::max(1, out->rows / 8));
}

// RenderExposure's inner loop over output rows [y_begin, y_end).
template <typename T, int C>
void SampleExposureRows(const cv::Mat& pano, const SampleGeometry& first, const SampleGeometry& last,
                        const std::vector<float>& fraction, const std::vector<float>& col_shift, int s,
                        int y_begin, int y_end, cv::Mat* out) {
  const EquirectLookup<T, C> lookup(pano);
  const int samples_x = out->cols * s;
  const auto half_w = static_cast<float>(pano.cols / 2), full_w = static_cast<float>(pano.cols);
  cv::Mat ax(s, samples_x, CV_32FC1), ay(s, samples_x, CV_32FC1), bx(s, samples_x, CV_32FC1),
      by(s, samples_x, CV_32FC1);
  const std::size_t n = fraction.size();
  for (int y = y_begin; y < y_end; ++y) {
    first.FillRows(y * s, s, samples_x, s, ax.ptr<float>(), ay.ptr<float>(), ax.step1());
    last.FillRows(y * s, s, samples_x, s, bx.ptr<float>(), by.ptr<float>(), bx.step1());
    T* dst = out->ptr<T>(y);
    for (int x = 0; x < out->cols; ++x) {
      float acc[C] = {};
      int count = 0;
      for (int j = 0; j < s; ++j) {
        for (int i = 0; i < s; ++i) {
          const int c = x * s + i;
          const float col_a = ax.at<float>(j, c), row_a = ay.at<float>(j, c);
          const float col_b = bx.at<float>(j, c), row_b = by.at<float>(j, c);
          if (std::isnan(col_a) || std::isnan(col_b))
            continue;
          float dcol = col_b - col_a; // the short way round the seam
          if (dcol > half_w)
            dcol -= full_w;
          if (dcol < -half_w)
            dcol += full_w;
          const float drow = row_b - row_a;
          for (std::size_t k = 0; k < n; ++k) {
            lookup.Add(col_a + fraction[k] * dcol + col_shift[k], row_a + fraction[k] * drow, acc);
          }
          count += static_cast<int>(n);
        }
      }
      const float inv = count > 0 ? 1.0f / static_cast<float>(count) : 0.0f;
      for (int c = 0; c < C; ++c)
        dst[x * C + c] = cv::saturate_cast<T>(acc[c] * inv);
    }
  }
}

} // namespace

void ViewRenderOptions::Check() const {
  Require(supersample >= 0 && supersample <= 32, "supersample must be 0 (automatic) or 1..32");
  Require(max_supersample >= 1 && max_supersample <= 32, "max_supersample must be 1..32");
}

int AutomaticSupersample(const PtzPose& pose, const CameraIntrinsics& intr, const cv::Size& panorama_size,
                         int max_supersample) {
  CheckView(pose, intr);
  // The angle one pixel spans, on a 9 × 9 grid of the image (the centre is the widest without
  // distortion; barrel distortion widens the corners).
  double widest_rad = 0.0;
  constexpr int kGrid = 9;
  for (int j = 0; j < kGrid; ++j) {
    for (int i = 0; i < kGrid; ++i) {
      const double x = (intr.width - 1) * i / static_cast<double>(kGrid - 1);
      const double y = (intr.height - 1) * j / static_cast<double>(kGrid - 1);
      const Eigen::Vector3d l = PixelToRayInMount({x - 0.5, y}, pose, intr);
      const Eigen::Vector3d r = PixelToRayInMount({x + 0.5, y}, pose, intr);
      const Eigen::Vector3d u = PixelToRayInMount({x, y - 0.5}, pose, intr);
      const Eigen::Vector3d d = PixelToRayInMount({x, y + 0.5}, pose, intr);
      if (l.isZero() || r.isZero() || u.isZero() || d.isZero())
        continue;
      widest_rad = std::max({widest_rad, AngleBetween(l, r), AngleBetween(u, d)});
    }
  }
  const double ratio =
      EquirectMapping(panorama_size.width, panorama_size.height).PixelsPerRadian() * widest_rad;
  const int s = static_cast<int>(std::ceil(ratio / 1.1));
  return std::clamp(s, 1, max_supersample);
}

ViewMaps ComputeViewMaps(const PtzPose& pose, const CameraIntrinsics& intr, const cv::Size& panorama_size,
                         int supersample) {
  CheckView(pose, intr);
  Require(supersample >= 1 && supersample <= 32, "supersample must be 1..32");
  Require(panorama_size.width > 0 && panorama_size.height > 0, "the panorama size must be positive");
  ViewMaps maps;
  maps.supersample = supersample;
  const int samples_x = intr.width * supersample, samples_y = intr.height * supersample;
  maps.map_x.create(samples_y, samples_x, CV_32FC1);
  maps.map_y.create(samples_y, samples_x, CV_32FC1);
  const SampleGeometry geometry(pose, intr, panorama_size);
  cv::parallel_for_(cv::Range(0, samples_y), [&](const cv::Range& range) {
    geometry.FillRows(range.start, range.end - range.start, samples_x, supersample,
                      maps.map_x.ptr<float>(range.start), maps.map_y.ptr<float>(range.start),
                      maps.map_x.step1());
  });
  return maps;
}

cv::Mat SampleEquirect(const cv::Mat& panorama, const ViewMaps& maps) {
  CheckPanorama(panorama);
  const int s = maps.supersample;
  Require(s >= 1 && !maps.map_x.empty() && maps.map_x.type() == CV_32FC1 && maps.map_y.type() == CV_32FC1 &&
              maps.map_x.size() == maps.map_y.size() && maps.map_x.cols % s == 0 && maps.map_x.rows % s == 0,
          "bad view maps");
  cv::Mat out(maps.map_x.rows / s, maps.map_x.cols / s, panorama.type());
  Sample(panorama, nullptr, &maps, s, &out);
  return out;
}

cv::Mat RenderView(const cv::Mat& panorama, const PtzPose& pose, const CameraIntrinsics& intr,
                   const ViewRenderOptions& options) {
  options.Check();
  CheckPanorama(panorama);
  CheckView(pose, intr);
  const int s = options.supersample > 0
                    ? options.supersample
                    : AutomaticSupersample(pose, intr, panorama.size(), options.max_supersample);
  cv::Mat out(intr.height, intr.width, panorama.type());
  const SampleGeometry geometry(pose, intr, panorama.size());
  Sample(panorama, &geometry, nullptr, s, &out);
  return out;
}

cv::Mat RenderExposure(const cv::Mat& panorama, const std::vector<PtzPose>& poses,
                       const CameraIntrinsics& intr, const ViewRenderOptions& options) {
  Require(!poses.empty(), "an exposure needs at least one pose");
  if (poses.size() == 1)
    return RenderView(panorama, poses.front(), intr, options);
  options.Check();
  CheckPanorama(panorama);
  for (const PtzPose& p : poses)
    CheckView(p, intr);
  const PtzPose& mid = poses[poses.size() / 2];
  const int s = options.supersample > 0
                    ? options.supersample
                    : AutomaticSupersample(mid, intr, panorama.size(), options.max_supersample);
  // Positions at pan 0 for the first and last sub-frame; each sub-frame adds its own pan as a shift.
  const PtzPose a{0.0, poses.front().tilt_rad, poses.front().focal_px};
  const PtzPose b{0.0, poses.back().tilt_rad, poses.back().focal_px};
  const SampleGeometry first(a, intr, panorama.size()), last(b, intr, panorama.size());
  // Each sub-frame's place between the first and last: the least-squares fraction of the tilt change
  // (in pixels, × f) and the zoom change (ln f, × the half diagonal), so the interpolation follows the
  // pose even when the motion is not uniform in time.
  const double half_diagonal = 0.5 * std::hypot(intr.width, intr.height);
  const double dt_px = (b.tilt_rad - a.tilt_rad) * mid.focal_px;
  const double dz_px = std::log(b.focal_px / a.focal_px) * half_diagonal;
  const double norm2 = dt_px * dt_px + dz_px * dz_px;
  std::vector<float> fraction, col_shift;
  const double cols_per_rad = panorama.cols / (2.0 * kPi);
  for (std::size_t k = 0; k < poses.size(); ++k) {
    double u = static_cast<double>(k) / static_cast<double>(poses.size() - 1);
    if (norm2 > 1e-18) {
      const double kt = (poses[k].tilt_rad - a.tilt_rad) * mid.focal_px;
      const double kz = std::log(poses[k].focal_px / a.focal_px) * half_diagonal;
      u = (kt * dt_px + kz * dz_px) / norm2;
    }
    fraction.push_back(static_cast<float>(u));
    col_shift.push_back(static_cast<float>(WrapRad(poses[k].pan_rad) * cols_per_rad));
  }
  cv::Mat out(intr.height, intr.width, panorama.type());
  cv::parallel_for_(
      cv::Range(0, out.rows),
      [&](const cv::Range& r) {
        switch (panorama.type()) {
        case CV_8UC1:
          SampleExposureRows<uchar, 1>(panorama, first, last, fraction, col_shift, s, r.start, r.end, &out);
          break;
        case CV_8UC3:
          SampleExposureRows<uchar, 3>(panorama, first, last, fraction, col_shift, s, r.start, r.end, &out);
          break;
        case CV_8UC4:
          SampleExposureRows<uchar, 4>(panorama, first, last, fraction, col_shift, s, r.start, r.end, &out);
          break;
        case CV_32FC1:
          SampleExposureRows<float, 1>(panorama, first, last, fraction, col_shift, s, r.start, r.end, &out);
          break;
        case CV_32FC3:
          SampleExposureRows<float, 3>(panorama, first, last, fraction, col_shift, s, r.start, r.end, &out);
          break;
        default:
          break;
        }
      },
      std::max(1, out.rows / 8));
  return out;
}

cv::Vec4d SampleEquirectPixel(const cv::Mat& panorama, double col, double row) {
  CheckPanorama(panorama);
  float acc[4] = {};
  const float c = static_cast<float>(col), r = static_cast<float>(row);
  switch (panorama.type()) {
  case CV_8UC1:
    EquirectLookup<uchar, 1>(panorama).Add(c, r, acc);
    break;
  case CV_8UC3:
    EquirectLookup<uchar, 3>(panorama).Add(c, r, acc);
    break;
  case CV_8UC4:
    EquirectLookup<uchar, 4>(panorama).Add(c, r, acc);
    break;
  case CV_32FC1:
    EquirectLookup<float, 1>(panorama).Add(c, r, acc);
    break;
  case CV_32FC3:
    EquirectLookup<float, 3>(panorama).Add(c, r, acc);
    break;
  default:
    break;
  }
  return {acc[0], acc[1], acc[2], acc[3]};
}

} // namespace ptzmr
