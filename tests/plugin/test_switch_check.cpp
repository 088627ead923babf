// Switch checking with BulletPlanChecker: a vee-to-line switch whose slot order crosses two
// followers' profiles. Without checking the two bodies overlap; with it the conflict is reported
// naming both and the leader distance, one of them reaches its new slot by a checked curve
// instead, and no two bodies overlap at any step, by exact rectangle geometry of the team's own
// poses (separating axes over the bodies' true extents, written here, not the checker's).
#include <formations/bullet/plan_checker.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>
#include <set>

#include "sweep_scene.h"

using namespace formations;

namespace {

// Four aircraft (17 m squares) in a vee; at d = 300 they switch over 300 m of leader travel to a
// line abreast at p = −90 in which followers 0 and 1 trade sides: their (p, q) profiles meet at
// q = 0 at the same p, halfway through, whatever the switch's length.
TeamSpec crossingSwitch() {
  TeamSpec s = formations::testing::sweepLeader(0.0);
  s.formations = {{"vee", {{-60.0, 30.0}, {-60.0, -30.0}, {-120.0, 70.0}, {-120.0, -70.0}}},
                  {"line", {{-90.0, -30.0}, {-90.0, 30.0}, {-90.0, 100.0}, {-90.0, -100.0}}}};
  s.schedule = {{0.0, "vee"}, {300.0, "line", 300.0}};
  for (int k = 0; k < 4; ++k) s.followers.push_back({"aircraft", std::nullopt});
  return s;
}

// The gap between two squares of half extent h, by their corners projected on the four edge
// normals: > 0 apart (a lower bound of their distance), <= 0 when they overlap.
double squareGap(const geometry::Pose2& a, const geometry::Pose2& b, double h) {
  auto corners = [h](const geometry::Pose2& p) {
    std::array<Eigen::Vector2d, 4> c;
    const Eigen::Vector2d t(std::cos(p.theta), std::sin(p.theta)), n(-t.y(), t.x());
    int k = 0;
    for (double sx : {-1.0, 1.0})
      for (double sy : {-1.0, 1.0}) c[k++] = p.position() + sx * h * t + sy * h * n;
    return c;
  };
  const auto ca = corners(a), cb = corners(b);
  double gap = -std::numeric_limits<double>::infinity();
  for (const geometry::Pose2* p : {&a, &b})
    for (double phi : {p->theta, p->theta + 0.5 * 3.14159265358979323846}) {
      const Eigen::Vector2d axis(std::cos(phi), std::sin(phi));
      double aLo = 1e300, aHi = -1e300, bLo = 1e300, bHi = -1e300;
      for (const auto& c : ca) aLo = std::min(aLo, c.dot(axis)), aHi = std::max(aHi, c.dot(axis));
      for (const auto& c : cb) bLo = std::min(bLo, c.dot(axis)), bHi = std::max(bHi, c.dot(axis));
      gap = std::max(gap, std::max(bLo - aHi, aLo - bHi));
    }
  return gap;
}

struct SwitchRun {
  double minGap = std::numeric_limits<double>::infinity();  // over every pair of bodies and step, m
  std::set<std::pair<int, int>> overlapping;                  // pairs that overlapped at some step
  Team team;
};

SwitchRun drive(bool checking, double seconds) {
  SwitchRun r{std::numeric_limits<double>::infinity(), {}, Team(crossingSwitch())};
  std::optional<bullet::BulletPlanChecker> checker;
  if (checking) {
    checker.emplace(r.team, 0.0);
    r.team.setPlanChecker(&*checker);
  }
  const double h = 8.5;
  for (int k = 0; k < static_cast<int>(seconds / 0.02); ++k) {
    r.team.step(0.02);
    const auto& fs = r.team.followers();
    for (std::size_t a = 0; a < fs.size(); ++a) {
      if (double g = squareGap(r.team.leaderPose(), fs[a].pose, h); g <= 0.0) r.overlapping.insert({-1, int(a)});
      else r.minGap = std::min(r.minGap, g);
      for (std::size_t b = a + 1; b < fs.size(); ++b) {
        const double g = squareGap(fs[a].pose, fs[b].pose, h);
        r.minGap = std::min(r.minGap, g);
        if (g <= 0.0) r.overlapping.insert({int(a), int(b)});
      }
    }
  }
  r.team.setPlanChecker(nullptr);
  return r;
}

}  // namespace

TEST(SwitchCheck, ACrossingVeeToLineSwitchOverlapsUnchecked) {
  const SwitchRun r = drive(false, 30.0);
  EXPECT_EQ(r.overlapping, (std::set<std::pair<int, int>>{{0, 1}}));
  EXPECT_EQ(r.team.eventTotal(EventKind::kSwitchConflict), 0);
}

TEST(SwitchCheck, ACrossingSwitchIsReportedAndReroutedWithoutContact) {
  const SwitchRun r = drive(true, 60.0);
  EXPECT_TRUE(r.overlapping.empty()) << "pairs overlapped: " << r.overlapping.size();
  EXPECT_GT(r.minGap, 0.0);
  // The conflict names the pair and a leader distance inside the switch, where their profiles
  // meet (halfway, at d = 450); one of the two is rerouted, the outer two still switch.
  std::optional<Event> conflict, rerouted;
  for (const Event& e : r.team.events()) {
    if (e.kind == EventKind::kSwitchConflict && !conflict) conflict = e;
    if (e.kind == EventKind::kSwitchRerouted) {
      EXPECT_FALSE(rerouted.has_value()) << "more than one follower rerouted";
      rerouted = e;
    }
  }
  ASSERT_TRUE(conflict.has_value());
  ASSERT_TRUE(rerouted.has_value());
  const std::set<int> pair{conflict->follower, static_cast<int>(conflict->value[0])};
  EXPECT_EQ(pair, (std::set<int>{0, 1}));
  EXPECT_GT(conflict->value[1], 300.0);
  EXPECT_LT(conflict->value[1], 450.0);
  EXPECT_TRUE(rerouted->follower == 0 || rerouted->follower == 1);
  EXPECT_EQ(r.team.eventTotal(EventKind::kSwitchStarted), 1);
  EXPECT_EQ(r.team.eventTotal(EventKind::kSwitchEnded), 1);
  // Every follower ends static in its line slot, where the slot is by the leader's recorded path.
  const Formation& line = r.team.formations()[1];
  for (std::size_t i = 0; i < r.team.followers().size(); ++i) {
    const FollowerState& f = r.team.followers()[i];
    EXPECT_EQ(f.mode, FollowerMode::kStatic) << "follower " << i;
    const Slot& s = line.slots[f.slot];
    // The leader drives straight along +x from the origin: the slot is at (d + p, q).
    const double d = r.team.leaderDistance();
    EXPECT_NEAR(f.pose.x, d + s.p, 1e-3) << "follower " << i;
    EXPECT_NEAR(f.pose.y, s.q, 1e-3) << "follower " << i;
  }
}
