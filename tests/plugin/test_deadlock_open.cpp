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

// The same trap, its slot behind the rear row and beside the held columns (−35, −6). Bound:
// 3 × 34.13 s (TrappedBesideSlotBehind), rounded up.
TEST(DeadlockOpen, TrappedBesideSlotBehindBesideTheColumns) {
  expectFormsWithin(trappedOffTheGrid({-35.0, -6.0}, 0.0, "trapped-beside, slot behind beside the columns"), 103.0);
}
