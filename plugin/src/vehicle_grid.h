#pragma once
/// @file A uniform grid over axis-aligned boxes in the plane, rebuilt in one pass: the spatial
/// index of FormationAction's residency mode and of its queries over every vehicle.
#include <formations/bullet/precision.h>

#include <cstddef>
#include <cstdint>
#include <vector>

namespace formations::bullet {
inline namespace FORMATIONS_BULLET_PRECISION_NAMESPACE {
namespace detail {

/// An axis-aligned box in the world's x–y plane, m.
struct Box2 {
  double minX = 0.0, minY = 0.0, maxX = 0.0, maxY = 0.0;
};

/// Largest of the gaps between two boxes along x and along y, m (<= 0: they overlap). Two boxes
/// closer than g along both axes have a gap below g.
inline double gapOf(const Box2& a, const Box2& b) noexcept {
  const double gx = a.minX > b.maxX ? a.minX - b.maxX : b.minX - a.maxX;
  const double gy = a.minY > b.maxY ? a.minY - b.maxY : b.minY - a.maxY;
  return gx > gy ? gx : gy;
}

/// Boxes bucketed by the cell of their centre: square cells of a given size, hashed into a
/// table of a power of two buckets (cells far apart may share one, so callers test the boxes).
/// A box no larger than a cell along either axis then overlaps only boxes whose centres are in
/// the 3 × 3 cells around its own.
class VehicleGrid {
 public:
  /// Buckets `boxes` (indices 0..size−1) into cells of `cell` m (> 0). Allocates only when the
  /// number of boxes grows.
  void build(const std::vector<Box2>& boxes, double cell);
  /// Calls f(i) for every box i whose centre lies in a cell that [x0, x1] × [y0, y1] widened by
  /// half a cell overlaps: a superset of the boxes no larger than a cell that overlap it. An
  /// index can come more than once (cells sharing a bucket).
  template <class F>
  void forEachCandidate(double x0, double y0, double x1, double y1, F&& f) const {
    if (starts_.empty()) return;
    const std::int64_t cx0 = cellOf(x0 - 0.5 * cell_), cx1 = cellOf(x1 + 0.5 * cell_);
    const std::int64_t cy0 = cellOf(y0 - 0.5 * cell_), cy1 = cellOf(y1 + 0.5 * cell_);
    // A query wider than the table would visit buckets more than once: walk every box instead.
    if ((cx1 - cx0 + 1) * (cy1 - cy0 + 1) > static_cast<std::int64_t>(starts_.size())) {
      for (std::size_t i = 0; i < order_.size(); ++i) f(order_[i]);
      return;
    }
    for (std::int64_t cy = cy0; cy <= cy1; ++cy)
      for (std::int64_t cx = cx0; cx <= cx1; ++cx) {
        const std::size_t b = bucketOf(cx, cy);
        for (std::uint32_t k = starts_[b]; k < starts_[b + 1]; ++k) f(order_[k]);
      }
  }
  /// Calls f(i, j) for pairs of boxes whose centres are in the same or in neighbouring cells
  /// (each such pair once, and no others): with boxes no larger than a cell less `margin`, every
  /// pair whose gap is below `margin` among them.
  template <class F>
  void forEachNeighbourPair(F&& f) const {
    // The cell itself and half of its eight neighbours: each neighbouring pair seen from one side.
    constexpr std::int64_t kForward[4][2] = {{1, -1}, {1, 0}, {1, 1}, {0, 1}};
    for (std::size_t i = 0; i < order_.size(); ++i) {
      const std::int64_t cx = cellX_[i], cy = cellY_[i];
      const std::size_t own = bucket_[i];
      for (std::uint32_t k = starts_[own]; k < starts_[own + 1]; ++k) {
        const std::uint32_t j = order_[k];
        if (j > i && cellX_[j] == cx && cellY_[j] == cy) f(static_cast<std::uint32_t>(i), j);
      }
      for (const auto& d : kForward) {
        const std::int64_t nx = cx + d[0], ny = cy + d[1];
        const std::size_t b = bucketOf(nx, ny);
        for (std::uint32_t k = starts_[b]; k < starts_[b + 1]; ++k) {
          const std::uint32_t j = order_[k];
          if (cellX_[j] == nx && cellY_[j] == ny) f(static_cast<std::uint32_t>(i), j);
        }
      }
    }
  }
  /// Cell edge of the last build, m.
  double cell() const noexcept { return cell_; }
  /// Number of boxes of the last build.
  std::size_t size() const noexcept { return order_.size(); }

 private:
  std::int64_t cellOf(double v) const noexcept;
  std::size_t bucketOf(std::int64_t cx, std::int64_t cy) const noexcept;

  double cell_ = 1.0;
  double inv_ = 1.0;
  std::size_t mask_ = 0;
  std::vector<std::uint32_t> starts_;  // bucket b holds order_[starts_[b] .. starts_[b + 1])
  std::vector<std::uint32_t> order_;   // box indices sorted by bucket
  std::vector<std::uint32_t> bucket_;  // per box: its bucket
  std::vector<std::uint32_t> cursor_;  // build's fill position per bucket
  std::vector<std::int64_t> cellX_, cellY_;  // per box: the cell of its centre
};

}  // namespace detail
}  // namespace FORMATIONS_BULLET_PRECISION_NAMESPACE
}  // namespace formations::bullet
