// The event store: bounded, with per-kind totals; a chunk of the parallel advance keeps its
// events aside (parallel_advance.cpp merges them in follower order).
#include "team/internal.h"

namespace formations {

const char* toString(EventKind kind) noexcept {
  switch (kind) {
    case EventKind::kLeaderClamped: return "leader_clamped";
    case EventKind::kLeaderCommandInvalid: return "leader_command_invalid";
    case EventKind::kLimitViolation: return "limit_violation";
    case EventKind::kSpeedRatioNonPositive: return "speed_ratio_non_positive";
    case EventKind::kSwitchStarted: return "switch_started";
    case EventKind::kSwitchEnded: return "switch_ended";
    case EventKind::kSwitchLengthened: return "switch_lengthened";
    case EventKind::kSwitchRejected: return "switch_rejected";
    case EventKind::kSwitchDelayed: return "switch_delayed";
    case EventKind::kLockStarted: return "lock_started";
    case EventKind::kLockEnded: return "lock_ended";
    case EventKind::kLockHeld: return "lock_held";
    case EventKind::kNoProjection: return "no_projection";
    case EventKind::kAcquireStarted: return "acquire_started";
    case EventKind::kAcquireReplanned: return "acquire_replanned";
    case EventKind::kAcquireCompleted: return "acquire_completed";
    case EventKind::kAcquireInfeasible: return "acquire_infeasible";
    case EventKind::kAcquireConflict: return "acquire_conflict";
    case EventKind::kConflictResolved: return "conflict_resolved";
    case EventKind::kConflictUnresolved: return "conflict_unresolved";
    case EventKind::kDisturbed: return "disturbed";
    case EventKind::kReacquire: return "reacquire";
    case EventKind::kAcquireMissed: return "acquire_missed";
    case EventKind::kInvalidStep: return "invalid_step";
    case EventKind::kSlotsSwapped: return "slots_swapped";
    case EventKind::kFollowerClamped: return "follower_clamped";
    case EventKind::kLeaderDiverted: return "leader_diverted";
    case EventKind::kSwitchConflict: return "switch_conflict";
    case EventKind::kSwitchRerouted: return "switch_rerouted";
    case EventKind::kYielded: return "yielded";
    case EventKind::kCount: break;
  }
  return "unknown";
}

void Team::report(EventKind kind, int follower, double a, double b) noexcept { report(nullptr, kind, follower, a, b); }

void Team::report(ChunkEvents* sink, EventKind kind, int follower, double a, double b) noexcept {
  Event e;
  e.kind = kind;
  e.step = clock_.step;
  e.t = clock_.t;
  e.follower = follower;
  e.value[0] = a;
  e.value[1] = b;
  if (sink) {
    // From a chunk of the parallel advance: kept aside, merged in follower order after the join.
    ChunkEvents& ce = *sink;
    if (ce.events.size() >= kEventCapacity) {
      ++ce.overflow[static_cast<int>(kind)];
    } else {
      ce.events.push_back(e);
    }
    return;
  }
  ++log_.totals[static_cast<int>(kind)];
  if (log_.events.size() >= kEventCapacity) {
    ++log_.dropped;
  } else {
    log_.events.push_back(e);
  }
}

}  // namespace formations
