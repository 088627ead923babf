#pragma once
// A TrueType font rasterised (stb_truetype, 2×2 oversampled) into one 8-bit atlas at a few pixel
// sizes, and the layout of UTF-8 text into textured quads.
#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

namespace formations::render::detail {

class FontAtlas {
 public:
  /// One glyph rectangle: screen pixels (y down) and atlas texture coordinates.
  struct Quad {
    float x0, y0, x1, y1, s0, t0, s1, t1;
  };

  /// Loads `path` and bakes the printable ASCII range plus a few symbols at each of
  /// `pixelSizes`; throws RenderError naming the file if it is missing or not a TrueType font.
  FontAtlas(const std::string& path, const std::vector<float>& pixelSizes);
  ~FontAtlas();
  FontAtlas(const FontAtlas&) = delete;
  FontAtlas& operator=(const FontAtlas&) = delete;

  /// Appends the quads of `text` drawn with size `size` from pen position (x, baseline y);
  /// returns the pen x after the text.
  float layout(int size, std::string_view text, float x, float y, std::vector<Quad>* out) const;
  /// Width of `text` in pixels at size `size`.
  float measure(int size, std::string_view text) const { return layout(size, text, 0.0f, 0.0f, nullptr); }
  /// Ascent above the baseline, pixels (positive).
  float ascent(int size) const;
  /// Descent below the baseline, pixels (positive).
  float descent(int size) const;

  int width() const { return width_; }
  int height() const { return height_; }
  const std::vector<std::uint8_t>& pixels() const { return pixels_; }
  /// Texture coordinates of an opaque texel, for solid shapes drawn with the same shader.
  float whiteS() const { return whiteS_; }
  float whiteT() const { return whiteT_; }

 private:
  struct State;
  std::unique_ptr<State> state_;
  int width_ = 0, height_ = 0;
  std::vector<std::uint8_t> pixels_;
  float whiteS_ = 0.0f, whiteT_ = 0.0f;
};

}  // namespace formations::render::detail
