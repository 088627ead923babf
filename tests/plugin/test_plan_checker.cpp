// BulletPlanChecker asked directly: its clearance and inflation against the exact geometry of
// two boxes passing each other, and firstConflictMotion against brute-force sampling of exact
// rectangles along the same constant motions.
#include <formations/bullet/plan_checker.h>
#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>

#include "sweep_scene.h"

using namespace formations;

namespace {

// The leader at the origin driving +x at 60 m/s; one aircraft (17 m × 17 m) 200 m ahead of it,
// `lateral` m to its left, facing it.
Team passingTeam(double lateral) {
  TeamSpec s = formations::testing::sweepLeader(0.0);
  s.formations = {{"one", {{-60.0, 0.0}}}};
  s.schedule = {{0.0, "one"}};
  s.followers = {{"aircraft", geometry::Pose2{200.0, lateral, 3.14159265358979323846}}};
  return Team(s);
}

// Exact overlap of two h × h squares (half extents) by separating axes.
bool squaresOverlap(const geometry::Pose2& a, const geometry::Pose2& b, double h) {
  const Eigen::Vector2d d = b.position() - a.position();
  const Eigen::Vector2d axes[4] = {a.tangent(), a.normal(), b.tangent(), b.normal()};
  for (const Eigen::Vector2d& ax : axes) {
    auto extent = [&](const geometry::Pose2& p) { return h * std::abs(p.tangent().dot(ax)) + h * std::abs(p.normal().dot(ax)); };
    if (std::abs(d.dot(ax)) > extent(a) + extent(b)) return false;
  }
  return true;
}

// The follower driving (u, K) by time while the leader keeps its speed uL: its pose when the
// leader has covered `s` m, by the centre of turning (not the library's chord form).
geometry::Pose2 drivenBy(const geometry::Pose2& p, const control::Controls& c, double s, double uL) {
  const double L = c.u * s / uL, phi = c.K * L;
  if (c.K == 0.0) return {p.x + L * std::cos(p.theta), p.y + L * std::sin(p.theta), p.theta};
  return {p.x + (std::sin(p.theta + phi) - std::sin(p.theta)) / c.K, p.y - (std::cos(p.theta + phi) - std::cos(p.theta)) / c.K,
          p.theta + phi};
}

}  // namespace

TEST(PlanChecker, InflationFractionOutsideItsRangeIsRefused) {
  const Team team = passingTeam(100.0);
  for (const double bad : {0.0, -0.25, 1.0 + 1e-12, std::nan("")}) {
    try {
      const bullet::BulletPlanChecker checker(team, 0.0, bad);
      ADD_FAILURE() << "accepted " << bad;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.path(), "inflation_fraction");
    }
  }
  // The largest fraction grows the 17 m boxes by their whole half-width.
  EXPECT_DOUBLE_EQ(bullet::BulletPlanChecker(team, 0.0, 1.0).inflation(), 8.5);
}

TEST(PlanChecker, ClearanceAndInflationWidenTheBoxesByExactlyTheirSum) {
  // Passing side by side (headings 0 and π), the checker's boxes (17 m + 2·(clearance + δ)
  // across, δ = inflationFraction · 8.5 m) meet when the lateral distance is below that width:
  // a conflict just inside it, none just outside. A reported conflict lies where the checker's
  // boxes overlap (at or after they first meet, the follower at 60 m/s closing 1 + 60/u_L m per
  // metre of leader distance), and where the boxes grown by the clearance alone overlap, no
  // later than where those first meet: no overlap slips between its samples.
  struct Case {
    double clearance, fraction;
  };
  for (const Case c : {Case{0.0, 0.25}, Case{2.0, 0.25}, Case{0.0, 0.5}, Case{1.0, 0.1}}) {
    SCOPED_TRACE("clearance " + std::to_string(c.clearance) + " m, inflation fraction " + std::to_string(c.fraction));
    const double delta = c.fraction * 8.5, reach = 17.0 + 2.0 * (c.clearance + delta), body = 17.0 + 2.0 * c.clearance;
    for (const double lateral : {reach + 0.2, reach - 0.2, body - 0.2}) {
      const Team team = passingTeam(lateral);
      bullet::BulletPlanChecker checker(team, c.clearance, c.fraction);
      EXPECT_DOUBLE_EQ(checker.inflation(), delta);
      const auto conflict = checker.firstConflictMotion(team, 0, {60.0, 0.0}, 300.0);
      if (lateral > reach) {
        EXPECT_FALSE(conflict.has_value()) << "lateral " << lateral << " m, conflict at " << conflict->second;
        continue;
      }
      ASSERT_TRUE(conflict.has_value()) << "lateral " << lateral << " m";
      EXPECT_EQ(conflict->first, -1);
      const double rate = 1.0 + 60.0 / team.leaderControls().u;  // closing, m per metre of leader distance
      const double meet = team.leaderDistance() + (200.0 - reach) / rate;
      EXPECT_GE(conflict->second, meet - 1e-9) << "reported before the checker's boxes meet";
      EXPECT_LE(conflict->second, meet + checker.lastStep() + 1e-9);
      if (lateral < body) {
        EXPECT_LE(conflict->second, team.leaderDistance() + (200.0 - body) / rate + 1e-9) << "reported after the bodies overlap";
      }
    }
  }
}

TEST(PlanChecker, AMotionIsCheckedOverItsHorizonOnly) {
  // Head on (lateral 0) at 60 m/s against the leader's 30 m/s (its speed before the first
  // step): the inflated boxes (21.25 m across) meet after (200 − 21.25)/3 = 59.6 m of leader
  // distance.
  const Team team = passingTeam(0.0);
  ASSERT_EQ(team.leaderControls().u, 30.0);
  bullet::BulletPlanChecker checker(team);
  EXPECT_FALSE(checker.firstConflictMotion(team, 0, {60.0, 0.0}, 55.0).has_value());
  const auto conflict = checker.firstConflictMotion(team, 0, {60.0, 0.0}, 65.0);
  ASSERT_TRUE(conflict.has_value());
  EXPECT_EQ(conflict->first, -1);
  EXPECT_NEAR(conflict->second, (200.0 - 21.25) / 3.0, checker.lastStep() + 1e-9);
  // Turning at K_max at the slowest speed leaves the leader's lane before they meet: over 150 m
  // of leader distance it is 38 m to the side when their x extents would meet.
  EXPECT_FALSE(checker.firstConflictMotion(team, 0, {30.0, 0.01}, 150.0).has_value());
}

TEST(PlanChecker, FirstConflictMotionFindsEveryOverlapThatBruteForceFinds) {
  // Constant motions within the limits from every follower of sweep scenes (stepped for a few
  // seconds, so that some are on curves and some wait), against the others' predicted motion,
  // brute-force sampled every 10 cm of leader distance with exact squares: every overlap found
  // is reported, and every reported conflict is an overlap of the inflated boxes.
  int overlapping = 0, free = 0, motions = 0;
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(30.0, 120.0), K(-0.01, 0.01);
  for (std::uint64_t seed : {4u, 9u}) {
    std::mt19937_64 scene(seed);
    Team team(formations::testing::placeSweepScene(scene, 20, seed % 2 ? 0.0015 : 0.0));
    bullet::BulletPlanChecker checker(team);
    team.setPlanChecker(&checker);
    for (int k = 0; k < 240; ++k) team.step(1.0 / 60.0);
    const double half = 8.5, grown = half + checker.inflation(), horizon = 150.0;
    const double d0 = team.leaderDistance(), uL = team.leaderControls().u;
    for (std::size_t i = 0; i < team.followers().size(); ++i) {
      for (int m = 0; m < 4; ++m) {
        const control::Controls c{u(rng), m == 0 ? 0.0 : m == 1 ? 0.01 : K(rng)};
        ++motions;
        const auto conflict = checker.firstConflictMotion(team, i, c, horizon);
        const geometry::Pose2 start = team.followers()[i].pose;
        bool overlap = false;
        for (double s = 0.0; s <= horizon && !overlap; s += 0.1)
          for (int v = -1; v < static_cast<int>(team.followers().size()) && !overlap; ++v)
            if (v != static_cast<int>(i)) overlap = squaresOverlap(drivenBy(start, c, s, uL), team.predictPose(v, d0 + s), half);
        (overlap ? overlapping : free) += 1;
        if (overlap) {
          EXPECT_TRUE(conflict.has_value()) << "seed " << seed << " follower " << i << " motion " << m << ": overlap missed";
        }
        if (conflict) {
          const double s = conflict->second - d0;
          EXPECT_GE(s, -1e-9);
          EXPECT_TRUE(squaresOverlap(drivenBy(start, c, s, uL), team.predictPose(conflict->first, conflict->second), grown))
              << "seed " << seed << " follower " << i << ": reported conflict is not an inflated overlap";
        }
      }
    }
  }
  EXPECT_GT(overlapping, 5) << "too few overlapping motions: the test proves little";
  EXPECT_GT(free, 20);
  std::printf("firstConflictMotion vs brute force: %d motions, %d overlapping (all found), %d free\n", motions, overlapping, free);
}

TEST(PlanChecker, ACurveIntoASlotCostsTheSameHoweverLongAnotherCurveRuns) {
  // A curve's check runs on while any other committed curve runs (the candidate then in its
  // slot). Vehicles holding slots on the leader's arc move with the candidate's slot as one rigid
  // body, so once found apart they are not sampled again: the check of follower 3's short curve
  // into the grid must cost about the same whether follower 13's curve, far from it, ends after
  // 1 km or after 4 km of leader distance. And it must agree with brute force: exact squares
  // every 0.5 m of leader distance over the whole window.
  struct Result { std::int64_t samples; double window; bool conflict, overlap; };
  auto run = [](double farBehind) {
    TeamSpec s = formations::testing::sweepLeader(0.0);
    s.formations = {formations::testing::sweepGrid(14)};
    s.schedule = {{0.0, "grid"}};
    s.followers.assign(14, {"aircraft", std::nullopt});
    s.followers[3].pose = geometry::Pose2{-60.0, 30.0, 0.0};          // beside its slot (−60, 0)
    s.followers[13].pose = geometry::Pose2{-farBehind, 600.0, 0.0};  // slot (−120, 180), far behind
    Team team(s);
    bullet::BulletPlanChecker checker(team);
    team.setPlanChecker(&checker);
    for (int k = 0; k < 600 && !(team.acquisition(3) && team.acquisition(13)); ++k) team.step(1.0 / 60.0);
    Result r{0, 0.0, false, false};
    const control::AcquisitionPlan* mine = team.acquisition(3);
    const control::AcquisitionPlan* far = team.acquisition(13);
    EXPECT_NE(mine, nullptr);
    EXPECT_NE(far, nullptr);
    if (!mine || !far) return r;
    const control::AcquisitionPlan plan = *mine;
    const double d1 = plan.d0 + plan.length, end = std::max(d1, far->d0 + far->length);
    r.window = end - plan.d0;
    const std::int64_t before = checker.samples();
    r.conflict = checker.firstConflict(team, 3, plan).has_value();
    r.samples = checker.samples() - before;
    auto self = [&](double d) { return d <= d1 ? plan.poseAt(d) : team.slotPose(d + plan.p, plan.q); };
    for (double d = plan.d0; d <= end && !r.overlap; d += 0.5)
      for (int v = -1; v < 14 && !r.overlap; ++v)
        if (v != 3) r.overlap = squaresOverlap(self(d), team.predictPose(v, d), 8.5);
    return r;
  };
  const Result shorter = run(1500.0), longer = run(6000.0);
  std::printf("curve into a slot: window %.0f m -> %lld samples, window %.0f m -> %lld samples\n", shorter.window,
              static_cast<long long>(shorter.samples), longer.window, static_cast<long long>(longer.samples));
  ASSERT_GT(longer.window, 3.0 * shorter.window) << "premise: the far curve sets the window";
  EXPECT_FALSE(shorter.overlap);
  EXPECT_FALSE(longer.overlap);
  EXPECT_EQ(shorter.conflict, shorter.overlap);
  EXPECT_EQ(longer.conflict, longer.overlap);
  EXPECT_LT(static_cast<double>(longer.samples), 1.5 * static_cast<double>(shorter.samples) + 10.0);
}
