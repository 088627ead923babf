#include <formations/control/admissible.h>
#include <formations/team.h>
#include <gtest/gtest.h>

#include <random>

#include "motion_check.h"
#include "team_fixture.h"

using namespace formations;
namespace ft = formations::testing;

TEST(Admissible, MatchesTheErrataBoundForOneType) {
  // Same type everywhere: the curvature bound of docs/paper-notes.md gives K_max/(1 + |q|max·K_max); the speed
  // part (u_min·(1+|q|K) <= u_max·(1−|q|K)) gives (u_max − u_min)/(|q|·(u_max + u_min)).
  const control::VehicleLimits a{30.0, 120.0, 0.01};
  std::vector<control::AdmissibleMember> m{{60, a}, {-60, a}, {120, a}, {-120, a}, {0, a}};
  control::AdmissibleLeaderSet set(a, m);
  ASSERT_TRUE(set.feasible());
  const double curvature = 0.01 / (1 + 120 * 0.01), speed = 90.0 / (120.0 * 150.0);
  EXPECT_NEAR(set.curvatureBound(), std::min(curvature, speed), 1e-12);
  EXPECT_NEAR(set.straightSpeeds().lo, 30.0, 0.0);
  EXPECT_NEAR(set.straightSpeeds().hi, 120.0, 0.0);
}

TEST(Admissible, BoundIsTightAndHoldsForEveryMixOfCurvatures) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> q(-150.0, 150.0), umin(5.0, 40.0), ratio(1.5, 5.0), kmax(0.005, 0.05);
  int feasible = 0, infeasible = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const control::VehicleLimits leader{umin(rng), 0, kmax(rng)};
    control::VehicleLimits L = leader;
    L.u_max = L.u_min * ratio(rng);
    std::vector<control::AdmissibleMember> m;
    for (int i = 0; i < 6; ++i) {
      control::VehicleLimits f{umin(rng), 0, kmax(rng)};
      f.u_max = f.u_min * ratio(rng);
      m.push_back({q(rng), f});
    }
    control::AdmissibleLeaderSet set(L, m);
    if (!set.feasible()) {
      // Infeasible must mean it: no common speed of the leader and every member on a straight line.
      double lo = L.u_min, hi = L.u_max;
      for (const auto& mem : m) {
        lo = std::max(lo, mem.limits.u_min);
        hi = std::min(hi, mem.limits.u_max);
      }
      EXPECT_GT(lo, hi) << "trial " << trial << " was called infeasible";
      ++infeasible;
      continue;
    }
    ++feasible;
    const double Kc = set.curvatureBound();
    // Brute force: random curvature under each follower within ±Kc; some leader speed must work.
    std::uniform_real_distribution<double> k(-Kc, Kc);
    for (int s = 0; s < 200; ++s) {
      double lo = L.u_min, hi = L.u_max;
      for (const auto& mem : m) {
        const double K = s == 0 ? Kc : k(rng);
        const double N = 1 - mem.q * K;
        ASSERT_GT(N, 0.0);
        ASSERT_LE(std::abs(K / N), mem.limits.K_max * (1 + 1e-9));
        lo = std::max(lo, mem.limits.u_min / N);
        hi = std::min(hi, mem.limits.u_max / N);
      }
      ASSERT_LE(lo, hi * (1 + 1e-9));
    }
    if (Kc < L.K_max) {
      EXPECT_FALSE(control::AdmissibleLeaderSet::boundHolds(L, m, Kc * (1 + 1e-9)));
    }
  }
  // Both kinds of trial were met, and most trials checked the bound.
  EXPECT_GE(feasible, 25);
  EXPECT_GE(infeasible, 1);
  std::printf("admissible bound: %d feasible trials checked, %d infeasible ones confirmed\n", feasible, infeasible);
}

TEST(Admissible, RandomLeaderRequestsNeverPushFollowersOutOfLimits) {
  // Mixed types; the leader asks for anything (too fast, too slow, too sharp, both ways).
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> U(-50.0, 400.0), K(-0.1, 0.1);
  std::bernoulli_distribution hold(0.9);
  control::Controls last{50, 0};
  auto controller = std::make_shared<control::CallbackController>([&](const control::LeaderState&, double) {
    if (!hold(rng)) last = {U(rng), K(rng)};
    return last;
  });
  TeamSpec spec = ft::basicSpec(controller);
  VehicleType fast = ft::aircraftType("fast");
  fast.limits = {45.0, 200.0, 0.02};
  VehicleType slow = ft::aircraftType("slow");
  slow.limits = {20.0, 90.0, 0.006};
  spec.vehicleTypes.push_back(fast);
  spec.vehicleTypes.push_back(slow);
  spec.followers[0].type = "fast";
  spec.followers[3].type = "slow";
  spec.followers[4].type = "slow";
  Team team(spec);
  const double dt = 1.0 / 60.0;
  // Independent of the reported controls: every vehicle's motion from its poses alone, against
  // its own type's limits (speed, curvature and sideways slip of each step).
  ft::MotionChecker motion(ft::limitsOf(spec), dt);
  motion.observe(0, ft::posesOf(team));
  for (int k = 0; k < 20 * 60 * 60 / 10; ++k) {
    team.step(dt);
    motion.observe(k + 1, ft::posesOf(team));
    const auto& lc = team.leaderControls();
    const auto& ll = team.vehicleTypes()[team.leaderType()].limits;
    ASSERT_TRUE(ll.admits(lc, 1e-12)) << "leader " << lc.u << " " << lc.K;
    for (std::size_t i = 0; i < 5; ++i) {
      const auto& f = team.followers()[i];
      const auto& lim = team.vehicleTypes()[f.type].limits;
      ASSERT_TRUE(lim.admits(f.controls, 1e-9)) << "follower " << i << " u=" << f.controls.u << " K=" << f.controls.K;
    }
    ASSERT_TRUE(motion.ok()) << "step " << k + 1 << ": " << motion.report();
  }
  EXPECT_EQ(motion.resolved(), 20 * 60 * 60 / 10 * 6);
  // The clamp drives the followers to their limits: the check is not vacuous.
  EXPECT_GT(motion.maxCurvatureRatio(), 0.95);
  EXPECT_GT(motion.maxSpeedRatio(), 0.95);
  EXPECT_LT(motion.minSpeedRatio(), 1.05);
  std::printf("random leader requests: %s\n", motion.summary().c_str());
  EXPECT_EQ(team.limitViolations(), 0);
  EXPECT_GT(team.clampedSteps(), 0);
  EXPECT_GT(team.eventTotal(EventKind::kLeaderClamped), 0);
}

TEST(Admissible, NonFiniteLeaderRequestIsHeldWithAnEvent) {
  int calls = 0;
  auto controller = std::make_shared<control::CallbackController>([&](const control::LeaderState&, double) {
    return ++calls == 5 ? control::Controls{std::nan(""), 0.0} : control::Controls{60.0, 0.002};
  });
  Team team(ft::basicSpec(controller));
  for (int k = 0; k < 10; ++k) team.step(1.0 / 60.0);
  EXPECT_EQ(team.eventTotal(EventKind::kLeaderCommandInvalid), 1);
  EXPECT_TRUE(std::isfinite(team.leaderPose().x));
  for (const auto& f : team.followers()) EXPECT_TRUE(std::isfinite(f.pose.x) && std::isfinite(f.pose.theta));
}
