#include <formations/control/leader_controller.h>
#include <formations/geometry/arc.h>
#include <gtest/gtest.h>

using namespace formations;

TEST(ScriptController, PiecesAndHoldAfterTheEnd) {
  control::ScriptController s({{1.0, 10.0, 0.1}, {0.5, 20.0, -0.2}});
  control::LeaderState st;
  const double dt = 0.1;
  std::vector<control::Controls> got;
  for (int k = 0; k < 25; ++k) {
    st.t = k * dt;
    got.push_back(s.command(st, dt));
  }
  for (int k = 0; k < 10; ++k) EXPECT_EQ(got[k].u, 10.0) << k;
  for (int k = 10; k < 25; ++k) EXPECT_EQ(got[k].u, 20.0) << k;  // held after 1.5 s
  EXPECT_EQ(got[24].K, -0.2);
}

TEST(WaypointController, VisitsTargetsInOrderThenCircles) {
  const std::vector<Eigen::Vector2d> targets{{2000, 0}, {2000, 2000}, {0, 2000}};
  control::WaypointController c(targets);
  control::LeaderState st;
  st.curvatureBound = 0.004;
  st.speedMin = 30;
  st.speedMax = 120;
  const double dt = 1.0 / 60.0;
  std::vector<double> closest(targets.size(), 1e18);
  std::size_t lastTarget = 0;
  double farthestLate = 0.0;
  for (int k = 0; k < 60 * 400; ++k) {
    st.t = k * dt;
    const control::Controls u = c.command(st, dt);
    ASSERT_LE(std::abs(u.K), 0.004 + 1e-15);
    ASSERT_GE(u.u, 30.0);
    ASSERT_LE(u.u, 120.0);
    EXPECT_GE(c.currentTarget(), lastTarget);  // never goes back
    lastTarget = c.currentTarget();
    st.pose = geometry::advanceArc(st.pose, u.K, u.u * dt);
    for (std::size_t i = 0; i < targets.size(); ++i)
      closest[i] = std::min(closest[i], (targets[i] - st.pose.position()).norm());
    if (k > 60 * 300) farthestLate = std::max(farthestLate, (targets.back() - st.pose.position()).norm());
  }
  for (std::size_t i = 0; i < targets.size(); ++i) EXPECT_LT(closest[i], 2.0 / 0.004) << "target " << i;
  EXPECT_EQ(c.currentTarget(), targets.size() - 1);
  // Circling the last target: it stays within a few turning radii of it.
  EXPECT_LT(farthestLate, 4.0 / 0.004);
}

TEST(WaypointController, LoopsBackToTheFirstTarget) {
  control::WaypointParams p;
  p.loop = true;
  control::WaypointController c({{1500, 0}, {1500, 1500}}, p);
  control::LeaderState st;
  st.curvatureBound = 0.005;
  st.speedMin = 30;
  st.speedMax = 100;
  bool wrapped = false;
  std::size_t prev = 0;
  for (int k = 0; k < 60 * 300; ++k) {
    const control::Controls u = c.command(st, 1.0 / 60.0);
    st.pose = geometry::advanceArc(st.pose, u.K, u.u / 60.0);
    if (prev == 1 && c.currentTarget() == 0) wrapped = true;
    prev = c.currentTarget();
  }
  EXPECT_TRUE(wrapped);
}
