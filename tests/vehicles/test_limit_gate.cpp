// The follower limits as a structural guarantee: every control piece of every mode passes one
// gate (Team::drive) that clamps it into the vehicle's limits before it moves the follower.
// Checked from outside: the controls each follower reports must lie inside its limits exactly
// (no slack), and its poses must imply a motion inside them (tests/motion_check.h).
#include <formations/team.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>

#include "motion_check.h"
#include "team_fixture.h"

namespace formations {
namespace {

namespace ft = formations::testing;
using control::Controls;
using control::VehicleLimits;

bool insideExactly(const VehicleLimits& lim, const Controls& c) {
  return c.u >= lim.u_min && c.u <= lim.u_max && c.K >= -lim.K_max && c.K <= lim.K_max;
}

TEST(LimitGate, ClampToLimitsKeepsInsideValuesAndMovesOthersOntoTheBoundary) {
  const VehicleLimits lim{5.0, 500.0, 2.83};
  const Controls inside{5.0, -2.83};
  const Controls same = control::clampToLimits(lim, inside);
  EXPECT_EQ(same.u, 5.0);
  EXPECT_EQ(same.K, -2.83);
  const Controls low = control::clampToLimits(lim, {4.99999, 2.8304});
  EXPECT_EQ(low.u, 5.0);
  EXPECT_EQ(low.K, 2.83);
  const Controls high = control::clampToLimits(lim, {1e300, -1e300});
  EXPECT_EQ(high.u, 500.0);
  EXPECT_EQ(high.K, -2.83);
  const Controls nan = control::clampToLimits(lim, {std::nan(""), std::nan("")});
  EXPECT_EQ(nan.u, 5.0);
  EXPECT_EQ(nan.K, 0.0);
}

// issue 15's "lim4b": a wide, short vehicle that must turn at K_max to acquire its slot; with
// collision checking (tests/demo/scenes/lim4b.json) its sampled Hermite curves peaked at
// K = 2.8396 between samples (K_max = 2.83). Here without a checker.
TeamSpec lim4b() {
  TeamSpec s;
  VehicleType t;
  t.name = "t0";
  t.limits = {5.0, 500.0, 2.83};
  t.length = 0.5;
  t.width = 5.0;
  t.radius = 12.0;
  s.vehicleTypes = {t};
  s.leaderType = "t0";
  s.leaderPose = {0.0, 0.0, 3.18};
  s.controller = std::make_shared<control::WaypointController>(std::vector<Eigen::Vector2d>{{1430.0, 671.0}});
  s.formations = {{"a", {{-1.84, 0.64}}}};
  s.followers = {{"t0", geometry::Pose2{-333.0, 115.0, 3.3}}};
  s.schedule = {{0.0, "a", 0.0, PProfile::kCubic}};
  return s;
}

struct GateRun {
  std::int64_t steps = 0;
  std::int64_t outside = 0;   // follower-steps whose reported controls left the limits
  std::int64_t clamped = 0;   // pieces the gate clamped
  bool modes[3] = {false, false, false};
  std::string firstOutside;
};

GateRun runGate(const TeamSpec& spec, double dt, int steps, ft::MotionChecker* motion) {
  Team team(spec);
  GateRun r;
  if (motion) motion->observe(0, ft::posesOf(team));
  for (int k = 0; k < steps; ++k) {
    team.clearEvents();
    team.step(dt);
    ++r.steps;
    if (motion) motion->observe(k + 1, ft::posesOf(team));
    for (std::size_t i = 0; i < team.followers().size(); ++i) {
      const FollowerState& f = team.followers()[i];
      r.modes[static_cast<int>(f.mode)] = true;
      if (!insideExactly(team.vehicleTypes()[f.type].limits, f.controls)) {
        if (r.outside++ == 0)
          r.firstOutside = "f" + std::to_string(i) + " step " + std::to_string(k + 1) + ": u = " +
                           std::to_string(f.controls.u) + ", K = " + std::to_string(f.controls.K);
      }
    }
  }
  r.clamped = team.eventTotal(EventKind::kFollowerClamped);
  EXPECT_EQ(team.limitViolations(), 0);
  return r;
}

TEST(LimitGate, Lim4bAcquisitionStaysInsideTheLimits) {
  const TeamSpec spec = lim4b();
  // K_max·u_max·dt = 141 rad: the motion checker can only apply its coarse bounds here.
  ft::MotionChecker motion(ft::limitsOf(spec), 0.1);
  const GateRun r = runGate(spec, 0.1, 100, &motion);
  EXPECT_EQ(r.outside, 0) << r.firstOutside;
  EXPECT_TRUE(motion.ok()) << motion.report();
  std::printf("lim4b: %lld pieces clamped into the limits\n", static_cast<long long>(r.clamped));
}

// Random teams through every mode (static behind a leader asking for anything, switching,
// acquiring with waiting and fallback motions) with limits the motion checker resolves. The
// gate must hold every reported control inside the limits exactly, and the poses must agree.
TEST(LimitGate, RandomTeamsInEveryModeNeverLeaveTheLimits) {
  std::mt19937_64 rng(20261221);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  bool modes[3] = {false, false, false};
  std::int64_t clamped = 0, checked = 0;
  std::int64_t clampedExtreme = 0;
  for (int scene = 0; scene < 60; ++scene) {
    // Every third scene: lim4b-like vehicles (tight turns at high speed, coarse steps), whose
    // sampled plans leave the limits between samples; the motion checker only bounds their
    // steps coarsely there, the exact check of the reported controls still holds.
    const bool extreme = scene % 3 == 2;
    TeamSpec s;
    const int types = 1 + static_cast<int>(rng() % 2);
    for (int k = 0; k < types; ++k) {
      VehicleType t;
      t.name = "t" + std::to_string(k);
      const double uMin = uni(1.0, 5.0);
      t.limits = {uMin, uMin * uni(1.5, 4.0), uni(0.05, 0.5)};
      if (extreme) t.limits = {uMin, uMin * uni(10.0, 100.0), uni(1.0, 3.0)};
      t.length = uni(1.0, 4.0);
      t.width = uni(0.5, 2.0);
      t.radius = 0.5 * std::hypot(t.length, t.width);
      s.vehicleTypes.push_back(t);
    }
    s.leaderType = "t0";
    s.leaderPose = {uni(-50, 50), uni(-50, 50), uni(-3, 3)};
    std::vector<control::ScriptSegment> script;
    for (int k = 0; k < 6; ++k) script.push_back({uni(1.0, 5.0), uni(0.0, 20.0), uni(-1.0, 1.0)});
    s.controller = std::make_shared<control::ScriptController>(script);
    const int n = 2 + static_cast<int>(rng() % 4);
    Formation a{"a", {}}, b{"b", {}};
    for (int i = 0; i < n; ++i) {
      a.slots.push_back({-8.0 * (i + 1), (i % 2 ? 5.0 : -5.0) * (1 + i / 2)});
      b.slots.push_back({-6.0 * (n - i), 4.0 * (i - 0.5 * n)});
    }
    s.formations = {a, b};
    for (int i = 0; i < n; ++i) {
      FollowerSpec f{"t" + std::to_string(rng() % types), std::nullopt};
      if (rng() % 2) f.pose = geometry::Pose2{s.leaderPose.x + uni(-60, 20), s.leaderPose.y + uni(-60, 60), uni(-3, 3)};
      s.followers.push_back(f);
    }
    s.schedule = {{0.0, "a", 0.0, PProfile::kCubic}, {uni(20, 60), "b", uni(5, 40), PProfile::kCubic}};
    std::unique_ptr<Team> probe;
    try {
      probe = std::make_unique<Team>(s);
    } catch (const ConfigError&) {
      continue;  // e.g. a slot too far out for a type's limits: not a valid scene
    }
    const double dt = extreme ? 0.1 : 0.05;
    ft::MotionChecker motion(ft::limitsOf(s), dt);
    const GateRun r = runGate(s, dt, 600, &motion);
    ++checked;
    EXPECT_EQ(r.outside, 0) << "scene " << scene << ": " << r.firstOutside;
    EXPECT_TRUE(motion.ok()) << "scene " << scene << ": " << motion.report();
    for (int m = 0; m < 3; ++m) modes[m] = modes[m] || r.modes[m];
    clamped += r.clamped;
    if (extreme) clampedExtreme += r.clamped;
  }
  EXPECT_GE(checked, 20);
  EXPECT_TRUE(modes[0] && modes[1] && modes[2]) << "not every mode was visited";
  EXPECT_GT(clampedExtreme, 0) << "the gate was never needed: the test could not see a bypass";
  std::printf("%lld random scenes, %lld pieces clamped\n", static_cast<long long>(checked), static_cast<long long>(clamped));
}

}  // namespace
}  // namespace formations
