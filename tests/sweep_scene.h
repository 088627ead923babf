#pragma once
// The acquisition scenes of the collision-regression sweep (tests/plugin/test_collision_regression.cpp),
// shared with the planning benchmark (tests/benchmarks/bench_plan.cpp) so that both run the very
// same scenes: aircraft behind a leader at 60 m/s, a grid of slots, followers at random poses.
#include <formations/control/leader_controller.h>
#include <formations/team.h>

#include <Eigen/Core>

#include <memory>
#include <random>
#include <vector>

namespace formations::testing {

/// The sweep's aircraft: 17 m × 17 m footprint, 30–120 m/s, |K| <= 0.01 1/m.
inline VehicleType sweepAircraft() {
  VehicleType t;
  t.name = "aircraft";
  t.limits = {30.0, 120.0, 0.01};
  t.length = 17.0;
  t.width = 17.0;
  t.height = 4.0;
  t.radius = 12.1;  // circumradius of the 17 × 17 footprint
  return t;
}

/// A team of sweep aircraft led from the origin at 60 m/s on curvature K (1/m): no formation,
/// schedule or followers yet.
inline TeamSpec sweepLeader(double K) {
  TeamSpec s;
  s.vehicleTypes = {sweepAircraft()};
  s.leaderType = "aircraft";
  s.leaderPose = {0.0, 0.0, 0.0};
  s.controller = std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1.0, 60.0, K}});
  return s;
}

/// The sweep's formation "grid": n slots in rows of up to 7, 60 m apart (the paper's spacing).
inline Formation sweepGrid(int n) {
  Formation grid{"grid", {}};
  for (int k = 0; k < n; ++k) grid.slots.push_back({-60.0 * (k / 7 + 1), 60.0 * (k % 7 - 3)});
  return grid;
}

/// n followers placed with `rng` at random poses behind and beside the leader (at least three
/// vehicle lengths apart, random headings in ±1.3 rad), acquiring sweepGrid(n); the leader on
/// curvature K (1/m).
inline TeamSpec placeSweepScene(std::mt19937_64& rng, int n, double K) {
  TeamSpec s = sweepLeader(K);
  s.formations = {sweepGrid(n)};
  s.schedule = {{0.0, "grid"}};
  const double separation = 3 * 17.0;
  const double depth = 200.0 + 25.0 * n, halfWidth = 150.0 + 6.0 * n;
  std::uniform_real_distribution<double> x(-depth, -60.0), y(-halfWidth, halfWidth), th(-1.3, 1.3);
  std::vector<Eigen::Vector2d> placed{{0.0, 0.0}};
  while (static_cast<int>(s.followers.size()) < n) {
    const Eigen::Vector2d p(x(rng), y(rng));
    bool ok = true;
    for (const auto& q : placed) ok = ok && (p - q).norm() >= separation;
    if (!ok) continue;
    placed.push_back(p);
    s.followers.push_back({"aircraft", geometry::Pose2{p.x(), p.y(), th(rng)}});
  }
  return s;
}

/// n followers packed in a block of rows of 7 (centres 1.2 vehicle lengths apart across and
/// 1.35 along, headings 0.1 rad with jitter from `seed`), 300 m behind and 200 m beside the leader,
/// acquiring sweepGrid(n); the leader on curvature K (1/m).
inline TeamSpec packedSweepScene(int n, double K, std::uint64_t seed = 7) {
  TeamSpec s = sweepLeader(K);
  s.formations = {sweepGrid(n)};
  s.schedule = {{0.0, "grid"}};
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> jitter(-1.0, 1.0);
  for (int k = 0; k < n; ++k) {
    const double x = -300.0 - 1.35 * 17.0 * (k / 7) + jitter(rng);
    const double y = 200.0 + 1.2 * 17.0 * (k % 7 - 3) + jitter(rng);
    s.followers.push_back({"aircraft", geometry::Pose2{x, y, 0.1 + 0.02 * jitter(rng)}});
  }
  return s;
}

/// The scene of BM_AcquireScene (n followers, seeded with 1000 + n).
inline TeamSpec benchmarkSweepScene(int n, double K) {
  std::mt19937_64 rng(1000 + static_cast<std::uint64_t>(n));
  return placeSweepScene(rng, n, K);
}

}  // namespace formations::testing
