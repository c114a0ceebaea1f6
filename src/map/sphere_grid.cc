#include "ptzmr/map/sphere_grid.h"

#include "ptzmr/geometry/angles.h"
#include "ptzmr/geometry/camera.h"
#include "ptzmr/util/error.h"

#include <algorithm>
#include <cmath>
#include <string>

namespace ptzmr {
namespace {

// Slack added to cone radii and pan half-widths against rounding (far below any cell).
constexpr double kSlackRad = 1e-9;

} // namespace

SphereGrid::SphereGrid(double cell_size_rad) {
  Require(std::isfinite(cell_size_rad) && cell_size_rad >= kMinCellSizeRad * (1.0 - 1e-12) &&
              cell_size_rad <= kMaxCellSizeRad * (1.0 + 1e-12),
          "key-ray index: cell size " + std::to_string(RadToDeg(cell_size_rad)) + "° is outside [0.1°, 90°]");
  cell_size_rad_ = cell_size_rad;
  num_bands_ = std::max(1, static_cast<int>(std::ceil(kPi / cell_size_rad - 1e-9)));
  band_height_rad_ = kPi / num_bands_;
  cells_in_band_.resize(static_cast<std::size_t>(num_bands_));
  first_cell_.resize(static_cast<std::size_t>(num_bands_) + 1);
  first_cell_[0] = 0;
  for (int b = 0; b < num_bands_; ++b) {
    const double top = kPi / 2.0 - b * band_height_rad_;
    const double bottom = top - band_height_rad_;
    const double nearest_equator =
        (bottom <= 0.0 && top >= 0.0) ? 0.0 : std::min(std::abs(top), std::abs(bottom));
    const int cells = std::max(
        1, static_cast<int>(std::ceil(2.0 * kPi * std::cos(nearest_equator) / band_height_rad_ - 1e-9)));
    cells_in_band_[static_cast<std::size_t>(b)] = cells;
    first_cell_[static_cast<std::size_t>(b) + 1] = first_cell_[static_cast<std::size_t>(b)] + cells;
  }
}

int SphereGrid::CellOf(const Eigen::Vector3d& ray) const {
  const RayAngles a = RayAnglesFromDirection(ray);
  const int band = std::clamp(static_cast<int>(std::floor((kPi / 2.0 - a.tilt_rad) / band_height_rad_)), 0,
                              num_bands_ - 1);
  const int cells = cells_in_band_[static_cast<std::size_t>(band)];
  const int k =
      std::clamp(static_cast<int>(std::floor((a.pan_rad + kPi) / (2.0 * kPi) * cells)), 0, cells - 1);
  return first_cell_[static_cast<std::size_t>(band)] + k;
}

void SphereGrid::ConeCells(const Eigen::Vector3d& axis, double radius_rad,
                           std::vector<std::pair<int, int>>* ranges) const {
  if (num_bands_ == 0)
    return;
  const double alpha = radius_rad + kSlackRad;
  if (alpha >= kPi / 2.0) { // big cones: whole bands over the tilt range (simple and conservative)
    if (alpha >= kPi) {
      ranges->emplace_back(0, num_cells());
      return;
    }
  }
  const RayAngles c = RayAnglesFromDirection(axis);
  const double t_high = std::min(kPi / 2.0, c.tilt_rad + alpha);
  const double t_low = std::max(-kPi / 2.0, c.tilt_rad - alpha);
  const int band_first =
      std::clamp(static_cast<int>(std::floor((kPi / 2.0 - t_high) / band_height_rad_)), 0, num_bands_ - 1);
  const int band_last =
      std::clamp(static_cast<int>(std::floor((kPi / 2.0 - t_low) / band_height_rad_)), 0, num_bands_ - 1);
  const double cos_alpha = std::cos(alpha);
  const double sin_tc = std::sin(c.tilt_rad);
  const double cos_tc = std::cos(c.tilt_rad);
  // A point at tilt t is within alpha of the axis at pan offsets |Δp| ≤ acos(q(t)) with
  // q(t) = (cos α − sin t_c sin t) / (cos t_c cos t); q has its minimum at sin t* = sin t_c / cos α.
  auto q = [&](double t) { return (cos_alpha - sin_tc * std::sin(t)) / (cos_tc * std::cos(t)); };
  const bool big = alpha >= kPi / 2.0 || cos_tc < 1e-12;
  for (int b = band_first; b <= band_last; ++b) {
    const int first = first_cell_[static_cast<std::size_t>(b)];
    const int cells = cells_in_band_[static_cast<std::size_t>(b)];
    const double top = kPi / 2.0 - b * band_height_rad_;
    const double t1 = std::min(top, t_high);
    const double t0 = std::max(top - band_height_rad_, t_low);
    bool full = big || cells == 1 || t1 >= kPi / 2.0 - 1e-12 || t0 <= -kPi / 2.0 + 1e-12;
    double half_width = 0.0;
    if (!full) {
      double q_min = std::min(q(t0), q(t1));
      const double s = sin_tc / cos_alpha;
      if (std::abs(s) <= 1.0) {
        const double t_star = std::asin(s);
        if (t_star > t0 && t_star < t1)
          q_min = std::min(q_min, q(t_star));
      }
      if (q_min <= -1.0) {
        full = true;
      } else {
        half_width = std::acos(std::min(1.0, q_min)) + kSlackRad;
      }
    }
    if (!full) {
      const double cell_width = 2.0 * kPi / cells;
      const long k0 = static_cast<long>(std::floor((c.pan_rad - half_width + kPi) / cell_width));
      const long k1 = static_cast<long>(std::floor((c.pan_rad + half_width + kPi) / cell_width));
      if (k1 - k0 + 1 >= cells) {
        full = true;
      } else {
        const long n = cells;
        const int a = static_cast<int>(((k0 % n) + n) % n);
        const int e = static_cast<int>(((k1 % n) + n) % n);
        if (a <= e) {
          ranges->emplace_back(first + a, first + e + 1);
        } else { // across pan ±π
          ranges->emplace_back(first + a, first + cells);
          ranges->emplace_back(first, first + e + 1);
        }
      }
    }
    if (full)
      ranges->emplace_back(first, first + cells);
  }
}

CellBuckets BucketByCell(const SphereGrid& grid, const std::vector<int>& cell_of_item) {
  CellBuckets buckets;
  const std::size_t cells = static_cast<std::size_t>(grid.num_cells());
  buckets.cell_start.assign(cells + 1, 0);
  for (int c : cell_of_item)
    ++buckets.cell_start[static_cast<std::size_t>(c) + 1];
  for (std::size_t c = 0; c < cells; ++c)
    buckets.cell_start[c + 1] += buckets.cell_start[c];
  // Counting sort: stable.
  std::vector<std::uint32_t> next(buckets.cell_start.begin(), buckets.cell_start.end() - 1);
  buckets.order.resize(cell_of_item.size());
  for (std::size_t i = 0; i < cell_of_item.size(); ++i) {
    buckets.order[next[static_cast<std::size_t>(cell_of_item[i])]++] = static_cast<std::uint32_t>(i);
  }
  return buckets;
}

} // namespace ptzmr
