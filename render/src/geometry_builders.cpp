#include "geometry_builders.h"

#include "math3d.h"

#include <algorithm>
#include <cmath>

namespace formations::render::detail {
namespace {

constexpr int kCircleSegments = 40;

Point2 direction(const Point2& a, const Point2& b) {
  const double dx = b.x - a.x, dy = b.y - a.y, n = std::hypot(dx, dy);
  return n > 0.0 ? Point2{dx / n, dy / n} : Point2{1.0, 0.0};
}

}  // namespace

std::vector<Point2> decimate(const std::vector<Point2>& points, double tolerance) {
  std::vector<Point2> in;
  in.reserve(points.size());
  for (const Point2& p : points) {
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
    if (!in.empty() && std::hypot(p.x - in.back().x, p.y - in.back().y) < 0.25 * tolerance) continue;
    in.push_back(p);
  }
  if (in.size() < 3) return in;
  // Douglas–Peucker: keep the points farther than `tolerance` from the chord of their span.
  std::vector<char> keep(in.size(), 0);
  keep.front() = keep.back() = 1;
  std::vector<std::pair<std::size_t, std::size_t>> spans{{0, in.size() - 1}};
  while (!spans.empty()) {
    const auto [a, b] = spans.back();
    spans.pop_back();
    const double dx = in[b].x - in[a].x, dy = in[b].y - in[a].y, len = std::hypot(dx, dy);
    double worst = -1.0;
    std::size_t at = a;
    for (std::size_t i = a + 1; i < b; ++i) {
      const double ex = in[i].x - in[a].x, ey = in[i].y - in[a].y;
      const double d = len > 0.0 ? std::abs(ex * dy - ey * dx) / len : std::hypot(ex, ey);
      if (d > worst) {
        worst = d;
        at = i;
      }
    }
    if (worst > tolerance) {
      keep[at] = 1;
      if (at - a > 1) spans.emplace_back(a, at);
      if (b - at > 1) spans.emplace_back(at, b);
    }
  }
  std::vector<Point2> out;
  for (std::size_t i = 0; i < in.size(); ++i)
    if (keep[i]) out.push_back(in[i]);
  return out;
}

std::uint32_t OverlayBuilder::vertex(double x, double y, const Rgba& c, float t, float k) {
  const auto index = static_cast<std::uint32_t>(v_.size() / kFloatsPerVertex);
  v_.insert(v_.end(), {static_cast<float>(x), static_cast<float>(y), 0.0f, c.r, c.g, c.b, c.a, t, k});
  return index;
}

namespace {

// Cross-section of a feathered band of half width hw: full opacity up to `inner`, zero at
// `outer`; a band thinner than the feather keeps its integral by lowering the peak opacity.
struct Band {
  double inner, outer;
  float peak;
};

Band band(double hw, double feather) {
  if (feather <= 0.0) return {hw, hw, 1.0f};
  if (2.0 * hw >= feather) return {hw - 0.5 * feather, hw + 0.5 * feather, 1.0f};
  return {0.0, hw + 0.5 * feather, static_cast<float>(2.0 * hw / feather)};
}

// The shader's fade parameter k of a band: opacity clamp(k − |t|, 0, 1) with t = ±k at the outer
// edges reaches 1 at the inner edges. A band without fade is opaque throughout.
float fadeK(const Band& b) {
  const double fade = b.outer - b.inner;
  return fade > 0.0 ? static_cast<float>(b.outer / fade) : 2.0f;
}

Rgba scaled(Rgba c, float k) {
  c.a *= k;
  return c;
}

}  // namespace

void OverlayBuilder::ribbon(const std::vector<Point2>& p, double hw, const Rgb& colour, float a0, float a1,
                            bool closed) {
  const std::size_t n = p.size();
  if (n < 2) return;
  const Band b = band(hw, feather_);
  const float k = fadeK(b);
  const auto first = static_cast<std::uint32_t>(v_.size() / kFloatsPerVertex);
  // Opacity runs with arc length, so it does not depend on how densely the line is sampled.
  double total = 0.0;
  for (std::size_t i = 1; i < n; ++i) total += std::hypot(p[i].x - p[i - 1].x, p[i].y - p[i - 1].y);
  double along = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (i > 0) along += std::hypot(p[i].x - p[i - 1].x, p[i].y - p[i - 1].y);
    const float fraction = total > 0.0 ? static_cast<float>(along / total) : 0.0f;
    const bool hasPrev = closed || i > 0, hasNext = closed || i + 1 < n;
    const Point2 d0 = hasPrev ? direction(p[(i + n - 1) % n], p[i]) : Point2{};
    const Point2 d1 = hasNext ? direction(p[i], p[(i + 1) % n]) : Point2{};
    Point2 t = hasPrev ? d0 : d1;
    double scale = 1.0;
    if (hasPrev && hasNext) {
      const double sx = d0.x + d1.x, sy = d0.y + d1.y, s = std::hypot(sx, sy);
      if (s > 1e-6) {
        t = {sx / s, sy / s};
        // Mitre length, limited so that sharp turns do not spike.
        scale = 1.0 / std::max(0.35, t.x * d1.x + t.y * d1.y);
      }
    }
    const double nx = -t.y * scale, ny = t.x * scale;
    const Rgba c = scaled(withAlpha(colour, a0 + (a1 - a0) * fraction), b.peak);
    // Two vertices across, at the outer edges; the shader fades the last `feather` to each.
    vertex(p[i].x + nx * b.outer, p[i].y + ny * b.outer, c, k, k);
    vertex(p[i].x - nx * b.outer, p[i].y - ny * b.outer, c, -k, k);
  }
  const std::size_t segments = closed ? n : n - 1;
  for (std::size_t i = 0; i < segments; ++i) {
    const auto a = first + static_cast<std::uint32_t>(2 * i), c = first + static_cast<std::uint32_t>(2 * ((i + 1) % n));
    quad(a, a + 1, c + 1, c);
  }
}

void OverlayBuilder::dashed(const std::vector<Point2>& p, double hw, const Rgba& colour, double dash, double gap) {
  if (p.size() < 2 || dash <= 0.0) return;
  const Rgb rgb{colour.r, colour.g, colour.b};
  std::vector<Point2> piece{p[0]};
  bool on = true;
  double left = dash;  // length left in the current dash or gap
  for (std::size_t i = 1; i < p.size(); ++i) {
    Point2 a = p[i - 1];
    double segment = std::hypot(p[i].x - a.x, p[i].y - a.y);
    const Point2 d = direction(a, p[i]);
    while (segment > left) {
      a = {a.x + d.x * left, a.y + d.y * left};
      segment -= left;
      if (on) {
        piece.push_back(a);
        ribbon(piece, hw, rgb, colour.a, colour.a);
        piece.clear();
      } else {
        piece = {a};
      }
      on = !on;
      left = on ? dash : gap;
    }
    left -= segment;
    if (on) piece.push_back(p[i]);
  }
  if (on) ribbon(piece, hw, rgb, colour.a, colour.a);
}

void OverlayBuilder::disc(double cx, double cy, double r, const Rgba& centre, const Rgba& edge) {
  const double ri = std::max(0.0, r - 0.5 * feather_), ro = r + 0.5 * feather_;
  const std::uint32_t c = vertex(cx, cy, centre);
  for (int k = 0; k < kCircleSegments; ++k) {
    const double a = 2.0 * kPi * k / kCircleSegments, ca = std::cos(a), sa = std::sin(a);
    vertex(cx + ri * ca, cy + ri * sa, edge);
    vertex(cx + ro * ca, cy + ro * sa, scaled(edge, 0.0f));
  }
  for (std::uint32_t k = 0; k < kCircleSegments; ++k) {
    const std::uint32_t i = c + 1 + 2 * k, j = c + 1 + 2 * ((k + 1) % kCircleSegments);
    triangle(c, i, j);
    quad(i, i + 1, j + 1, j);
  }
}

void OverlayBuilder::ring(double cx, double cy, double r, double hw, const Rgba& colour) {
  const Band b = band(hw, feather_);
  const Rgba c = scaled(colour, b.peak);
  const float k = fadeK(b);
  // t runs with the radius: ±k at r ± outer (the inner edge may stop at the centre).
  const double inner = std::max(0.0, r - b.outer), outer = r + b.outer;
  const auto tInner = static_cast<float>((inner - r) / b.outer * k);
  const auto first = static_cast<std::uint32_t>(v_.size() / kFloatsPerVertex);
  for (int s = 0; s < kCircleSegments; ++s) {
    const double a = 2.0 * kPi * s / kCircleSegments, ca = std::cos(a), sa = std::sin(a);
    vertex(cx + inner * ca, cy + inner * sa, c, tInner, k);
    vertex(cx + outer * ca, cy + outer * sa, c, k, k);
  }
  for (std::uint32_t s = 0; s < kCircleSegments; ++s) {
    const std::uint32_t i = first + 2 * s, j = first + 2 * ((s + 1) % kCircleSegments);
    quad(i, i + 1, j + 1, j);
  }
}

void convexHull(std::vector<Point2>& points, std::vector<Point2>& hull) {
  // Andrew's monotone chain; `points` is sorted in place.
  hull.clear();
  std::sort(points.begin(), points.end(), [](const Point2& a, const Point2& b) { return a.x < b.x || (a.x == b.x && a.y < b.y); });
  const std::size_t n = points.size();
  if (n < 3) return;
  auto cross = [](const Point2& o, const Point2& a, const Point2& b) {
    return (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x);
  };
  hull.resize(2 * n);
  std::size_t k = 0;
  for (std::size_t i = 0; i < n; ++i) {  // lower chain
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], points[i]) <= 0.0) --k;
    hull[k++] = points[i];
  }
  for (std::size_t i = n - 1, lower = k + 1; i-- > 0;) {  // upper chain
    while (k >= lower && cross(hull[k - 2], hull[k - 1], points[i]) <= 0.0) --k;
    hull[k++] = points[i];
  }
  hull.resize(k - 1);  // the last point repeats the first
}

std::vector<PixelBox> disjointBoxes(const std::vector<PixelBox>& boxes) {
  std::vector<int> edges;
  for (const PixelBox& b : boxes) {
    if (b.x1 <= b.x0 || b.y1 <= b.y0) continue;
    edges.push_back(b.y0);
    edges.push_back(b.y1);
  }
  std::sort(edges.begin(), edges.end());
  edges.erase(std::unique(edges.begin(), edges.end()), edges.end());
  std::vector<PixelBox> out;
  std::vector<std::pair<int, int>> spans;
  std::vector<std::size_t> open, next;  // indices into `out` of the boxes ending at the band's top
  for (std::size_t e = 0; e + 1 < edges.size(); ++e) {
    const int y0 = edges[e], y1 = edges[e + 1];
    spans.clear();
    for (const PixelBox& b : boxes)
      if (b.x1 > b.x0 && b.y0 <= y0 && b.y1 >= y1) spans.emplace_back(b.x0, b.x1);
    std::sort(spans.begin(), spans.end());
    next.clear();
    std::size_t k = 0;
    while (k < spans.size()) {
      int x0 = spans[k].first, x1 = spans[k].second;
      for (++k; k < spans.size() && spans[k].first <= x1; ++k) x1 = std::max(x1, spans[k].second);
      std::size_t index = out.size();
      for (std::size_t o : open)
        if (out[o].x0 == x0 && out[o].x1 == x1 && out[o].y1 == y0) index = o;
      if (index == out.size()) {
        out.push_back({x0, y0, x1, y1});
      } else {
        out[index].y1 = y1;
      }
      next.push_back(index);
    }
    open.swap(next);
  }
  return out;
}

void HudBuilder::vertex(float x, float y, float u, float v, const Rgba& c) {
  v_.insert(v_.end(), {x, y, u, v, c.r, c.g, c.b, c.a});
}

void HudBuilder::rect(float x0, float y0, float x1, float y1, const Rgba& c) {
  const float u = font_.whiteS(), v = font_.whiteT();
  vertex(x0, y0, u, v, c);
  vertex(x1, y0, u, v, c);
  vertex(x1, y1, u, v, c);
  vertex(x0, y0, u, v, c);
  vertex(x1, y1, u, v, c);
  vertex(x0, y1, u, v, c);
}

void HudBuilder::roundedRect(float x0, float y0, float x1, float y1, float radius, const Rgba& c) {
  radius = std::min({radius, 0.5f * (x1 - x0), 0.5f * (y1 - y0)});
  radius = std::max(radius, 1.0f);
  const float u = font_.whiteS(), v = font_.whiteT();
  const float cx = 0.5f * (x0 + x1), cy = 0.5f * (y0 + y1);
  constexpr int kCorner = 8;
  // Outline at the edge minus half a pixel (opaque) and plus half a pixel (clear).
  struct P {
    float x, y, nx, ny;
  };
  std::vector<P> outline;
  const std::pair<float, float> centres[4] = {
      {x1 - radius, y0 + radius}, {x0 + radius, y0 + radius}, {x0 + radius, y1 - radius}, {x1 - radius, y1 - radius}};
  for (int corner = 0; corner < 4; ++corner) {
    for (int k = 0; k <= kCorner; ++k) {
      const double a = kPi / 2.0 * (corner + static_cast<double>(k) / kCorner);
      const auto nx = static_cast<float>(std::cos(a)), ny = -static_cast<float>(std::sin(a));
      outline.push_back({centres[corner].first + radius * nx, centres[corner].second + radius * ny, nx, ny});
    }
  }
  const Rgba clear{c.r, c.g, c.b, 0.0f};
  for (std::size_t i = 0; i < outline.size(); ++i) {
    const P& a = outline[i];
    const P& b = outline[(i + 1) % outline.size()];
    const float ax = a.x - 0.5f * a.nx, ay = a.y - 0.5f * a.ny, bx = b.x - 0.5f * b.nx, by = b.y - 0.5f * b.ny;
    vertex(cx, cy, u, v, c);
    vertex(ax, ay, u, v, c);
    vertex(bx, by, u, v, c);
    vertex(ax, ay, u, v, c);
    vertex(a.x + 0.5f * a.nx, a.y + 0.5f * a.ny, u, v, clear);
    vertex(b.x + 0.5f * b.nx, b.y + 0.5f * b.ny, u, v, clear);
    vertex(ax, ay, u, v, c);
    vertex(b.x + 0.5f * b.nx, b.y + 0.5f * b.ny, u, v, clear);
    vertex(bx, by, u, v, c);
  }
}

float HudBuilder::text(int size, std::string_view text, float x, float y, const Rgba& c) {
  quads_.clear();
  const float end = font_.layout(size, text, x, y, &quads_);
  for (const FontAtlas::Quad& q : quads_) {
    vertex(q.x0, q.y0, q.s0, q.t0, c);
    vertex(q.x1, q.y0, q.s1, q.t0, c);
    vertex(q.x1, q.y1, q.s1, q.t1, c);
    vertex(q.x0, q.y0, q.s0, q.t0, c);
    vertex(q.x1, q.y1, q.s1, q.t1, c);
    vertex(q.x0, q.y1, q.s0, q.t1, c);
  }
  return end;
}

}  // namespace formations::render::detail
