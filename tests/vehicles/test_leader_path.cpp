#include <formations/geometry/leader_path.h>
#include <gtest/gtest.h>

#include <random>

#include "reference_geometry.h"

namespace fg = formations::geometry;
namespace ft = formations::testing;

namespace {

struct RandomPath {
  fg::LeaderPath path;
  ft::RefPath ref;
  RandomPath(std::uint64_t seed, int n, double Kmax = 0.02)
      : path(fg::Pose2{10.0, -5.0, 0.4}, 0.0), ref({10.0, -5.0, 0.4}, 0.0) {
    std::mt19937_64 rng(seed);
    std::uniform_real_distribution<double> K(-Kmax, Kmax), L(0.2, 3.0);
    std::bernoulli_distribution straight(0.2);
    for (int i = 0; i < n; ++i) {
      const double k = straight(rng) ? 0.0 : K(rng), l = L(rng);
      path.append(k, l, l * 60.0);
      ref.append(k, l);
    }
  }
};

}  // namespace

TEST(LeaderPath, PoseAndPointMatchReferenceEverywhere) {
  RandomPath rp(1, 500);
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> s(-50.0, rp.path.endS() + 20.0), q(-80.0, 80.0);
  for (int k = 0; k < 2000; ++k) {
    const double ss = s(rng), qq = q(rng);
    const fg::Pose2 p = rp.path.poseAt(ss);
    const ft::RefPose r = rp.ref.poseAt(std::min(ss, rp.path.endS()));
    if (ss <= rp.path.endS()) {
      ASSERT_NEAR(p.x, r.x, 1e-9) << "s=" << ss;
      ASSERT_NEAR(p.y, r.y, 1e-9);
      ASSERT_NEAR(p.theta, r.th, 1e-12);
      double x, y;
      rp.ref.pointAt(ss, qq, x, y);
      const Eigen::Vector2d pt = rp.path.pointAt(ss, qq);
      ASSERT_NEAR(pt.x(), x, 1e-9);
      ASSERT_NEAR(pt.y(), y, 1e-9);
    } else {  // straight extension beyond the newest point
      const fg::Pose2 e = rp.path.endPose();
      EXPECT_NEAR(p.x, e.x + (ss - rp.path.endS()) * std::cos(e.theta), 1e-9);
      EXPECT_NEAR(p.theta, e.theta, 0.0);
    }
  }
  // Straight prehistory before s = 0 (docs/paper-notes.md, Conventions).
  const fg::Pose2 b = rp.path.poseAt(-30.0);
  EXPECT_NEAR(b.x, 10.0 - 30.0 * std::cos(0.4), 1e-12);
  EXPECT_NEAR(b.y, -5.0 - 30.0 * std::sin(0.4), 1e-12);
}

TEST(LeaderPath, FindAgreesWithLinearSearch) {
  RandomPath rp(3, 300);
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> s(-10.0, rp.path.endS() + 10.0);
  fg::LeaderPath::Index hint = rp.path.firstIndex() - 1;
  std::vector<double> ss(1000);
  for (double& v : ss) v = s(rng);
  std::sort(ss.begin(), ss.end());
  for (double v : ss) {
    fg::LeaderPath::Index linear = rp.path.firstIndex() - 1;
    for (auto i = rp.path.firstIndex(); i < rp.path.endIndex(); ++i)
      if (rp.path.segment(i).s0 <= v) linear = i;
    ASSERT_EQ(rp.path.find(v), linear);
    hint = rp.path.find(v, hint);
    ASSERT_EQ(hint, linear);
    ASSERT_EQ(rp.path.find(v, rp.path.endIndex() - 1), linear);  // a hint ahead falls back
  }
}

TEST(LeaderPath, CurvatureAtIsThatOfTheSegment) {
  fg::LeaderPath p(fg::Pose2{}, 0.0);
  p.append(0.01, 10.0, 1.0);
  p.append(-0.02, 5.0, 1.0);
  EXPECT_EQ(p.curvatureAt(-1.0), 0.0);
  EXPECT_EQ(p.curvatureAt(0.0), 0.01);
  EXPECT_EQ(p.curvatureAt(9.999), 0.01);
  EXPECT_EQ(p.curvatureAt(10.0), -0.02);
  EXPECT_EQ(p.curvatureAt(15.0), 0.0);
}

// Brute force: the feet of the normals through a point are the local extrema of the distance
// along s. Sample densely, refine each sign change of d/ds|P − γ(s)|² by bisection.
static std::vector<std::pair<double, double>> bruteFeet(const ft::RefPath& ref, double sMin, double sMax,
                                                        double px, double py) {
  std::vector<std::pair<double, double>> out;
  auto g = [&](double s) {  // (P − γ(s))·t(s)
    const ft::RefPose r = ref.poseAt(s);
    return (px - r.x) * std::cos(r.th) + (py - r.y) * std::sin(r.th);
  };
  const int n = 20000;
  double prev = g(sMin);
  for (int k = 1; k <= n; ++k) {
    const double s = sMin + (sMax - sMin) * k / n;
    const double cur = g(s);
    if ((prev > 0) != (cur > 0)) {
      double a = s - (sMax - sMin) / n, b = s;
      for (int it = 0; it < 80; ++it) {
        const double m = 0.5 * (a + b);
        ((g(a) > 0) == (g(m) > 0) ? a : b) = m;
      }
      const double sf = 0.5 * (a + b);
      const ft::RefPose r = ref.poseAt(sf);
      const double q = -(px - r.x) * std::sin(r.th) + (py - r.y) * std::cos(r.th);
      out.emplace_back(sf, q);
    }
    prev = cur;
  }
  return out;
}

TEST(LeaderPath, ProjectionMatchesBruteForce) {
  RandomPath rp(5, 120, 0.03);
  const fg::LeaderPath& path = rp.path;
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> s(0.0, path.endS()), q(-25.0, 25.0);
  int checked = 0;
  for (int k = 0; k < 150; ++k) {
    double x, y;
    rp.ref.pointAt(s(rng), q(rng), x, y);
    const double sMin = 0.0, sMax = path.endS();
    const auto proj = path.project({x, y}, sMin, sMax);
    // Keep the feet where N = 1 − q·K > 0 and take the smallest |q|, as documented.
    std::optional<std::pair<double, double>> best;
    for (auto [sf, qf] : bruteFeet(rp.ref, sMin, sMax, x, y)) {
      if (1.0 - qf * path.curvatureAt(sf) <= 0.0) continue;
      if (!best || std::abs(qf) < std::abs(best->second)) best = std::make_pair(sf, qf);
    }
    ASSERT_EQ(proj.has_value(), best.has_value());
    if (!proj) continue;
    EXPECT_NEAR(proj->s, best->first, 1e-6);
    EXPECT_NEAR(proj->q, best->second, 1e-6);
    ++checked;
  }
  EXPECT_GT(checked, 100);
}

TEST(LeaderPath, ProjectionOnStraightPrehistoryAndNone) {
  fg::LeaderPath p(fg::Pose2{0, 0, 0}, 0.0);
  p.append(0.0, 10.0, 1.0);
  const auto a = p.project({-20.0, 3.0}, -100.0, 10.0);
  ASSERT_TRUE(a);
  EXPECT_NEAR(a->s, -20.0, 1e-12);
  EXPECT_NEAR(a->q, 3.0, 1e-12);
  // Ahead of the leader, within [−100, 10]: no normal passes through the point.
  EXPECT_FALSE(p.project({30.0, 3.0}, -100.0, 10.0));
  // Beyond the centre of a left turn the only feet have N <= 0: none.
  fg::LeaderPath c(fg::Pose2{0, 0, 0}, 0.0);
  c.append(0.1, 15.0, 1.0);  // radius 10 around (0, 10), 1.5 rad
  // (0, 12) is 2 m past the centre: its feet are (0, 0) with q = 12, N = −0.2, and (0, 20) at
  // φ = π, outside the 1.5 rad arc.
  EXPECT_FALSE(c.project({0.0, 12.0}, 0.0, 15.0));
  // (0, 8) is inside the turn with N = 0.2 > 0 at s = 0.
  const auto inner = c.project({0.0, 8.0}, 0.0, 15.0);
  ASSERT_TRUE(inner);
  EXPECT_NEAR(inner->s, 0.0, 1e-12);
  EXPECT_NEAR(inner->q, 8.0, 1e-12);
}

TEST(LeaderPath, MemoryIsBoundedByTrimming) {
  fg::LeaderPath p(fg::Pose2{}, 0.0);
  const double dt = 1.0 / 60.0, u = 50.0, keep = 400.0;
  std::size_t bytesAfterMinute = 0;
  for (int k = 1; k <= 60 * 60 * 60; ++k) {  // one simulated hour at 60 Hz
    p.append(0.001 * std::sin(k * 0.01), u * dt, u);
    p.trimBefore(p.endS() - keep);
    if (k == 60 * 60) bytesAfterMinute = p.memoryBytes();
    ASSERT_LE(p.size(), static_cast<std::size_t>(keep / (u * dt)) + 2);
  }
  EXPECT_EQ(p.memoryBytes(), bytesAfterMinute);
  EXPECT_GE(p.beginS(), p.endS() - keep - u * dt);
  // Pose lookups still right after wrapping the ring many times.
  EXPECT_NEAR(p.poseAt(p.endS()).x, p.endPose().x, 1e-9);
}
