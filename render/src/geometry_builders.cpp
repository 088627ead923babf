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

std::vector<Point2> decimate(const std::vector<Point2>& points, double minStep) {
  std::vector<Point2> out;
  out.reserve(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Point2& p = points[i];
    if (!std::isfinite(p.x) || !std::isfinite(p.y)) continue;
    if (!out.empty() && std::hypot(p.x - out.back().x, p.y - out.back().y) < minStep) {
      if (i + 1 == points.size() && out.size() > 1) out.back() = p;  // keep the newest point exact
      continue;
    }
    out.push_back(p);
  }
  return out;
}

void OverlayBuilder::vertex(double x, double y, const Rgba& c) {
  v_.insert(v_.end(), {static_cast<float>(x), static_cast<float>(y), 0.0f, c.r, c.g, c.b, c.a});
}

void OverlayBuilder::ribbon(const std::vector<Point2>& p, double hw, const Rgb& colour, float a0, float a1,
                            bool closed) {
  const std::size_t n = p.size();
  if (n < 2) return;
  std::vector<Point2> left(n), right(n);
  for (std::size_t i = 0; i < n; ++i) {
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
    const double nx = -t.y * hw * scale, ny = t.x * hw * scale;
    left[i] = {p[i].x + nx, p[i].y + ny};
    right[i] = {p[i].x - nx, p[i].y - ny};
  }
  const std::size_t segments = closed ? n : n - 1;
  auto alpha = [&](std::size_t i) {
    return withAlpha(colour, a0 + (a1 - a0) * static_cast<float>(i) / static_cast<float>(n - 1));
  };
  for (std::size_t i = 0; i < segments; ++i) {
    const std::size_t j = (i + 1) % n;
    const Rgba ci = alpha(i), cj = alpha(j);
    vertex(left[i].x, left[i].y, ci);
    vertex(right[i].x, right[i].y, ci);
    vertex(left[j].x, left[j].y, cj);
    vertex(right[i].x, right[i].y, ci);
    vertex(right[j].x, right[j].y, cj);
    vertex(left[j].x, left[j].y, cj);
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
  for (int k = 0; k < kCircleSegments; ++k) {
    const double a0 = 2.0 * kPi * k / kCircleSegments, a1 = 2.0 * kPi * (k + 1) / kCircleSegments;
    vertex(cx, cy, centre);
    vertex(cx + r * std::cos(a0), cy + r * std::sin(a0), edge);
    vertex(cx + r * std::cos(a1), cy + r * std::sin(a1), edge);
  }
}

void OverlayBuilder::ring(double cx, double cy, double r, double hw, const Rgba& c) {
  const double ri = std::max(0.0, r - hw), ro = r + hw;
  for (int k = 0; k < kCircleSegments; ++k) {
    const double a0 = 2.0 * kPi * k / kCircleSegments, a1 = 2.0 * kPi * (k + 1) / kCircleSegments;
    const double c0 = std::cos(a0), s0 = std::sin(a0), c1 = std::cos(a1), s1 = std::sin(a1);
    vertex(cx + ri * c0, cy + ri * s0, c);
    vertex(cx + ro * c0, cy + ro * s0, c);
    vertex(cx + ro * c1, cy + ro * s1, c);
    vertex(cx + ri * c0, cy + ri * s0, c);
    vertex(cx + ro * c1, cy + ro * s1, c);
    vertex(cx + ri * c1, cy + ri * s1, c);
  }
}

void OverlayBuilder::convex(const std::vector<Point2>& p, const Rgba& c) {
  for (std::size_t i = 1; i + 1 < p.size(); ++i) {
    vertex(p[0].x, p[0].y, c);
    vertex(p[i].x, p[i].y, c);
    vertex(p[i + 1].x, p[i + 1].y, c);
  }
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
  const float u = font_.whiteS(), v = font_.whiteT();
  const float cx = 0.5f * (x0 + x1), cy = 0.5f * (y0 + y1);
  constexpr int kCorner = 6;
  std::vector<std::pair<float, float>> outline;
  const std::pair<float, float> centres[4] = {
      {x1 - radius, y0 + radius}, {x0 + radius, y0 + radius}, {x0 + radius, y1 - radius}, {x1 - radius, y1 - radius}};
  for (int corner = 0; corner < 4; ++corner) {
    for (int k = 0; k <= kCorner; ++k) {
      const double a = kPi / 2.0 * (corner + static_cast<double>(k) / kCorner);
      outline.emplace_back(centres[corner].first + radius * static_cast<float>(std::cos(a)),
                           centres[corner].second - radius * static_cast<float>(std::sin(a)));
    }
  }
  for (std::size_t i = 0; i < outline.size(); ++i) {
    const auto& a = outline[i];
    const auto& b = outline[(i + 1) % outline.size()];
    vertex(cx, cy, u, v, c);
    vertex(a.first, a.second, u, v, c);
    vertex(b.first, b.second, u, v, c);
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
