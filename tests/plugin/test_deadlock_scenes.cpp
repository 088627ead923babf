// Constructed deadlock scenes (tests/plugin/deadlock_scenes.h) that acquisition resolves: a
// follower boxed in by held slots, one trapped in a gap of the formation, two in each other's
// slots, a packed lane. Each must end with every follower static within 1 cm and 1e-3 rad of a
// distinct slot of the rebuilt leader path, no two rectangles ever overlapping, no limit left,
// and in formation within a bound of three times the time measured (quoted beside it), so that
// a regression to a deadlock, or to a much slower way out, fails. Those whose slot the current
// planner never reaches are in test_deadlock_open.cpp (label "open").
#include <formations/control/hermite.h>
#include <gtest/gtest.h>

#include "deadlock_scenes.h"

#include <cmath>
#include <string>

using namespace formations;
using namespace formations::testing;

// Measured (double-precision adapter, RelWithDebInfo): in formation after 15.38 s; one slot
// swap with the follower behind the centre (no staging slot fits in the 2.2 m column gaps).
TEST(DeadlockScenes, BoxedInFromBehind) {
  const DeadlockRun r = expectFormsWithin(boxedIn(true, 0.0), 47.0);
  EXPECT_GE(r.swaps, 1) << "the centre slot was expected to be reachable only by a swap";
}

// Measured: 12.87 s, one swap.
TEST(DeadlockScenes, BoxedInFromBeside) {
  const DeadlockRun r = expectFormsWithin(boxedIn(false, 0.0), 39.0);
  EXPECT_GE(r.swaps, 1);
}

// The leader on K = 0.004 1/m (250 m radius). Measured: 15.28 s, one swap.
TEST(DeadlockScenes, BoxedInFromBehindTurning) { expectFormsWithin(boxedIn(true, 0.004), 46.0); }

// Measured: 13.10 s, one swap.
TEST(DeadlockScenes, BoxedInFromBesideTurning) { expectFormsWithin(boxedIn(false, 0.004), 40.0); }

// The centre of a 5 × 5 grid (two rings of held slots), from behind (p = −100). Measured:
// 23.48 s, two swaps (the follower works inwards one slot at a time).
TEST(DeadlockScenes, BoxedInTwoRingsDeep) {
  const DeadlockRun r = expectFormsWithin(carScene("boxed-in 5 x 5", carGrid(5, 5, -10.0, 10.0, 4.0),
                                                   {{12, geometry::Pose2{-100.0, 0.0, 0.0}}}, 0.0),
                                          71.0);
  EXPECT_GE(r.swaps, 2);
}

// Measured: 34.58 s, two swaps along the front row.
TEST(DeadlockScenes, TrappedBesideSlotAhead) { expectFormsWithin(trappedBeside(true), 104.0); }

// Measured: 34.13 s, one swap.
TEST(DeadlockScenes, TrappedBesideSlotBehind) { expectFormsWithin(trappedBeside(false), 103.0); }

// Measured: 4.80 s, no swap.
TEST(DeadlockScenes, MutualBlockInOpenLane) { expectFormsWithin(mutualBlock(false), 15.0); }

// Measured: 11.45 s, no swap (the lane is open behind the formation).
TEST(DeadlockScenes, MutualBlockInWalledLane) { expectFormsWithin(mutualBlock(true), 35.0); }

// Two followers in each other's slots in the centre column of a held 3 × 3 grid (front and
// middle rows), walled in on every side. Measured: 11.87 s; the two trade targets (one swap).
TEST(DeadlockScenes, MutualBlockInsideGridColumn) {
  expectFormsWithin(carScene("mutual block in a grid column", carGrid(3, 3, -10.0, 10.0, 4.0),
                             {{1, geometry::Pose2{-20.0, 0.0, 0.0}}, {4, geometry::Pose2{-10.0, 0.0, 0.0}}}, 0.0),
                    36.0);
}

// Trapped beside, its slot ahead at (−10, 10), off the held columns. Measured: 3.97 s, through
// a staging slot (the only scene here that uses one).
TEST(DeadlockScenes, TrappedBesideSlotAheadOffTheColumns) {
  const DeadlockRun r = expectFormsWithin(trappedOffTheGrid({-10.0, 10.0}, 0.0, "trapped-beside, slot ahead off the columns"), 12.0);
  EXPECT_GE(r.staged, 1);
}

// DeadlockOpen.TrappedBesideSlotBehindOffTheColumns behind a turning leader (K = 0.004 1/m),
// which forms. Measured: 18.68 s, no swap.
TEST(DeadlockScenes, TrappedBesideSlotBehindOffTheColumnsTurning) {
  expectFormsWithin(trappedOffTheGrid({-35.0, 2.0}, 0.004, "trapped-beside, slot behind off the columns, turning"), 57.0);
}

// Two followers side by side in each other's slots in the rear row of the held 3 × 3 grid
// (slots 6 and 7; open behind). Measured: 4.25 s, no swap.
TEST(DeadlockScenes, MutualBlockSideBySideInTheRearRow) {
  expectFormsWithin(heldGridWith("mutual block side by side, rear row", {{6, {-30.0, 0.0}}, {7, {-30.0, -4.0}}}, 0.0), 13.0);
}

// MutualBlockSideBySideInARow behind a turning leader (K = 0.004 1/m). Measured: 11.87 s,
// no swap.
TEST(DeadlockScenes, MutualBlockSideBySideInARowTurning) {
  expectFormsWithin(heldGridWith("mutual block side by side, middle row, turning", {{3, {-20.0, 0.0}}, {4, {-20.0, -4.0}}}, 0.004), 30.0);
}

// MutualBlockAcrossARow behind a turning leader (K = 0.004 1/m). Measured: 22.27 s, one swap.
TEST(DeadlockScenes, MutualBlockAcrossARowTurning) {
  expectFormsWithin(heldGridWith("mutual block across a row, turning", {{3, {-20.0, 4.0}}, {5, {-20.0, -4.0}}}, 0.004), 67.0);
}

// Two followers each in the other's slot, side by side in the middle row of a held 3 × 3 grid
// (slots 3 and 4). Neither can leave through the 5.5 m row gaps while the other holds its
// place; after 10 s of failed searches they trade targets and are in their slots. Measured:
// 10.95 s, one swap (the trade).
TEST(DeadlockScenes, MutualBlockSideBySideInARow) {
  const DeadlockRun r = expectFormsWithin(heldGridWith("mutual block side by side, middle row", {{3, {-20.0, 0.0}}, {4, {-20.0, -4.0}}}, 0.0), 33.0);
  EXPECT_GE(r.swaps, 1) << "the pair was expected to form only by trading targets";
}

// The same in the front row (slots 0 and 1), right behind the leader. Measured: 10.95 s.
TEST(DeadlockScenes, MutualBlockSideBySideInTheFrontRow) {
  expectFormsWithin(heldGridWith("mutual block side by side, front row", {{0, {-10.0, 0.0}}, {1, {-10.0, -4.0}}}, 0.0), 33.0);
}

// The two outer followers of the middle row in each other's slots (3 and 5), the centre one
// held between them. A swap with the centre would make a cycle of three; trading targets
// comes first. Measured: 13.23 s, one swap.
TEST(DeadlockScenes, MutualBlockAcrossARow) {
  expectFormsWithin(heldGridWith("mutual block across a row", {{3, {-20.0, 4.0}}, {5, {-20.0, -4.0}}}, 0.0), 40.0);
}

// Two followers in each other's slots on a diagonal (slots 0 and 4: front right, centre).
// Measured: 10.95 s, one swap.
TEST(DeadlockScenes, MutualBlockOnADiagonal) {
  expectFormsWithin(heldGridWith("mutual block on a diagonal", {{0, {-20.0, 0.0}}, {4, {-10.0, -4.0}}}, 0.0), 33.0);
}

// Three followers of the centre column each in the next one's slot (1 -> 4 -> 7 -> 1).
// Measured: 24.92 s, no swap.
TEST(DeadlockScenes, CycleOfThreeInAGridColumn) {
  expectFormsWithin(heldGridWith("cycle of three in a grid column", {{1, {-20.0, 0.0}}, {4, {-30.0, 0.0}}, {7, {-10.0, 0.0}}}, 0.0), 75.0);
}

// DeadlockOpen.TrappedBesideSlotBehindOffTheColumns is not a trap without a way out: from
// its start, a Hermite curve within the limits (Eqs. 12–14) leads along the 8 m gap out of
// the formation's side to (−16.25, 7), free of every other car (the checker says so, and so
// does the exact rectangle test every 5 cm of leader distance against the held slots and the
// leader, all on the straight path); and a follower that starts there forms. Measured: 4.62 s.
TEST(DeadlockScenes, TrappedBesideOffTheColumnsHasAWayOut) {
  const DeadlockScene scene = trappedOffTheGrid({-35.0, 2.0}, 0.0, "trapped-beside way out");
  Team team(scene.spec);
  bullet::BulletPlanChecker checker(team);
  team.setPlanChecker(&checker);
  team.step(1.0 / 60.0);
  control::AcquisitionRequest r;
  r.follower = team.followers()[6].pose;
  r.followerSpeed = team.followers()[6].controls.u;
  r.limits = deadlockCar().limits;
  r.p = -16.25;
  r.q = 7.0;
  r.uL = team.leaderControls().u;
  r.KL = 0.0;
  const auto plan = control::planAcquisition(team.path(), r);
  ASSERT_TRUE(plan.has_value()) << "no curve within the limits out of the gap";
  EXPECT_FALSE(checker.firstConflict(team, 6, *plan).has_value());
  // Independently: the straight path puts slot (p, q) at world (d + p, q), heading 0.
  const double hl = 2.25, hw = 0.9;
  int samples = 0;
  for (double d = plan->d0; d <= plan->d0 + plan->length; d += 0.05, ++samples) {
    const geometry::Pose2 x = plan->poseAt(d);
    const RefPose self{x.x, x.y, x.theta};
    EXPECT_FALSE(boxesOverlap(self, {d, 0.0, 0.0}, hl, hw)) << "leader at d = " << d;
    for (std::size_t j = 0; j < 6; ++j) {
      const Slot& o = scene.spec.formations.front().slots[j];
      EXPECT_FALSE(boxesOverlap(self, {d + o.p, o.q, 0.0}, hl, hw)) << "f" << j << " at d = " << d;
    }
  }
  EXPECT_GT(samples, 100);
  std::vector<Slot> slots = carGrid(2, 3, -10.0, 12.5, 4.0);
  slots.push_back({-35.0, 2.0});
  expectFormsWithin(carScene("trapped-beside, from the gap's end", slots, {{6, geometry::Pose2{-16.25, 7.0, 0.0}}}, 0.0), 14.0,
                    false);
}

// Measured: 48.95 s with slots assigned by the team, no swap.
TEST(DeadlockScenes, PackedLaneOfSix) { expectFormsWithin(packedLane(), 147.0); }

// The overlap test the scenes rely on, against cases whose answer is known exactly: cars
// (half extents 2.25 × 0.9) side by side, nose to tail, crossed at 90° and at 45°.
TEST(DeadlockScenes, OverlapTestSeparatesKnownPairs) {
  const double hl = 2.25, hw = 0.9;
  EXPECT_TRUE(boxesOverlap({0, 0, 0}, {0, 1.79, 0}, hl, hw));   // side by side, 1 cm overlap
  EXPECT_FALSE(boxesOverlap({0, 0, 0}, {0, 1.81, 0}, hl, hw));  // 1 cm apart
  EXPECT_TRUE(boxesOverlap({0, 0, 0}, {4.49, 0, 0}, hl, hw));   // nose to tail
  EXPECT_FALSE(boxesOverlap({0, 0, 0}, {4.51, 0, 0}, hl, hw));
  const double halfPi = 1.5707963267948966;
  EXPECT_TRUE(boxesOverlap({0, 0, 0}, {3.14, 0, halfPi}, hl, hw));  // T: 2.25 + 0.9 = 3.15
  EXPECT_FALSE(boxesOverlap({0, 0, 0}, {3.16, 0, halfPi}, hl, hw));
  // Turned by 45°, a car's rearmost corner lies (hl + hw)/√2 behind its centre and
  // (hl − hw)/√2 to its right: with its centre that far to the left, the corner meets the
  // middle of the first car's front end.
  const double back = (hl + hw) / std::sqrt(2.0), left = (hl - hw) / std::sqrt(2.0);
  EXPECT_TRUE(boxesOverlap({0, 0, 0}, {hl + back - 0.01, left, 0.5 * halfPi}, hl, hw));
  EXPECT_FALSE(boxesOverlap({0, 0, 0}, {hl + back + 0.01, left, 0.5 * halfPi}, hl, hw));
}
