// Constructed deadlock scenes (tests/plugin/deadlock_scenes.h) that acquisition does not
// resolve yet: every follower keeps a free motion for ever (moving like the formation) and
// never reaches its slot within 300 s. They are held to the same truth as
// test_deadlock_scenes.cpp: in formation within a bound derived from a scene of the same kind
// that does form, no overlap, no limit left. Built, labelled "open", and left out of
// scripts/test (ctest -LE 'sweep|open') until the planner resolves them; run them with
// `ctest --test-dir build -L open`.
#include <gtest/gtest.h>

#include "deadlock_scenes.h"

#include <string>

using namespace formations;
using namespace formations::testing;

namespace {

void expectFormsWithin(const DeadlockScene& scene, double bound) {
  SCOPED_TRACE(scene.name);
  const DeadlockRun r = runDeadlockScene(scene, 300.0);
  printDeadlockRun(scene, r);
  EXPECT_TRUE(r.formed) << r.stuck;
  EXPECT_EQ(r.matched, static_cast<int>(scene.spec.followers.size()))
      << "slot error up to " << r.maxSlotError << " m, " << r.maxHeadingError << " rad";
  EXPECT_GE(r.formationTime, 0.0);
  EXPECT_LE(r.formationTime, bound);
  EXPECT_EQ(r.overlapSteps, 0) << "first overlap: " << r.firstOverlap;
  EXPECT_EQ(r.motionBreaches, 0) << r.motionReport;
}

}  // namespace

// Trapped beside (trappedBeside's two held rows, the follower in their 8 m gap), its slot
// behind the rear row but off its columns (−35, 2): the rear row blocks every curve back and
// the drift-back at u_min alike, no held slot shares the slot's p or q (no swap partner), and
// every staging slot lies behind the rear row too. The way out is sideways along the gap (a
// car turned by α spans 4.5·cos α + 1.8·sin α <= 4.85 m along the path), then back past the
// formation's side. Bound: 3 × 34.13 s, the same scene with the slot on the centre column
// (DeadlockScenes.TrappedBesideSlotBehind), rounded up.
TEST(DeadlockOpen, TrappedBesideSlotBehindOffTheColumns) {
  expectFormsWithin(trappedOffTheGrid({-35.0, 2.0}, 0.0, "trapped-beside, slot behind off the columns"), 103.0);
}

// Two followers each in the other's slot, side by side in the middle row of a held 3 × 3 grid
// (slots 3 and 4). Trading the two slots puts both in formation at once; driving, each must
// leave through a 5.5 m row gap. Bound: 3 × 34.08 s, the same block in a grid column
// (MutualBlockInsideGridColumn), rounded up.
TEST(DeadlockOpen, MutualBlockSideBySideInARow) {
  expectFormsWithin(heldGridWith("mutual block side by side, middle row", {{3, {-20.0, 0.0}}, {4, {-20.0, -4.0}}}, 0.0), 103.0);
}

// The same in the front row (slots 0 and 1), right behind the leader. Bound as above.
TEST(DeadlockOpen, MutualBlockSideBySideInTheFrontRow) {
  expectFormsWithin(heldGridWith("mutual block side by side, front row", {{0, {-10.0, 0.0}}, {1, {-10.0, -4.0}}}, 0.0), 103.0);
}

// The two outer followers of the middle row in each other's slots (3 and 5), the centre one
// held between them. A slot swap with the centre turns the pair into a cycle of three, each
// in the next one's slot. Bound: 3 × 36.60 s, the same scene behind a turning leader
// (K = 0.004 1/m), which forms, rounded up.
TEST(DeadlockOpen, MutualBlockAcrossARow) {
  expectFormsWithin(heldGridWith("mutual block across a row", {{3, {-20.0, 4.0}}, {5, {-20.0, -4.0}}}, 0.0), 110.0);
}

// The same trap, its slot behind the rear row and beside the held columns (−35, −6). Bound:
// 3 × 34.13 s (TrappedBesideSlotBehind), rounded up.
TEST(DeadlockOpen, TrappedBesideSlotBehindBesideTheColumns) {
  expectFormsWithin(trappedOffTheGrid({-35.0, -6.0}, 0.0, "trapped-beside, slot behind beside the columns"), 103.0);
}

// Two followers in each other's slots on a diagonal (slots 0 and 4: front right, centre). Two
// slot swaps with static neighbours (at 10.35 s and 20.68 s) turn the pair into a cycle of four,
// two of them staged, none of them in a pair that tradeStages undoes. Bound: 3 × 34.08 s
// (MutualBlockInsideGridColumn), rounded up.
TEST(DeadlockOpen, MutualBlockOnADiagonal) {
  expectFormsWithin(heldGridWith("mutual block on a diagonal", {{0, {-20.0, 0.0}}, {4, {-10.0, -4.0}}}, 0.0), 103.0);
}
