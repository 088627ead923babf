// Fallback motions with a stub PlanChecker (no Bullet): while no curve is free, a follower
// drives the constant motion the checker calls free, else the one whose first conflict comes
// latest. The stub decides which motion that is; the follower's pose is checked against an
// exact arc by the centre of turning (reference_geometry.h).
#include <gtest/gtest.h>

#include <functional>

#include "team_fixture.h"

namespace formations {
namespace {

using control::Controls;

// Every curve (where the team finds one) conflicts with the leader; a constant motion conflicts `conflictAhead(c)` metres
// of leader distance ahead (none where it returns infinity).
class StubChecker final : public PlanChecker {
 public:
  explicit StubChecker(std::function<double(const Controls&)> conflictAhead) : ahead_(std::move(conflictAhead)) {}
  std::optional<std::pair<int, double>> firstConflict(const Team& team, std::size_t,
                                                      const control::AcquisitionPlan&) override {
    ++curves;
    return std::make_pair(-1, team.leaderDistance() + 5.0);
  }
  std::optional<std::pair<int, double>> firstConflictMotion(const Team& team, std::size_t, const Controls& c,
                                                            double) override {
    ++motions;
    const double a = ahead_(c);
    if (std::isinf(a)) return std::nullopt;
    return std::make_pair(0, team.leaderDistance() + a);
  }
  int curves = 0, motions = 0;

 private:
  std::function<double(const Controls&)> ahead_;
};

// One aircraft 300 m beside the leader's start, acquiring the vee's first slot.
TeamSpec waitingSpec() {
  TeamSpec s = testing::basicSpec(std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1e6, 60.0, 0.0}}),
                                  {{"one", {{-60.0, 60.0}}}});
  s.leaderPose = {0.0, 0.0, 0.0};
  s.followers = {{"aircraft", geometry::Pose2{-200.0, 300.0, 0.5}}};
  return s;
}

void expectDroveArc(const Team& team, const geometry::Pose2& start, const Controls& c, double dt) {
  const testing::RefPose want = testing::refArc({start.x, start.y, start.theta}, c.K, c.u * dt);
  const FollowerState& f = team.followers()[0];
  EXPECT_EQ(f.controls.u, c.u);
  EXPECT_EQ(f.controls.K, c.K);
  EXPECT_NEAR(f.pose.x, want.x, 1e-9);
  EXPECT_NEAR(f.pose.y, want.y, 1e-9);
  EXPECT_NEAR(f.pose.theta, want.th, 1e-12);
}

TEST(Fallback, DrivesTheOnlyMotionTheCheckerCallsFree) {
  const control::VehicleLimits lim = testing::aircraftType().limits;
  const Controls free{lim.u_min, -lim.K_max};
  StubChecker checker([&](const Controls& c) {
    return c.u == free.u && c.K == free.K ? std::numeric_limits<double>::infinity() : 1.0;
  });
  Team team(waitingSpec());
  team.setPlanChecker(&checker);
  const geometry::Pose2 start = team.followers()[0].pose;
  const double dt = 1.0 / 60.0;
  team.step(dt);
  EXPECT_GT(checker.motions, 1) << "the free motion is not the first it tries";
  EXPECT_EQ(team.acquisition(0), nullptr);
  expectDroveArc(team, start, free, dt);
}

TEST(Fallback, WithNoMotionFreeDrivesTheOneThatConflictsLatest) {
  const control::VehicleLimits lim = testing::aircraftType().limits;
  const Controls latest{lim.u_max, 0.5 * lim.K_max};
  StubChecker checker([&](const Controls& c) { return c.u == latest.u && c.K == latest.K ? 40.0 : 10.0 + 0.01 * c.u; });
  Team team(waitingSpec());
  team.setPlanChecker(&checker);
  const geometry::Pose2 start = team.followers()[0].pose;
  const double dt = 1.0 / 60.0;
  team.step(dt);
  EXPECT_EQ(team.acquisition(0), nullptr);
  expectDroveArc(team, start, latest, dt);
}

}  // namespace
}  // namespace formations
