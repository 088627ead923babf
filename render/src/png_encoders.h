#pragma once
// stb_image_write compiled twice (each copy static to its file): once with stb's own deflate,
// once with zlib's through the STBIW_ZLIB_COMPRESS hook. stb keeps its PNG settings in
// globals, so each copy serialises changes of settings (equal settings encode in parallel).
#include <cstdint>
#include <vector>

namespace formations::render::detail {

/// PNG bytes of `pixels` (w×h, `channels` bytes each, rows top to bottom) with stb's deflate at
/// stb quality `level` and PNG filter `filter` (-1: stb picks per row).
std::vector<std::uint8_t> encodePngStb(const std::uint8_t* pixels, int w, int h, int channels, int level, int filter);
/// The same with zlib's deflate at zlib level `level` (0–9).
std::vector<std::uint8_t> encodePngZlib(const std::uint8_t* pixels, int w, int h, int channels, int level, int filter);

}  // namespace formations::render::detail
