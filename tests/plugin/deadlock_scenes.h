#pragma once
// Constructed deadlock scenes for acquisition (tests/plugin/test_deadlock_scenes.cpp and
// test_deadlock_open.cpp): small, hand-placed grids of cars in which followers hold their slots
// and others must get in, run with a real BulletPlanChecker in a real Bullet world.
//
// The outcome is judged against independent truth, not the team's own flags:
// - the slots' poses come from the leader's path rebuilt from its controls
//   (tests/reference_geometry.h): γ(d + p) + q·n(d + p), heading along the path there;
// - overlaps come from an exact separating-axis test on the cars' rectangles (the spec's
//   length and width), every pair, every step;
// - limits come from the poses alone (tests/motion_check.h).
#include <formations/bullet/formation_action.h>
#include <formations/bullet/plan_checker.h>
#include <formations/control/leader_controller.h>
#include <formations/team.h>

#include <gtest/gtest.h>

#include "bullet_world.h"
#include "motion_check.h"
#include "reference_geometry.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <limits>
#include <memory>
#include <string>
#include <vector>

namespace formations::testing {

/// The scenes' car: 4.5 m × 1.8 m, 2–15 m/s, |K| <= 0.2 1/m (the scenes: u 2–15, K_max 0.2).
inline VehicleType deadlockCar() { return VehicleType{"car", {2.0, 15.0, 0.2}, 4.5, 1.8, 1.5, 2.5, ""}; }

/// A scene: the team and, for the report, its name.
struct DeadlockScene {
  std::string name;
  TeamSpec spec;
};

/// A team of cars led from the origin along +x at `uL` m/s on curvature K (1/m), holding
/// `slots` (the only formation; follower i's slot is slot i, no reassignment): followers with a
/// start pose in `starts` (index, pose) start there, every other one static in its slot.
inline DeadlockScene carScene(std::string name, const std::vector<Slot>& slots,
                              const std::vector<std::pair<std::size_t, geometry::Pose2>>& starts, double K,
                              double uL = 8.0) {
  DeadlockScene s{std::move(name), {}};
  s.spec.vehicleTypes = {deadlockCar()};
  s.spec.leaderType = "car";
  s.spec.leaderPose = {0.0, 0.0, 0.0};
  s.spec.controller = std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1.0, uL, K}});
  s.spec.formations = {{"grid", slots}};
  s.spec.schedule = {{0.0, "grid"}};
  s.spec.followers.assign(slots.size(), {"car", std::nullopt});
  for (const auto& [i, pose] : starts) s.spec.followers[i].pose = pose;
  s.spec.assignSlots = false;  // the scene as constructed: each follower heads for its own slot
  return s;
}

/// Rows at p = p0, p0 − dp, … and columns at q = (k − (cols − 1)/2)·dq, row by row from the front.
inline std::vector<Slot> carGrid(int rows, int cols, double p0, double dp, double dq) {
  std::vector<Slot> g;
  for (int r = 0; r < rows; ++r)
    for (int c = 0; c < cols; ++c) g.push_back({p0 - dp * r, dq * (c - 0.5 * (cols - 1))});
  return g;
}

/// Exact overlap of two oriented rectangles (half extents hl along the heading, hw across) by
/// separating axes: the four edge normals of the two boxes.
inline bool boxesOverlap(const RefPose& a, const RefPose& b, double hl, double hw) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double ta[2] = {std::cos(a.th), std::sin(a.th)}, tb[2] = {std::cos(b.th), std::sin(b.th)};
  const double axes[4][2] = {{ta[0], ta[1]}, {-ta[1], ta[0]}, {tb[0], tb[1]}, {-tb[1], tb[0]}};
  for (const auto& ax : axes) {
    auto extent = [&](const double t[2]) {
      const double along = std::abs(t[0] * ax[0] + t[1] * ax[1]);
      const double across = std::abs(-t[1] * ax[0] + t[0] * ax[1]);
      return hl * along + hw * across;
    };
    if (std::abs(dx * ax[0] + dy * ax[1]) > extent(ta) + extent(tb)) return false;
  }
  return true;
}

/// What a run found: outcome, independent checks and the planner's effort.
struct DeadlockRun {
  bool formed = false;          ///< every follower static and within tolerance of a distinct slot at the end
  double formationTime = -1.0;  ///< s: end of the last step at which some follower was not static (−1: never formed)
  double seconds = 0.0;         ///< simulated time run, s
  int overlapSteps = 0;         ///< steps with at least one pair of overlapping rectangles
  std::string firstOverlap;     ///< which pair, when
  std::int64_t motionBreaches = 0;
  std::string motionReport;
  double maxSlotError = 0.0;    ///< largest distance of a follower from its matched slot at the end, m
  double maxHeadingError = 0.0; ///< largest heading difference from its matched slot's heading, rad
  int matched = 0;              ///< followers within 1 cm and 1e-3 rad of a slot no other follower matched
  std::int64_t swaps = 0, staged = 0, plans = 0, conflicts = 0, unresolved = 0, missed = 0, reacquired = 0;
  std::int64_t waitingSteps = 0;  ///< follower-steps acquiring without a committed curve (fallback, waiting, staged)
  std::int64_t slowSteps = 0;     ///< follower-steps of those at u_min (the drift-back out of a gap, among others)
  double firstSlowAt = -1.0;      ///< s, first such step
  double worstStepMs = 0.0;       ///< largest CPU time of one stepSimulation call, ms
  double worstStepAt = 0.0;       ///< s
  std::int64_t worstStepChecks = 0;
  std::int64_t checkedSteps = 0;  ///< steps with at least one plan-checker query (curves, staging slots, fallbacks)
  std::int64_t checks = 0;        ///< plan-checker queries in all
  std::string stuck;            ///< for an unformed run: what each follower not in its slot is doing
};

inline double threadCpuMs() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * static_cast<double>(ts.tv_sec) + 1e-6 * static_cast<double>(ts.tv_nsec);
}

/// Runs `scene` with checking for at most `maxSeconds` of simulated time; once every follower
/// is static it runs `hold` s more (they must stay so), then judges the end.
/// FORMATIONS_DEBUG_DEADLOCK=1 prints every follower not in its slot each 5 s, and every event
/// but the leader's clamps.
inline DeadlockRun runDeadlockScene(const DeadlockScene& scene, double maxSeconds, double hold = 3.0) {
  BulletWorld bw;
  auto owned = std::make_unique<Team>(scene.spec);
  bullet::BulletPlanChecker checker(*owned);
  owned->setPlanChecker(&checker);
  bullet::FormationAction action(bw.world, std::move(owned));
  bw.world.addAction(&action);
  Team& team = action.team();
  const double dt = 1.0 / 60.0;
  const VehicleType car = deadlockCar();
  const double hl = 0.5 * car.length, hw = 0.5 * car.width;
  const std::size_t n = team.followers().size();
  MotionChecker motion(limitsOf(scene.spec), dt);
  motion.observe(0, posesOf(team));
  RefPath path({team.leaderPose().x, team.leaderPose().y, team.leaderPose().theta}, team.leaderDistance());
  double d = team.leaderDistance();
  const bool debug = std::getenv("FORMATIONS_DEBUG_DEADLOCK") != nullptr;
  DeadlockRun run;
  std::vector<std::array<double, 2>> lastTarget(n, {std::nan(""), std::nan("")});
  // What each follower not static does now (pose in the path frame, target, controls, its
  // curve or the target of its last curve), for the stuck report and the debug trace.
  auto describe = [&]() {
    std::string out;
    for (std::size_t i = 0; i < n; ++i) {
      const FollowerState& f = team.followers()[i];
      if (f.mode == FollowerMode::kStatic) continue;
      const auto proj = team.path().project(f.pose.position(), -std::numeric_limits<double>::infinity(), team.leaderDistance());
      const control::AcquisitionPlan* plan = team.acquisition(i);
      char buf[400];
      std::string doing;
      if (plan) {
        char b2[120];
        std::snprintf(b2, sizeof b2, "on a curve to (%.2f, %.2f), %.1f m of d left", plan->p, plan->q,
                      plan->d0 + plan->length - team.leaderDistance());
        doing = b2;
      } else if (!std::isnan(lastTarget[i][0]) && (lastTarget[i][0] != f.reference.p || lastTarget[i][1] != f.reference.q)) {
        char b2[120];
        std::snprintf(b2, sizeof b2, "no curve, last curve went to staging slot (%.2f, %.2f)", lastTarget[i][0], lastTarget[i][1]);
        doing = b2;
      } else {
        doing = "no curve (waiting or fallback motion)";
      }
      std::snprintf(buf, sizeof buf, "  t=%.1f f%zu at p=%.2f q=%.2f th=%.3f, slot (%.2f, %.2f), u=%.2f K=%.4f: %s\n",
                    team.time(), i, proj ? proj->s - team.leaderDistance() : std::nan(""), proj ? proj->q : std::nan(""),
                    f.pose.theta, f.reference.p, f.reference.q, f.controls.u, f.controls.K, doing.c_str());
      out += buf;
    }
    return out;
  };
  const int maxSteps = static_cast<int>(maxSeconds / dt);
  int allStaticSince = -1;
  int k = 0;
  for (; k < maxSteps; ++k) {
    const double c0 = threadCpuMs();
    bw.world.stepSimulation(dt, 1, dt);
    const double ms = threadCpuMs() - c0;
    if (ms > run.worstStepMs) {
      run.worstStepMs = ms;
      run.worstStepAt = (k + 1) * dt;
      run.worstStepChecks = team.stepChecks();
    }
    if (team.stepChecks() > 0) ++run.checkedSteps;
    run.checks += team.stepChecks();
    motion.observe(k + 1, posesOf(team));
    path.append(team.leaderControls().K, team.leaderControls().u * dt);
    d += team.leaderControls().u * dt;
    for (const Event& e : team.events()) {
      if (e.kind == EventKind::kConflictResolved && e.value[0] >= 100) ++run.staged;
      if (debug && e.kind != EventKind::kLeaderClamped)
        std::printf("  t=%.2f event %s f%d (%.3f, %.3f)\n", e.t, toString(e.kind), e.follower, e.value[0], e.value[1]);
    }
    team.clearEvents();
    std::vector<RefPose> poses{{team.leaderPose().x, team.leaderPose().y, team.leaderPose().theta}};
    for (const auto& f : team.followers()) poses.push_back({f.pose.x, f.pose.y, f.pose.theta});
    bool overlap = false;
    for (std::size_t a = 0; a < poses.size(); ++a)
      for (std::size_t b = a + 1; b < poses.size(); ++b)
        if (boxesOverlap(poses[a], poses[b], hl, hw)) {
          if (!overlap && run.overlapSteps == 0) {
            char buf[120];
            std::snprintf(buf, sizeof buf, "%s and f%zu at t = %.3f s", a == 0 ? "leader" : ("f" + std::to_string(a - 1)).c_str(),
                          b - 1, (k + 1) * dt);
            run.firstOverlap = buf;
          }
          overlap = true;
        }
    if (overlap) ++run.overlapSteps;
    bool all = true;
    for (std::size_t i = 0; i < n; ++i) {
      const FollowerState& f = team.followers()[i];
      if (const auto* plan = team.acquisition(i)) lastTarget[i] = {plan->p, plan->q};
      if (f.mode == FollowerMode::kStatic) continue;
      all = false;
      if (f.mode == FollowerMode::kAcquiring && !team.acquisition(i)) {
        ++run.waitingSteps;
        if (f.controls.u == car.limits.u_min) {
          if (run.slowSteps == 0) run.firstSlowAt = (k + 1) * dt;
          ++run.slowSteps;
        }
      }
    }
    if (!all) {
      allStaticSince = -1;
    } else if (allStaticSince < 0) {
      allStaticSince = k;
      run.formationTime = k * dt;  // the end of step k - 1, the last with a follower not static
    }
    if (debug && (k + 1) % 300 == 0) std::printf("%s", describe().c_str());
    if (allStaticSince >= 0 && (k - allStaticSince) * dt >= hold) break;
  }
  run.seconds = std::min(k + 1, maxSteps) * dt;
  if (allStaticSince < 0) run.formationTime = -1.0;
  // The end: each follower against the slots on the rebuilt path (nearest slot, and no two
  // followers on the same one).
  const std::vector<Slot>& slots = scene.spec.formations.front().slots;
  std::vector<int> claims(slots.size(), 0), nearest(n, -1);
  std::vector<double> posErr(n, 0.0), headErr(n, 0.0);
  for (std::size_t i = 0; i < n; ++i) {
    const FollowerState& f = team.followers()[i];
    double best = std::numeric_limits<double>::infinity();
    for (std::size_t s = 0; s < slots.size(); ++s) {
      double x = 0.0, y = 0.0;
      path.pointAt(d + slots[s].p, slots[s].q, x, y);
      const double e = std::hypot(f.pose.x - x, f.pose.y - y);
      if (e < best) {
        best = e;
        nearest[i] = static_cast<int>(s);
        posErr[i] = e;
        headErr[i] = std::abs(wrap(f.pose.theta - path.poseAt(d + slots[s].p).th));
      }
    }
    if (posErr[i] <= 1e-2 && headErr[i] <= 1e-3 && f.mode == FollowerMode::kStatic)
      ++claims[static_cast<std::size_t>(nearest[i])];
    else
      nearest[i] = -1;
    run.maxSlotError = std::max(run.maxSlotError, posErr[i]);
    run.maxHeadingError = std::max(run.maxHeadingError, headErr[i]);
  }
  for (std::size_t i = 0; i < n; ++i)
    if (nearest[i] >= 0 && claims[static_cast<std::size_t>(nearest[i])] == 1) ++run.matched;
  run.formed = run.formationTime >= 0.0 && run.matched == static_cast<int>(n);
  run.motionBreaches = motion.breachCount();
  run.motionReport = motion.report();
  run.swaps = team.eventTotal(EventKind::kSlotsSwapped);
  run.plans = team.eventTotal(EventKind::kAcquireStarted) + team.eventTotal(EventKind::kAcquireReplanned);
  run.conflicts = team.eventTotal(EventKind::kAcquireConflict);
  run.unresolved = team.eventTotal(EventKind::kConflictUnresolved);
  run.missed = team.eventTotal(EventKind::kAcquireMissed);
  run.reacquired = team.eventTotal(EventKind::kReacquire);
  if (!run.formed) run.stuck = describe();
  bw.world.removeAction(&action);
  return run;
}

/// One line of numbers for the test log (the measurements quoted in the tests' comments).
inline void printDeadlockRun(const DeadlockScene& scene, const DeadlockRun& r) {
  std::printf("%s: %s at %.2f s (run %.1f s); %lld swaps, %lld staged, %lld plans, %lld conflicts, %lld unresolved, "
              "%lld missed; %lld follower-steps without a curve (%lld at u_min, first at %.2f s); worst step %.2f ms CPU "
              "at %.2f s (%lld checks); %lld checks in %lld steps; %d overlap steps; slot error <= %.2g m, %.2g rad; "
              "%d matched\n",
              scene.name.c_str(), r.formed ? "in formation" : "NOT in formation", r.formationTime, r.seconds,
              static_cast<long long>(r.swaps), static_cast<long long>(r.staged), static_cast<long long>(r.plans),
              static_cast<long long>(r.conflicts), static_cast<long long>(r.unresolved),
              static_cast<long long>(r.missed), static_cast<long long>(r.waitingSteps),
              static_cast<long long>(r.slowSteps), r.firstSlowAt, r.worstStepMs, r.worstStepAt,
              static_cast<long long>(r.worstStepChecks), static_cast<long long>(r.checks),
              static_cast<long long>(r.checkedSteps), r.overlapSteps, r.maxSlotError, r.maxHeadingError, r.matched);
  if (!r.stuck.empty()) std::printf("%s", r.stuck.c_str());
}

}  // namespace formations::testing

namespace formations::testing {

// The scenes. Cars 4.5 m × 1.8 m; the leader at the origin heading +x at 8 m/s, so that at
// t = 0 a point (p, q) of the formation lies at world (p, q).

/// A 3 × 3 grid, rows 10 m apart (5.5 m gaps), columns 4 m apart (2.2 m gaps, too narrow for
/// a car and the checker's inflation): every slot held but the centre (p = −20, q = 0), whose
/// follower starts `behind` (at p = −70 in the centre column) or beside (p = −20, q = +25).
inline DeadlockScene boxedIn(bool behind, double K) {
  const geometry::Pose2 start = behind ? geometry::Pose2{-70.0, 0.0, 0.0} : geometry::Pose2{-20.0, 25.0, 0.0};
  return carScene(std::string("boxed-in ") + (behind ? "behind" : "beside") + (K != 0.0 ? " turning" : ""),
                  carGrid(3, 3, -10.0, 10.0, 4.0), {{4, start}}, K);
}

/// Two rows of three held slots 12.5 m apart (an 8 m gap between the cars), columns 4 m
/// apart, and a follower in the middle of that gap (p = −16.25, q = 0) moving like the
/// formation, its slot elsewhere: `ahead` at the left end of the front row (−10, 8), else
/// behind the rear row (−35, 0).
inline DeadlockScene trappedBeside(bool ahead) {
  std::vector<Slot> slots = carGrid(2, 3, -10.0, 12.5, 4.0);
  slots.push_back(ahead ? Slot{-10.0, 8.0} : Slot{-35.0, 0.0});
  return carScene(std::string("trapped-beside, slot ") + (ahead ? "ahead" : "behind"), slots,
                  {{6, geometry::Pose2{-16.25, 0.0, 0.0}}}, 0.0);
}

/// trappedBeside's two held rows with the follower in their gap at (−16.25, 0), its slot
/// `slot` (off the held rows and columns); the leader on curvature K (1/m).
inline DeadlockScene trappedOffTheGrid(const Slot& slot, double K, std::string name) {
  std::vector<Slot> slots = carGrid(2, 3, -10.0, 12.5, 4.0);
  slots.push_back(slot);
  return carScene(std::move(name), slots, {{6, geometry::Pose2{-16.25, 0.0, 0.0}}}, K);
}

/// A held 3 × 3 grid (slot 3k + c at p = −10 − 10·k, q = 4·(c − 1): 5.5 m gaps between rows,
/// 2.2 m between columns) in which the followers `moved` start at the given points (p, q),
/// heading along the path, instead of in their slots; the leader on curvature K (1/m).
inline DeadlockScene heldGridWith(std::string name, const std::vector<std::pair<std::size_t, Slot>>& moved, double K) {
  std::vector<std::pair<std::size_t, geometry::Pose2>> starts;
  for (const auto& [i, at] : moved) starts.push_back({i, geometry::Pose2{at.p, at.q, 0.0}});
  return carScene(std::move(name), carGrid(3, 3, -10.0, 10.0, 4.0), starts, K);
}

/// Two followers in one column (slots −10 and −20 at q = 0), each starting in the other's
/// slot; `walled`: the columns beside them (q = ±4, 2.2 m gaps) held, so that neither can
/// pass the other within the lane.
inline DeadlockScene mutualBlock(bool walled) {
  std::vector<Slot> slots{{-10.0, 0.0}, {-20.0, 0.0}};
  if (walled)
    for (const Slot& s : {Slot{-10.0, -4.0}, Slot{-10.0, 4.0}, Slot{-20.0, -4.0}, Slot{-20.0, 4.0}}) slots.push_back(s);
  return carScene(std::string("mutual block") + (walled ? ", walled lane" : ", open"), slots,
                  {{0, geometry::Pose2{-20.0, 0.0, 0.0}}, {1, geometry::Pose2{-10.0, 0.0, 0.0}}}, 0.0);
}

/// Six cars nose to tail in the centre lane behind a 2 × 3 grid (rows −10, −20, columns 4 m
/// apart): 6 m between centres (1.5 m gaps), the first at p = −40; slots assigned by the team.
inline DeadlockScene packedLane() {
  std::vector<std::pair<std::size_t, geometry::Pose2>> starts;
  for (std::size_t k = 0; k < 6; ++k) starts.push_back({k, geometry::Pose2{-40.0 - 6.0 * static_cast<double>(k), 0.0, 0.0}});
  DeadlockScene s = carScene("packed lane of 6", carGrid(2, 3, -10.0, 10.0, 4.0), starts, 0.0);
  s.spec.assignSlots = true;
  return s;
}

// Runs `scene` (at most 300 s) and checks it against the independent truth. `bound` (s) is
// three times the formation time measured, rounded up. `blocked`: the scene's direct way in
// is expected to be blocked (at least one conflict), else it is not the case it claims to be.
inline DeadlockRun expectFormsWithin(const DeadlockScene& scene, double bound, bool blocked = true) {
  SCOPED_TRACE(scene.name);
  const DeadlockRun r = runDeadlockScene(scene, 300.0);
  printDeadlockRun(scene, r);
  EXPECT_TRUE(r.formed) << r.stuck;
  EXPECT_EQ(r.matched, static_cast<int>(scene.spec.followers.size()))
      << "slot error up to " << r.maxSlotError << " m, " << r.maxHeadingError << " rad";
  EXPECT_GE(r.formationTime, 0.0);
  EXPECT_LE(r.formationTime, bound) << "in formation later than 3x the measured time";
  EXPECT_EQ(r.overlapSteps, 0) << "first overlap: " << r.firstOverlap;
  EXPECT_EQ(r.motionBreaches, 0) << r.motionReport;
  if (blocked) {
    EXPECT_GE(r.conflicts, 1) << "no conflict: the way in was not blocked as constructed";
  }
  ::testing::Test::RecordProperty("formation_time_s", std::to_string(r.formationTime));
  ::testing::Test::RecordProperty("worst_step_ms", std::to_string(r.worstStepMs));
  return r;
}

}  // namespace formations::testing
