// Clearance of a static formation behind a turning leader (control::clearanceBound and the
// Team's admissible curvature). Checked against a second method: slot poses from the reference
// arc (tests/reference_geometry.h, centre of turning) and footprint overlap by edge crossings
// and corner containment, not by separating axes as the library does.
#include <formations/control/clearance.h>
#include <formations/team.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <random>

#include "motion_check.h"
#include "reference_geometry.h"
#include "team_fixture.h"

namespace formations {
namespace {

namespace ft = formations::testing;

using Corners = std::array<std::array<double, 2>, 4>;

// The footprint of a body at slot (p, q) behind a leader at the origin heading +x whose path
// has constant curvature K: the path point p back along the arc, q along its left normal.
Corners footprint(double p, double q, double K, double length, double width) {
  const ft::RefPose on = ft::refArc({0.0, 0.0, 0.0}, K, p);
  const double c = std::cos(on.th), s = std::sin(on.th);
  const double x = on.x - s * q, y = on.y + c * q;
  Corners r;
  const double hl = 0.5 * length, hw = 0.5 * width;
  const double sl[4][2] = {{hl, hw}, {-hl, hw}, {-hl, -hw}, {hl, -hw}};
  for (int k = 0; k < 4; ++k) r[k] = {x + c * sl[k][0] - s * sl[k][1], y + s * sl[k][0] + c * sl[k][1]};
  return r;
}

double cross(const std::array<double, 2>& o, const std::array<double, 2>& a, const std::array<double, 2>& b) {
  return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
}

constexpr double kFlat = 1e-6;  // m²: cross products below this are rounding (coordinates ~1e3 m)

// Strictly inside a counter-clockwise convex polygon (by more than rounding).
bool strictlyInside(const std::array<double, 2>& pt, const Corners& poly) {
  for (int k = 0; k < 4; ++k)
    if (!(cross(poly[k], poly[(k + 1) % 4], pt) > kFlat)) return false;
  return true;
}

// Interiors meet: two edges cross properly, or a corner (or the centre) of one lies inside the other.
bool interiorsMeet(const Corners& a, const Corners& b) {
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      const auto &p1 = a[i], &p2 = a[(i + 1) % 4], &q1 = b[j], &q2 = b[(j + 1) % 4];
      const double d1 = cross(q1, q2, p1), d2 = cross(q1, q2, p2), d3 = cross(p1, p2, q1), d4 = cross(p1, p2, q2);
      // Signs beyond rounding (kFlat m²): collinear edges of one row are not a crossing.
      auto opposite = [](double x, double y) { return (x > kFlat && y < -kFlat) || (x < -kFlat && y > kFlat); };
      if (opposite(d1, d2) && opposite(d3, d4)) return true;
    }
  auto centre = [](const Corners& c) { return std::array<double, 2>{0.25 * (c[0][0] + c[1][0] + c[2][0] + c[3][0]), 0.25 * (c[0][1] + c[1][1] + c[2][1] + c[3][1])}; };
  for (int k = 0; k < 4; ++k)
    if (strictlyInside(a[k], b) || strictlyInside(b[k], a)) return true;
  return strictlyInside(centre(a), b) || strictlyInside(centre(b), a);
}

// issue 15's grid: 200 aircraft (17 m boxes) 40 m apart in p and q, 20 across (q = ±20 … ±380
// m) and 10 deep, behind an aircraft leader. Its limit-based bound is |K| <= 0.00158 1/m.
TeamSpec aircraftGrid(std::shared_ptr<control::LeaderController> controller) {
  Formation grid{"grid", {}};
  for (int row = 0; row < 10; ++row)
    for (int col = 0; col < 20; ++col) grid.slots.push_back({-40.0 * (row + 1), -380.0 + 40.0 * col});
  TeamSpec s = ft::basicSpec(std::move(controller), {grid});
  s.leaderPose = {0.0, 0.0, 0.0};
  return s;
}

// The grid's footprints, each grown by `grow` m in length and width.
std::vector<control::ClearanceMember> membersOf(const TeamSpec& s, double grow = 0.0) {
  std::vector<control::ClearanceMember> m{{0.0, 0.0, 17.0 + grow, 17.0 + grow}};
  for (const Slot& slot : s.formations.front().slots) m.push_back({slot.p, slot.q, 17.0 + grow, 17.0 + grow});
  return m;
}

// Pairs whose footprints meet at curvature K, by brute force over every pair.
int meetingPairs(const std::vector<control::ClearanceMember>& m, double K) {
  std::vector<Corners> c;
  for (const auto& x : m) c.push_back(footprint(x.p, x.q, K, x.length, x.width));
  int count = 0;
  for (std::size_t i = 0; i < c.size(); ++i)
    for (std::size_t j = i + 1; j < c.size(); ++j) count += interiorsMeet(c[i], c[j]) ? 1 : 0;
  return count;
}

TEST(Clearance, SlotPoseOnArcMatchesTheCentreOfTurning) {
  for (double K : {-0.02, -1e-7, 0.0, 3e-9, 0.00158, 0.3}) {
    for (double p : {0.0, -40.0, -400.0}) {
      for (double q : {0.0, 380.0, -17.5}) {
        const control::ClearancePose a = control::slotPoseOnArc(p, q, K);
        const ft::RefPose on = ft::refArc({0.0, 0.0, 0.0}, K, p);
        EXPECT_NEAR(a.x, on.x - std::sin(on.th) * q, 1e-9 * (1 + std::abs(p) + std::abs(q))) << K << " " << p << " " << q;
        EXPECT_NEAR(a.y, on.y + std::cos(on.th) * q, 1e-9 * (1 + std::abs(p) + std::abs(q))) << K << " " << p << " " << q;
        EXPECT_NEAR(a.theta, on.th, 1e-12);
      }
    }
  }
}

TEST(Clearance, GridBoundIsTightByBruteForceOverK) {
  const TeamSpec spec = aircraftGrid(std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1.0, 60.0, 0.0}}));
  const Team team(spec);
  const TeamClearance& c = team.clearance();
  const double limitK = team.admissible().limitCurvatureBound();
  std::printf("limit bound %.9g 1/m, clearance bound %.9g 1/m (slots %d and %d meet at K = %.9g)\n", limitK, c.K, c.a, c.b,
              c.contactK);
  EXPECT_NEAR(limitK, 0.00158, 1e-5);
  ASSERT_LT(c.K, limitK);
  EXPECT_EQ(team.admissible().curvatureBound(), c.K);
  // The binding pair: the outermost column's neighbours, on the inside of the turn.
  ASSERT_GE(c.a, 0);
  EXPECT_EQ(std::abs(spec.formations[0].slots[c.a].q), 380.0);
  EXPECT_EQ(spec.formations[0].slots[c.a].q, spec.formations[0].slots[c.b].q);
  const auto m = membersOf(spec);
  // Below the bound no pair meets at any K of either sign (a fine grid), just above it some do.
  for (int k = 0; k <= 400; ++k) {
    const double K = c.K * k / 400.0;
    ASSERT_EQ(meetingPairs(m, K), 0) << "K = " << K;
    ASSERT_EQ(meetingPairs(m, -K), 0) << "K = " << -K;
  }
  // Tight: the team keeps kClearanceGap between footprints. Grown by that gap, the footprints
  // stay apart up to the bound and meet just above it.
  const auto grown = membersOf(spec, control::kClearanceGap);
  EXPECT_EQ(meetingPairs(grown, c.K * (1 - 1e-9)), 0);
  EXPECT_EQ(meetingPairs(grown, -c.K * (1 - 1e-9)), 0);
  EXPECT_GT(meetingPairs(grown, c.contactK > 0 ? c.K * (1 + 1e-6) : -c.K * (1 + 1e-6)), 0);
  // The real footprints meet only a little beyond (the gap, 1 mm, is closed by then).
  EXPECT_GT(meetingPairs(m, c.contactK > 0 ? c.K * 1.001 : -c.K * 1.001), 0);
  // And the limit-based bound alone would let them meet.
  EXPECT_GT(meetingPairs(m, limitK), 0);
}

TEST(Clearance, MixedSizesAndTheLeaderBindByBruteForce) {
  // Random formations of mixed boxes: the bound separates "no pair meets" from "some pair meets".
  std::mt19937_64 rng(7);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  int bound = 0;
  for (int scene = 0; scene < 30; ++scene) {
    std::vector<control::ClearanceMember> m{{0.0, 0.0, uni(1, 6), uni(1, 4)}};
    for (int i = 0; i < 12; ++i) m.push_back({-uni(5, 60), uni(-40, 40), uni(1, 6), uni(1, 4)});
    bool apart = meetingPairs(m, 0.0) == 0;
    if (!apart) continue;
    const control::ClearanceBound b = control::clearanceBound(m, 0.2);
    if (!std::isfinite(b.K)) {
      for (int k = 0; k <= 200; ++k) ASSERT_EQ(meetingPairs(m, 0.2 * k / 200.0) + meetingPairs(m, -0.2 * k / 200.0), 0);
      continue;
    }
    ++bound;
    for (int k = 0; k <= 200; ++k) {
      ASSERT_EQ(meetingPairs(m, b.K * k / 200.0), 0) << "scene " << scene;
      ASSERT_EQ(meetingPairs(m, -b.K * k / 200.0), 0) << "scene " << scene;
    }
    EXPECT_GT(meetingPairs(m, (b.contactK > 0 ? 1 : -1) * b.K * (1 + 1e-4)), 0) << "scene " << scene << " K " << b.contactK << " pair " << b.a << " " << b.b;
  }
  EXPECT_GT(bound, 5);
}

TEST(Clearance, GridBehindATurningLeaderHasNoContacts) {
  // The leader asks for the limit-based bound (and beyond) both ways; the team holds it to the
  // clearance bound. Every follower-pair's footprints, from the poses, at every step.
  const double Klim = 0.00158;
  const TeamSpec spec = aircraftGrid(std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{
      {3.0, 60.0, 0.0}, {25.0, 60.0, Klim}, {25.0, 120.0, -Klim}, {20.0, 30.0, 0.01}, {10.0, 60.0, -0.01}}));
  Team team(spec);
  const double dt = 1.0 / 30.0;
  ft::MotionChecker motion(ft::limitsOf(spec), dt);
  motion.observe(0, ft::posesOf(team));
  std::int64_t contacts = 0;
  double maxK = 0.0, nearest = 1e300;
  const auto& types = team.vehicleTypes();
  for (int k = 0; k < static_cast<int>(83.0 / dt); ++k) {
    team.step(dt);
    motion.observe(k + 1, ft::posesOf(team));
    maxK = std::max(maxK, std::abs(team.leaderControls().K));
    std::vector<Corners> c;
    const auto& l = team.leaderPose();
    auto box = [](double x, double y, double th, double length, double width) {
      Corners r;
      const double cs = std::cos(th), sn = std::sin(th), hl = 0.5 * length, hw = 0.5 * width;
      const double sl[4][2] = {{hl, hw}, {-hl, hw}, {-hl, -hw}, {hl, -hw}};
      for (int j = 0; j < 4; ++j) r[j] = {x + cs * sl[j][0] - sn * sl[j][1], y + sn * sl[j][0] + cs * sl[j][1]};
      return r;
    };
    c.push_back(box(l.x, l.y, l.theta, types[team.leaderType()].length, types[team.leaderType()].width));
    for (const FollowerState& f : team.followers())
      c.push_back(box(f.pose.x, f.pose.y, f.pose.theta, types[f.type].length, types[f.type].width));
    for (std::size_t i = 0; i < c.size(); ++i)
      for (std::size_t j = i + 1; j < c.size(); ++j) {
        const double d = std::hypot(c[i][0][0] + c[i][2][0] - c[j][0][0] - c[j][2][0], c[i][0][1] + c[i][2][1] - c[j][0][1] - c[j][2][1]) / 2;
        nearest = std::min(nearest, d);
        if (d < 17.0 * std::sqrt(2.0) && interiorsMeet(c[i], c[j])) ++contacts;
      }
  }
  std::printf("leader |K| <= %.9g 1/m (clearance bound %.9g); nearest centres %.6g m; %lld contacts\n", maxK,
              team.clearance().K, nearest, static_cast<long long>(contacts));
  EXPECT_EQ(contacts, 0);
  EXPECT_LE(maxK, team.clearance().K);
  EXPECT_GT(maxK, 0.99 * team.clearance().K);  // it did turn at the bound
  EXPECT_TRUE(motion.ok()) << motion.report();
  EXPECT_EQ(team.limitViolations(), 0);
  EXPECT_EQ(team.eventTotal(EventKind::kFollowerClamped), 0);
}

// Random formations of a few hundred members: scattered, in rows (many columns at one p, as
// large teams are laid out), and with coincident and overlapping members. The culled search
// must give what the walk over every pair gives, to the bit, and the smallest first contact of
// every pair searched on its own (a brute force over all n² pairs), to the search's precision.
std::vector<control::ClearanceMember> randomLayout(std::mt19937_64& rng, int kind, int n) {
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  std::vector<control::ClearanceMember> m{{0.0, 0.0, 4.001, 2.001}};
  const int cols = 25;
  for (int i = 0; static_cast<int>(m.size()) < n; ++i) {
    switch (kind) {
      case 0:  // scattered, mixed sizes
        m.push_back({-uni(5.0, 200.0), uni(-150.0, 150.0), uni(1.0, 6.0), uni(1.0, 4.0)});
        break;
      case 1: {  // rows 8 m apart, columns 5 m apart (4 m × 2 m cars)
        const int r = i / cols, c = i % cols;
        m.push_back({-8.0 * (r + 1), 5.0 * (c - 0.5 * (cols - 1)), 4.001, 2.001});
        break;
      }
      case 2: {  // rows with jitter and a few odd sizes
        const int r = i / cols, c = i % cols;
        m.push_back({-8.0 * (r + 1) + uni(-0.5, 0.5), 5.0 * (c - 0.5 * (cols - 1)) + uni(-0.4, 0.4), uni(3.5, 4.5), uni(1.5, 2.5)});
        break;
      }
      default: {  // rows, some members on top of others (coincident) or half over a neighbour
        const int r = i / cols, c = i % cols;
        m.push_back({-8.0 * (r + 1), 5.0 * (c - 0.5 * (cols - 1)), 4.001, 2.001});
        if (uni(0.0, 1.0) < 0.05) m.push_back(m.back());
        if (uni(0.0, 1.0) < 0.05) m.push_back({m.back().p - 1.0, m.back().q + 0.5, 4.001, 2.001});
        break;
      }
    }
  }
  m.resize(static_cast<std::size_t>(n));
  std::shuffle(m.begin() + 1, m.end(), rng);
  return m;
}

TEST(Clearance, CulledSearchEqualsEveryPair) {
  std::mt19937_64 rng(11);
  int finite = 0, zero = 0, compared = 0;
  for (int scene = 0; scene < 12; ++scene) {
    const int kind = scene % 4;
    const auto m = randomLayout(rng, kind, 250);
    double maxQ = 0.0;
    for (const auto& x : m) maxQ = std::max(maxQ, std::abs(x.q));
    // From bounds a big team's limits give (|K|·max|q| < 1, where the search is culled) to
    // curvatures at which slots wrap round the centre of the turn.
    for (double kSearch : {0.05 / maxQ, 0.2 / maxQ, 0.9 / maxQ, 0.2}) {
      // Brute force: each pair on its own, over the whole search; with skipOverlapping, the
      // pairs that overlap at K = 0 (those searched up to 0 meet at 0) are left out.
      std::vector<double> pairK;
      std::vector<bool> pairOverlaps;
      for (std::size_t i = 0; i < m.size(); ++i)
        for (std::size_t j = i + 1; j < m.size(); ++j) {
          pairK.push_back(control::clearanceBound({m[i], m[j]}, kSearch).K);
          pairOverlaps.push_back(std::isfinite(pairK.back()) && control::clearanceBound({m[i], m[j]}, 0.0).K == 0.0);
        }
      for (bool skip : {false, true}) {
        const control::ClearanceBound culled = control::clearanceBound(m, kSearch, skip);
        const control::ClearanceBound every = control::detail::clearanceBoundEveryPair(m, kSearch, skip);
        ASSERT_EQ(std::memcmp(&culled.K, &every.K, sizeof(double)), 0) << "scene " << scene << " kSearch " << kSearch;
        ASSERT_EQ(culled.a, every.a) << "scene " << scene;
        ASSERT_EQ(culled.b, every.b) << "scene " << scene;
        ASSERT_EQ(std::memcmp(&culled.contactK, &every.contactK, sizeof(double)), 0) << "scene " << scene;
        double brute = std::numeric_limits<double>::infinity();
        for (std::size_t k = 0; k < pairK.size(); ++k)
          if (!(skip && pairOverlaps[k])) brute = std::min(brute, pairK[k]);
        if (std::isinf(brute)) {
          EXPECT_TRUE(std::isinf(culled.K)) << "scene " << scene;
        } else {
          EXPECT_NEAR(culled.K, brute, 1e-12 * brute) << "scene " << scene << " kSearch " << kSearch;
          // The pair named binds it, on its own too.
          EXPECT_NEAR(control::clearanceBound({m[culled.a], m[culled.b]}, kSearch, skip).K, brute, 1e-12 * brute);
          finite += culled.K > 0.0 ? 1 : 0;
          zero += culled.K == 0.0 ? 1 : 0;
        }
        ++compared;
      }
    }
  }
  std::printf("%d searches compared: %d bound by a contact in a turn, %d by overlapping members\n", compared, finite, zero);
  EXPECT_GT(finite, 30);
  EXPECT_GT(zero, 4);
}

}  // namespace
}  // namespace formations
