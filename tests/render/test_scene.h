#pragma once
// Synthetic formation scenes for the render tests, the benchmark and the visual check: a leader
// on a gently curving path, followers in a V formation offset along and across that path.
#include <formations/render/scene.h>

#include <cmath>
#include <cstdio>
#include <string>

namespace formations::render::test {

/// Leader path: x = s, y = A sin(s / L) (m), driven at constant parameter speed.
struct PathPoint {
  double x, y, theta;
};

inline PathPoint leaderPathAt(double s) {
  constexpr double kAmplitude = 18.0, kLength = 45.0;
  const double y = kAmplitude * std::sin(s / kLength);
  const double dy = kAmplitude / kLength * std::cos(s / kLength);
  return {s, y, std::atan2(dy, 1.0)};
}

/// The pose of follower `i` (0-based) of a V formation: p metres behind, q metres to the side.
inline PathPoint followerAt(int i, double s, double lateralError = 0.0) {
  const int rank = i / 2 + 1;
  const double side = (i % 2 == 0) ? 1.0 : -1.0;
  const double p = -9.0 * rank, q = side * (7.0 * rank + lateralError);
  const PathPoint c = leaderPathAt(s + p);
  return {c.x - q * std::sin(c.theta), c.y + q * std::cos(c.theta), c.theta};
}

/// A scene at time `t` s with `followers` followers of `kind`, speed 8 m/s, trails of 12 s.
inline SceneSnapshot makeScene(int followers, double t, VehicleKind kind = VehicleKind::kCar,
                               bool decorations = true) {
  constexpr double kSpeed = 8.0, kTrail = 12.0, kDt = 0.1;
  const double length = kind == VehicleKind::kCar ? 4.5 : 6.0;
  const double width = kind == VehicleKind::kCar ? 1.9 : 6.5;
  SceneSnapshot scene;
  scene.time = t;
  scene.title = "V formation (synthetic)";
  scene.formation = "V, 9 m rows";
  scene.maxError = 0.4;
  scene.contacts = 0;
  const double s = kSpeed * t;

  VehicleDraw leader;
  const PathPoint l = leaderPathAt(s);
  leader.x = l.x;
  leader.y = l.y;
  leader.theta = l.theta;
  leader.kind = kind;
  leader.colour = leaderColour();
  leader.leader = true;
  leader.length = length;
  leader.width = width;
  leader.label = "L";
  scene.vehicles.push_back(leader);

  if (decorations) {
    scene.leaderPath.colour = leaderColour();
    for (double u = std::max(0.0, s - 400.0); u <= s; u += 0.5) {
      const PathPoint p = leaderPathAt(u);
      scene.leaderPath.points.push_back({p.x, p.y});
    }
    Polyline trail;
    trail.colour = leaderColour();
    for (double u = t - kTrail; u <= t + 1e-9; u += kDt) {
      const PathPoint p = leaderPathAt(kSpeed * u);
      trail.points.push_back({p.x, p.y});
    }
    scene.trails.push_back(trail);
  }

  for (int i = 0; i < followers; ++i) {
    // Follower 1 is still converging sideways; the rest sit in their slots.
    auto error = [&](double time) { return i == 1 ? 5.0 * std::exp(-0.3 * time) : 0.0; };
    const PathPoint f = followerAt(i, s, error(t));
    VehicleDraw v;
    v.x = f.x;
    v.y = f.y;
    v.theta = f.theta + (i == 1 ? -0.15 * std::exp(-0.3 * t) : 0.0);
    v.kind = kind;
    v.colour = followerColour(static_cast<std::size_t>(i));
    v.length = length;
    v.width = width;
    char label[16];
    std::snprintf(label, sizeof label, "f%d", i);
    v.label = label;
    scene.vehicles.push_back(v);
    if (!decorations) continue;
    Polyline trail;
    trail.colour = v.colour;
    for (double u = t - kTrail; u <= t + 1e-9; u += kDt) {
      const PathPoint p = followerAt(i, kSpeed * u, error(std::max(0.0, u)));
      trail.points.push_back({p.x, p.y});
    }
    scene.trails.push_back(trail);
    const PathPoint slot = followerAt(i, s);
    scene.slots.push_back({slot.x, slot.y, slot.theta, v.colour, length, width, kind});
    if (i == 1) {
      // A planned (Hermite) curve from the follower's pose to its slot a little ahead.
      const PathPoint target = followerAt(i, s + 20.0);
      Polyline curve;
      curve.colour = v.colour;
      const double d = 20.0;
      for (int k = 0; k <= 40; ++k) {
        const double a = k / 40.0;
        const double h00 = 2 * a * a * a - 3 * a * a + 1, h10 = a * a * a - 2 * a * a + a;
        const double h01 = -2 * a * a * a + 3 * a * a, h11 = a * a * a - a * a;
        curve.points.push_back({h00 * v.x + h10 * d * std::cos(v.theta) + h01 * target.x + h11 * d * std::cos(target.theta),
                                h00 * v.y + h10 * d * std::sin(v.theta) + h01 * target.y + h11 * d * std::sin(target.theta)});
      }
      scene.plannedCurves.push_back(curve);
    }
  }
  return scene;
}

}  // namespace formations::render::test
