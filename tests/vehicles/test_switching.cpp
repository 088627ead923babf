#include <formations/control/switching.h>
#include <formations/team.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <iterator>
#include <random>

#include "motion_check.h"
#include "team_fixture.h"

using namespace formations;
namespace ft = formations::testing;

namespace {

// The ideal follower trajectory X(d) = γ(d + p(d)) + q(d)·n(d + p(d)) on a leader circle of
// curvature K through the origin with heading 0 (a straight line for K = 0), written directly.
Eigen::Vector2d ideal(const control::SwitchProfile& prof, double K, double d) {
  const control::CurvilinearJet j = prof.at(d);
  const double s = d + j.p;
  double gx, gy, th;
  if (K == 0.0) {
    gx = s, gy = 0.0, th = 0.0;
  } else {
    th = K * s;
    gx = std::sin(th) / K;
    gy = (1 - std::cos(th)) / K;
  }
  return {gx - j.q * std::sin(th), gy + j.q * std::cos(th)};
}

}  // namespace

TEST(DynamicControls, MatchFiniteDifferencesOfTheIdealTrajectory) {
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> slot(-120.0, 120.0), pSlot(-180.0, -10.0), len(150.0, 600.0),
      tau(0.02, 0.98), K(-0.004, 0.004);
  int checked = 0;
  for (int trial = 0; trial < 400; ++trial) {
    control::SwitchProfile prof{pSlot(rng), slot(rng), pSlot(rng), slot(rng), 100.0, len(rng), trial % 2 == 0};
    const double KL = trial % 5 == 0 ? 0.0 : K(rng);
    const double d = prof.d0 + tau(rng) * prof.length;
    const auto c = control::dynamicControls(1.0, KL, prof.at(d));
    if (!c) continue;
    // Central differences, Richardson-extrapolated from h and 2h (h = 0.1 m): truncation is
    // O(h⁴) and negligible, rounding is ~1e-16·|X|/h² ≈ 1e-11 in X''. The corrected Eq. 8 is
    // exact (checked symbolically), so the tolerances only cover the difference scheme.
    auto derivs = [&](double h, Eigen::Vector2d& v, Eigen::Vector2d& a) {
      const Eigen::Vector2d xm = ideal(prof, KL, d - h), x0 = ideal(prof, KL, d), xp = ideal(prof, KL, d + h);
      v = (xp - xm) / (2 * h);
      a = (xp - 2 * x0 + xm) / (h * h);
    };
    Eigen::Vector2d v1, a1, v2, a2;
    derivs(0.1, v1, a1);
    derivs(0.2, v2, a2);
    const Eigen::Vector2d v = (4 * v1 - v2) / 3, a = (4 * a1 - a2) / 3;
    const double speed = v.norm();
    const double curvature = (v.x() * a.y() - v.y() * a.x()) / (speed * speed * speed);
    EXPECT_NEAR(c->u, speed, 1e-9 * speed) << "trial " << trial;
    EXPECT_NEAR(c->K, curvature, 1e-9) << "trial " << trial << " KL " << KL;
    ++checked;
  }
  EXPECT_GT(checked, 350);
}

TEST(DynamicControls, StraightLeaderFollowerTracesTheGraphOfQ) {
  // The check of docs/paper-notes.md: K_L = 0 and constant p: the follower traces y = q(x) and its curvature is
  // q''/(1+q'²)^{3/2}. The printed Eq. 8 (N·p'' in place of N·q'') would give 0.
  control::SwitchProfile prof{-60.0, 60.0, -60.0, -60.0, 0.0, 200.0, true};
  for (double d : {10.0, 50.0, 99.0, 150.0, 190.0}) {
    const control::CurvilinearJet j = prof.at(d);
    const auto c = control::dynamicControls(40.0, 0.0, j);
    ASSERT_TRUE(c);
    EXPECT_NEAR(c->K, j.ddq / std::pow(1 + j.dq * j.dq, 1.5), 1e-15);
    EXPECT_NEAR(c->u, 40.0 * std::sqrt(1 + j.dq * j.dq), 1e-12);
    EXPECT_NE(c->K, 0.0);
  }
}

TEST(DynamicControls, ProfilesMatchEq10AndCorrectedEq11) {
  control::SwitchProfile lin{-10.0, 5.0, -70.0, 25.0, 50.0, 100.0, false};
  const auto a = lin.at(75.0);
  EXPECT_DOUBLE_EQ(a.p, -25.0);  // p0 + (p1 − p0)·τ, τ = 0.25 (the p0 the printed Eq. 11 drops)
  EXPECT_DOUBLE_EQ(a.dp, -0.6);
  EXPECT_DOUBLE_EQ(a.ddp, 0.0);
  EXPECT_DOUBLE_EQ(a.q, 5.0 + 20.0 * 0.25 * 0.25 * 2.5);
  EXPECT_EQ(lin.at(49.0).p, -10.0);
  EXPECT_EQ(lin.at(151.0).q, 25.0);
  EXPECT_EQ(lin.at(151.0).dp, 0.0);
  // Cubic p: speed continuous at both ends (p' = 0 there).
  control::SwitchProfile cub{-10.0, 5.0, -70.0, 25.0, 50.0, 100.0, true};
  EXPECT_NEAR(cub.at(50.0).dp, 0.0, 1e-15);
  EXPECT_NEAR(cub.at(150.0 - 1e-9).dp, 0.0, 1e-9);
}

namespace {

Formation line(double spacing = 60.0) {
  return {"line", {{-spacing, 0}, {-2 * spacing, 0}, {-3 * spacing, 0}, {-4 * spacing, 0}, {-5 * spacing, 0}}};
}
Formation abreast(double spacing = 60.0) {
  return {"abreast", {{0, spacing}, {0, -spacing}, {0, 2 * spacing}, {0, -2 * spacing}, {-spacing, 0}}};
}
// The vee with its rows 1.5 times as far back: every q stays, only p changes.
Formation deep() {
  Formation f = ft::vee();
  f.name = "deep";
  for (Slot& s : f.slots) s.p *= 1.5;
  return f;
}

double smooth(double t) { return t <= 0 ? 0 : t >= 1 ? 1 : t * t * (3 - 2 * t); }

struct SwitchRun {
  double maxDuring = 0.0, maxOutside = 0.0, maxAfter = 0.0;
  double lengthChosen = 0.0;
  int started = 0, delayed = 0, lengthened = 0, rejected = 0;
  std::vector<double> startD;  // d0 of each switch, by the test's own timing
  std::vector<double> dAt;     // leader distance after each step (dAt[0]: at the start), from its poses
  std::vector<ft::MotionPose> leader;  // the leader's pose after each step (leader[0]: at the start)
  Team* team = nullptr;
};

// An API request (Team::requestSwitch) made before step `beforeStep` (1 = the first step).
struct Request {
  int beforeStep;
  ScheduleEntry entry;
};

// Runs a team through `schedule` (and `requests`) and measures every follower against the ideal
// X(d) written in the test (its own smoothstep/linear profile). The timing is the test's own:
// a switch starts at d0 = `at` and takes Δd = `over` of leader distance (d from the leader's
// poses, Observer), unless the team reports delaying (switch_delayed) or lengthening
// (switch_lengthened) it; switch_started must then agree. Every vehicle's motion is checked from
// its poses (tests/motion_check.h). pieces > 0: exactly that many sub-pieces per step;
// pieces = 0: the default (a cap on the sub-piece length).
SwitchRun runSwitches(std::shared_ptr<control::LeaderController> controller, std::vector<ScheduleEntry> schedule,
                      double seconds, double dt, int pieces, std::unique_ptr<Team>& holder,
                      const std::vector<Request>& requests = {}) {
  TeamSpec spec = ft::basicSpec(std::move(controller), {ft::vee(), line(), abreast(), deep()});
  spec.schedule.insert(spec.schedule.end(), schedule.begin(), schedule.end());
  if (pieces > 0) {
    spec.piecesPerStep = pieces;
    spec.maxPieceLength = 1e6;  // no cap: exactly `pieces` per step
  }
  holder = std::make_unique<Team>(spec);
  Team& team = *holder;
  ft::Observer obs(team);
  ft::MotionChecker motion(ft::limitsOf(spec), dt);
  motion.observe(0, ft::posesOf(team));
  SwitchRun r;
  r.team = &team;
  struct Planned {
    double d0, length;
    std::vector<Slot> a, b;
    PProfile prof;
    bool started = false;
  };
  std::vector<Planned> plan;
  std::vector<Slot> last = spec.formations[0].slots;
  auto add = [&](const ScheduleEntry& se) {
    std::size_t f = 0;
    for (std::size_t m = 0; m < spec.formations.size(); ++m)
      if (spec.formations[m].name == se.formation) f = m;
    plan.push_back({se.at, se.over, last, spec.formations[f].slots, se.profile});
    last = spec.formations[f].slots;
  };
  for (std::size_t k = 1; k < spec.schedule.size(); ++k) add(spec.schedule[k]);
  const int steps = static_cast<int>(seconds / dt);
  r.dAt.push_back(obs.d());
  r.leader.push_back(ft::posesOf(team).front());
  for (int k = 0; k < steps; ++k) {
    for (const Request& q : requests)
      if (q.beforeStep == k + 1) {
        team.requestSwitch(q.entry);
        add(q.entry);
      }
    team.clearEvents();
    team.step(dt);
    obs.afterStep(team, dt);
    r.dAt.push_back(obs.d());
    r.leader.push_back(ft::posesOf(team).front());
    motion.observe(k + 1, ft::posesOf(team));
    for (const Event& e : team.events()) {
      auto firstWaiting = [&](auto&& match) -> Planned* {
        for (Planned& w : plan)
          if (!w.started && match(w)) return &w;
        return nullptr;
      };
      if (e.kind == EventKind::kSwitchDelayed) {
        Planned* w = firstWaiting([&](const Planned& x) { return x.d0 == e.value[0]; });
        if (!w) {
          ADD_FAILURE() << "switch_delayed for no scheduled switch at " << e.value[0];
          continue;
        }
        EXPECT_GT(e.value[1], e.value[0]) << "a delay moves the start later";
        w->d0 = e.value[1];
        ++r.delayed;
      } else if (e.kind == EventKind::kSwitchLengthened) {
        Planned* w = firstWaiting([&](const Planned& x) { return x.length == e.value[0]; });
        if (!w) {
          ADD_FAILURE() << "switch_lengthened for no scheduled switch over " << e.value[0];
          continue;
        }
        EXPECT_GT(e.value[1], e.value[0]);
        w->length = e.value[1];
        r.lengthChosen = e.value[1];
        ++r.lengthened;
      } else if (e.kind == EventKind::kSwitchRejected) {
        // Not done at all: the formation stays, and the next switch leaves from it.
        auto it = std::find_if(plan.begin(), plan.end(), [&](const Planned& x) { return !x.started && x.d0 == e.value[0]; });
        if (it == plan.end()) {
          ADD_FAILURE() << "switch_rejected for no scheduled switch at " << e.value[0];
          continue;
        }
        if (std::next(it) != plan.end()) std::next(it)->a = it->a;
        plan.erase(it);
        ++r.rejected;
      } else if (e.kind == EventKind::kSwitchStarted) {
        Planned* w = firstWaiting([](const Planned&) { return true; });
        if (!w) {
          ADD_FAILURE() << "switch_started with no scheduled switch";
          continue;
        }
        EXPECT_EQ(e.value[0], w->d0) << "switch_started disagrees with the schedule";
        EXPECT_EQ(e.value[1], w->length) << "switch_started disagrees with the schedule";
        w->started = true;
        r.startD.push_back(w->d0);
        ++r.started;
      }
    }
    const double d = obs.d();
    for (std::size_t i = 0; i < 5; ++i) {
      double p = spec.formations[0].slots[i].p, q = spec.formations[0].slots[i].q;
      bool during = false, after = false;
      for (const Planned& w : plan) {
        if (!(d > w.d0)) break;
        const double tau = (d - w.d0) / w.length;
        const Slot a = w.a[i], b = w.b[i];
        q = a.q + (b.q - a.q) * smooth(tau);
        p = w.prof == PProfile::kCubic ? a.p + (b.p - a.p) * smooth(tau) : a.p + (b.p - a.p) * std::clamp(tau, 0.0, 1.0);
        during = tau < 1;
        after = tau >= 1;
      }
      const double err = obs.error(team, i, p, q);
      (during ? r.maxDuring : r.maxOutside) = std::max(during ? r.maxDuring : r.maxOutside, err);
      if (after) r.maxAfter = std::max(r.maxAfter, err);
      // The team's own reference must agree with the test's profile.
      EXPECT_NEAR(team.followers()[i].reference.q, q, 1e-9) << "step " << k + 1;
      EXPECT_NEAR(team.followers()[i].reference.p, p, 1e-9) << "step " << k + 1;
    }
  }
  EXPECT_EQ(team.limitViolations(), 0);
  EXPECT_EQ(team.eventTotal(EventKind::kSpeedRatioNonPositive), 0);
  EXPECT_TRUE(motion.ok()) << motion.report();
  EXPECT_LT(obs.leaderMismatch(), 1e-7);
  return r;
}

std::shared_ptr<control::LeaderController> constantLeader(double u, double K) {
  return std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1.0, u, K}});
}

}  // namespace

TEST(Switching, StraightAndTurningLeadersStayOnTheIdealTrajectory) {
  for (double K : {0.0, 0.003, -0.004}) {
    for (PProfile prof : {PProfile::kCubic, PProfile::kLinear}) {
      std::unique_ptr<Team> team;
      const SwitchRun r = runSwitches(constantLeader(60.0, K),
                                      {{300.0, "line", 800.0, prof}, {1500.0, "abreast", 600.0, prof},
                                       {2600.0, "vee", 700.0, prof}},
                                      70.0, 1.0 / 60.0, 0, team);
      RecordProperty("during_K" + std::to_string(K), std::to_string(r.maxDuring));
      EXPECT_LE(r.maxDuring, 1e-3) << "K " << K;
      EXPECT_LE(r.maxOutside, 1e-5) << "K " << K;
      EXPECT_EQ(team->eventTotal(EventKind::kSwitchStarted), 3);
      EXPECT_EQ(team->eventTotal(EventKind::kSwitchEnded), 3);
      // Feasible as scheduled: each switch starts at its `at` and takes its `over`.
      EXPECT_EQ(r.started, 3);
      EXPECT_EQ(r.delayed + r.lengthened + r.rejected, 0);
      EXPECT_EQ(team->formations()[team->currentFormation()].name, "vee");
    }
  }
}

TEST(Switching, ErrorShrinksWithMorePiecesAndSmallerSteps) {
  // A short (300 m) switch on a turning leader: the harshest of the paper-scale cases.
  const std::vector<ScheduleEntry> s{{300.0, "line", 300.0, PProfile::kCubic}};
  auto run = [&](double dt, int pieces) {
    std::unique_ptr<Team> t;
    return runSwitches(constantLeader(60.0, 0.003), s, 25.0, dt, pieces, t).maxDuring;
  };
  const double e1 = run(1.0 / 60.0, 1), e4 = run(1.0 / 60.0, 4), e16 = run(1.0 / 60.0, 16);
  const double e240 = run(1.0 / 240.0, 16);
  const double eDefault = run(1.0 / 60.0, 0), eDefault240 = run(1.0 / 240.0, 0);
  RecordProperty("err_pieces1_dt60", std::to_string(e1));
  RecordProperty("err_pieces16_dt60", std::to_string(e16));
  RecordProperty("err_pieces16_dt240", std::to_string(e240));
  std::printf("switch error: 1 piece/60 Hz %.3g m, 4 pieces %.3g m, 16 pieces %.3g m, 16 pieces/240 Hz %.3g m, "
              "default (<= 2.5 cm pieces) %.3g m at 60 Hz, %.3g m at 240 Hz\n",
              e1, e4, e16, e240, eDefault, eDefault240);
  RecordProperty("err_default_dt60", std::to_string(eDefault));
  RecordProperty("err_default_dt240", std::to_string(eDefault240));
  EXPECT_LE(eDefault, 1e-6);
  // Second order in the piece length: 4x the pieces, about 16x less error.
  EXPECT_LT(e4, e1 / 8);
  EXPECT_LT(e16, e4 / 8);
  EXPECT_LT(e240, e16);
  EXPECT_LE(e16, 1e-5);
}

TEST(Switching, LeaderCurvatureIsLockedUnderEveryProjectionPoint) {
  // A leader that wants to turn all the time: the lock must hold its curvature from
  // d0 + min(p) until d1 + max(p1), and say so with events.
  auto wavy = std::make_shared<control::CallbackController>([](const control::LeaderState& s, double) {
    return control::Controls{70.0, 0.004 * std::sin(s.t * 0.5)};
  });
  TeamSpec spec = ft::basicSpec(wavy, {ft::vee(), line()});
  spec.schedule.push_back({1000.0, "line", 500.0, PProfile::kCubic});
  Team team(spec);
  const double dt = 1.0 / 60.0;
  std::vector<std::pair<double, double>> dk;  // (d at step start, K applied)
  for (int k = 0; k < 60 * 40; ++k) {
    const double d = team.leaderDistance();
    team.step(dt);
    dk.emplace_back(d, team.leaderControls().K);
  }
  EXPECT_EQ(team.eventTotal(EventKind::kLockStarted), 1);
  EXPECT_EQ(team.eventTotal(EventKind::kLockEnded), 1);
  EXPECT_GE(team.eventTotal(EventKind::kLockHeld), 1);
  EXPECT_GT(team.lockHeldSteps(), 0);
  // Lock region: [1000 + min p0, 1500 + max p1] = [820, 1440].
  double Klock = std::nan("");
  for (auto [d, K] : dk) {
    if (d >= 820.0 && d + 70.0 * dt <= 1440.0) {
      if (std::isnan(Klock)) Klock = K;
      EXPECT_EQ(K, Klock) << "d " << d;
    }
  }
  EXPECT_EQ(team.limitViolations(), 0);
  EXPECT_EQ(team.formations()[team.currentFormation()].name, "line");
}

TEST(Switching, TooShortASwitchIsLengthenedToStayInsideLimits) {
  std::unique_ptr<Team> team;
  const SwitchRun r = runSwitches(constantLeader(100.0, 0.002), {{300.0, "abreast", 40.0, PProfile::kCubic}}, 30.0,
                                  1.0 / 60.0, 0, team);
  EXPECT_EQ(team->eventTotal(EventKind::kSwitchLengthened), 1);
  EXPECT_GT(r.lengthChosen, 40.0);
  EXPECT_LE(r.maxDuring, 1e-3);
  EXPECT_EQ(team->limitViolations(), 0);
}

TEST(Switching, AStartAlreadyPassedIsDelayedToWhereTheLeaderIs) {
  // Requested for 100 m when the leader is already at 300 m: the profile cannot reach into the
  // past, so the switch starts where the leader is when the team sees it, over the Δd asked.
  std::unique_ptr<Team> team;
  const SwitchRun r = runSwitches(constantLeader(60.0, 0.0), {}, 20.0, 1.0 / 60.0, 0, team,
                                  {{301, {100.0, "line", 500.0, PProfile::kCubic}}});
  EXPECT_EQ(team->eventTotal(EventKind::kSwitchDelayed), 1);
  EXPECT_EQ(r.delayed, 1);
  ASSERT_EQ(r.startD.size(), 1u);
  EXPECT_NEAR(r.startD[0], r.dAt[300], 1e-9) << "the leader's distance when step 301 began";
  EXPECT_LE(r.maxDuring, 1e-3);
  EXPECT_LE(r.maxOutside, 1e-5);
  EXPECT_EQ(team->formations()[team->currentFormation()].name, "line");
}

TEST(Switching, ASwitchQueuedBehindAnotherStartsWhereThatOneEnds) {
  // Asked for 650 m while the scheduled switch runs from 300 m over 500 m: it waits for 800 m.
  std::unique_ptr<Team> team;
  const SwitchRun r = runSwitches(constantLeader(60.0, 0.002), {{300.0, "line", 500.0, PProfile::kCubic}}, 30.0,
                                  1.0 / 60.0, 0, team, {{1, {650.0, "abreast", 400.0, PProfile::kLinear}}});
  EXPECT_EQ(r.delayed, 1);
  ASSERT_EQ(r.startD.size(), 2u);
  EXPECT_EQ(r.startD[0], 300.0);
  EXPECT_EQ(r.startD[1], 300.0 + 500.0);
  EXPECT_LE(r.maxDuring, 1e-3);
  EXPECT_LE(r.maxOutside, 1e-5);
  EXPECT_EQ(team->formations()[team->currentFormation()].name, "abreast");
}

TEST(Switching, ALeaderThatTurnedUnderTheLockRegionDelaysTheSwitchByTheLead) {
  // Straight for 240 m, then turning. Asked at 300 m for a switch at 400 m: its lock region would
  // begin at 400 + min p = 220 m, where the path has already changed curvature. The lock starts
  // now instead, and the switch moves to where the leader is plus the lead |min p| = 180 m.
  std::unique_ptr<Team> team;
  auto leader = std::make_shared<control::ScriptController>(
      std::vector<control::ScriptSegment>{{4.0, 60.0, 0.0}, {100.0, 60.0, 0.002}});
  const SwitchRun r = runSwitches(leader, {}, 30.0, 1.0 / 60.0, 0, team, {{301, {400.0, "line", 500.0, PProfile::kCubic}}});
  EXPECT_EQ(r.delayed, 1);
  ASSERT_EQ(r.startD.size(), 1u);
  EXPECT_NEAR(r.startD[0], r.dAt[300] + 180.0, 1e-9);
  EXPECT_LE(r.maxDuring, 1e-3);
  EXPECT_LE(r.maxOutside, 1e-5);
}

TEST(Switching, ASwitchInfeasibleAtTheLockedCurvatureIsRejected) {
  // The leader asks for a turn beyond the admissible bound and is held at it, where the vee's
  // follower on the inside at q = 120 m already drives at K_max. The switch to the deeper vee
  // keeps its q, so it would drive at K_max all along, and switch plans keep a relative margin
  // of 1e-6 inside the limits: no Δd is feasible, and the switch is rejected.
  std::unique_ptr<Team> team;
  const SwitchRun r = runSwitches(constantLeader(60.0, 0.01), {{300.0, "deep", 500.0, PProfile::kCubic}}, 25.0,
                                  1.0 / 60.0, 0, team);
  EXPECT_EQ(team->eventTotal(EventKind::kSwitchRejected), 1);
  EXPECT_EQ(r.rejected, 1);
  EXPECT_EQ(r.started, 0);
  EXPECT_EQ(team->eventTotal(EventKind::kSwitchStarted), 0);
  EXPECT_EQ(team->formations()[team->currentFormation()].name, "vee");
  EXPECT_LE(r.maxOutside, 1e-5) << "the followers stayed in the vee";
  // The reason, from the leader's poses alone: its curvature over the last step puts the
  // follower at q = 120 m at K/(1 − 120 K) = K_max within the plans' relative margin of 1e-6.
  const double KL = ft::MotionChecker::derive(r.leader[r.leader.size() - 2], r.leader.back(), 1.0 / 60.0).K;
  EXPECT_GT(KL / (1.0 - 120.0 * KL), 0.01 * (1.0 - 1e-6));
}

TEST(Switching, OverlappingScheduleIsRejectedAtConstruction) {
  TeamSpec spec = ft::basicSpec(constantLeader(60, 0), {ft::vee(), line()});
  spec.schedule.push_back({300.0, "line", 500.0, PProfile::kCubic});
  spec.schedule.push_back({600.0, "vee", 500.0, PProfile::kCubic});
  try {
    Team t(spec);
    ADD_FAILURE();
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.path(), "schedule[2].at");
  }
}

// Found by fuzz_team (tests/fuzz/regressions/team/crash-f3790a81...): a switch over 1e-300 m
// made the profile's q'' = Δq·6/Δd² = 0·inf = NaN, which slipped through the feasibility test
// (NaN > K_max is false) and into the follower's pose.
TEST(Switching, AVanishinglyShortSwitchIsRejectedNotTurnedIntoNaN) {
  for (const double over : {1e-300, 4.9406564584124654e-324, 1e-7}) {
    TeamSpec spec = ft::basicSpec(constantLeader(60, 0), {ft::vee(), line()});
    spec.schedule.push_back({300.0, "line", over, PProfile::kCubic});
    try {
      Team t(spec);
      ADD_FAILURE() << "over " << over;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.path(), "schedule[1].over");
    }
    Team team(ft::basicSpec(constantLeader(60, 0), {ft::vee(), line()}));
    EXPECT_THROW(team.requestSwitch({300.0, "line", over, PProfile::kCubic}), ConfigError) << over;
  }
  // The controls themselves refuse a profile whose Δd² underflows, rather than return NaN.
  formations::control::SwitchProfile prof;
  prof.p0 = prof.p1 = -40.0;
  prof.q0 = prof.q1 = 60.0;
  prof.length = 1e-300;
  for (const double tau : {0.1, 0.5, 0.9}) {
    EXPECT_FALSE(formations::control::dynamicControls(1.0, 0.0, prof.at(tau * prof.length)).has_value()) << tau;
  }
}

TEST(Switching, RandomScriptedSwitchesOnStraightAndCircularLeaders) {
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> over(200.0, 900.0), gap(50.0, 400.0), K(-0.003, 0.003);
  const char* names[] = {"vee", "line", "abreast"};
  for (int trial = 0; trial < 6; ++trial) {
    const double k = trial % 3 == 0 ? 0.0 : K(rng);
    std::vector<ScheduleEntry> s;
    double at = 200.0;
    int current = 0;
    for (int m = 0; m < 3; ++m) {
      int next = (current + 1 + static_cast<int>(rng() % 2)) % 3;
      const double o = over(rng);
      s.push_back({at, names[next], o, rng() % 2 ? PProfile::kCubic : PProfile::kLinear});
      at += o + gap(rng);
      current = next;
    }
    std::unique_ptr<Team> team;
    const SwitchRun r = runSwitches(constantLeader(70.0, k), s, at / 70.0 + 20.0, 1.0 / 60.0, 0, team);
    EXPECT_LE(r.maxDuring, 1e-3) << "trial " << trial;
    EXPECT_LE(r.maxOutside, 1e-5) << "trial " << trial;
    EXPECT_EQ(team->eventTotal(EventKind::kSwitchEnded), 3) << "trial " << trial;
  }
}

TEST(Switching, RequestedFromTheApi) {
  TeamSpec spec = ft::basicSpec(constantLeader(60.0, 0.002), {ft::vee(), line()});
  Team team(spec);
  team.requestSwitch({400.0, "line", 500.0, PProfile::kCubic});
  EXPECT_THROW(team.requestSwitch({900.0, "nope", 100.0, PProfile::kCubic}), ConfigError);
  ft::Observer obs(team);
  for (int k = 0; k < 60 * 25; ++k) {
    team.step(1.0 / 60.0);
    obs.afterStep(team, 1.0 / 60.0);
    if (team.switchTarget() >= 0) {
      EXPECT_EQ(team.formations()[team.switchTarget()].name, "line");
    }
  }
  EXPECT_EQ(team.eventTotal(EventKind::kSwitchStarted), 1);
  EXPECT_EQ(team.eventTotal(EventKind::kSwitchEnded), 1);
  EXPECT_EQ(team.formations()[team.currentFormation()].name, "line");
  for (std::size_t i = 0; i < 5; ++i) EXPECT_LE(obs.error(team, i, line().slots[i].p, line().slots[i].q), 1e-5);
}
