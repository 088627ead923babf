#pragma once
// CPU-side builders of the per-frame vertex streams: ground overlays (world metres) and the
// HUD (framebuffer pixels).
#include <formations/render/scene.h>

#include "font_atlas.h"

#include <cstdint>
#include <string_view>
#include <vector>

namespace formations::render::detail {

/// A colour with opacity, each in [0, 1].
struct Rgba {
  float r, g, b, a;
};

inline Rgba withAlpha(const Rgb& c, float a) { return {c.r, c.g, c.b, a}; }

/// Indexed triangles on the ground plane: x, y, z, r, g, b, a, t, k per vertex (drawn in order,
/// blended). Edges are anti-aliased analytically: every shape fades to transparent over one pixel
/// (setFeather()), so it needs no multisampling. Lines and rings are one quad per segment whose
/// fragment opacity is scaled by clamp(k − |t|, 0, 1), t interpolated across the band (±k at its
/// outer edges, |t| = k − 1 where the fade starts): the same profile as separate fade strips,
/// with a third of the triangles (llvmpipe's cost grows with triangles × 4×4 blocks touched).
class OverlayBuilder {
 public:
  static constexpr int kFloatsPerVertex = 9;

  void clear() {
    v_.clear();
    i_.clear();
  }
  /// The width of the fade at shape edges, m (one pixel).
  void setFeather(double metres) { feather_ = metres; }
  const std::vector<float>& vertices() const { return v_; }
  const std::vector<std::uint32_t>& indices() const { return i_; }
  int indexCount() const { return static_cast<int>(i_.size()); }

  /// A line of half width `halfWidth` (m) through `points` with mitred joins; opacity goes from
  /// `alphaStart` at the first point to `alphaEnd` at the last. `closed` joins last to first.
  void ribbon(const std::vector<Point2>& points, double halfWidth, const Rgb& colour, float alphaStart,
              float alphaEnd, bool closed = false);
  /// A dashed line: dashes of `dash` m separated by `gap` m.
  void dashed(const std::vector<Point2>& points, double halfWidth, const Rgba& colour, double dash, double gap);
  /// A filled disc of radius `radius` (m), colour `centre` fading to `edge`.
  void disc(double cx, double cy, double radius, const Rgba& centre, const Rgba& edge);
  /// A ring of radius `radius` and half width `halfWidth`, m.
  void ring(double cx, double cy, double radius, double halfWidth, const Rgba& colour);

 private:
  std::uint32_t vertex(double x, double y, const Rgba& c, float t = 0.0f, float k = 1.0f);
  void triangle(std::uint32_t a, std::uint32_t b, std::uint32_t c) { i_.insert(i_.end(), {a, b, c}); }
  void quad(std::uint32_t a, std::uint32_t b, std::uint32_t c, std::uint32_t d) {
    triangle(a, b, c);
    triangle(a, c, d);
  }
  std::vector<float> v_;
  std::vector<std::uint32_t> i_;
  double feather_ = 0.0;
};

/// `points` without non-finite ones, simplified (Douglas–Peucker) so that the polyline moves
/// by at most `tolerance` m; the first and last points are kept.
std::vector<Point2> decimate(const std::vector<Point2>& points, double tolerance);

/// The convex hull of `points` into `hull`, counter-clockwise (y up), starting at the lowest-x
/// point, without collinear points; fewer than 3 points when the input spans no area.
void convexHull(std::vector<Point2>& points, std::vector<Point2>& hull);

/// An axis-aligned pixel box [x0, x1) × [y0, y1).
struct PixelBox {
  int x0, y0, x1, y1;
};

/// Boxes that cover exactly the union of `boxes` (empty ones ignored) and do not overlap, so
/// that drawing them touches each pixel once: horizontal bands between consecutive box edges,
/// the overlapping spans of each band merged, and a band's span that continues the one above it
/// extended instead of repeated.
std::vector<PixelBox> disjointBoxes(const std::vector<PixelBox>& boxes);

/// Pixel-space quads for the HUD: x, y, u, v, r, g, b, a per vertex (y down).
class HudBuilder {
 public:
  static constexpr int kFloatsPerVertex = 8;

  explicit HudBuilder(const FontAtlas& font) : font_(font) {}
  void clear() { v_.clear(); }
  const std::vector<float>& vertices() const { return v_; }
  int vertexCount() const { return static_cast<int>(v_.size() / kFloatsPerVertex); }

  /// A solid axis-aligned rectangle.
  void rect(float x0, float y0, float x1, float y1, const Rgba& colour);
  /// A solid rectangle with rounded corners of radius `radius` pixels, edges faded over one pixel.
  void roundedRect(float x0, float y0, float x1, float y1, float radius, const Rgba& colour);
  /// `text` with font size index `size`, pen at (x, baseline y); returns the pen x after it.
  float text(int size, std::string_view text, float x, float y, const Rgba& colour);

 private:
  void vertex(float x, float y, float u, float v, const Rgba& c);
  const FontAtlas& font_;
  std::vector<float> v_;
  std::vector<FontAtlas::Quad> quads_;
};

}  // namespace formations::render::detail
