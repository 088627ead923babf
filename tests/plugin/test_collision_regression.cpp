// Collision-regression suite for acquisition: seeded random scenes in a real Bullet world. Every
// scene must end with every follower in a slot of its own (checked against the leader's path
// rebuilt here, tests/reference_geometry.h), zero vehicle contacts (Bullet's own contact
// manifolds, plus an independent brute-force rectangle-overlap check) and zero limit violations
// (the team's count, and every vehicle's motion from its poses alone, tests/motion_check.h).
#include <formations/bullet/formation_action.h>
#include <formations/bullet/plan_checker.h>
#include <gtest/gtest.h>

#include <btBulletDynamicsCommon.h>

#include "motion_check.h"
#include "reference_geometry.h"
#include "sweep_scene.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <ostream>
#include <random>
#include <string>

using namespace formations;

namespace {

// Exact overlap of two oriented rectangles by separating axes (the independent truth).
bool rectanglesOverlap(const geometry::Pose2& a, const geometry::Pose2& b, double hl, double hw) {
  const Eigen::Vector2d d = b.position() - a.position();
  const Eigen::Vector2d axes[4] = {a.tangent(), a.normal(), b.tangent(), b.normal()};
  for (const Eigen::Vector2d& ax : axes) {
    auto extent = [&](const geometry::Pose2& p) {
      return hl * std::abs(p.tangent().dot(ax)) + hw * std::abs(p.normal().dot(ax));
    };
    if (std::abs(d.dot(ax)) > extent(a) + extent(b)) return false;
  }
  return true;
}

// A planning request for follower f of `team`: from its pose at `speed` into its reference slot.
control::AcquisitionRequest acquisitionRequest(const Team& team, const FollowerState& f, double speed) {
  control::AcquisitionRequest r;
  r.follower = f.pose;
  r.followerSpeed = speed;
  r.limits = team.vehicleTypes()[f.type].limits;
  r.p = f.reference.p;
  r.q = f.reference.q;
  r.uL = team.leaderControls().u;
  r.KL = team.leaderControls().K;
  return r;
}

// Steps `team` for `moments` × 3 s; at the end of each 3 s, calls visit(i, plan) for every
// acquiring follower i without a committed curve, with the curve it would plan from there now.
template <class Visit>
void forEachWaitingCandidate(Team& team, int moments, Visit&& visit) {
  for (int k = 1; k <= moments * 180; ++k) {
    team.step(1.0 / 60.0);
    if (k % 180 != 0) continue;
    for (std::size_t i = 0; i < team.followers().size(); ++i) {
      const auto& f = team.followers()[i];
      if (f.mode != FollowerMode::kAcquiring || team.acquisition(i)) continue;
      const auto plan = control::planAcquisition(team.path(), acquisitionRequest(team, f, std::clamp(f.controls.u, 30.2, 119.7)));
      if (plan) visit(i, *plan);
    }
  }
}

struct Scene {
  TeamSpec spec;
  int followers = 0;
};

// 5–50 followers at random poses, behind or beside the leader, with random headings; the
// leader straight or turning (tests/sweep_scene.h).
Scene placeScene(std::mt19937_64& rng, int n, double K) { return {formations::testing::placeSweepScene(rng, n, K), n}; }

Scene makeScene(std::uint64_t seed, int minFollowers, int maxFollowers) {
  std::mt19937_64 rng(seed);
  const int n = std::uniform_int_distribution<int>(minFollowers, maxFollowers)(rng);
  return placeScene(rng, n, std::array<double, 3>{0.0, 0.0015, -0.0015}[seed % 3]);
}

// The scene of tests/benchmarks/bench_plan.cpp's BM_AcquireScene.
Scene benchmarkScene(int n, double K) { return {formations::testing::benchmarkSweepScene(n, K), n}; }

struct Outcome {
  int contactSteps = 0;
  int bruteOverlaps = 0;
  std::int64_t violations = 0;
  std::int64_t motionBreaches = 0;  // tests/motion_check.h on every vehicle's poses
  std::string motionReport;
  double leaderMismatch = 0.0;      // rebuilt leader path vs the leader's poses, m
  int inSlot = 0;                   // followers within 1e-2 m of a slot no other follower is nearest to
  double maxCompletionErr = 0.0;
  std::int64_t conflicts = 0, resolved = 0, unresolved = 0;
  std::int64_t checks = 0, samples = 0;
  std::int64_t swaps = 0;  // slot trades (kSlotsSwapped)
  std::int64_t plans = 0, staged = 0;  // committed curves; conflicts resolved by a staging slot
  double dMin = std::numeric_limits<double>::infinity(), dMax = 0.0, dSum = 0.0;  // Δd of committed curves, m
  double seconds = 0.0;
};

Outcome runScene(const Scene& scene, bool checking, double maxSeconds = 400.0) {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher(&config);
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
  auto team = std::make_unique<Team>(scene.spec);
  bullet::BulletPlanChecker checker(*team);
  checker.setEnabled(checking);
  team->setPlanChecker(&checker);
  bullet::FormationAction action(world, std::move(team));
  world.addAction(&action);
  const double dt = 1.0 / 60.0;
  Outcome o;
  const Team& t = action.team();
  formations::testing::MotionChecker motion(formations::testing::limitsOf(scene.spec), dt);
  motion.observe(0, formations::testing::posesOf(t));
  formations::testing::RefPath path({t.leaderPose().x, t.leaderPose().y, t.leaderPose().theta}, t.leaderDistance());
  double d = t.leaderDistance();
  int k = 0;
  for (; k < static_cast<int>(maxSeconds / dt); ++k) {
    world.stepSimulation(dt, 1, dt);
    motion.observe(k + 1, formations::testing::posesOf(t));
    path.append(t.leaderControls().K, t.leaderControls().u * dt);
    d += t.leaderControls().u * dt;
    const formations::testing::RefPose end = path.poseAt(d);
    o.leaderMismatch = std::max(o.leaderMismatch, std::hypot(end.x - t.leaderPose().x, end.y - t.leaderPose().y));
    if (!action.contacts().empty()) {
      if (o.contactSteps == 0 && std::getenv("FORMATIONS_DEBUG_CONTACTS")) {
        for (const auto& c : action.contacts()) {
          auto describe = [&](int v) {
            if (v < 0) return std::string("leader");
            const auto& f = t.followers()[v];
            return "f" + std::to_string(v) + " " + toString(f.mode) + (t.acquisition(v) ? " planned" : " unplanned") +
                   " u=" + std::to_string(f.controls.u) + " K=" + std::to_string(f.controls.K);
          };
          std::printf("first contact at t=%.2f d=%.1f: %s <-> %s depth %.2f\n", k * dt, t.leaderDistance(),
                      describe(c.a).c_str(), describe(c.b).c_str(), c.depth);
        }
      }
      ++o.contactSteps;
    }
    for (const Event& e : t.events()) {
      if (e.kind == EventKind::kAcquireCompleted) o.maxCompletionErr = std::max(o.maxCompletionErr, e.value[0]);
      if (e.kind == EventKind::kAcquireStarted || e.kind == EventKind::kAcquireReplanned) {
        ++o.plans;
        o.dMin = std::min(o.dMin, e.value[1]);
        o.dMax = std::max(o.dMax, e.value[1]);
        o.dSum += e.value[1];
      }
      if (e.kind == EventKind::kConflictResolved && e.value[0] >= 100) ++o.staged;
    }
    action.team().clearEvents();
    // Brute force over every pair, on the poses just written.
    const auto& fs = t.followers();
    for (std::size_t i = 0; i < fs.size(); ++i) {
      if (rectanglesOverlap(fs[i].pose, t.leaderPose(), 8.5, 8.5)) ++o.bruteOverlaps;
      for (std::size_t j = i + 1; j < fs.size(); ++j)
        if (rectanglesOverlap(fs[i].pose, fs[j].pose, 8.5, 8.5)) ++o.bruteOverlaps;
    }
    bool all = true;
    for (const auto& f : fs) all = all && f.mode == FollowerMode::kStatic;
    if (all) break;
  }
  o.seconds = k * dt;
  if (std::getenv("FORMATIONS_DEBUG_CONTACTS")) {
    for (std::size_t i = 0; i < t.followers().size(); ++i) {
      const auto& f = t.followers()[i];
      if (f.mode == FollowerMode::kStatic) continue;
      const Eigen::Vector2d slot = t.path().pointAt(t.leaderDistance() + f.reference.p, f.reference.q);
      const auto plan = control::planAcquisition(t.path(), acquisitionRequest(t, f, f.controls.u));
      std::string why = "no plan";
      if (plan) {
        const auto c = checker.firstConflict(t, i, *plan);
        why = c ? "conflict with " + std::to_string(c->first) + " at +" + std::to_string(c->second - plan->d0) +
                      " m (len " + std::to_string(plan->length) + ")"
                : "free";
      }
      std::printf("stuck f%zu at (%.0f, %.0f) th %.2f u %.1f K %.4f, slot (%.0f, %.0f) [%g, %g], %s\n", i, f.pose.x,
                  f.pose.y, f.pose.theta, f.controls.u, f.controls.K, slot.x(), slot.y(), f.reference.p, f.reference.q,
                  why.c_str());
    }
  }
  // In a slot: the nearest slot of the formation on the rebuilt path within 1e-2 m, and no two
  // followers nearest to the same slot (whichever slot the team says each holds).
  const std::vector<Slot>& slots = scene.spec.formations.front().slots;
  std::vector<int> nearest(t.followers().size(), -1), claims(slots.size(), 0);
  for (std::size_t i = 0; i < t.followers().size(); ++i) {
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t s = 0; s < slots.size(); ++s) {
      double x = 0.0, y = 0.0;
      path.pointAt(d + slots[s].p, slots[s].q, x, y);
      const double e = std::hypot(t.followers()[i].pose.x - x, t.followers()[i].pose.y - y);
      if (e < best) {
        best = e;
        nearest[i] = static_cast<int>(s);
      }
    }
    if (best <= 1e-2) ++claims[static_cast<std::size_t>(nearest[i])];
    else nearest[i] = -1;
  }
  for (std::size_t i = 0; i < t.followers().size(); ++i)
    if (nearest[i] >= 0 && claims[static_cast<std::size_t>(nearest[i])] == 1 && t.followers()[i].mode == FollowerMode::kStatic)
      ++o.inSlot;
  o.motionBreaches = motion.breachCount();
  o.motionReport = motion.report();
  o.violations = t.limitViolations();
  o.conflicts = t.eventTotal(EventKind::kAcquireConflict);
  o.resolved = t.eventTotal(EventKind::kConflictResolved);
  o.unresolved = t.eventTotal(EventKind::kConflictUnresolved);
  o.swaps = t.eventTotal(EventKind::kSlotsSwapped);
  o.checks = checker.checks();
  o.samples = checker.samples();
  world.removeAction(&action);
  return o;
}

// Seeds that ever failed are kept here by name, so they run forever after (in CI too), with the
// follower range they failed with.
struct Kept {
  std::uint64_t seed;
  int minFollowers, maxFollowers;
};
void PrintTo(const Kept& k, std::ostream* os) { *os << "seed " << k.seed << " (" << k.minFollowers << "-" << k.maxFollowers << ")"; }
constexpr Kept kRegressionSeeds[] = {
    {0, 5, 20},
    // Sweep seeds (5–50 followers) that failed before two-segment approaches (followers stuck
    // beside or between held slots whose direct curves crossed them, mostly behind a turning
    // leader) and fallback motions re-chosen before an overlap (contacts between waiting
    // followers). Each takes 1–8 s of CPU (scripts/collision-sweep's 100 scenes: 180 s).
    {2, 5, 50},  {5, 5, 50},  {15, 5, 50}, {20, 5, 50}, {22, 5, 50}, {25, 5, 50}, {34, 5, 50}, {38, 5, 50},
    {54, 5, 50}, {57, 5, 50}, {69, 5, 50}, {72, 5, 50}, {81, 5, 50}, {89, 5, 50}, {90, 5, 50}, {96, 5, 50},
    // Found by sweeping seeds 101–300 after slot swaps came in: after a swap, the blocked
    // follower staged in the very slot its swap partner was heading for, each then holding the
    // other's slot (fixed by Team::tradeStages).
    {108, 5, 50},
};

// FORMATIONS_COLLISION_SWEEP: the full sweep (5–50 followers, 100 seeds), a separate command
// (scripts/collision-sweep); otherwise the CI part (100 seeds of 5–20 followers).
#ifdef FORMATIONS_COLLISION_SWEEP
constexpr int kMinFollowers = 5, kMaxFollowers = 50;
constexpr std::uint64_t kSeeds = 100;
#else
constexpr int kMinFollowers = 5, kMaxFollowers = 20;
constexpr std::uint64_t kSeeds = 100;
#endif

class CollisionRegression : public ::testing::TestWithParam<std::uint64_t> {};
class KeptRegression : public ::testing::TestWithParam<Kept> {};

// What every scene must end with: no contact (Bullet's, and brute force), no limit violation,
// all `followers` in their slots, completion errors <= 1e-2 m.
void expectAllInSlots(const Outcome& o, int followers) {
  EXPECT_EQ(o.contactSteps, 0) << "Bullet reported vehicle contacts";
  EXPECT_EQ(o.bruteOverlaps, 0) << "brute-force footprint overlaps";
  EXPECT_EQ(o.violations, 0);
  EXPECT_EQ(o.motionBreaches, 0) << o.motionReport;
  EXPECT_LT(o.leaderMismatch, 1e-7);
  EXPECT_EQ(o.inSlot, followers) << "followers not in their slots after " << o.seconds << " s";
  EXPECT_LE(o.maxCompletionErr, 1e-2);
}

// Aircraft holding `slots` (the only formation), all in their slots but `newcomer`, which
// starts at `start`.
Scene heldSlots(const std::vector<Slot>& slots, std::size_t newcomer, const geometry::Pose2& start) {
  Scene s{formations::testing::sweepLeader(0.0), static_cast<int>(slots.size())};
  s.spec.formations = {{"held", slots}};
  s.spec.schedule = {{0.0, "held"}};
  s.spec.followers.assign(slots.size(), {"aircraft", std::nullopt});
  s.spec.followers[newcomer].pose = start;
  return s;
}

void expectInFormation(std::uint64_t seed, const Scene& scene) {
  const Outcome o = runScene(scene, true);
  expectAllInSlots(o, scene.followers);
  ::testing::Test::RecordProperty("followers", scene.followers);
  ::testing::Test::RecordProperty("conflicts", std::to_string(o.conflicts));
  ::testing::Test::RecordProperty("completion_err_max_m", std::to_string(o.maxCompletionErr));
  std::printf("seed %llu: %d followers, in formation after %.1f s, conflicts %lld resolved %lld (%lld by staging) "
              "unresolved %lld, completion error %.2g m, %lld plans with dd %.0f/%.0f/%.0f m (min/mean/max), "
              "%lld swaps, %lld checks, %lld samples\n",
              static_cast<unsigned long long>(seed), scene.followers, o.seconds,
              static_cast<long long>(o.conflicts), static_cast<long long>(o.resolved),
              static_cast<long long>(o.staged), static_cast<long long>(o.unresolved), o.maxCompletionErr,
              static_cast<long long>(o.plans), o.dMin, o.plans ? o.dSum / static_cast<double>(o.plans) : 0.0, o.dMax,
              static_cast<long long>(o.swaps), static_cast<long long>(o.checks), static_cast<long long>(o.samples));
}

}  // namespace

TEST_P(CollisionRegression, SceneEndsInFormationWithoutContacts) {
  expectInFormation(GetParam(), makeScene(GetParam(), kMinFollowers, kMaxFollowers));
}

TEST_P(KeptRegression, SceneEndsInFormationWithoutContacts) {
  const Kept k = GetParam();
  expectInFormation(k.seed, makeScene(k.seed, k.minFollowers, k.maxFollowers));
}

INSTANTIATE_TEST_SUITE_P(Seeds, CollisionRegression, ::testing::Range<std::uint64_t>(1, kSeeds + 1));
INSTANTIATE_TEST_SUITE_P(Kept, KeptRegression, ::testing::ValuesIn(kRegressionSeeds));

// BM_AcquireScene/straight/50 once left one follower in a gap inside the formation, keeping pace
// with it for ever (every curve into its slot and every staging slot near it blocked).
TEST(KeptScene, BenchmarkStraight50EndsInFormation) { expectInFormation(1050, benchmarkScene(50, 0.0)); }

// Followers packed in a block (3.4 m between wingtips, 6 m nose to tail), as on an apron: the
// first to plan sits inside the block, where every curve out meets a neighbour that is still
// waiting, and the gaps are narrower than two default inflations of the checker's boxes.
TEST(KeptScene, PackedBlockEndsInFormation) {
  for (int n : {14, 35, 50})
    for (double K : {0.0, 0.0015}) {
      SCOPED_TRACE("packed block of " + std::to_string(n) + ", K = " + std::to_string(K));
      expectInFormation(2000 + n, Scene{formations::testing::packedSweepScene(n, K), n});
    }
}

TEST(CollisionChecking, CrossingCurvesCollideWithoutCheckingAndNotWithIt) {
  // Two followers mirrored about the leader's line, heading across it: their shortest Hermite
  // curves to the opposite-side slots cross at the same leader distance.
  Scene s{formations::testing::sweepLeader(0.0), 2};
  s.spec.formations = {{"pair", {{-60.0, -60.0}, {-60.0, 60.0}}}};
  s.spec.schedule = {{0.0, "pair"}};
  s.spec.followers = {{"aircraft", geometry::Pose2{-300.0, 120.0, -0.6}},
                      {"aircraft", geometry::Pose2{-300.0, -120.0, 0.6}}};
  s.spec.assignSlots = false;  // keep the crossing assignment: slot i for follower i
  const Outcome off = runScene(s, false, 120.0);
  const Outcome on = runScene(s, true, 120.0);
  // Slot assignment alone also removes this crossing (least total distance never crosses).
  s.spec.assignSlots = true;
  const Outcome assigned = runScene(s, false, 120.0);
  EXPECT_EQ(assigned.contactSteps, 0);
  EXPECT_EQ(assigned.inSlot, 2);
  EXPECT_GT(off.contactSteps, 0) << "the constructed scene should collide without checking";
  EXPECT_EQ(off.motionBreaches + on.motionBreaches + assigned.motionBreaches, 0) << off.motionReport << on.motionReport;
  EXPECT_EQ(on.contactSteps, 0);
  EXPECT_EQ(on.bruteOverlaps, 0);
  EXPECT_GE(on.conflicts, 1);
  EXPECT_EQ(on.inSlot, 2);
  std::printf("crossing: without checking %d contact steps, with checking %d (conflicts %lld, resolved %lld)\n",
              off.contactSteps, on.contactSteps, static_cast<long long>(on.conflicts),
              static_cast<long long>(on.resolved));
}

TEST(CollisionChecking, BlockedSlotIsReachedThroughAStagingSlot) {
  // The middle slot of a 3 × 3 grid, every other slot already held, and its follower straight
  // behind the formation: every direct curve (both end headings along the column) runs through
  // the slot behind it, so only a two-segment approach (a staging slot in the gaps, then a
  // short entry) gets it in without contact.
  std::vector<Slot> grid;
  for (int k = 0; k < 9; ++k) grid.push_back({-60.0 * (k / 3 + 1), 60.0 * (k % 3 - 1)});
  const Outcome o = runScene(heldSlots(grid, 4, {-500.0, 0.0, 0.0}), true, 200.0);  // slot 4: p = −120, q = 0
  expectAllInSlots(o, 9);
  EXPECT_GE(o.staged, 1) << "the direct curve was expected to be blocked";
  EXPECT_GE(o.plans, 2);  // the staging segment and the entry
  std::printf("blocked slot: %lld plans, %lld resolved by staging, in formation after %.1f s\n",
              static_cast<long long>(o.plans), static_cast<long long>(o.staged), o.seconds);
}

// Distance between two disjoint rectangles (half extents hl × hw about their poses, hl along
// the heading), brute force over vertex–edge pairs; 0 if they overlap.
double rectangleDistance(const geometry::Pose2& a, const geometry::Pose2& b, double hl, double hw) {
  if (rectanglesOverlap(a, b, hl, hw)) return 0.0;
  auto corners = [&](const geometry::Pose2& p) {
    std::array<Eigen::Vector2d, 4> c;
    for (int k = 0; k < 4; ++k)
      c[k] = p.position() + ((k & 1) ? hl : -hl) * p.tangent() + ((k & 2) ? hw : -hw) * p.normal();
    return std::array<Eigen::Vector2d, 4>{c[0], c[1], c[3], c[2]};  // in order around the rectangle
  };
  auto toSegment = [](const Eigen::Vector2d& x, const Eigen::Vector2d& s0, const Eigen::Vector2d& s1) {
    const double t = std::clamp((x - s0).dot(s1 - s0) / (s1 - s0).squaredNorm(), 0.0, 1.0);
    return (x - (s0 + t * (s1 - s0))).norm();
  };
  const auto ca = corners(a), cb = corners(b);
  double d = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 4; ++k)
    for (int e = 0; e < 4; ++e) {
      d = std::min(d, toSegment(ca[k], cb[e], cb[(e + 1) % 4]));
      d = std::min(d, toSegment(cb[k], ca[e], ca[(e + 1) % 4]));
    }
  return d;
}

TEST(CollisionChecking, InflationShrinksBelowTheGapsOfAPackedStart) {
  // The default inflation (a quarter of the 8.5 m half-width) where vehicles start far apart;
  // in the packed block, inflated boxes must not meet at the start (every pair's distance with
  // both boxes grown by δ, by brute force), and δ is not needlessly small.
  {
    const Scene s = makeScene(4, 20, 30);
    Team team(s.spec);
    EXPECT_EQ(bullet::BulletPlanChecker(team).inflation(), 0.25 * 8.5);
  }
  const TeamSpec spec = formations::testing::packedSweepScene(35, 0.0);
  Team team(spec);
  const bullet::BulletPlanChecker checker(team);
  std::vector<geometry::Pose2> poses{team.leaderPose()};
  for (const auto& f : team.followers()) poses.push_back(f.pose);
  double gap = std::numeric_limits<double>::infinity();
  for (std::size_t a = 0; a < poses.size(); ++a)
    for (std::size_t b = a + 1; b < poses.size(); ++b) {
      gap = std::min(gap, rectangleDistance(poses[a], poses[b], 8.5, 8.5));
      const double grown = 8.5 + checker.inflation();
      EXPECT_GT(rectangleDistance(poses[a], poses[b], grown, grown), 0.0) << "bodies " << a << " and " << b;
    }
  ASSERT_LT(gap, 2.0 * 0.25 * 8.5) << "the block is not packed tighter than the default inflation";
  EXPECT_GT(checker.inflation(), 0.3 * gap);  // not needlessly small (the headings differ by at most 0.04 rad)
  std::printf("packed start: smallest gap %.3f m, inflation %.3f m (default %.3f m)\n", gap, checker.inflation(), 0.25 * 8.5);
}

TEST(CollisionChecking, InflatedBoxesOfCarsTurnedTowardsEachOtherDoNotMeet) {
  // Two 4.5 m × 1.8 m cars side by side, 3.2 m apart, noses turned towards each other (+0.20
  // and −0.23 rad): 0.47 m between their footprints, just over twice the default δ (0.225 m).
  // Boxes turned against each other lose more than 2δ of their gap when both grow by δ, so the
  // inflation must still shrink, or every motion of either conflicts from the first sample on.
  TeamSpec s;
  s.vehicleTypes = {VehicleType{"car", {1.0, 16.0, 0.2}, 4.5, 1.8, 1.5, 2.5, ""}};  // name, limits, L, W, H, r
  s.leaderType = "car";
  s.leaderPose = {0.0, 0.0, 0.0};
  s.controller = std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1.0, 8.0, 0.0}});
  s.formations = {{"pair", {{-10.0, -2.0}, {-10.0, 2.0}}}};
  s.schedule = {{0.0, "pair"}};
  const geometry::Pose2 a{-49.5, 3.2, 0.2007}, b{-49.5, 6.4, -0.2347};
  s.followers = {{"car", a}, {"car", b}};
  Team team(s);
  bullet::BulletPlanChecker checker(team);
  const double gap = rectangleDistance(a, b, 2.25, 0.9);
  ASSERT_GT(gap, 2.0 * 0.25 * 0.9) << "the pair is not the case of a gap just over 2δ";
  const double d = checker.inflation();
  EXPECT_GT(rectangleDistance(a, b, 2.25 + d, 0.9 + d), 0.0) << "inflated by " << d << " m, the boxes meet";
  EXPECT_GT(d, 0.25 * gap);  // not needlessly small: 0.28 of the gap for boxes at 45°, more here
  // The checker agrees that neither is in conflict yet: over a horizon in which the inflated
  // boxes close by at most half their distance (each corner moving at most u·(1 + ρ·K_max),
  // ρ the inflated half-diagonal), no motion of car 0 can reach car 1.
  const double inflatedGap = rectangleDistance(a, b, 2.25 + d, 0.9 + d);
  const double rate = 1.0 + std::hypot(2.25 + d, 0.9 + d) * 0.2;
  const double uL = team.leaderControls().u, ua = 16.0, ub = team.followers()[1].controls.u;
  const double horizon = 0.5 * inflatedGap / (rate * (ua + ub)) * uL;  // m of leader distance
  for (const double K : {-0.2, 0.0, 0.2}) {
    EXPECT_FALSE(checker.firstConflictMotion(team, 0, {ua, K}, horizon).has_value()) << "K = " << K;
    EXPECT_FALSE(checker.firstConflictMotion(team, 0, {1.0, K}, horizon).has_value()) << "K = " << K;
  }
  std::printf("cars turned towards each other: gap %.3f m, inflation %.3f m (default %.3f m)\n", gap, d, 0.25 * 0.9);
}

TEST(CollisionChecking, EnclosedSlotIsReachedBySwappingWithANeighbour) {
  // Two dense rows of five slots (22 m apart across for 17 m aircraft, 24 m between the rows),
  // every slot held but the middle of the front row, whose follower starts far out to the side.
  // Every way into that slot passes a neighbour (the staging gaps are too narrow), so only
  // trading slots along the row gets it in: the neighbour between moves one slot inwards, the
  // newcomer takes the slot it left, and so on to the open end of the row.
  std::vector<Slot> rows;
  for (int k = 0; k < 10; ++k) rows.push_back({-40.0 - 24.0 * (k / 5), 22.0 * (k % 5 - 2)});
  const Outcome o = runScene(heldSlots(rows, 2, {-40.0, 300.0, 0.0}), true, 300.0);  // slot 2: p = −40, q = 0
  expectAllInSlots(o, 10);
  EXPECT_GE(o.swaps, 1) << "the slot was expected to be reachable only by a swap";
  std::printf("enclosed slot: %lld swaps, %lld plans, in formation after %.1f s\n", static_cast<long long>(o.swaps),
              static_cast<long long>(o.plans), o.seconds);
}

TEST(CollisionChecking, CheckerFindsEveryOverlapThatBruteForceFinds) {
  // Candidate curves of every acquiring follower in sweep scenes at a few moments, against the
  // team's predicted motion: wherever dense brute-force sampling (every 10 cm of d, exact
  // rectangles) finds an overlap, the checker (inflated boxes, chunked culling, conservative
  // advancement) must report a conflict; and a conflict it reports must be a real overlap of
  // the inflated boxes at the reported d.
  int overlapping = 0, free = 0, conservative = 0;
  for (std::uint64_t seed : {3u, 7u, 11u}) {
    const Scene scene = makeScene(seed, 20, 30);
    Team team(scene.spec);
    bullet::BulletPlanChecker checker(team);
    team.setPlanChecker(&checker);
    const double half = 8.5, grown = half + checker.inflation();
    forEachWaitingCandidate(team, 3, [&](std::size_t i, const control::AcquisitionPlan& plan) {
      const auto conflict = checker.firstConflict(team, i, plan);
      // The window the checker covers: the curve, and the slot while others' curves still run.
      double end = plan.d0 + plan.length;
      for (std::size_t j = 0; j < team.followers().size(); ++j)
        if (const auto* o = team.acquisition(j); o && j != i) end = std::max(end, o->d0 + o->length);
      const double d1 = plan.d0 + plan.length;
      auto self = [&](double d) { return d <= d1 ? plan.poseAt(d) : team.slotPose(d + plan.p, plan.q); };
      bool overlap = false;
      for (double d = plan.d0; d <= end && !overlap; d += 0.1)
        for (int v = -1; v < static_cast<int>(team.followers().size()) && !overlap; ++v)
          if (v != static_cast<int>(i)) overlap = rectanglesOverlap(self(d), team.predictPose(v, d), half, half);
      if (overlap) {
        ++overlapping;
        EXPECT_TRUE(conflict.has_value()) << "seed " << seed << " follower " << i << ": overlap missed";
      } else {
        ++free;
        if (conflict) ++conservative;
      }
      if (conflict) {
        EXPECT_TRUE(rectanglesOverlap(self(conflict->second), team.predictPose(conflict->first, conflict->second),
                                      grown, grown))
            << "seed " << seed << " follower " << i << ": reported conflict is not an inflated overlap";
      }
    });
  }
  EXPECT_GT(overlapping, 0) << "no overlapping candidate: the test proves nothing";
  EXPECT_GT(free, 0);
  std::printf("checker vs brute force: %d overlapping candidates (all found), %d free (%d reported, inflation)\n",
              overlapping, free, conservative);
}

TEST(CollisionChecking, KeptGridPointsNeverGoStale) {
  // The checker keeps the other vehicles' cull-grid points across checks for as long as their
  // Team::predictionStamp is unchanged. Its answers must be those of a new checker, which keeps
  // nothing: after the team's own planning in a step, and right after a disturbance moved a
  // vehicle within the step (a waiting follower put onto the candidate's start: a conflict with
  // it from the first sample, where its old points lie far away).
  int compared = 0, moved = 0;
  for (std::uint64_t seed : {3u, 7u}) {
    const Scene scene = makeScene(seed, 20, 30);
    Team team(scene.spec);
    bullet::BulletPlanChecker checker(team);
    team.setPlanChecker(&checker);
    auto sameAsFresh = [&](std::size_t i, const control::AcquisitionPlan& plan) {
      bullet::BulletPlanChecker fresh(team);
      const auto kept = checker.firstConflict(team, i, plan);
      const auto none = fresh.firstConflict(team, i, plan);
      EXPECT_EQ(kept.has_value(), none.has_value()) << "seed " << seed << " follower " << i;
      if (kept && none) {
        EXPECT_EQ(kept->first, none->first);
        EXPECT_EQ(kept->second, none->second);
      }
      ++compared;
      return none;
    };
    forEachWaitingCandidate(team, 2, [&](std::size_t i, const control::AcquisitionPlan& plan) {
      const auto& f = team.followers()[i];
      sameAsFresh(i, plan);
      // The waiting follower farthest from this one, moved onto its start.
      std::size_t far = i;
      double farthest = 0.0;
      for (std::size_t j = 0; j < team.followers().size(); ++j) {
        const auto& o = team.followers()[j];
        const double dist = (o.pose.position() - f.pose.position()).norm();
        if (j != i && o.mode == FollowerMode::kAcquiring && !team.acquisition(j) && dist > farthest) {
          far = j;
          farthest = dist;
        }
      }
      if (far == i || farthest < 500.0) return;
      const Eigen::Vector2d shift = f.pose.position() - team.followers()[far].pose.position();
      team.disturb(far, shift.x(), shift.y(), 0.0);
      const auto conflict = sameAsFresh(i, plan);
      if (conflict && conflict->first == static_cast<int>(far) && conflict->second == plan.d0) ++moved;
    });
  }
  EXPECT_GT(compared, 10);
  EXPECT_GT(moved, 0) << "no disturbance reached a check: the test proves nothing";
  std::printf("kept grid points vs a new checker: %d checks compared, %d right after a vehicle was moved\n", compared,
              moved);
}

// Far from the origin. The same acquisition scenes, moved 100 km out (along the diagonal, so
// both coordinates are large), with checking in this test's Bullet precision
// (bullet::kPrecision: formations_collision_tests is double, _float single). They must end
// as they do at the origin, with no contact by Bullet's manifolds or by brute force, and with
// the same counts of conflicts, plans, swaps, checks and samples: the core decides in double
// and the checker asks Bullet in a frame centred on the candidate. kFarCounts holds those
// counts once more, as the double-precision build found them, so that both precisions are held
// to the same numbers.
namespace {

const char* precisionName() { return bullet::kPrecision == bullet::Precision::kDouble ? "double" : "single"; }

Scene shifted(Scene s, double dx, double dy) {
  s.spec.leaderPose.x += dx;
  s.spec.leaderPose.y += dy;
  for (auto& f : s.spec.followers)
    if (f.pose) {
      f.pose->x += dx;
      f.pose->y += dy;
    }
  return s;
}

struct FarCase {
  const char* name;
  Scene (*make)();
  std::int64_t conflicts, plans, swaps, checks, samples;  // as the double-precision build counts them
};

void PrintTo(const FarCase& c, std::ostream* os) { *os << c.name; }

const FarCase kFarCases[] = {
    {"seed3", [] { return makeScene(3, 5, 20); }, 12, 25, 0, 730, 56324},
    {"seed7", [] { return makeScene(7, 5, 20); }, 11, 24, 0, 398, 18771},
    {"packed14", [] { return Scene{formations::testing::packedSweepScene(14, 0.0), 14}; }, 10, 19, 0, 553, 63691},
    {"packed14_turning", [] { return Scene{formations::testing::packedSweepScene(14, 0.0015), 14}; }, 11, 15, 0, 427, 42646},
};

class FarFromOrigin : public ::testing::TestWithParam<FarCase> {};

}  // namespace

TEST_P(FarFromOrigin, SceneEndsAsAtTheOriginWithoutContacts) {
  const FarCase& c = GetParam();
  const Scene scene = c.make();
  const double offset = 1e5 / std::sqrt(2.0);
  const Outcome near = runScene(scene, true);
  const Outcome far = runScene(shifted(scene, offset, offset), true);
  SCOPED_TRACE(std::string(c.name) + " 100 km from the origin, Bullet precision " + precisionName());
  expectAllInSlots(far, scene.followers);
  EXPECT_EQ(far.conflicts, near.conflicts);
  EXPECT_EQ(far.resolved, near.resolved);
  EXPECT_EQ(far.unresolved, near.unresolved);
  EXPECT_EQ(far.plans, near.plans);
  EXPECT_EQ(far.staged, near.staged);
  EXPECT_EQ(far.swaps, near.swaps);
  EXPECT_EQ(far.checks, near.checks);
  EXPECT_EQ(far.samples, near.samples);
  EXPECT_DOUBLE_EQ(far.seconds, near.seconds);
  std::printf("%s (%s): far conflicts %lld plans %lld swaps %lld checks %lld samples %lld, in formation after %.2f s\n",
              c.name, precisionName(), static_cast<long long>(far.conflicts), static_cast<long long>(far.plans),
              static_cast<long long>(far.swaps), static_cast<long long>(far.checks),
              static_cast<long long>(far.samples), far.seconds);
  EXPECT_EQ(far.conflicts, c.conflicts);
  EXPECT_EQ(far.plans, c.plans);
  EXPECT_EQ(far.swaps, c.swaps);
  EXPECT_EQ(far.checks, c.checks);
  EXPECT_EQ(far.samples, c.samples);
}

INSTANTIATE_TEST_SUITE_P(Scenes, FarFromOrigin, ::testing::ValuesIn(kFarCases),
                         [](const ::testing::TestParamInfo<FarCase>& i) { return std::string(i.param.name); });
