#include <formations/control/hermite.h>
#include <formations/geometry/arc.h>
#include <formations/team.h>
#include <gtest/gtest.h>

#include <array>
#include <random>

#include "motion_check.h"
#include "team_fixture.h"

using namespace formations;
namespace ft = formations::testing;

TEST(Hermite, ControlsMatchFiniteDifferencesOfTheCurve) {
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> c(-300.0, 300.0), len(50.0, 800.0), tau(0.01, 0.99), uL(20.0, 100.0);
  for (int k = 0; k < 300; ++k) {
    control::HermiteCurve h{{c(rng), c(rng)}, {c(rng), c(rng)}, {c(rng), c(rng)}, {c(rng), c(rng)}};
    const double L = len(rng), t = tau(rng), u = uL(rng);
    const auto ctl = control::hermiteControls(u, h, L, t);
    ASSERT_TRUE(ctl);
    // The follower's position as a function of the leader distance d = d0 + τ·Δd, differenced
    // in d (h = 1e-3·Δd) with Richardson extrapolation; the leader moves at u, so speed = u·|dX/dd|.
    auto X = [&](double dd) { return h.point(dd / L); };
    const double d = t * L, e = 1e-3 * L;
    auto derivs = [&](double step, Eigen::Vector2d& v, Eigen::Vector2d& a) {
      v = (X(d + step) - X(d - step)) / (2 * step);
      a = (X(d + step) - 2 * X(d) + X(d - step)) / (step * step);
    };
    Eigen::Vector2d v1, a1, v2, a2;
    derivs(e, v1, a1);
    derivs(2 * e, v2, a2);
    const Eigen::Vector2d v = (4 * v1 - v2) / 3, a = (4 * a1 - a2) / 3;
    const double speed = v.norm();
    EXPECT_NEAR(ctl->u, u * speed, 1e-8 * u * speed);
    EXPECT_NEAR(ctl->K, (v.x() * a.y() - v.y() * a.x()) / std::pow(speed, 3), 1e-7 * std::abs(ctl->K) + 1e-12);
  }
}

TEST(Hermite, PlanIsTheShortestWithinLimitsAndSpeedContinuous) {
  geometry::LeaderPath path(geometry::Pose2{0, 0, 0}, 0.0);
  path.append(0.002, 50.0, 60.0);
  control::AcquisitionRequest r;
  r.follower = {-150.0, 90.0, -0.8};
  r.followerSpeed = 45.0;
  r.limits = {30.0, 120.0, 0.01};
  r.p = -60.0;
  r.q = -60.0;
  r.uL = 60.0;
  r.KL = 0.002;
  const auto plan = control::planAcquisition(path, r);
  ASSERT_TRUE(plan);
  // Dense independent check of the limits (4096 points, not the planner's 256).
  for (int k = 0; k <= 4096; ++k) {
    const auto c = control::hermiteControls(r.uL, plan->curve, plan->length, k / 4096.0);
    ASSERT_TRUE(c);
    EXPECT_LE(std::abs(c->K), r.limits.K_max);
    EXPECT_GE(c->u, r.limits.u_min);
    EXPECT_LE(c->u, r.limits.u_max);
  }
  // Speed continuous at both ends (docs/paper-notes.md on R1 and R4): u(0) = the follower's speed, u(1) = u_L·N1.
  EXPECT_NEAR(control::hermiteControls(r.uL, plan->curve, plan->length, 0.0)->u, 45.0, 1e-9);
  EXPECT_NEAR(control::hermiteControls(r.uL, plan->curve, plan->length, 1.0)->u, 60.0 * (1 + 60.0 * 0.002), 1e-9);
  // Starts at the follower, heading along it; ends in the slot on the predicted arc.
  EXPECT_NEAR((plan->curve.P1 - r.follower.position()).norm(), 0.0, 1e-12);
  const geometry::Pose2 start = plan->poseAt(plan->d0);
  EXPECT_NEAR(geometry::wrapAngle(start.theta - r.follower.theta), 0.0, 1e-12);
  const geometry::Pose2 leaderThen = geometry::advanceArc(path.endPose(), 0.002, plan->length + r.p);
  const Eigen::Vector2d slot = leaderThen.position() + r.q * leaderThen.normal();
  EXPECT_NEAR((plan->curve.P4 - slot).norm(), 0.0, 1e-9);
  // Shortest: a clearly shorter curve breaks a limit somewhere.
  control::AcquisitionRequest shorter = r;
  shorter.maxLength = plan->length * 0.97;
  EXPECT_FALSE(control::planAcquisition(path, shorter));
  RecordProperty("chosen_length_m", std::to_string(plan->length));
}

namespace {

// Eq. 12 written in the power basis, not hermite.cpp's Hermite basis: C(τ) = a + b·τ + c·τ² + e·τ³
// with C(0) = P1, C(1) = P4, C'(0) = T1, C'(1) = T4.
struct PowerCubic {
  Eigen::Vector2d a, b, c, e;
  PowerCubic(const Eigen::Vector2d& P1, const Eigen::Vector2d& P4, const Eigen::Vector2d& T1, const Eigen::Vector2d& T4)
      : a(P1), b(T1), c(3.0 * (P4 - P1) - 2.0 * T1 - T4), e(2.0 * (P1 - P4) + T1 + T4) {}
  Eigen::Vector2d d1(double t) const { return b + 2.0 * c * t + 3.0 * e * t * t; }
  Eigen::Vector2d d2(double t) const { return 2.0 * c + 6.0 * e * t; }
};

// The curve of an acquisition over Δd = `length` as Eqs. 12–14 and docs/paper-notes.md define it, built from
// the request alone: P1 the follower's position, T1 = Δd·(u_f/u_L)·its heading; the slot where
// the leader will be after Δd + p: on the straight prehistory of an empty path behind the leader
// (K = 0 there), on the arc of K_L ahead of it (reference_geometry's arc); T4 = Δd·N1·the path
// tangent there, N1 = 1 − q·K.
PowerCubic curveFor(const control::AcquisitionRequest& r, const ft::RefPose& leader, double length) {
  const double ahead = length + r.p;
  const double K = ahead > 0.0 ? r.KL : 0.0;
  const ft::RefPose base = ft::refArc(leader, K, ahead);
  const Eigen::Vector2d tangent(std::cos(base.th), std::sin(base.th)), normal(-std::sin(base.th), std::cos(base.th));
  const Eigen::Vector2d P4 = Eigen::Vector2d(base.x, base.y) + r.q * normal;
  const Eigen::Vector2d T1 = length * (r.followerSpeed / r.uL) * Eigen::Vector2d(std::cos(r.follower.theta), std::sin(r.follower.theta));
  return PowerCubic(r.follower.position(), P4, T1, length * (1.0 - r.q * K) * tangent);
}

// Eqs. 13–14 at `samples` + 1 points: u = u_L·|C'|/Δd within [u_min·(1 + m), u_max·(1 − m)] and
// |K| = |C'×C''|/|C'|³ <= K_max·(1 − m).
bool withinLimits(const PowerCubic& h, const control::AcquisitionRequest& r, double length, double m, int samples) {
  for (int k = 0; k <= samples; ++k) {
    const double t = static_cast<double>(k) / samples;
    const Eigen::Vector2d v = h.d1(t), a = h.d2(t);
    const double speed = v.norm();
    if (!(speed > 0.0)) return false;
    const double u = r.uL * speed / length, K = (v.x() * a.y() - v.y() * a.x()) / (speed * speed * speed);
    if (!(u >= r.limits.u_min * (1.0 + m) && u <= r.limits.u_max * (1.0 - m) && std::abs(K) <= r.limits.K_max * (1.0 - m)))
      return false;
  }
  return true;
}

}  // namespace

TEST(Hermite, PlannedLengthIsTheShortestByAnIndependentEvaluation) {
  // Random requests; the plan's curve is rebuilt from the request with the code above and
  // sampled 20 000 times (the planner samples 256): it keeps the limits, it is the shortest
  // (0.99·Δd is infeasible, and an independent scan in 1 % steps with bisection finds no
  // feasible Δd more than 1 % shorter), and where the planner finds none, neither does the scan.
  constexpr double kMargin = 1e-3;  // the margin planAcquisition documents (kAcquisitionMargin)
  ASSERT_EQ(control::kAcquisitionMargin, kMargin);
  const geometry::LeaderPath path(geometry::Pose2{0, 0, 0}, 0.0);  // the straight prehistory only
  const ft::RefPose leader{0, 0, 0};
  std::mt19937_64 rng(29);
  std::uniform_real_distribution<double> x(-600.0, -50.0), y(-300.0, 300.0), th(-1.2, 1.2), uf(35.0, 110.0), uL(40.0, 90.0);
  const Formation slots = ft::vee();
  int planned = 0, none = 0;
  double worst = 1.0;  // largest planned Δd over the independent shortest
  for (int trial = 0; trial < 40; ++trial) {
    control::AcquisitionRequest r;
    r.follower = {x(rng), y(rng), th(rng)};
    r.followerSpeed = uf(rng);
    r.limits = {30.0, 120.0, 0.01};
    const Slot s = slots.slots[static_cast<std::size_t>(trial) % slots.slots.size()];
    r.p = s.p;
    r.q = s.q;
    r.uL = uL(rng);
    r.KL = std::array<double, 3>{0.0, 0.002, -0.002}[trial % 3];
    r.minLength = 1.0;
    r.maxLength = 3000.0;
    const auto plan = control::planAcquisition(path, r);
    // The independent scan: the first Δd on a 1 % grid feasible with the margin, then bisection.
    double shortest = 0.0;
    for (double L = r.minLength, prev = 0.0; L <= r.maxLength; prev = L, L *= 1.01) {
      if (!withinLimits(curveFor(r, leader, L), r, L, kMargin, 1024)) continue;
      double lo = prev > 0.0 ? prev : L / 1.01, hi = L;
      for (int it = 0; it < 30; ++it) {
        const double mid = 0.5 * (lo + hi);
        (withinLimits(curveFor(r, leader, mid), r, mid, kMargin, 1024) ? hi : lo) = mid;
      }
      shortest = hi;
      break;
    }
    if (!plan) {
      ++none;
      EXPECT_EQ(shortest, 0.0) << "trial " << trial << ": the planner found nothing, the scan found " << shortest << " m";
      continue;
    }
    ++planned;
    const double L = plan->length;
    const PowerCubic mine = curveFor(r, leader, L);
    // The plan is the curve of Eq. 12 for its Δd.
    EXPECT_LT((plan->curve.P1 - mine.a).norm(), 1e-9);
    EXPECT_LT((plan->curve.T1 - mine.b).norm(), 1e-9 * L);
    EXPECT_LT((plan->curve.P4 - (mine.a + mine.b + mine.c + mine.e)).norm(), 1e-8 * L);
    EXPECT_LT((plan->curve.T4 - mine.d1(1.0)).norm(), 1e-8 * L);
    // Within the limits everywhere, and the shortest.
    EXPECT_TRUE(withinLimits(mine, r, L, 0.0, 20000)) << "trial " << trial << ": the plan leaves the limits";
    EXPECT_FALSE(withinLimits(curveFor(r, leader, 0.99 * L), r, 0.99 * L, kMargin, 20000))
        << "trial " << trial << ": 0.99 Δd = " << 0.99 * L << " m is feasible too";
    ASSERT_GT(shortest, 0.0) << "trial " << trial << ": the scan found no feasible Δd below " << r.maxLength;
    EXPECT_LE(L, 1.01 * shortest) << "trial " << trial << ": the scan's shortest is " << shortest << " m";
    EXPECT_GE(L, 0.99 * shortest) << "trial " << trial;
    worst = std::max(worst, L / shortest);
  }
  EXPECT_GE(planned, 30);
  std::printf("shortest Δd: %d plans within %.4f of the independent shortest, %d requests without a plan (none by the scan either)\n",
              planned, worst, none);
}

namespace {

struct AcquireRun {
  double maxCompletionErr = 0.0;
  double maxStaticErrAfter = 0.0;
  int completed = 0;
  double maxCurvatureRatio = 0.0;  // largest |K|/K_max the motion checker saw
};

AcquireRun runAcquisition(TeamSpec spec, double seconds, std::unique_ptr<Team>& holder) {
  holder = std::make_unique<Team>(spec);
  Team& team = *holder;
  ft::Observer obs(team);
  AcquireRun r;
  const double dt = 1.0 / 60.0;
  // Approach, waiting, Hermite curves and the static slot at the end: limits from the poses.
  ft::MotionChecker motion(ft::limitsOf(spec), dt);
  motion.observe(0, ft::posesOf(team));
  std::vector<bool> done(spec.followers.size(), false);
  for (int k = 0; k < static_cast<int>(seconds / dt); ++k) {
    team.clearEvents();
    team.step(dt);
    obs.afterStep(team, dt);
    motion.observe(k + 1, ft::posesOf(team));
    for (const Event& e : team.events()) {
      if (e.kind == EventKind::kAcquireCompleted) {
        ++r.completed;
        done[e.follower] = true;
        // Completion error recomputed independently from the rebuilt path.
        const Slot s = team.followers()[e.follower].reference;
        r.maxCompletionErr = std::max(r.maxCompletionErr, obs.error(team, e.follower, s.p, s.q));
      }
    }
    for (std::size_t i = 0; i < done.size(); ++i) {
      if (!done[i] || team.followers()[i].mode != FollowerMode::kStatic) continue;
      const Slot s = team.followers()[i].reference;
      r.maxStaticErrAfter = std::max(r.maxStaticErrAfter, obs.error(team, i, s.p, s.q));
    }
  }
  EXPECT_EQ(team.limitViolations(), 0);
  EXPECT_TRUE(motion.ok()) << motion.report();
  EXPECT_LT(obs.leaderMismatch(), 1e-7);
  r.maxCurvatureRatio = motion.maxCurvatureRatio();
  return r;
}

}  // namespace

TEST(Acquisition, FromRandomPosesBehindAndBesideTheLeader) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    for (double K : {0.0, 0.002}) {
      std::mt19937_64 rng(seed);
      std::uniform_real_distribution<double> x(-700.0, -100.0), y(-300.0, 300.0), th(-1.2, 1.2);
      TeamSpec spec = ft::basicSpec(std::make_shared<control::ScriptController>(
          std::vector<control::ScriptSegment>{{1.0, 60.0, K}}));
      spec.leaderPose = {0, 0, 0};
      for (auto& f : spec.followers) f.pose = geometry::Pose2{x(rng), y(rng), th(rng)};
      std::unique_ptr<Team> team;
      const AcquireRun r = runAcquisition(spec, 150.0, team);
      EXPECT_EQ(r.completed, 5) << "seed " << seed << " K " << K;
      EXPECT_LE(r.maxCompletionErr, 1e-2) << "seed " << seed;
      EXPECT_LE(r.maxStaticErrAfter, 1e-2);
      for (const auto& f : team->followers()) EXPECT_EQ(f.mode, FollowerMode::kStatic);
      // Their references are the formation's slots, each held once (the errors above are
      // measured from them).
      std::vector<int> held(spec.formations[0].slots.size(), 0);
      for (const auto& f : team->followers())
        for (std::size_t k = 0; k < held.size(); ++k)
          held[k] += f.reference.p == spec.formations[0].slots[k].p && f.reference.q == spec.formations[0].slots[k].q;
      for (std::size_t k = 0; k < held.size(); ++k) EXPECT_EQ(held[k], 1) << "slot " << k << ", seed " << seed;
      EXPECT_GT(r.maxCurvatureRatio, 0.9) << "the check saw turns near K_max (curves at their limits, waiting motions at it)";
      std::printf("acquire seed %d K %g: completion error %.3g m, largest |K|/K_max from the poses %.6f\n", int(seed), K,
                  r.maxCompletionErr, r.maxCurvatureRatio);
    }
  }
}

TEST(Acquisition, NoProjectionFirstApproachesTheLeader) {
  // A follower far ahead of the leader, facing it: no normal of the past path passes through it.
  TeamSpec spec = ft::basicSpec(std::make_shared<control::ScriptController>(
      std::vector<control::ScriptSegment>{{1.0, 60.0, 0.0}}));
  spec.leaderPose = {0, 0, 0};
  spec.followers[0].pose = geometry::Pose2{800.0, 150.0, 3.0};
  std::unique_ptr<Team> team;
  const AcquireRun r = runAcquisition(spec, 200.0, team);
  EXPECT_EQ(team->eventTotal(EventKind::kNoProjection), 1);
  EXPECT_GE(team->eventTotal(EventKind::kAcquireStarted), 1);
  EXPECT_EQ(r.completed, 1);
  EXPECT_LE(r.maxCompletionErr, 1e-2);
}

TEST(Acquisition, ReplansWhenTheLeaderTurns) {
  TeamSpec spec = ft::basicSpec(std::make_shared<control::ScriptController>(
      std::vector<control::ScriptSegment>{{4.0, 60.0, 0.0}, {6.0, 60.0, 0.003}, {100.0, 60.0, -0.002}}));
  spec.leaderPose = {0, 0, 0};
  spec.followers[2].pose = geometry::Pose2{-500.0, 350.0, -0.5};
  std::unique_ptr<Team> team;
  const AcquireRun r = runAcquisition(spec, 120.0, team);
  EXPECT_GE(team->eventTotal(EventKind::kAcquireReplanned), 1);
  EXPECT_EQ(r.completed, 1);
  EXPECT_LE(r.maxCompletionErr, 1e-2);
  std::printf("replanned acquisition: completion error %.3g m\n", r.maxCompletionErr);
}

TEST(Acquisition, DisturbedFollowerReacquiresItsSlot) {
  TeamSpec spec = ft::basicSpec(std::make_shared<control::ScriptController>(
      std::vector<control::ScriptSegment>{{1.0, 70.0, 0.001}}));
  Team team(spec);
  ft::Observer obs(team);
  const double dt = 1.0 / 60.0;
  ft::MotionChecker motion(ft::limitsOf(spec), dt);
  motion.exempt(2, 101);  // follower 1 is moved from outside before step 101
  motion.observe(0, ft::posesOf(team));
  for (int k = 0; k < 600; ++k) {
    if (k == 100) team.disturb(1, 8.0, -5.0, 0.3);
    team.step(dt);
    obs.afterStep(team, dt);
    motion.observe(k + 1, ft::posesOf(team));
  }
  EXPECT_TRUE(motion.ok()) << motion.report();
  EXPECT_EQ(team.eventTotal(EventKind::kDisturbed), 1);
  EXPECT_EQ(team.eventTotal(EventKind::kReacquire), 1);
  EXPECT_EQ(team.eventTotal(EventKind::kAcquireCompleted), 1);
  const Slot s = spec.formations[0].slots[1];
  EXPECT_LE(obs.error(team, 1, s.p, s.q), 1e-2);
  EXPECT_EQ(team.followers()[1].mode, FollowerMode::kStatic);
  EXPECT_EQ(team.limitViolations(), 0);
}

TEST(Acquisition, DisturbedOnItsCurvePlansAgainFromWhereItIs) {
  // Knocked off its Hermite curve halfway: it must not drive the rest of the old curve from the
  // new pose (which would miss the slot) but plan again from there.
  TeamSpec spec = ft::basicSpec(std::make_shared<control::ScriptController>(
      std::vector<control::ScriptSegment>{{1.0, 60.0, 0.001}}));
  spec.leaderPose = {0, 0, 0};
  spec.followers[2].pose = geometry::Pose2{-400.0, 250.0, -0.3};
  Team team(spec);
  ft::Observer obs(team);
  const double dt = 1.0 / 60.0;
  ft::MotionChecker motion(ft::limitsOf(spec), dt);
  motion.observe(0, ft::posesOf(team));
  bool disturbed = false;
  for (int k = 0; k < 150 * 60; ++k) {
    if (!disturbed && k > 120 && team.followers()[2].mode == FollowerMode::kAcquiring && team.acquisition(2)) {
      team.disturb(2, 6.0, -4.0, 0.2);
      motion.exempt(3, k + 1);
      disturbed = true;
    }
    team.step(dt);
    obs.afterStep(team, dt);
    motion.observe(k + 1, ft::posesOf(team));
  }
  ASSERT_TRUE(disturbed);
  EXPECT_TRUE(motion.ok()) << motion.report();
  EXPECT_EQ(team.eventTotal(EventKind::kAcquireMissed), 0);
  EXPECT_GE(team.eventTotal(EventKind::kAcquireStarted) + team.eventTotal(EventKind::kAcquireReplanned), 2);
  EXPECT_EQ(team.followers()[2].mode, FollowerMode::kStatic);
  const Slot s = spec.formations[0].slots[team.followers()[2].slot];
  EXPECT_LE(obs.error(team, 2, s.p, s.q), 1e-2);
  EXPECT_EQ(team.limitViolations(), 0);
}

TEST(Acquisition, NarrowSpeedRangeStillPlansSafely) {
  // Fuzz regression: u_max/u_min < 1.004 left no speed inside the planning margins.
  VehicleType t = ft::aircraftType("slow");
  t.limits = {1.0, 1.00001, 0.1};
  t.length = t.width = t.radius = 1.0;  // its slot is 5 m behind the leader
  TeamSpec spec;
  spec.vehicleTypes = {t};
  spec.leaderType = "slow";
  spec.controller = std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1.0, 1.000005, 0.0}});
  spec.formations = {{"one", {{-5.0, 0.0}}}};
  spec.followers = {{"slow", std::nullopt}};
  spec.schedule = {{0.0, "one"}};
  Team team(spec);
  for (int k = 0; k < 600; ++k) {
    if (k == 10) team.disturb(0, 2.0, 0.0, 0.0);
    team.step(1.0 / 60.0);
    const auto& f = team.followers()[0];
    ASSERT_TRUE(std::isfinite(f.pose.x) && std::isfinite(f.pose.y) && std::isfinite(f.pose.theta));
  }
  EXPECT_EQ(team.eventTotal(EventKind::kReacquire), 1);
}

namespace {

// A plan checker that watches Team::predictionStamp: at every query it compares each vehicle's
// predicted poses with those it saw under the same stamp before (bit for bit), and it reports
// a conflict for two queries in three, so that the team also reshapes curves, stages and chooses
// fallback motions between queries. A search for a shorter curve (a follower whose curve was made
// for the leader's curvature of now) is always answered with a conflict, outside that count, so
// that the team keeps its curves and the others wait on fallback motions most of the run.
class StampSpy final : public PlanChecker {
 public:
  std::optional<std::pair<int, double>> firstConflict(const Team& team, std::size_t follower,
                                                      const control::AcquisitionPlan&) override {
    const control::AcquisitionPlan* curve = team.acquisition(follower);
    const bool shorter = curve != nullptr && curve->KL == team.leaderControls().K;
    const auto conflict = watch(team, follower, !shorter);
    return shorter ? std::make_optional(std::make_pair(-1, team.leaderDistance() + 1.0)) : conflict;
  }
  std::optional<std::pair<int, double>> firstConflictMotion(const Team& team, std::size_t follower,
                                                            const control::Controls&, double) override {
    return watch(team, follower, true);
  }
  int queries = 0, compared = 0, stale = 0, changed = 0;

 private:
  struct Seen {
    std::uint64_t stamp = 0;
    std::vector<double> d;
    std::vector<geometry::Pose2> poses;
  };
  std::optional<std::pair<int, double>> watch(const Team& team, std::size_t follower, bool counted) {
    if (counted) ++queries;
    const int n = static_cast<int>(team.followers().size());
    seen_.resize(static_cast<std::size_t>(n) + 1);
    for (int v = -1; v < n; ++v) {
      Seen& s = seen_[static_cast<std::size_t>(v + 1)];
      const std::uint64_t stamp = team.predictionStamp(v);
      EXPECT_NE(stamp, 0u);
      if (stamp == s.stamp) {
        for (std::size_t k = 0; k < s.d.size(); ++k) {
          const geometry::Pose2 p = team.predictPose(v, s.d[k]);
          ++compared;
          if (p.x != s.poses[k].x || p.y != s.poses[k].y || p.theta != s.poses[k].theta) ++stale;
        }
        continue;
      }
      ++changed;
      s.stamp = stamp;
      s.d.clear();
      s.poses.clear();
      for (double ahead : {0.0, 37.0, 250.0, 1200.0}) {
        s.d.push_back(team.leaderDistance() + ahead);
        s.poses.push_back(team.predictPose(v, s.d.back()));
      }
    }
    if (queries % 3 != 0) return std::make_pair(static_cast<int>(follower) == 0 ? 1 : 0, team.leaderDistance() + 1.0);
    return std::nullopt;
  }
  std::vector<Seen> seen_;
};

}  // namespace

TEST(Acquisition, PredictionStampChangesWheneverAPredictionDoes) {
  // A turning leader and five followers acquiring from scattered poses, one disturbed every
  // 15 s: every prediction a checker sees under an unchanged stamp must be what it saw before.
  TeamSpec spec = ft::basicSpec(std::make_shared<control::ScriptController>(
      std::vector<control::ScriptSegment>{{3.0, 60.0, 0.0}, {5.0, 60.0, 0.002}, {100.0, 60.0, -0.001}}));
  spec.leaderPose = {0, 0, 0};
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> x(-600.0, -100.0), y(-300.0, 300.0), th(-1.0, 1.0);
  for (auto& f : spec.followers) f.pose = geometry::Pose2{x(rng), y(rng), th(rng)};
  Team team(spec);
  StampSpy spy;
  team.setPlanChecker(&spy);
  // Two queries in three conflict: followers wait on checked fallback motions most of the run.
  ft::MotionChecker motion(ft::limitsOf(spec), 1.0 / 60.0);
  motion.observe(0, ft::posesOf(team));
  for (int k = 0; k < 60 * 60; ++k) {
    if (k % 900 == 400) {
      team.disturb(static_cast<std::size_t>(k / 900), 5.0, -3.0, 0.2);
      motion.exempt(k / 900 + 1, k + 1);
    }
    team.step(1.0 / 60.0);
    motion.observe(k + 1, ft::posesOf(team));
  }
  EXPECT_TRUE(motion.ok()) << motion.report();
  EXPECT_GT(motion.maxCurvatureRatio(), 0.99) << "fallback manoeuvres turn at K_max";
  EXPECT_EQ(spy.stale, 0) << "a prediction changed under an unchanged stamp";
  EXPECT_GT(spy.compared, 1000) << "too few predictions compared under kept stamps: the test proves little";
  EXPECT_GT(spy.changed, 40);
  EXPECT_GT(team.eventTotal(EventKind::kAcquireConflict), 0);
  std::printf("prediction stamps: %d queries, %d kept predictions compared (%d stale), %d stamp changes\n", spy.queries,
              spy.compared, spy.stale, spy.changed);
}
