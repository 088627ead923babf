#include <formations/geometry/arc.h>
#include <gtest/gtest.h>

#include <random>

#include "reference_geometry.h"

namespace fg = formations::geometry;
namespace ft = formations::testing;

TEST(Arc, MatchesRk4WithTinySteps) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> K(-0.2, 0.2), L(0.0, 30.0), th(-3.0, 3.0);
  for (int k = 0; k < 200; ++k) {
    const fg::Pose2 p{1.5, -2.0, th(rng)};
    const double kk = K(rng), ll = L(rng);
    const fg::Pose2 a = fg::advanceArc(p, kk, ll);
    // RK4 with u = 1 over time L: global error O(h^4) ≈ (30/20000)^4 — far below 1e-9.
    const ft::RefPose r = ft::rk4({p.x, p.y, p.theta}, 1.0, kk, ll, 20000);
    EXPECT_NEAR(a.x, r.x, 1e-9);
    EXPECT_NEAR(a.y, r.y, 1e-9);
    EXPECT_NEAR(a.theta, r.th, 1e-10);  // RK4 sums 20000 increments: ~1e-12 of rounding
  }
}

TEST(Arc, SmallCurvatureTendsToTheLine) {
  const fg::Pose2 p{3.0, 4.0, 0.7};
  const double L = 100.0;
  const fg::Pose2 line = fg::advanceArc(p, 0.0, L);
  EXPECT_DOUBLE_EQ(line.x, 3.0 + L * std::cos(0.7));
  EXPECT_DOUBLE_EQ(line.y, 4.0 + L * std::sin(0.7));
  for (double K : {1e-6, 1e-9, 1e-12, 1e-15, -1e-12}) {
    const fg::Pose2 a = fg::advanceArc(p, K, L);
    const ft::RefPose r = ft::refArc({p.x, p.y, p.theta}, K, L);  // Taylor series there
    // The deviation from the line is K·L²/2: the arc must follow it, not round it away.
    EXPECT_NEAR(a.x, r.x, 1e-12 * L);
    EXPECT_NEAR(a.y, r.y, 1e-12 * L);
    EXPECT_NEAR(std::hypot(a.x - line.x, a.y - line.y), std::abs(K) * L * L / 2, 1e-12 * L + 1e-3 * std::abs(K) * L * L);
  }
}

TEST(Arc, CentreFormAgreesAwayFromZero) {
  for (double K : {0.5, -0.05, 0.001, -1e-4}) {
    const fg::Pose2 a = fg::advanceArc({0, 0, 0.3}, K, 17.0);
    const ft::RefPose r = ft::refArc({0, 0, 0.3}, K, 17.0);
    EXPECT_NEAR(a.x, r.x, 1e-9);
    EXPECT_NEAR(a.y, r.y, 1e-9);
  }
}

TEST(Arc, OffsetIsPoseOfArcPlusNormal) {
  // Eq. 3 in the form of docs/paper-notes.md against the arc's end pose moved by q along its normal.
  for (double K : {0.0, 1e-10, 0.01, -0.02}) {
    for (double s : {0.0, 5.0, -40.0, 120.0}) {
      for (double q : {0.0, 30.0, -60.0}) {
        const Eigen::Vector2d o = fg::arcOffset(K, s, q);
        const ft::RefPose r = ft::refArc({0, 0, 0}, K, s);
        EXPECT_NEAR(o.x(), r.x - q * std::sin(r.th), 1e-9);
        EXPECT_NEAR(o.y(), r.y + q * std::cos(r.th), 1e-9);
      }
    }
  }
}

TEST(Arc, SincIsSmoothThroughZero) {
  EXPECT_EQ(fg::sinc(0.0), 1.0);
  for (double x : {1e-9, 1e-5, 9.9e-5, 1.01e-4, 1e-3, 0.5, 3.0})
    EXPECT_NEAR(fg::sinc(x), std::sin(x) / x, 2.3e-16);  // 2 ulps
  EXPECT_NEAR(fg::sinc(1e-300), 1.0, 0.0);
}

TEST(Arc, SincIsWithinAnUlpOfExtendedPrecision) {
  // sin(x)/x in long double (64-bit mantissa) as the truth, over the range where sinc uses its
  // series, across the switch to sin(x)/x and beyond.
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> small(-0.1, 0.1), wide(-3.0, 3.0);
  auto check = [](double x) {
    const long double xl = x;
    const double truth = static_cast<double>(std::sin(xl) / xl);
    ASSERT_LE(std::abs(fg::sinc(x) - truth), 1.2e-16) << "x = " << x;  // one ulp of values near 1
  };
  for (int k = 0; k < 100000; ++k) check(small(rng));
  for (int k = 0; k < 10000; ++k) check(wide(rng));
  for (double x : {0.0999999999, 0.1, 0.1000000001, -0.1, 1e-4, 9.99e-5})
    if (x != 0.0) check(x);
}

TEST(Angle, WrapIntoHalfOpenInterval) {
  const double pi = 3.14159265358979323846;
  EXPECT_DOUBLE_EQ(fg::wrapAngle(pi), pi);
  EXPECT_DOUBLE_EQ(fg::wrapAngle(-pi), pi);
  EXPECT_NEAR(fg::wrapAngle(3 * pi + 0.1), -pi + 0.1, 1e-12);
  EXPECT_NEAR(fg::wrapAngle(-0.2), -0.2, 0.0);
}
