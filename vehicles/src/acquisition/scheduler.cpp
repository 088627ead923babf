// The acquisition scheduler: reacquire checks, the planning order and budget, retries, replans
// when the leader's curvature moves a curve's target, and shorter curves in place of detours; it
// applies what the planner's searches find (planner.cpp).
#include "team/internal.h"

namespace formations {

Team::PlanResult Team::applyPlan(std::size_t i, const PlanOutcome& out, bool replan) noexcept {
  const TouchOnExit touched{*this, i};  // its prediction may change below
  Hot& hot = hot_[i];
  Cold& cold = cold_[i];
  const FollowerState& f = followers_[i];
  const int v = static_cast<int>(i);
  switch (out.result) {
    case PlanResult::kNoProjection:
      if (!cold.episodeReported) report(EventKind::kNoProjection, v, f.pose.x, f.pose.y);
      cold.episodeReported = true;
      dropCurve(i);
      return out.result;
    case PlanResult::kInfeasible:
      if (!cold.episodeReported) report(EventKind::kAcquireInfeasible, v, hot.slot.p, hot.slot.q);
      cold.episodeReported = true;
      return out.result;  // a replan keeps its curve (the caller decides)
    case PlanResult::kConflict: {
      // Stagger: keep the current motion (or the curve already committed) and try again later.
      const int other = out.firstConflict ? out.firstConflict->first : 0;
      const double at = out.firstConflict ? out.firstConflict->second : path_.endS();
      if (!cold.conflictReported) {
        report(EventKind::kAcquireConflict, v, other, at);
        report(EventKind::kConflictUnresolved, v, other, at);
      }
      cold.conflictReported = true;
      return out.result;
    }
    case PlanResult::kPlanned: break;
  }
  const control::AcquisitionPlan& chosen = *out.plan;
  if (out.firstConflict) {
    report(EventKind::kAcquireConflict, v, out.firstConflict->first, out.firstConflict->second);
    // Variant: the index of the reshaped/lengthened curve, or 100 + k for the k-th staging slot.
    report(EventKind::kConflictResolved, v, out.staging >= 0 ? 100 + out.staging : out.variant, chosen.length);
  }
  cold.plan = chosen;
  cold.shortenIn = kRetrySteps;
  setPhase(i, Phase::kOnCurve);
  cold.episodeReported = false;
  cold.conflictReported = false;
  report(replan ? EventKind::kAcquireReplanned : EventKind::kAcquireStarted, v, chosen.d0, chosen.length);
  return out.result;
}

void Team::updateAcquisitions() noexcept {
  const double d = path_.endS();
  const bool reacquire = spec_.reacquireDistance > 0.0 || spec_.reacquireHeading > 0.0;
  acquisition_.order.clear();
  // Every follower exact and none acquiring after the last advance (and none disturbed since):
  // the loop below would find nothing to check or plan.
  if (advance_.allExact) return;
  for (std::size_t i = 0; i < followers_.size(); ++i) {
    Hot& hot = hot_[i];
    Cold& cold = cold_[i];
    // A follower that has driven only exact Eq. 9 arcs from its slot is in it (to rounding).
    if (reacquire && !hot.exact && hot.phase == Phase::kStatic) {
      const auto [ep, et] = slotError(i);
      if ((spec_.reacquireDistance > 0.0 && ep > spec_.reacquireDistance) ||
          (spec_.reacquireHeading > 0.0 && std::abs(et) > spec_.reacquireHeading)) {
        report(EventKind::kReacquire, static_cast<int>(i), ep, et);
        cold.episodeReported = false;
        cold.waited = 0;
        cold.swapMark = 0;
        setPhase(i, Phase::kWaiting);
      }
    }
    if (hot.acquiring()) acquisition_.order.push_back(i);
  }
  if (acquisition_.order.empty()) return;
  // Staggered starts: slots nearer the front of the formation are taken first, so that later
  // curves into rear slots need not pass through rows that are already held. A follower waits
  // while one before it in this order has no curve yet (at most kMaxWaitSteps).
  std::sort(acquisition_.order.begin(), acquisition_.order.end(), [&](std::size_t a, std::size_t b) {
    const Slot& sa = hot_[a].slot;
    const Slot& sb = hot_[b].slot;
    if (sa.p != sb.p) return sa.p > sb.p;
    if (std::abs(sa.q) != std::abs(sb.q)) return std::abs(sa.q) < std::abs(sb.q);
    return a < b;
  });
  bool earlierWaiting = false;
  int budget = spec_.planBudget;
  const double soon = 3.0 * std::max(leaderControls_.u, 1e-9) * clock_.lastDt;  // m of leader distance
  for (std::size_t i : acquisition_.order) {
    Hot& hot = hot_[i];
    Cold& cold = cold_[i];
    if (!hot.acquiring()) continue;  // static again since the order was made (tradeStages)
    if (cold.retryIn > 0) {
      --cold.retryIn;
      cold.waited += 1;
      earlierWaiting = earlierWaiting || (hot.phase != Phase::kOnCurve && cold.blocking);
      continue;
    }
    if (hot.phase != Phase::kOnCurve) {
      // After a failure, planning is retried every kRetrySteps steps, not every step, and
      // meanwhile the follower drives a checked constant motion.
      PlanResult r = PlanResult::kPlanned;
      if (earlierWaiting && cold.waited < kMaxWaitSteps) {
        r = PlanResult::kConflict;  // staggered: not its turn yet
      } else if (budget <= 0 && (hot.phase == Phase::kStaged || (hot.phase == Phase::kFallback && cold.safeUntil > d + soon))) {
        // Planning budget of this step spent (at most spec_.planBudget curves are searched per
        // step, so that a large team never makes one step slow): try next step.
        cold.waited += 1;
        earlierWaiting = earlierWaiting || cold.blocking;
        continue;
      } else {
        --budget;
        r = tryPlan(i, false);
        // Its search found curves, all in conflict, and so has every search for kSwapSteps.
        // Another waiting follower may sit in (or before) its slot while it sits before that
        // one's: trading targets first, else a static neighbour's slot.
        if (r == PlanResult::kConflict && hot.phase != Phase::kStaged && cold.waited - cold.swapMark >= kSwapSteps && !tradeTargets(i)) swapSlots(i);
        // Held in a staging slot that another follower, staged in this one's slot, is to take.
        if (r == PlanResult::kConflict && hot.phase == Phase::kStaged && tradeStages(i)) continue;
      }
      if (r != PlanResult::kPlanned) {
        cold.retryIn = kRetrySteps;
        cold.blocking = r != PlanResult::kNoProjection;
        chooseFallback(i);
        earlierWaiting = earlierWaiting || cold.blocking;
      }
    } else if (cold.plan.KL != leaderControls_.K) {
      // The leader's curvature changed, so its predicted path moved under the target: replan
      // from the current pose (III.B) once the target has moved by more than a tolerance that
      // shrinks with the predicted distance (to 1 mm once the target lies on the recorded path).
      const double remaining = cold.plan.d0 + cold.plan.length - d;
      const double ahead = remaining + cold.plan.p;
      const geometry::Pose2 target = control::predictedSlot(path_, leaderControls_.K, remaining, cold.plan.p, cold.plan.q);
      const double tolerance = std::max(1e-3, 5e-4 * ahead);
      // The end heading matters as much: an error δ there becomes δ·distance in static mode.
      const double planHeading = std::atan2(cold.plan.curve.T4.y(), cold.plan.curve.T4.x());
      const double headingTolerance = std::max(1e-9, 5e-7 * ahead);
      if ((target.position() - cold.plan.curve.P4).norm() > tolerance ||
          std::abs(geometry::wrapAngle(target.theta - planHeading)) > headingTolerance) {
        // No new curve: the committed one was checked against the others' motion on the old
        // curvature. Keep it only while it is still free; else leave it for a checked motion.
        if (tryPlan(i, true) != PlanResult::kPlanned && acquisition_.checker && checkPlan(i, cold.plan)) {
          setPhase(i, Phase::kWaiting);
          cold.retryIn = kRetrySteps;
          cold.blocking = true;
          chooseFallback(i);
        }
      }
    }
  }
  if (acquisition_.checker) shortenDetours(budget);
}

void Team::shortenDetours(int budget) noexcept {
  // A curve chosen around conflicts (stretched, reshaped, or into a staging slot) can be many
  // times longer than the way into the slot needs, and the vehicles it avoided have often moved
  // on since. With the budget that first plans left, each such curve is searched again every
  // kRetrySteps (the first plan's search, checked against everyone's motion), and a free curve
  // is taken when it is much shorter.
  const double d = path_.endS();
  for (std::size_t i : acquisition_.order) {
    Hot& hot = hot_[i];
    Cold& cold = cold_[i];
    if (hot.phase != Phase::kOnCurve || cold.plan.KL != leaderControls_.K || --cold.shortenIn > 0) continue;
    if (budget <= 0) return;
    cold.shortenIn = kRetrySteps;
    const double remaining = cold.plan.d0 + cold.plan.length - d;
    const double distance = (slotPose(d + hot.slot.p, hot.slot.q).position() - followers_[i].pose.position()).norm();
    if (remaining <= kDetourFactor * std::max(distance, spec_.vehicleTypes[followers_[i].type].length)) continue;
    --budget;
    const PlanOutcome out = planCurve(i, true);
    if (out.result == PlanResult::kPlanned && out.plan->length < kShorterShare * remaining) applyPlan(i, out, true);
  }
}

}  // namespace formations
