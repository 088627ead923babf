// The acquisition scheduler: reacquire checks, the planning order and budget, retries and
// replans when the leader's curvature moves a curve's target; it applies what the planner's
// searches find (planner.cpp).
#include "team/internal.h"

namespace formations {

Team::PlanResult Team::applyPlan(std::size_t i, const PlanOutcome& out, bool replan) noexcept {
  const TouchOnExit touched{*this, i};  // its prediction may change below
  Internal& in = internal_[i];
  const FollowerState& f = followers_[i];
  const int v = static_cast<int>(i);
  switch (out.result) {
    case PlanResult::kNoProjection:
      if (!in.episodeReported) report(EventKind::kNoProjection, v, f.pose.x, f.pose.y);
      in.episodeReported = true;
      dropCurve(i);
      return out.result;
    case PlanResult::kInfeasible:
      if (!in.episodeReported) report(EventKind::kAcquireInfeasible, v, in.slot.p, in.slot.q);
      in.episodeReported = true;
      return out.result;  // a replan keeps its curve (the caller decides)
    case PlanResult::kConflict: {
      // Stagger: keep the current motion (or the curve already committed) and try again later.
      const int other = out.firstConflict ? out.firstConflict->first : 0;
      const double at = out.firstConflict ? out.firstConflict->second : path_.endS();
      if (!in.conflictReported) {
        report(EventKind::kAcquireConflict, v, other, at);
        report(EventKind::kConflictUnresolved, v, other, at);
      }
      in.conflictReported = true;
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
  in.plan = chosen;
  setPhase(i, Phase::kOnCurve);
  in.episodeReported = false;
  in.conflictReported = false;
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
    Internal& in = internal_[i];
    // A follower that has driven only exact Eq. 9 arcs from its slot is in it (to rounding).
    if (reacquire && !in.exact && in.phase == Phase::kStatic) {
      const auto [ep, et] = slotError(i);
      if ((spec_.reacquireDistance > 0.0 && ep > spec_.reacquireDistance) ||
          (spec_.reacquireHeading > 0.0 && std::abs(et) > spec_.reacquireHeading)) {
        report(EventKind::kReacquire, static_cast<int>(i), ep, et);
        in.episodeReported = false;
        in.waited = 0;
        in.swapMark = 0;
        setPhase(i, Phase::kWaiting);
      }
    }
    if (in.acquiring()) acquisition_.order.push_back(i);
  }
  if (acquisition_.order.empty()) return;
  // Staggered starts: slots nearer the front of the formation are taken first, so that later
  // curves into rear slots need not pass through rows that are already held. A follower waits
  // while one before it in this order has no curve yet (at most kMaxWaitSteps).
  std::sort(acquisition_.order.begin(), acquisition_.order.end(), [&](std::size_t a, std::size_t b) {
    const Slot& sa = internal_[a].slot;
    const Slot& sb = internal_[b].slot;
    if (sa.p != sb.p) return sa.p > sb.p;
    if (std::abs(sa.q) != std::abs(sb.q)) return std::abs(sa.q) < std::abs(sb.q);
    return a < b;
  });
  bool earlierWaiting = false;
  int budget = kPlanBudget;
  const double soon = 3.0 * std::max(leaderControls_.u, 1e-9) * clock_.lastDt;  // m of leader distance
  for (std::size_t i : acquisition_.order) {
    Internal& in = internal_[i];
    if (!in.acquiring()) continue;  // static again since the order was made (tradeStages)
    if (in.retryIn > 0) {
      --in.retryIn;
      in.waited += 1;
      earlierWaiting = earlierWaiting || (in.phase != Phase::kOnCurve && in.blocking);
      continue;
    }
    if (in.phase != Phase::kOnCurve) {
      // After a failure, planning is retried every kRetrySteps steps, not every step, and
      // meanwhile the follower drives a checked constant motion.
      PlanResult r = PlanResult::kPlanned;
      if (earlierWaiting && in.waited < kMaxWaitSteps) {
        r = PlanResult::kConflict;  // staggered: not its turn yet
      } else if (budget <= 0 && (in.phase == Phase::kStaged || (in.phase == Phase::kFallback && in.safeUntil > d + soon))) {
        // Planning budget of this step spent (at most kPlanBudget curves are searched per
        // step, so that a large team never makes one step slow): try next step.
        in.waited += 1;
        earlierWaiting = earlierWaiting || in.blocking;
        continue;
      } else {
        --budget;
        r = tryPlan(i, false);
        // Its search found curves, all in conflict, and so has every search for kSwapSteps.
        if (r == PlanResult::kConflict && in.phase != Phase::kStaged && in.waited - in.swapMark >= kSwapSteps) swapSlots(i);
        // Held in a staging slot that another follower, staged in this one's slot, is to take.
        if (r == PlanResult::kConflict && in.phase == Phase::kStaged && tradeStages(i)) continue;
      }
      if (r != PlanResult::kPlanned) {
        in.retryIn = kRetrySteps;
        in.blocking = r != PlanResult::kNoProjection;
        chooseFallback(i);
        earlierWaiting = earlierWaiting || in.blocking;
      }
    } else if (in.plan.KL != leaderControls_.K) {
      // The leader's curvature changed, so its predicted path moved under the target: replan
      // from the current pose (III.B) once the target has moved by more than a tolerance that
      // shrinks with the predicted distance (to 1 mm once the target lies on the recorded path).
      const double remaining = in.plan.d0 + in.plan.length - d;
      const double ahead = remaining + in.plan.p;
      const geometry::Pose2 target = control::predictedSlot(path_, leaderControls_.K, remaining, in.plan.p, in.plan.q);
      const double tolerance = std::max(1e-3, 5e-4 * ahead);
      // The end heading matters as much: an error δ there becomes δ·distance in static mode.
      const double planHeading = std::atan2(in.plan.curve.T4.y(), in.plan.curve.T4.x());
      const double headingTolerance = std::max(1e-9, 5e-7 * ahead);
      if ((target.position() - in.plan.curve.P4).norm() > tolerance ||
          std::abs(geometry::wrapAngle(target.theta - planHeading)) > headingTolerance) {
        // No new curve: the committed one was checked against the others' motion on the old
        // curvature. Keep it only while it is still free; else leave it for a checked motion.
        if (tryPlan(i, true) != PlanResult::kPlanned && acquisition_.checker && checkPlan(i, in.plan)) {
          setPhase(i, Phase::kWaiting);
          in.retryIn = kRetrySteps;
          in.blocking = true;
          chooseFallback(i);
        }
      }
    }
  }
}

}  // namespace formations
