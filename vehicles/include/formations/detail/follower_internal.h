#pragma once
/// @file
/// A follower's phase and what its step and acquisition keep besides FollowerState, as plain
/// data in two parallel arrays of Team, indexed by follower: the few bytes a static step reads
/// (FollowerHot) apart from the switch and acquisition state it does not (FollowerCold), so that
/// a step over a static formation walks a compact array. Part of Team's private state
/// (formations/detail/team_state.h). Not API.
#include <formations/control/hermite.h>
#include <formations/control/limits.h>
#include <formations/geometry/leader_path.h>
#include <formations/team_spec.h>

#include <cstdint>

namespace formations::detail {

/// A follower's switch plan (Eqs. 5–11), while its phase is Phase::kSwitching.
struct Switch {
  double d0 = 0.0, d1 = 0.0;
  Slot from, to;
  PProfile profile = PProfile::kCubic;
};
/// A follower's phase: what it drives in a step. Team::setPhase() is the one function that
/// changes it, and it keeps FollowerState::mode (shown in brackets) and the follower's
/// prediction stamp in step with it.
///
///   kStatic     holds its slot (Eq. 9)                                              [static]
///   kSwitching  follows its switch profile `sw` (Eqs. 5–11), static before d0       [switching]
///   kWaiting    no curve: drives waitingControls() (towards the leader while it has
///               no projection point, else home on the corridor beside its slot)      [acquiring]
///   kFallback   no curve: drives `fallback`, a checked constant motion               [acquiring]
///   kStaged     holds the staging slot `stage` (Eq. 9) until a curve into its slot
///               is free                                                              [acquiring]
///   kOnCurve    follows the committed curve `plan` (Eqs. 12–14)                      [acquiring]
///
/// Transitions (and where they happen):
///   Static -> Switching      a switch begins (beginSwitch); Switching -> Static at its end
///   Switching -> Waiting     with checking on, its profile meets another vehicle at every
///                            switch length tried: it acquires its new slot instead (checkSwitch)
///   Static -> Waiting        off its slot beyond the reacquire tolerances (updateAcquisitions)
///   Static -> Staged         a swap gives its slot to a follower that cannot reach its own: it
///                            holds its old slot as a staging slot (swapSlots)
///   Waiting, Fallback, Staged -> OnCurve   a conflict-free curve is committed (applyPlan)
///   Waiting <-> Fallback     a checked motion is chosen; chosen again with no checker set
///   OnCurve -> Waiting       the curve is dropped: no projection point or a failed replan
///                            (applyPlan, updateAcquisitions, step), the curve ends off its
///                            target, a switch begins (beginSwitch), a disturbance (disturb)
///   OnCurve -> Staged        the curve into a staging slot ends (advanceAcquiring)
///   OnCurve -> Static        the curve into its slot ends (advanceAcquiring)
///   Staged -> Static         two staged followers trade slots and are in them (tradeStages)
///   Fallback, Staged -> Waiting   a disturbance (disturb)
/// A team starts with every follower Static, or Waiting where its spec gives a start pose.
enum class Phase : std::uint8_t { kStatic, kSwitching, kWaiting, kFallback, kStaged, kOnCurve };

/// What a static follower's step reads and writes besides FollowerState (32 bytes): the
/// follower advance and the static row kernel touch nothing else of a static follower.
struct FollowerHot {
  geometry::LeaderPath::Index cursor = 0;  // path segment at its projection window's end (a hint for find())
  Slot slot;                      // static slot (the start slot while switching; the target while acquiring)
  Phase phase = Phase::kStatic;   // changed only by Team::setPhase()
  bool exact = true;              // static in its slot since the start, never disturbed: it cannot be off its slot

  /// Acquiring its slot (FollowerMode::kAcquiring): waiting, on a fallback, staged or on a curve.
  bool acquiring() const noexcept { return phase >= Phase::kWaiting; }
};

/// What a follower's switch and acquisition keep, beside its FollowerHot (a static step reads none of it).
struct FollowerCold {
  Switch sw;       // switch plan, when switching
  double qMin = 1.0, qMax = 1.0;  // range of Q (Eq. 6) over the switch
  bool episodeReported = false;   // no-projection / infeasible already reported
  bool conflictReported = false;  // an unresolved conflict already reported
  int retryIn = 0;                // steps until the next planning attempt after a failure
  bool blocking = false;          // its last failed plan had a projection: while it has no curve, later followers wait for it
  int waited = 0;                 // steps spent waiting for a curve
  bool speedMismatch = false;     // its curve does not admit this step's leader speed
  double neighbour = -1.0;        // distance from its slot to the nearest other slot (m; < 0: not yet known)
  Slot stage;                     // the staging slot of a two-segment approach (held in kStaged)
  double safeUntil = 0.0;         // leader distance (m) up to which its checked fallback motion is free
  control::Controls fallback;     // the motion of kFallback
  control::Controls fallbackLeader;  // the leader's controls `fallback` was checked with (they map its time to d)
  control::AcquisitionPlan plan;  // the curve of kOnCurve
  std::uint64_t stamp = 0;        // predictionStamp: set by touch() when its own prediction changes
  int swapMark = 0;               // `waited` at its last slot swap (swapSlots)
  int shortenIn = 0;              // steps until its curve is next searched for a much shorter one (kOnCurve)
};

static_assert(sizeof(FollowerHot) <= 32, "a static step's per-follower data stays two to a cache line");

}  // namespace formations::detail
