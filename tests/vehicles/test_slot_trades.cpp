// Slot swaps with a stub PlanChecker (no Bullet): a follower that finds no free curve into its
// slot for long takes the slot of the static neighbour between it and its slot, and that
// neighbour moves one slot on. Who ends in which slot is worked out by hand from the scene and
// checked against the slot's position on the straight path, not against the team's slot code.
#include <gtest/gtest.h>

#include "team_fixture.h"

namespace formations {
namespace {

using control::Controls;

// One column behind a leader driving straight along +x from the origin at 60 m/s: slot 0 at
// p = −40, slot 1 at p = −80 (both q = 0). Follower 1 holds slot 1; follower 0 starts 80 m
// behind slot 1, on the column's line, and is to acquire slot 0, past follower 1.
TeamSpec columnSpec() {
  TeamSpec s = testing::basicSpec(std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1e6, 60.0, 0.0}}),
                                  {{"column", {{-40.0, 0.0}, {-80.0, 0.0}}}});
  s.leaderPose = {0.0, 0.0, 0.0};
  s.followers = {{"aircraft", geometry::Pose2{-160.0, 0.0, 0.0}}, {"aircraft", std::nullopt}};
  return s;
}

// Follower 0's curves conflict (with follower 1) except a curve into slot 1 once slot 1 is its
// own; follower 1's curves are free. A constant motion is free only when it keeps its place in
// the formation (the leader's speed, straight), so follower 0 waits behind follower 1.
class ColumnChecker final : public PlanChecker {
 public:
  std::optional<std::pair<int, double>> firstConflict(const Team& team, std::size_t follower,
                                                      const control::AcquisitionPlan& plan) override {
    if (follower != 0) return std::nullopt;
    if (team.followers()[0].slot == 1 && plan.p == rearP && plan.q == 0.0) return std::nullopt;
    return std::make_pair(1, team.leaderDistance() + 5.0);
  }
  std::optional<std::pair<int, double>> firstConflictMotion(const Team& team, std::size_t, const Controls& c,
                                                            double) override {
    if (c.K == 0.0 && std::abs(c.u - team.leaderControls().u) < 1e-9) return std::nullopt;
    return std::make_pair(1, team.leaderDistance() + 1.0);
  }
  double rearP = -80.0;  // p of slot 1, m
};

constexpr double kDt = 1.0 / 60.0;

// Distance of follower i from the point (p, q) behind the leader on its straight path (the
// leader drives along +x at y = 0, so that point is (x_L + p, q)).
double offSlot(const Team& team, std::size_t i, const Slot& s) {
  const geometry::Pose2& f = team.followers()[i].pose;
  return std::hypot(f.x - (team.leaderPose().x + s.p), f.y - s.q);
}

TEST(SlotTrades, BlockedFollowerTakesTheNeighboursSlotAndTheNeighbourMovesUp) {
  ColumnChecker checker;
  Team team(columnSpec());
  team.setPlanChecker(&checker);
  ASSERT_EQ(team.followers()[0].slot, 0);
  ASSERT_EQ(team.followers()[1].slot, 1);
  // No swap while it has searched for less than 600 steps.
  for (int k = 0; k < 590; ++k) team.step(kDt);
  EXPECT_EQ(team.eventTotal(EventKind::kSlotsSwapped), 0);
  EXPECT_LT(team.followers()[0].pose.x, team.followers()[1].pose.x) << "it waited behind follower 1";
  int k = 0;
  while (team.eventTotal(EventKind::kSlotsSwapped) == 0 && k++ < 200) team.step(kDt);
  ASSERT_EQ(team.eventTotal(EventKind::kSlotsSwapped), 1);
  EXPECT_EQ(team.followers()[0].slot, 1);
  EXPECT_EQ(team.followers()[1].slot, 0);
  // Follower 1 leaves the static formation for its new slot, first holding its old one.
  EXPECT_EQ(team.followers()[1].mode, FollowerMode::kAcquiring);
  EXPECT_LT(offSlot(team, 1, {-80.0, 0.0}), 1e-6);
  // Both arrive: follower 1 in slot 0, follower 0 in slot 1, static.
  for (int s = 0; s < 3600 && (team.followers()[0].mode != FollowerMode::kStatic ||
                               team.followers()[1].mode != FollowerMode::kStatic); ++s)
    team.step(kDt);
  EXPECT_EQ(team.followers()[0].mode, FollowerMode::kStatic);
  EXPECT_EQ(team.followers()[1].mode, FollowerMode::kStatic);
  EXPECT_LT(offSlot(team, 0, {-80.0, 0.0}), 0.01);
  EXPECT_LT(offSlot(team, 1, {-40.0, 0.0}), 0.01);
  EXPECT_EQ(team.eventTotal(EventKind::kSlotsSwapped), 1);
}

TEST(SlotTrades, NoSwapWhenNoNeighbourLiesBetweenItAndItsSlot) {
  // The same column, but follower 0 waits beside slot 0 (level with it, 60 m to the left): slot 1
  // is not between them, so it keeps its slot however long it searches.
  TeamSpec spec = columnSpec();
  spec.followers[0].pose = geometry::Pose2{-40.0, 60.0, 0.0};
  ColumnChecker checker;
  Team team(spec);
  team.setPlanChecker(&checker);
  for (int k = 0; k < 1300; ++k) team.step(kDt);
  EXPECT_EQ(team.eventTotal(EventKind::kSlotsSwapped), 0);
  EXPECT_EQ(team.followers()[0].slot, 0);
  EXPECT_EQ(team.followers()[1].slot, 1);
  EXPECT_EQ(team.followers()[1].mode, FollowerMode::kStatic);
}

TEST(SlotTrades, ReachAlongAColumnIsMeasuredByItsOwnSpacing) {
  // Two columns 25 m apart, their rows 60 m apart: slot 0 at (−40, 0), slot 1 at (−100, 0),
  // slots 2 and 3 beside them at q = 25. Follower 1, static in slot 1, is the neighbour
  // between follower 0 and its slot 0, though 60 m away, farther than 1.75 times the nearest
  // slot (25 m, across): its own axis has no nearer slot, so it is the next one in the column.
  TeamSpec spec = testing::basicSpec(std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1e6, 60.0, 0.0}}),
                                     {{"grid", {{-40.0, 0.0}, {-100.0, 0.0}, {-40.0, 25.0}, {-100.0, 25.0}}}});
  spec.leaderPose = {0.0, 0.0, 0.0};
  spec.followers = {{"aircraft", geometry::Pose2{-180.0, 0.0, 0.0}},
                    {"aircraft", std::nullopt}, {"aircraft", std::nullopt}, {"aircraft", std::nullopt}};
  ColumnChecker checker;
  checker.rearP = -100.0;
  Team team(spec);
  team.setPlanChecker(&checker);
  ASSERT_EQ(team.followers()[0].slot, 0);
  ASSERT_EQ(team.followers()[1].slot, 1);
  int k = 0;
  while (team.eventTotal(EventKind::kSlotsSwapped) == 0 && k++ < 800) team.step(kDt);
  ASSERT_EQ(team.eventTotal(EventKind::kSlotsSwapped), 1);
  EXPECT_EQ(team.followers()[0].slot, 1);
  EXPECT_EQ(team.followers()[1].slot, 0);
  for (int s = 0; s < 3600 && (team.followers()[0].mode != FollowerMode::kStatic ||
                               team.followers()[1].mode != FollowerMode::kStatic); ++s)
    team.step(kDt);
  EXPECT_LT(offSlot(team, 0, {-100.0, 0.0}), 0.01);
  EXPECT_LT(offSlot(team, 1, {-40.0, 0.0}), 0.01);
  // The other column never moved.
  EXPECT_LT(offSlot(team, 2, {-40.0, 25.0}), 1e-6);
  EXPECT_LT(offSlot(team, 3, {-100.0, 25.0}), 1e-6);
}

}  // namespace
}  // namespace formations
