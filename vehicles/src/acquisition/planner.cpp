// Acquisition planning: a checked Hermite curve (Eqs. 12–14) into the slot, reshaped or
// lengthened around conflicts, else through a staging slot. The search changes no follower's
// state; it returns what it found, and the scheduler applies it (scheduler.cpp).
#include "team/internal.h"

#include <cassert>

namespace formations {

double Team::slotSpacing(std::size_t i) noexcept {
  Hot& hot = hot_[i];
  Cold& cold = cold_[i];
  if (cold.neighbour < 0.0) {
    const FollowerState& f = followers_[i];
    cold.neighbour = std::numeric_limits<double>::infinity();
    const Formation& fm = spec_.formations[schedule_.formation];
    for (const FollowerState& o : followers_) {
      if (&o == &f) continue;
      const Slot& os = fm.slots[o.slot];
      cold.neighbour = std::min(cold.neighbour, std::hypot(os.p - hot.slot.p, os.q - hot.slot.q));
    }
    if (!std::isfinite(cold.neighbour)) cold.neighbour = 4.0 * spec_.vehicleTypes[f.type].length;
  }
  return cold.neighbour;
}

Team::PlanOutcome Team::planCurve(std::size_t i, bool replan) noexcept {
  const Hot& hot = hot_[i];
  const Cold& cold = cold_[i];
  assert(replan == (hot.phase == Phase::kOnCurve));  // a first plan is for a follower without a curve
  const FollowerState& f = followers_[i];
  const double d = path_.endS();
  PlanOutcome out;
  if (!path_.project(f.pose.position(), -std::numeric_limits<double>::infinity(), d)) {
    out.result = PlanResult::kNoProjection;
    return out;
  }
  control::AcquisitionRequest r;
  r.follower = f.pose;
  const control::VehicleLimits& lim = spec_.vehicleTypes[f.type].limits;
  // Speed continuity at τ = 0, kept just inside the plan's margin so that a follower at a
  // speed limit can still plan (a jump of at most 2·kAcquisitionMargin relative).
  const double m2 = 2.0 * control::kAcquisitionMargin;
  const double lo = lim.u_min * (1.0 + m2), hi = lim.u_max * (1.0 - m2);
  // A speed range narrower than the margins leaves no inner interval: take its middle.
  r.followerSpeed = lo <= hi ? std::clamp(f.controls.u, lo, hi) : 0.5 * (lim.u_min + lim.u_max);
  r.limits = lim;
  r.p = hot.slot.p;
  r.q = hot.slot.q;
  r.uL = leaderControls_.u;
  r.KL = leaderControls_.K;
  r.minLength = 1.0;
  // Long curves around a turning leader only loop: look no farther than 30 times the distance
  // to the slot (plus a floor for nearby slots).
  const Eigen::Vector2d slotNow = path_.pointAt(d + hot.slot.p, hot.slot.q);
  r.maxLength = 500.0 + 30.0 * (slotNow - f.pose.position()).norm();
  const auto base = control::planAcquisition(path_, r);
  if (!base) {
    out.result = PlanResult::kInfeasible;
    return out;
  }
  // Collision resolution: reshape the curve (|R1|, |R4|) and lengthen Δd, in this order, and
  // take the first variant that conflicts with nobody.
  struct Variant { double r1, r4, stretch; };
  static constexpr Variant kVariants[] = {{1, 1, 1},     {1, 1, 1.5},   {0.6, 1, 1},   {1.6, 1, 1},
                                          {1, 0.6, 1},   {1, 1.6, 1},   {1, 1, 2.5},   {0.6, 0.6, 1.5},
                                          {1.6, 1.6, 1.5}, {1, 1, 4},   {0.6, 1.6, 2.5}, {1, 1, 6}};
  std::optional<std::pair<int, double>>& firstConflict = out.firstConflict;
  std::optional<control::AcquisitionPlan>& chosen = out.plan;
  int& variant = out.variant;
  for (const Variant& v : kVariants) {
    std::optional<control::AcquisitionPlan> plan = base;
    if (variant > 0) {
      r.r1Scale = v.r1;
      r.r4Scale = v.r4;
      r.minLength = base->length * v.stretch;
      plan = control::planAcquisition(path_, r);
    }
    if (plan) {
      const auto conflict = acquisition_.checker ? checkPlan(i, *plan) : std::nullopt;
      if (!conflict) {
        chosen = plan;
        break;
      }
      if (!firstConflict) firstConflict = conflict;
    }
    if (!acquisition_.checker) break;
    ++variant;
  }
  if (!chosen && acquisition_.checker && hot.phase != Phase::kStaged) {
    // Two-segment approach: the direct curve is blocked (typically by followers already in the
    // slots around its own), so first acquire a staging slot in the gaps of the formation just
    // behind or beside its slot (half the slot spacing off, where every neighbour is at least
    // that far), hold it in static mode, and enter the slot from there by a second, short
    // curve. Both are ordinary plans (Eqs. 12–14, limits, checked). Staging slots stay within
    // the formation's q range, where the admissible leader set keeps static motion in limits,
    // and within the kept path history.
    const Formation& fm = spec_.formations[schedule_.formation];
    double qLo = std::numeric_limits<double>::infinity(), qHi = -qLo, pLo = 0.0;
    for (const FollowerState& o : followers_) {
      if (o.type != f.type) continue;
      const Slot& os = fm.slots[static_cast<std::size_t>(o.slot)];
      qLo = std::min(qLo, os.q);
      qHi = std::max(qHi, os.q);
      pLo = std::min(pLo, os.p);
    }
    const double h = 0.5 * std::min(slotSpacing(i), 4.0 * spec_.vehicleTypes[f.type].length);
    const double pMin = std::max(pLo - h, bounds_.minP - 0.5 * spec_.historyMargin);
    const geometry::Pose2 slotPoseNow = slotPose(d + hot.slot.p, hot.slot.q);
    const double side = (f.pose.position() - slotPoseNow.position()).dot(slotPoseNow.normal()) >= 0.0 ? 1.0 : -1.0;
    Slot candidates[7];
    int nc = 0;
    if (replan && hot.phase == Phase::kOnCurve && (cold.plan.p != hot.slot.p || cold.plan.q != hot.slot.q)) candidates[nc++] = {cold.plan.p, cold.plan.q};
    const Slot offsets[] = {{-h, 0.0}, {-h, side * h}, {-h, -side * h}, {0.0, side * h}, {0.0, -side * h}, {-2.0 * h, 0.0}};
    for (const Slot& o : offsets) candidates[nc++] = {hot.slot.p + o.p, hot.slot.q + o.q};
    for (int k = 0; k < nc && !chosen; ++k) {
      const Slot& c = candidates[k];
      if (c.q < qLo || c.q > qHi || c.p < pMin || c.p >= 0.0) continue;
      r.p = c.p;
      r.q = c.q;
      r.r1Scale = r.r4Scale = 1.0;
      r.minLength = 1.0;
      const auto plan = control::planAcquisition(path_, r);
      if (!plan) continue;
      const auto conflict = checkPlan(i, *plan);
      if (!conflict) {
        chosen = plan;
        out.staging = k;
      } else if (!firstConflict) {
        firstConflict = conflict;
      }
    }
  }
  out.result = chosen ? PlanResult::kPlanned : PlanResult::kConflict;
  return out;
}

}  // namespace formations
