#include <formations/control/static_formation.h>
#include <formations/team.h>
#include <gtest/gtest.h>

#include <random>

#include "motion_check.h"
#include "team_fixture.h"

using namespace formations;
namespace ft = formations::testing;

TEST(StaticControls, Eq9) {
  const auto c = control::staticControls(50.0, 0.004, 60.0);
  ASSERT_TRUE(c);
  EXPECT_DOUBLE_EQ(c->u, 50.0 * (1 - 0.24));
  EXPECT_DOUBLE_EQ(c->K, 0.004 / (1 - 0.24));
  EXPECT_FALSE(control::staticControls(50.0, 0.02, 50.0));  // N = 0: at the centre of turning
  EXPECT_FALSE(control::staticControls(50.0, 0.03, 50.0));  // N < 0: beyond it
}

TEST(StaticControls, FollowerOnConcentricArcHasEq9Curvature) {
  // Exact geometry: a follower at offset q of a circle of radius R drives the concentric circle
  // of radius R − q; its arc length per leader arc length is (R − q)/R = N.
  const double R = 250.0, q = -40.0, uL = 70.0;
  const auto c = control::staticControls(uL, 1.0 / R, q);
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->K, 1.0 / (R - q), 1e-15);
  EXPECT_NEAR(c->u, uL * (R - q) / R, 1e-12);
}

namespace {

// Runs `minutes` of simulated time with a leader whose curvature changes every step, and
// returns the largest follower error against the rebuilt path.
double runRandomLeader(std::uint64_t seed, double minutes, double qScale, double* maxHeading) {
  std::mt19937_64 rng(seed);
  auto K = std::make_shared<std::uniform_real_distribution<double>>(-0.01, 0.01);
  auto U = std::make_shared<std::uniform_real_distribution<double>>(20.0, 130.0);
  auto controller = std::make_shared<control::CallbackController>(
      [&rng, K, U](const control::LeaderState&, double) { return control::Controls{(*U)(rng), (*K)(rng)}; });
  TeamSpec spec = ft::basicSpec(controller, {ft::vee(60.0 * qScale)});
  Team team(spec);
  ft::Observer obs(team);
  const double dt = 1.0 / 60.0;
  ft::MotionChecker motion(ft::limitsOf(spec), dt);
  motion.observe(0, ft::posesOf(team));
  double maxErr = 0.0;
  *maxHeading = 0.0;
  const int steps = static_cast<int>(minutes * 60.0 / dt);
  for (int k = 0; k < steps; ++k) {
    team.step(dt);
    obs.afterStep(team, dt);
    motion.observe(k + 1, ft::posesOf(team));
    for (std::size_t i = 0; i < team.followers().size(); ++i) {
      const Slot s = spec.formations[0].slots[i];
      maxErr = std::max(maxErr, obs.error(team, i, s.p, s.q));
      *maxHeading = std::max(*maxHeading, std::abs(obs.headingError(team, i, s.p)));
    }
  }
  EXPECT_EQ(team.limitViolations(), 0);
  // Limits from the poses alone. At the admissible bound Kc (docs/paper-notes.md: the smaller of
  // K_max/(1 + |q|·K_max) and (u_max − u_min)/(|q|·(u_max + u_min))) the inner follower at
  // |q| = 120·qScale m turns at Kc/(1 − |q|·Kc): K_max itself where the curvature part binds.
  EXPECT_TRUE(motion.ok()) << motion.report();
  EXPECT_EQ(motion.resolved(), static_cast<std::int64_t>(steps) * 6);
  const double q = 120.0 * qScale, Kc = std::min(0.01 / (1 + q * 0.01), 90.0 / (q * 150.0));
  EXPECT_NEAR(motion.maxCurvatureRatio(), Kc / (1 - q * Kc) / 0.01, 0.01);
  EXPECT_GT(motion.maxSpeedRatio(), 0.99);
  EXPECT_LT(obs.leaderMismatch(), 1e-7);
  std::printf("static, seed %d: %s\n", static_cast<int>(seed), motion.summary().c_str());
  ft::expectOnlyEvents(team, {EventKind::kLeaderClamped});
  return maxErr;
}

}  // namespace

TEST(StaticFormation, StaysExactUnderRandomCurvatureForTenMinutes) {
  for (std::uint64_t seed : {1u, 2u}) {
    double heading = 0.0;
    const double err = runRandomLeader(seed, 10.0, 1.0, &heading);
    RecordProperty("max_err_pos_m_seed" + std::to_string(seed), std::to_string(err));
    EXPECT_LE(err, 1e-6) << "seed " << seed;
    EXPECT_LE(heading, 1e-9);
  }
}

TEST(StaticFormation, WideFormationAtTheFeasibleLimit) {
  // q up to 240 m: the admissible bound shrinks to about K_max/(1 + |q|·K_max).
  double heading = 0.0;
  const double err = runRandomLeader(3, 3.0, 2.0, &heading);
  EXPECT_LE(err, 1e-6);
}

TEST(StaticFormation, BothTurnDirectionsWithScript) {
  // Long constant turns both ways at the admissible bound: exact concentric circles.
  auto script = std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{
      {30.0, 80.0, 0.01}, {30.0, 60.0, -0.01}, {5.0, 100.0, 0.0}, {20.0, 40.0, 0.003}});
  TeamSpec spec = ft::basicSpec(script);
  Team team(spec);
  ft::Observer obs(team);
  const double dt = 1.0 / 60.0;
  double maxErr = 0.0;
  for (int k = 0; k < 85 * 60; ++k) {
    team.step(dt);
    obs.afterStep(team, dt);
    for (std::size_t i = 0; i < 5; ++i)
      maxErr = std::max(maxErr, obs.error(team, i, spec.formations[0].slots[i].p, spec.formations[0].slots[i].q));
  }
  EXPECT_LE(maxErr, 1e-6);
  EXPECT_GT(team.clampedSteps(), 0);  // 0.01 is above the bound for |q| = 120
  EXPECT_GE(team.eventTotal(EventKind::kLeaderClamped), 1);
  EXPECT_LE(std::abs(team.leaderControls().K), team.admissible().curvatureBound());
}

TEST(StaticFormation, InitialSlotsAreOnTheStraightPrehistory) {
  auto script = std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1.0, 50.0, 0.0}});
  Team team(ft::basicSpec(script));
  const auto& l = team.leaderPose();
  const auto& f = team.followers()[2].pose;  // slot (−120, 120)
  EXPECT_NEAR(f.x, l.x - 120 * std::cos(l.theta) - 120 * std::sin(l.theta), 1e-9);
  EXPECT_NEAR(f.y, l.y - 120 * std::sin(l.theta) + 120 * std::cos(l.theta), 1e-9);
  EXPECT_EQ(f.theta, l.theta);
}

TEST(TeamConfig, BadSpecsNameTheField) {
  auto script = std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1.0, 50.0, 0.0}});
  auto expectPath = [&](TeamSpec s, const std::string& path) {
    try {
      Team t(std::move(s));
      ADD_FAILURE() << "no error for " << path;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.path(), path) << e.what();
    }
  };
  TeamSpec s = ft::basicSpec(script);
  s.formations[0].slots[3].p = 5.0;
  expectPath(s, "formations.vee[3][0]");
  s = ft::basicSpec(script);
  s.vehicleTypes[0].limits.u_min = 200.0;
  expectPath(s, "vehicle_types.aircraft.u_max");
  s = ft::basicSpec(script);
  s.vehicleTypes[0].limits.K_max = 0.0;
  expectPath(s, "vehicle_types.aircraft.K_max");
  s = ft::basicSpec(script);
  s.followers.push_back({"aircraft", std::nullopt});
  expectPath(s, "formations.vee");
  s = ft::basicSpec(script);
  s.followers[1].type = "boat";
  expectPath(s, "followers[1].type");
  s = ft::basicSpec(script);
  s.vehicleTypes.push_back(ft::aircraftType("slow"));
  s.vehicleTypes[1].limits = {1.0, 5.0, 0.1};
  s.followers[0].type = "slow";  // 1–5 m/s never overlaps the aircraft's 30–120 m/s
  expectPath(s, "followers");
  s = ft::basicSpec(script);
  s.schedule.push_back({100.0, "nope", 50.0, PProfile::kCubic});
  expectPath(s, "schedule[1].formation");
}
