#include "vehicle_grid.h"

#include <cassert>
#include <cmath>
#include <limits>

namespace formations::bullet {
inline namespace FORMATIONS_BULLET_PRECISION_NAMESPACE {
namespace detail {

std::int64_t VehicleGrid::cellOf(double v) const noexcept {
  // Clamped so that a far-off (or non-finite) coordinate still names a cell.
  const double c = std::floor(v * inv_);
  constexpr double kLimit = 4.0e18;
  if (!(c > -kLimit)) return -static_cast<std::int64_t>(kLimit);
  if (!(c < kLimit)) return static_cast<std::int64_t>(kLimit);
  return static_cast<std::int64_t>(c);
}

std::size_t VehicleGrid::bucketOf(std::int64_t cx, std::int64_t cy) const noexcept {
  // Two large odd multipliers mix the cell coordinates (as in Teschner et al.'s spatial hash).
  const std::uint64_t h = static_cast<std::uint64_t>(cx) * 0x9E3779B97F4A7C15ull ^
                          static_cast<std::uint64_t>(cy) * 0xC2B2AE3D27D4EB4Full;
  return static_cast<std::size_t>((h ^ (h >> 29)) & mask_);
}

void VehicleGrid::build(const std::vector<Box2>& boxes, double cell) {
  assert(cell > 0.0 && boxes.size() < std::numeric_limits<std::uint32_t>::max());
  cell_ = cell;
  inv_ = 1.0 / cell;
  std::size_t buckets = 16;
  while (buckets < 2 * boxes.size()) buckets *= 2;
  mask_ = buckets - 1;
  starts_.assign(buckets + 1, 0);
  bucket_.resize(boxes.size());
  order_.resize(boxes.size());
  cellX_.resize(boxes.size());
  cellY_.resize(boxes.size());
  // Counting sort by bucket.
  for (std::size_t i = 0; i < boxes.size(); ++i) {
    const Box2& b = boxes[i];
    cellX_[i] = cellOf(0.5 * (b.minX + b.maxX));
    cellY_[i] = cellOf(0.5 * (b.minY + b.maxY));
    const std::size_t k = bucketOf(cellX_[i], cellY_[i]);
    bucket_[i] = static_cast<std::uint32_t>(k);
    ++starts_[k + 1];
  }
  for (std::size_t k = 0; k < buckets; ++k) starts_[k + 1] += starts_[k];
  // Each bucket lists its boxes in increasing index.
  cursor_.assign(starts_.begin(), starts_.end() - 1);
  for (std::size_t i = 0; i < boxes.size(); ++i) order_[cursor_[bucket_[i]]++] = static_cast<std::uint32_t>(i);
}

}  // namespace detail
}  // namespace FORMATIONS_BULLET_PRECISION_NAMESPACE
}  // namespace formations::bullet
