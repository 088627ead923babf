#pragma once
/// @file
/// An 8-bit RGBA image in memory.
#include <cstddef>
#include <cstdint>
#include <vector>

namespace formations::render {

/// An 8-bit RGBA image, rows stored top to bottom, pixels left to right (4 bytes each).
struct Image {
  int width = 0;                    ///< pixels
  int height = 0;                   ///< pixels
  std::vector<std::uint8_t> rgba;   ///< width·height·4 bytes, row 0 is the top row

  /// Resizes to `w`×`h` pixels, keeping the allocation when it is large enough.
  void resize(int w, int h) {
    width = w;
    height = h;
    rgba.resize(static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * 4u);
  }
  /// The 4 bytes (R, G, B, A) of pixel column `x`, row `y` (0, 0 is the top-left pixel).
  const std::uint8_t* pixel(int x, int y) const {
    return rgba.data() + (static_cast<std::size_t>(y) * static_cast<std::size_t>(width) +
                          static_cast<std::size_t>(x)) * 4u;
  }
  /// Bytes per row.
  std::size_t stride() const { return static_cast<std::size_t>(width) * 4u; }
};

}  // namespace formations::render
