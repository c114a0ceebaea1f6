// Iso-latitude cells on the unit sphere, the spatial index of the key-ray map.
//
// num_bands = ceil(π / cell_size) tilt bands of equal height h = π / num_bands, band 0 at the north
// pole (tilt +90°). Band b holds max(1, ceil(2π cos(t_b) / h)) pan cells, t_b its tilt nearest the
// equator, so cells are at most h wide in pan and nearly square; the polar bands hold a handful of
// cells. Cells are numbered band by band, pan from −π to π within a band: a band is a contiguous
// range of cell ids, and so is any pan interval of a band that does not cross ±π.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <utility>
#include <vector>

namespace ptzmr {

class SphereGrid {
public:
  // Smallest and largest cell size accepted (the smallest keeps the table at ~4 million cells).
  static constexpr double kMinCellSizeRad = 0.1 * 3.14159265358979323846 / 180.0;
  static constexpr double kMaxCellSizeRad = 3.14159265358979323846 / 2.0;

  SphereGrid() = default;
  // Throws Error unless cell_size_rad ∈ [kMinCellSizeRad, kMaxCellSizeRad].
  explicit SphereGrid(double cell_size_rad);

  double cell_size_rad() const { return cell_size_rad_; }
  int num_cells() const { return first_cell_.empty() ? 0 : first_cell_.back(); }
  int num_bands() const { return num_bands_; }

  // Cell of a direction (any non-zero length).
  int CellOf(const Eigen::Vector3d& ray) const;

  // Appends to *ranges cell-id ranges [first, last) that together contain every cell holding a
  // direction within radius_rad of axis (conservative: possibly more). Handles the poles (a pole
  // inside the cone takes whole bands) and the pan wrap (an interval across ±π becomes two ranges).
  void ConeCells(const Eigen::Vector3d& axis, double radius_rad,
                 std::vector<std::pair<int, int>>* ranges) const;

private:
  double cell_size_rad_ = 0.0;
  int num_bands_ = 0;
  double band_height_rad_ = 0.0;
  std::vector<int> cells_in_band_;
  std::vector<int> first_cell_; // per band, and the total at the end
};

// Items (directions) sorted by cell: order[k] is the item at sorted position k (stable within a
// cell); the items of cell c are order[cell_start[c] .. cell_start[c + 1]).
struct CellBuckets {
  std::vector<std::uint32_t> order;
  std::vector<std::uint32_t> cell_start; // num_cells + 1 entries
};
CellBuckets BucketByCell(const SphereGrid& grid, const std::vector<int>& cell_of_item);

} // namespace ptzmr
