// The leader governor: clamps the leader's request into what every follower can follow this
// step (the admissible set, the lock, committed curves) and diverts it around its formation.
#include "team/internal.h"

#include <iterator>

namespace formations {

std::pair<double, double> Team::curvatureRange(geometry::LeaderPath::Index first, double sb, double Knew,
                                               double dNew) const noexcept {
  // Extreme leader curvatures from segment `first` up to arc length sb, and the segment laid this
  // step (curvature Knew, from dNew) where sb reaches past its start.
  double kLo = std::numeric_limits<double>::infinity(), kHi = -kLo;
  if (sb > dNew) kLo = kHi = Knew;
  for (auto j = first; j < path_.endIndex(); ++j) {
    // Before the retained segments: the straight prehistory (K = 0), whatever sb.
    const double K = j < path_.firstIndex() ? 0.0 : path_.retained(j).K;
    if (j >= path_.firstIndex() && path_.retained(j).s0 >= sb) break;
    kLo = std::min(kLo, K);
    kHi = std::max(kHi, K);
  }
  return {kLo, kHi};
}

void Team::restrictStatic(control::SpeedInterval& iv, std::size_t i, const Slot& slot, double da,
                          double db, double Knew, double dNew) const noexcept {
  const auto [kLo, kHi] = curvatureRange(path_.find(da + slot.p, hot_[i].cursor), db + slot.p, Knew, dNew);
  const double n1 = 1.0 - slot.q * kLo, n2 = 1.0 - slot.q * kHi;
  iv.restrictBy(spec_.vehicleTypes[followers_[i].type].limits, std::min(n1, n2), std::max(n1, n2));
}

bool Team::clampStaticFast(control::SpeedInterval& iv, double d, double dMax, double K) noexcept {
  // Every follower static (none acquiring, none switching, no switch begun this step): the
  // interval restrictStatic() leaves for one follower depends on its vehicle type, its q and
  // the curvatures under [d + p, dMax + p]. For followers that share p and type (a row) the
  // curvatures are the same, and the interval depends only on the row's extreme q (u_min/N and
  // u_max/N are monotone in q for each curvature, and N = 1 − q·K is), so the bound is found
  // per row, bit for bit as the per-follower loop would find it. Where the curvature is the
  // same K under the whole formation, per vehicle type.
  const bool allStatic = advance_.nonStatic == 0 && acquisition_.order.empty() && !schedule_.running;
  if (!allStatic) {
    governor_.offsetsValid = false;
    return false;
  }
  if (followers_.empty()) return true;
  if (!governor_.offsetsValid) {
    // Recomputed once per stretch of all-static steps: slots change only by a switch or an
    // acquisition, and either ends the stretch.
    for (TypeOffsets& t : governor_.typeOffsets) t = TypeOffsets{};
    governor_.staticPMin = std::numeric_limits<double>::infinity();
    governor_.rowOffsets.clear();
    for (std::size_t i = 0; i < followers_.size(); ++i) {
      const Slot& slot = hot_[i].slot;
      TypeOffsets& t = governor_.typeOffsets[followers_[i].type];
      t.qMin = t.any ? std::min(t.qMin, slot.q) : slot.q;
      t.qMax = t.any ? std::max(t.qMax, slot.q) : slot.q;
      t.any = true;
      governor_.staticPMin = std::min(governor_.staticPMin, slot.p);
      governor_.rowOffsets.push_back({slot.p, followers_[i].type, slot.q, slot.q, std::numeric_limits<geometry::LeaderPath::Index>::min()});
    }
    std::sort(governor_.rowOffsets.begin(), governor_.rowOffsets.end(), [](const RowOffsets& a, const RowOffsets& b) {
      return a.p != b.p ? a.p < b.p : a.type != b.type ? a.type < b.type : a.qMin < b.qMin;
    });
    std::size_t rows = 0;
    for (const RowOffsets& r : governor_.rowOffsets) {
      if (rows > 0 && governor_.rowOffsets[rows - 1].p == r.p && governor_.rowOffsets[rows - 1].type == r.type) {
        governor_.rowOffsets[rows - 1].qMax = r.qMax;  // sorted by q within the row
      } else {
        governor_.rowOffsets[rows++] = r;
      }
    }
    governor_.rowOffsets.resize(rows);
    governor_.offsetsValid = true;
  }
  control::SpeedInterval out = iv;
  // The window [d + min p, dMax + max p) lies on segments of curvature governor_.runK (appended since
  // governor_.runStart; before the retained path the prehistory is straight) and on the new segment (K).
  const double sa = d + governor_.staticPMin;
  if (K == governor_.runK && sa >= governor_.runStart && (sa >= path_.beginS() || governor_.runK == 0.0)) {
    for (std::size_t k = 0; k < governor_.typeOffsets.size(); ++k) {
      const TypeOffsets& t = governor_.typeOffsets[k];
      if (!t.any) continue;
      const double n1 = 1.0 - t.qMin * K, n2 = 1.0 - t.qMax * K;
      const double nLo = std::min(n1, n2), nHi = std::max(n1, n2);
      if (!(nLo > 0.0)) return false;  // N <= 0 somewhere: the per-follower path decides
      out.restrictBy(spec_.vehicleTypes[k].limits, nLo, nHi);
    }
    iv = out;
    return true;
  }
  for (RowOffsets& r : governor_.rowOffsets) {
    // As restrictStatic(), once per row.
    r.cursor = path_.find(d + r.p, r.cursor);
    const auto [kLo, kHi] = curvatureRange(r.cursor, dMax + r.p, K, d);
    const double a1 = 1.0 - r.qMin * kLo, a2 = 1.0 - r.qMin * kHi;
    const double b1 = 1.0 - r.qMax * kLo, b2 = 1.0 - r.qMax * kHi;
    const double nLo = std::min(std::min(a1, a2), std::min(b1, b2)), nHi = std::max(std::max(a1, a2), std::max(b1, b2));
    if (!(nLo > 0.0)) return false;
    out.restrictBy(spec_.vehicleTypes[r.type].limits, nLo, nHi);
  }
  iv = out;
  return true;
}

Controls Team::clampLeader(Controls req, double dt) noexcept {
  const control::VehicleLimits& leaderLimits = spec_.vehicleTypes[bounds_.leaderType].limits;
  Controls c = req;
  if (schedule_.lock.active) {
    if (req.K != schedule_.lock.K) {
      if (!schedule_.lockHeldReported) report(EventKind::kLockHeld, -1, req.K, schedule_.lock.K);
      schedule_.lockHeldReported = true;
      ++schedule_.lockHeldSteps;
    }
    c.K = schedule_.lock.K;
  } else {
    const double Kc = bounds_.admissible.curvatureBound();
    c.K = std::clamp(req.K, -Kc, Kc);
  }

  // Leader speeds that keep every follower inside its limits over every piece it may drive
  // this step, whatever the step's length up to the leader's top speed.
  const double d = path_.endS(), dMax = d + leaderLimits.u_max * dt;
  control::SpeedInterval iv{leaderLimits.u_min, leaderLimits.u_max};
  const bool fast = clampStaticFast(iv, d, dMax, c.K);
  for (std::size_t i = 0; i < followers_.size() && !fast; ++i) {
    const Hot& hot = hot_[i];
    const Cold& cold = cold_[i];
    if (hot.acquiring()) {
      // A committed curve needs u_L·|H'| inside the limits; the plan sampled |H'| with a
      // margin of kAcquisitionMargin, of which half is kept here for the unsampled extremes.
      const control::VehicleLimits& lim = spec_.vehicleTypes[followers_[i].type].limits;
      if (hot.phase == Phase::kOnCurve) {
        continue;  // after the hard constraints, below
      } else if (iv.lo <= lim.u_max * (1.0 - spec_.acquireSpeedHeadroom)) {
        // Leave it room to catch up with its slot (it drives by time, not bound to u_L).
        iv.hi = std::min(iv.hi, lim.u_max * (1.0 - spec_.acquireSpeedHeadroom));
      }
      continue;
    }
    if (hot.phase == Phase::kStatic) {
      restrictStatic(iv, i, hot.slot, d, dMax, c.K, d);
      continue;
    }
    // The plan sampled Q densely; its extremes may lie between samples, so keep the same
    // relative margin inside the limits that the plan was checked with.
    const control::VehicleLimits& lim = spec_.vehicleTypes[followers_[i].type].limits;
    const control::VehicleLimits inner{lim.u_min * (1.0 + kPlanMargin), lim.u_max * (1.0 - kPlanMargin), lim.K_max};
    if (d < cold.sw.d1 && dMax > cold.sw.d0) iv.restrictBy(inner, cold.qMin, cold.qMax);
    if (d < cold.sw.d0) restrictStatic(iv, i, cold.sw.from, d, std::min(dMax, cold.sw.d0), c.K, d);
    if (dMax > cold.sw.d1) restrictStatic(iv, i, cold.sw.to, std::max(d, cold.sw.d1), dMax, c.K, d);
  }
  // Committed curves come after the hard constraints (the leader's, static and switching
  // followers'): a curve whose speed range no longer fits is replanned for the chosen speed
  // (in step()) instead of being driven outside its limits.
  const double m = 0.5 * control::kAcquisitionMargin;
  for (std::size_t i : acquisition_.order) {
    Hot& hot = hot_[i];
    Cold& cold = cold_[i];
    cold.speedMismatch = false;
    if (hot.phase != Phase::kOnCurve) continue;
    const control::VehicleLimits& lim = spec_.vehicleTypes[followers_[i].type].limits;
    control::SpeedInterval narrowed = iv;
    narrowed.restrictBy({lim.u_min * (1.0 + m), lim.u_max * (1.0 - m), lim.K_max}, cold.plan.hMin, cold.plan.hMax);
    if (narrowed.empty() || iv.empty()) {
      cold.speedMismatch = true;
    } else {
      iv = narrowed;
    }
  }
  c.u = iv.empty() ? iv.lo : std::clamp(req.u, iv.lo, iv.hi);

  const bool clamped = std::abs(c.u - req.u) > 1e-12 * std::max(1.0, std::abs(req.u)) ||
                       (!schedule_.lock.active && c.K != req.K);
  if (clamped) {
    ++governor_.clampedSteps;
    if (!governor_.clamping) report(EventKind::kLeaderClamped, -1, req.u, req.K);
  }
  governor_.clamping = clamped;
  return c;
}

Controls Team::divertLeader(Controls req) noexcept {
  // The followers check their own motion against the leader's predicted one; the leader's is
  // the user's. A leader whose path turns back over its formation (static followers hold slots
  // on its recorded path) would run into it, and nothing else could prevent that: with a body
  // and checking on, its motion at the curvature it asks for is checked against every follower
  // whenever that curvature changes, and at least every half horizon. If it meets someone, the
  // leader drives the nearest curvature that is free (straight, the bound either way, half of
  // it); if none is, what it asked for, reported once.
  if (!acquisition_.checker || !spec_.leaderBody || schedule_.lock.active || followers_.empty()) return req;
  const double Kb = bounds_.admissible.curvatureBound();
  const double K0 = std::clamp(req.K, -Kb, Kb);
  const double d = path_.endS();
  if (K0 == governor_.checkedK && d < governor_.checkedUntil) return req;
  const double horizon = std::max(fallbackHorizon(), Kb > 0.0 ? geometry::kPi / Kb : 0.0);
  const Controls saved = leaderControls_;
  auto conflictAt = [&](double K) {
    // The followers' slots ahead of the recorded path lie on the leader's curvature.
    leaderControls_ = {saved.u, K};
    newGeneration();
    const std::int64_t w0 = acquisition_.checker->work();
    auto conflict = acquisition_.checker->firstConflictLeader(*this, leaderControls_, horizon);
    ++acquisition_.stepChecks;
    acquisition_.stepWork += acquisition_.checker->work() - w0;
    return conflict;
  };
  auto first = conflictAt(K0);
  double chosen = K0;
  if (first) {
    double options[] = {0.0, Kb, -Kb, 0.5 * Kb, -0.5 * Kb};
    std::stable_sort(std::begin(options), std::end(options),
                     [&](double a, double b) { return std::abs(a - K0) < std::abs(b - K0); });
    bool found = false;
    for (double K : options) {
      if (K == K0 || conflictAt(K)) continue;
      chosen = K;
      found = true;
      break;
    }
    if (found) {
      report(EventKind::kLeaderDiverted, -1, req.K, chosen);
      governor_.conflictReported = false;
    } else if (!governor_.conflictReported) {
      report(EventKind::kConflictUnresolved, -1, first->first, first->second);
      governor_.conflictReported = true;
    }
  } else {
    governor_.conflictReported = false;
  }
  leaderControls_ = saved;
  newGeneration();
  governor_.checkedK = chosen;
  governor_.checkedUntil = first && chosen == K0 ? d : d + 0.5 * horizon;  // unresolved: look again next step
  if (chosen != K0) req.K = chosen;
  return req;
}

}  // namespace formations
