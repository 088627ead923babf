// Precision of static formation keeping over long runs. After hours the leader's arc length
// reaches 1e7 m (an ulp of 2e-9 m) and its heading, which is not wrapped, thousands of rad;
// roundings of both used to accumulate into the followers' poses (a 24 h soak drifted by
// 5.8e-4 m). A team started at a large arc length and heading is in that state from its first
// step, so a few thousand steps here test what a day of simulation does.
#include <formations/team.h>
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <vector>

#include "team_fixture.h"

using namespace formations;
namespace ft = formations::testing;

namespace {

constexpr double kDt = 1.0 / 60.0;

// A leader whose curvature changes every step (a deterministic mix of slow and fast terms,
// mostly turning left so the heading keeps growing), at a speed no follower limit binds and
// whose step u·dt is no round number (its sum with a large arc length rounds).
std::shared_ptr<control::LeaderController> wigglingLeader() {
  auto k = std::make_shared<int>(0);
  return std::make_shared<control::CallbackController>([k](const control::LeaderState&, double) {
    const double n = (*k)++;
    return control::Controls{61.7, 0.0012 + 0.0008 * std::sin(0.37 * n) + 0.0004 * std::sin(2.9 * n + 1.0)};
  });
}

TeamSpec longRunSpec(double leaderDistance, double heading) {
  TeamSpec s = ft::basicSpec(wigglingLeader(), {ft::vee(60.0), {"line", {{-60, 0}, {-120, 0}, {-180, 0}, {-240, 0}, {-300, 0}}}});
  s.vehicleTypes[0].limits = {20.0, 120.0, 0.01};
  s.vehicleTypes[0].width = 10.0;  // the rows' slots are 13 m apart across
  s.leaderPose = {100.0, -20.0, heading};
  s.leaderDistance = leaderDistance;
  return s;
}

// The slot (p, q) at the leader's current arc length, evaluated from the team's recorded path
// by the centre of turning of its segment in long double: the closed form of the arcs the leader
// recorded, written independently of the library's chord and sinc forms.
Eigen::Vector2d slotOnRecordedPath(const Team& team, double p, double q) {
  const geometry::LeaderPath& path = team.path();
  const double s = team.leaderDistance() + p;  // the arc length the follower is measured at
  const geometry::PathSegment seg = path.segment(path.find(s));
  const long double sigma = static_cast<long double>(s) - seg.s0;  // exact (both are doubles close together)
  const long double th0 = seg.start.theta, K = seg.K;
  long double x, y;
  if (K == 0.0L) {
    x = seg.start.x + sigma * std::cos(th0) - q * std::sin(th0);
    y = seg.start.y + sigma * std::sin(th0) + q * std::cos(th0);
  } else {
    const long double cx = seg.start.x - std::sin(th0) / K, cy = seg.start.y + std::cos(th0) / K;
    const long double th = th0 + K * sigma, r = 1.0L / K - q;  // the slot circle, concentric
    x = cx + r * std::sin(th);
    y = cy - r * std::cos(th);
  }
  return {static_cast<double>(x), static_cast<double>(y)};
}

double worstStaticError(const Team& team) {
  double worst = 0.0;
  for (std::size_t i = 0; i < team.followers().size(); ++i) {
    const FollowerState& f = team.followers()[i];
    if (f.mode != FollowerMode::kStatic) continue;
    worst = std::max(worst, (f.pose.position() - slotOnRecordedPath(team, f.reference.p, f.reference.q)).norm());
  }
  return worst;
}

double worstPoseGap(const Team& a, const Team& b) {
  double worst = 0.0;
  for (std::size_t i = 0; i < a.followers().size(); ++i)
    worst = std::max(worst, (a.followers()[i].pose.position() - b.followers()[i].pose.position()).norm());
  return worst;
}

// Steps both teams `steps` times; the largest worstPoseGap after any step.
double stepSideBySide(Team& near, Team& far, int steps) {
  double gap = 0.0;
  for (int k = 0; k < steps; ++k) {
    near.step(kDt);
    far.step(kDt);
    gap = std::max(gap, worstPoseGap(near, far));
  }
  return gap;
}

void expectSameEventTotals(const Team& near, const Team& far) {
  for (int k = 0; k < static_cast<int>(EventKind::kCount); ++k)
    EXPECT_EQ(near.eventTotal(static_cast<EventKind>(k)), far.eventTotal(static_cast<EventKind>(k)))
        << toString(static_cast<EventKind>(k));
}

}  // namespace

TEST(LongRun, StaticErrorStaysAtMachinePrecisionAtLargeArcLengthAndHeading) {
  // 1e8 m (ulp 1.5e-8 m, past a month of the soak scenario) and 1e5 rad (ulp 1.5e-11 rad): the
  // old arithmetic drifted by some 1e-5 m in these 20 000 steps.
  for (const auto& [d0, heading] : {std::pair{0.0, 0.3}, std::pair{1e8, 0.3}, std::pair{1e8, 1e5}, std::pair{-3e7, -2e4}}) {
    SCOPED_TRACE("leader distance " + std::to_string(d0) + " m, heading " + std::to_string(heading) + " rad");
    Team team(longRunSpec(d0, heading));
    double worst = 0.0;
    for (int k = 0; k < 20000; ++k) {
      team.step(kDt);
      if (k % 10 == 0) worst = std::max(worst, worstStaticError(team));
    }
    worst = std::max(worst, worstStaticError(team));
    EXPECT_LE(worst, 1e-8) << "static error against the slot on the recorded path, m";
    EXPECT_GT(team.path().size(), 100u) << "the path is made of many segments";
    EXPECT_EQ(team.limitViolations(), 0);
    ft::expectOnlyEvents(team, {});
  }
}

// Three rows of four followers (p = −60, −120, −180 m): followers at one p share their row's
// pieces of the leader's path (Team::staticRows()).
Formation rows() {
  Formation f{"rows", {}};
  for (double p : {-60.0, -120.0, -180.0})
    for (double q : {-20.0, -7.0, 7.0, 20.0}) f.slots.push_back({p, q});
  return f;
}

TeamSpec rowsSpec(double leaderDistance, double heading, std::vector<Slot> slots = rows().slots) {
  TeamSpec s = ft::basicSpec(wigglingLeader(), {Formation{"rows", std::move(slots)}});
  s.vehicleTypes[0].limits = {20.0, 120.0, 0.01};
  s.vehicleTypes[0].width = 10.0;  // the rows' slots are 13 m apart across
  s.leaderPose = {100.0, -20.0, heading};
  s.leaderDistance = leaderDistance;
  s.reacquireDistance = 0.0;  // a disturbed follower stays static (RowMatesChangeNoBit)
  s.reacquireHeading = 0.0;
  return s;
}

TEST(LongRun, StaticErrorStaysAtMachinePrecisionWhenRowsSharePieces) {
  for (const auto& [d0, heading] : {std::pair{0.0, 0.3}, std::pair{1e8, 1e5}, std::pair{-3e7, -2e4}}) {
    SCOPED_TRACE("leader distance " + std::to_string(d0) + " m, heading " + std::to_string(heading) + " rad");
    Team team(rowsSpec(d0, heading));
    double worst = 0.0;
    for (int k = 0; k < 20000; ++k) {
      team.step(kDt);
      ASSERT_EQ(team.staticRows(), 3u) << "the followers share their rows' pieces";
      if (k % 10 == 0) worst = std::max(worst, worstStaticError(team));
    }
    worst = std::max(worst, worstStaticError(team));
    EXPECT_LE(worst, 1e-8) << "static error against the slot on the recorded path, m";
    EXPECT_EQ(team.limitViolations(), 0);
    ft::expectOnlyEvents(team, {});
  }
}

TEST(LongRun, RowMatesChangeNoBit) {
  // A follower that shares its row's pieces moves bit for bit as the same follower alone (which
  // walks the path itself), also one whose heading is not the path's (disturbed at step 100).
  constexpr int kSteps = 3000, kDisturbed = 5;
  const std::vector<Slot> slots = rows().slots;
  Team team(rowsSpec(1e8, 1e5));
  std::vector<std::unique_ptr<Team>> alone;
  for (const Slot& slot : slots) alone.push_back(std::make_unique<Team>(rowsSpec(1e8, 1e5, {slot})));
  for (int k = 0; k < kSteps; ++k) {
    if (k == 100) {
      team.disturb(kDisturbed, 0.05, -0.03, 2e-3);
      alone[kDisturbed]->disturb(0, 0.05, -0.03, 2e-3);
    }
    team.step(kDt);
    for (auto& t : alone) t->step(kDt);
  }
  EXPECT_EQ(team.staticRows(), 3u);
  for (std::size_t i = 0; i < slots.size(); ++i) {
    SCOPED_TRACE("follower " + std::to_string(i));
    const Team& lone = *alone[i];
    EXPECT_EQ(lone.staticRows(), 0u) << "a lone follower walks the path itself";
    ASSERT_EQ(lone.leaderPose().x, team.leaderPose().x) << "the leaders drove the same path";
    ASSERT_EQ(lone.leaderPose().theta, team.leaderPose().theta);
    EXPECT_EQ(lone.followers()[0].mode, FollowerMode::kStatic);
    EXPECT_EQ(lone.followers()[0].pose.x, team.followers()[i].pose.x);
    EXPECT_EQ(lone.followers()[0].pose.y, team.followers()[i].pose.y);
    EXPECT_EQ(lone.followers()[0].pose.theta, team.followers()[i].pose.theta);
    EXPECT_EQ(lone.followers()[0].controls.u, team.followers()[i].controls.u);
    EXPECT_EQ(lone.followers()[0].controls.K, team.followers()[i].controls.K);
  }
  EXPECT_GT(std::abs(team.followers()[kDisturbed].pose.theta - team.followers()[kDisturbed + 1].pose.theta), 1e-3)
      << "the disturbed follower's heading is off the path's";
  // The cos/sin of the heading the step leaves where it had them (FollowerState::cosTheta):
  // those of libm, for every follower whose heading is the path's.
  int cached = 0;
  for (std::size_t i = 0; i < slots.size(); ++i) {
    const FollowerState& f = team.followers()[i];
    if (f.headingOf != f.pose.theta) continue;
    ++cached;
    EXPECT_EQ(f.cosTheta, std::cos(f.pose.theta)) << "follower " << i;
    EXPECT_EQ(f.sinTheta, std::sin(f.pose.theta)) << "follower " << i;
  }
  EXPECT_EQ(cached, static_cast<int>(slots.size()) - 1) << "all but the disturbed follower";
}

TEST(LongRun, MotionDoesNotDependOnTheArcLengthOrigin) {
  // The same leader commands from arc length 0 and from 1e7 m (ulp 1.9e-9 m, about a day of the
  // soak scenario): the leader's motion is the same bit for bit (its geometry never uses the
  // arc-length values). The arc lengths themselves are sums rounded to that ulp, so a follower's
  // d + p lies up to half an ulp per segment between it and the leader away from the exact
  // distance |p| behind it, a shift of up to N = 1 + |q|·K times as much at the follower;
  // within twice that bound the followers must agree (the old arithmetic drifted apart by 6e-5 m).
  constexpr double kFar = 1e7;
  Team near(longRunSpec(0.0, 0.3)), far(longRunSpec(kFar, 0.3));
  const double grid = std::nextafter(kFar * 1.01, HUGE_VAL) - kFar * 1.01;  // ulp of the arc lengths reached
  double gap = 0.0;
  constexpr int kSteps = 20000;
  for (int k = 0; k < kSteps; ++k) {
    near.step(kDt);
    far.step(kDt);
    ASSERT_EQ(near.leaderPose().x, far.leaderPose().x) << "step " << k;
    ASSERT_EQ(near.leaderPose().y, far.leaderPose().y) << "step " << k;
    ASSERT_EQ(near.leaderPose().theta, far.leaderPose().theta) << "step " << k;
    gap = std::max(gap, worstPoseGap(near, far));
  }
  const double step = 61.7 * kDt, pMax = 120.0, nMax = 1.0 + 120.0 * 0.0024;
  const double bound = nMax * (pMax / step + 2.0) * 0.5 * grid;
  EXPECT_LE(gap, 2.0 * bound) << "m; the bound is " << bound << " m";
  EXPECT_NEAR(far.leaderDistance() - near.leaderDistance(), kFar, kSteps * 0.5 * grid);
  for (std::size_t i = 0; i < near.followers().size(); ++i)
    EXPECT_NEAR(near.followers()[i].pose.theta, far.followers()[i].pose.theta, 0.0024 * 2.0 * bound)
        << "follower " << i << ": the path's heading K·(that shift) apart";
}

TEST(LongRun, SwitchAtLargeArcLengthMatchesTheSameSwitchNearZero) {
  // A switch vee → line and back, scheduled by arc length on both scales.
  auto spec = [](double d0) {
    TeamSpec s = longRunSpec(d0, 0.3);
    s.schedule.push_back({d0 + 400.0, "line", 500.0, PProfile::kCubic});
    s.schedule.push_back({d0 + 1500.0, "vee", 500.0, PProfile::kLinear});
    return s;
  };
  Team near(spec(0.0)), far(spec(1e7));
  const double gap = stepSideBySide(near, far, 4000);
  // Switching followers are integrated to second order over pieces cut at arc lengths, which
  // round differently on the two scales: equal to the order of the method's own error.
  EXPECT_LE(gap, 5e-6);
  for (const Team* t : {&near, &far}) {
    EXPECT_EQ(t->eventTotal(EventKind::kSwitchStarted), 2);
    EXPECT_EQ(t->eventTotal(EventKind::kSwitchEnded), 2);
    EXPECT_EQ(t->currentFormation(), 0);
    EXPECT_EQ(t->limitViolations(), 0);
    for (const FollowerState& f : t->followers()) EXPECT_EQ(f.mode, FollowerMode::kStatic);
    EXPECT_LE(worstStaticError(*t), 1e-5) << "back in the vee after the switches";
  }
  expectSameEventTotals(near, far);
}

TEST(LongRun, AcquisitionAtLargeArcLengthMatchesTheSameAcquisitionNearZero) {
  auto spec = [](double d0) {
    TeamSpec s = longRunSpec(d0, 0.3);
    s.followers[1].pose = geometry::Pose2{-150.0, 60.0, 0.1};  // off its slot: acquires it
    return s;
  };
  Team near(spec(0.0)), far(spec(1e7));
  const double gap = stepSideBySide(near, far, 6000);
  EXPECT_LE(gap, 1e-6);
  for (const Team* t : {&near, &far}) {
    EXPECT_GE(t->eventTotal(EventKind::kAcquireCompleted), 1);
    EXPECT_EQ(t->followers()[1].mode, FollowerMode::kStatic);
    EXPECT_LE(t->slotError(1).first, 5e-3) << "in its slot";
    EXPECT_EQ(t->limitViolations(), 0);
  }
  expectSameEventTotals(near, far);
}

TEST(LongRun, LeaderDistanceIsValidated) {
  for (double bad : {std::nan(""), HUGE_VAL, 2e9}) {
    TeamSpec s = longRunSpec(bad, 0.3);
    try {
      Team t(std::move(s));
      ADD_FAILURE() << "accepted leader distance " << bad;
    } catch (const ConfigError& e) {
      EXPECT_EQ(e.path(), "leader.distance");
    }
  }
}
