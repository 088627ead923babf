// The independent motion checker (tests/motion_check.h) itself: it accepts every motion a simple
// car within its limits can make, including steps built of many arcs at the extremes, and it
// rejects each kind of breach. Curves are built with reference_geometry.h's centre-of-turning
// arcs, not the library's.
#include <gtest/gtest.h>

#include <random>

#include "motion_check.h"
#include "reference_geometry.h"

namespace ft = formations::testing;

namespace {

ft::MotionPose toPose(const ft::RefPose& p) { return {p.x, p.y, p.th}; }

// Drives one step of dt as `pieces` arcs of equal duration with the given (u, K) each.
ft::RefPose drive(ft::RefPose p, const std::vector<std::pair<double, double>>& pieces, double dt) {
  for (const auto& [u, K] : pieces) p = ft::refArc(p, K, u * dt / static_cast<double>(pieces.size()));
  return p;
}

struct Case {
  const char* name;
  ft::MotionLimits lim;
  double dt;
};

// Limits of the tests' vehicles: aircraft (paper), the adapter's and the demo's cars.
const Case kCases[] = {{"aircraft", {30.0, 120.0, 0.01}, 1.0 / 60.0},
                       {"adapter car", {1.0, 3.0, 0.2}, 1.0 / 60.0},
                       {"demo car", {2.0, 20.0, 0.2}, 1.0 / 60.0},
                       {"demo car at 10 Hz", {2.0, 20.0, 0.2}, 0.1}};

}  // namespace

TEST(MotionCheck, AcceptsEveryMotionWithinTheLimitsEvenAtTheExtremes) {
  for (const Case& c : kCases) {
    SCOPED_TRACE(c.name);
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> uniform(0.0, 1.0);
    ft::MotionChecker checker({c.lim}, c.dt);
    ft::RefPose p{1200.0, -800.0, 40.0};  // far from the origin, heading not wrapped
    checker.observe(0, {toPose(p)});
    for (int step = 1; step <= 20000; ++step) {
      // Steps of 1 to 8 arcs: single arcs at the corners of the limits, bang-bang curvature,
      // random speeds and curvatures; a quarter of them at u_min or u_max throughout.
      const int kind = step % 4, n = 1 + static_cast<int>(uniform(rng) * 8);
      std::vector<std::pair<double, double>> pieces;
      for (int k = 0; k < n; ++k) {
        const double u = kind == 0 ? (step % 8 == 0 ? c.lim.uMin : c.lim.uMax)
                                   : c.lim.uMin + (c.lim.uMax - c.lim.uMin) * uniform(rng);
        const double sign = uniform(rng) < 0.5 ? -1.0 : 1.0;
        const double K = kind == 1 ? sign * c.lim.KMax : kind == 2 ? (k % 2 ? -1.0 : 1.0) * c.lim.KMax
                                                                   : c.lim.KMax * (2.0 * uniform(rng) - 1.0);
        pieces.emplace_back(u, K);
      }
      if (kind == 0) pieces.assign(1, {pieces.front().first, (step % 3 - 1) * c.lim.KMax});
      p = drive(p, pieces, c.dt);
      checker.observe(step, {toPose(p)});
    }
    EXPECT_TRUE(checker.ok()) << checker.report();
    EXPECT_EQ(checker.checked(), 20000);
    EXPECT_EQ(checker.resolved(), 20000);
    // The extremes were reached: the check is tight, not vacuous.
    EXPECT_GT(checker.maxCurvatureRatio(), 0.999);
    EXPECT_GT(checker.maxSpeedRatio(), 0.999);
    EXPECT_LT(checker.minSpeedRatio(), 1.001);
    EXPECT_GT(checker.maxSlipRatio(), 0.1) << "bang-bang steps come near the slip bound";
    std::printf("[ %s ] %s\n", c.name, checker.summary().c_str());
  }
}

TEST(MotionCheck, RejectsEachKindOfBreach) {
  const ft::MotionLimits lim{30.0, 120.0, 0.01};
  const double dt = 1.0 / 60.0;
  const ft::RefPose start{100.0, 50.0, 0.3};
  auto breaches = [&](const ft::RefPose& end) {
    ft::MotionChecker checker({lim}, dt);
    checker.observe(0, {toPose(start)});
    checker.observe(1, {toPose(end)});
    return checker.breaches();
  };
  auto expectBreach = [&](const ft::RefPose& end, const std::string& what) {
    const auto b = breaches(end);
    ASSERT_FALSE(b.empty()) << "no breach; expected: " << what;
    bool found = false;
    for (const auto& x : b) found = found || x.what.find(what) != std::string::npos;
    EXPECT_TRUE(found) << "expected '" << what << "', got '" << b.front().what << "'";
  };
  // Each limit left by 1 %.
  expectBreach(ft::refArc(start, 0.0, 1.01 * lim.uMax * dt), "above u_max");
  expectBreach(ft::refArc(start, 0.0, 0.99 * lim.uMin * dt), "below u_min");
  expectBreach(ft::refArc(start, 1.01 * lim.KMax, 60.0 * dt), "curvature");
  expectBreach(ft::refArc(start, -1.01 * lim.KMax, 60.0 * dt), "curvature");
  // Half speed and twice K_max: the heading changes by exactly K_max·u_max·dt, which a bound on
  // the heading change alone (the check this replaces) lets through.
  const ft::RefPose sharp = ft::refArc(start, 2.0 * lim.KMax, 0.5 * lim.uMax * dt);
  EXPECT_LE(std::abs(sharp.th - start.th), lim.KMax * lim.uMax * dt * (1 + 1e-9));
  expectBreach(sharp, "curvature");
  // Sideways slip: a straight step of 1 m moved 5 mm across (the bound is about K_max·L/4 =
  // 2.5e-3 rad), and a step that turned by 0.9·K_max·L while its chord did not turn with it.
  ft::RefPose across = ft::refArc(start, 0.0, 60.0 * dt);
  across.x += -std::sin(start.th) * 0.005;
  across.y += std::cos(start.th) * 0.005;
  expectBreach(across, "sideways slip");
  ft::RefPose skewed = ft::refArc(start, 0.0, 60.0 * dt);
  skewed.th += 0.9 * lim.KMax * 1.0;
  expectBreach(skewed, "sideways slip");
  // A jump: too far and too much turn for one step.
  expectBreach({start.x + 10.0, start.y, start.th}, "chord");
  expectBreach({start.x + 1.0, start.y, start.th + 0.1}, "heading change");
  // The same motions within the limits pass.
  EXPECT_TRUE(breaches(ft::refArc(start, lim.KMax, lim.uMax * dt)).empty());
  EXPECT_TRUE(breaches(ft::refArc(start, -lim.KMax, lim.uMin * dt)).empty());
}

TEST(MotionCheck, ExemptStepsAndCoarseMode) {
  const ft::MotionLimits lim{1.0, 3.0, 0.2};
  ft::MotionChecker checker({lim, lim}, 1.0 / 60.0);
  ft::RefPose a{0, 0, 0}, b{5, 5, 1};
  checker.exempt(1, 2);  // vehicle 1 is moved from outside before step 2
  checker.observe(0, {toPose(a), toPose(b)});
  a = ft::refArc(a, 0.1, 2.0 / 60.0);
  b = ft::refArc(b, 0.1, 2.0 / 60.0);
  checker.observe(1, {toPose(a), toPose(b)});
  b.x += 3.0;  // the disturbance
  a = ft::refArc(a, 0.1, 2.0 / 60.0);
  b = ft::refArc(b, 0.1, 2.0 / 60.0);
  checker.observe(2, {toPose(a), toPose(b)});
  EXPECT_TRUE(checker.ok()) << checker.report();
  EXPECT_EQ(checker.checked(), 3);
  // Where K_max·u_max·dt is too large for the inversion (2.83·500·0.1 rad per step), only the
  // coarse bounds run, and they still catch a jump.
  ft::MotionChecker coarse({{5.0, 500.0, 2.83}}, 0.1);
  coarse.observe(0, {{0, 0, 0}});
  coarse.observe(1, {toPose(ft::refArc({0, 0, 0}, 2.0, 30.0))});
  EXPECT_TRUE(coarse.ok()) << coarse.report();
  EXPECT_EQ(coarse.resolved(), 0);
  coarse.observe(2, {{1e3, 0, 0}});
  EXPECT_FALSE(coarse.ok());
}
