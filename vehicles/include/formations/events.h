#pragma once
/// @file
/// Runtime events a team reports instead of failing.
#include <cstdint>

namespace formations {

/// What happened. Each kind is a condition the team handled with a safe command.
enum class EventKind : std::uint8_t {
  kLeaderClamped,         ///< leader request left the admissible set; value = {u requested, K requested}
  kLeaderCommandInvalid,  ///< leader request was not finite; the previous controls were held
  kLimitViolation,        ///< a follower control left its limits after Team's gate clamped it (a defect; the gate makes it impossible); value = {u, K}
  kSpeedRatioNonPositive, ///< N = 1 − q·K <= 0 under a follower; it held its previous controls; value = {K of the path there, q} for a static follower, else {d at the piece's start, 0}
  kSwitchStarted,         ///< a formation switch began; value = {d0, Δd}
  kSwitchEnded,           ///< a formation switch completed; value = {d, 0}
  kSwitchLengthened,      ///< Δd was lengthened to keep every follower inside its limits; value = {requested, chosen}
  kSwitchRejected,        ///< a requested switch cannot be done; value = {d0, Δd}
  kSwitchDelayed,         ///< a switch had to start later (lock lead or a previous switch); value = {requested d0, new d0}
  kLockStarted,           ///< the leader's curvature is locked for a switch; value = {d, K}
  kLockEnded,             ///< the curvature lock was released; value = {d, K}
  kLockHeld,              ///< the leader asked for another curvature during a lock; value = {K requested, K held}
  kNoProjection,          ///< a follower has no projection point on the leader's path and approaches the leader; value = {x, y}
  kAcquireStarted,        ///< a follower committed a Hermite acquisition; value = {d0, Δd}
  kAcquireReplanned,      ///< the leader's curvature changed and the acquisition was replanned; value = {d0, Δd}
  kAcquireCompleted,      ///< a follower reached its slot and is static; value = {err_pos at completion (m), Δd}
  kAcquireInfeasible,     ///< no Hermite curve within limits was found this step (it keeps its motion); value = {p, q}
  kAcquireConflict,       ///< a candidate curve would collide; value = {other vehicle (−1 leader), d of first overlap}
  kConflictResolved,      ///< a conflict was resolved by reshaping/lengthening/delaying (variant k) or through staging slot k (100 + k); value = {variant, Δd}
  kConflictUnresolved,    ///< no conflict-free curve this step (the start is staggered), or a fallback motion meets another vehicle within 3 steps, or (follower −1) every curvature the leader could drive meets a follower; value = {other vehicle, d}
  kDisturbed,             ///< a follower's pose was moved from outside; value = {dx, dy}
  kReacquire,             ///< a static follower left its slot by more than the tolerance; value = {err_pos, err_theta}
  kAcquireMissed,         ///< a curve ended more than 5 mm from the slot (the leader turned and no replan was possible); it plans again; value = {err_pos, 0}
  kInvalidStep,           ///< step() was called with dt <= 0 or not finite; nothing moved; value = {dt, 0}
  kSlotsSwapped,          ///< a follower long blocked from its slot took the neighbouring slot of a static follower nearer to it, which moves into the freed slot; or it traded targets with another follower without a curve, both then nearer their slots; or two staged followers, each holding the other's slot, traded; value = {other follower, slot distance}
  kFollowerClamped,       ///< a follower control piece lay outside its limits by more than rounding and was clamped into them before it moved the follower (Team's single gate); value = {u, K} before the clamp
  kLeaderDiverted,        ///< with checking on, the leader's requested curvature would run it into a follower within the check horizon (its path turning back over the formation): it drove another; value = {K requested, K driven}
  kSwitchConflict,        ///< with checking on, the follower's switch profile would bring it into contact with another vehicle (checked when the switch starts); value = {other vehicle (−1 leader), d of first overlap}; a d at or before the switch's start means the two meet in the checker's inflated boxes already in their slots (slots closer than the inflation, in a turn): that follower keeps its profile, unchecked
  kSwitchRerouted,        ///< a follower whose switch profile met another vehicle at every length tried acquires its new slot by a checked curve instead (mode acquiring); value = {other vehicle, d of first overlap}
  kYielded,               ///< with checking on, a follower with no free fallback motion was about to meet this follower, which left its slot, curve or motion for a checked motion that clears the way; value = {the follower it yields to, d of the overlap it avoids}
  kCount
};

/// Name of an event kind, for logs and summaries (snake_case).
const char* toString(EventKind kind) noexcept;

/// One reported event.
struct Event {
  /// What happened (the meaning of value[] depends on it).
  EventKind kind = EventKind::kLeaderClamped;
  std::int64_t step = 0;   ///< step index at which it happened (1 = the first step)
  double t = 0.0;          ///< simulated time at the end of that step, s
  int follower = -1;       ///< follower index, or −1 for the leader / the team
  double value[2] = {0.0, 0.0};  ///< payload, see EventKind
};

}  // namespace formations
