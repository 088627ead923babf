// One follower's step in every mode: static, switching (Eqs. 5–11), acquiring (Eqs. 12–14),
// with the piecewise integration of varying controls.
#include "team/motion_kernel.h"

namespace formations {

void Team::driveArc(ChunkEvents* sink, std::size_t i, const Controls& c, double time, const LimitBounds& lim) noexcept {
  FollowerState& f = followers_[i];
  drive(sink, i, f.pose, f.controls, c, time, lim, [&](Pose2& pose) { pose = geometry::advanceArc(pose, c.K, c.u * time); });
}

template <class Fn>
void Team::advancePieces(ChunkEvents* sink, std::size_t i, double a, double b, double uL, Fn&& unitControls) noexcept {
  // Where the controls vary continuously, split [a, b] (leader distance) into sub-pieces and
  // give each the constant arc whose length ∫u/u_L dd and turn ∫K·u/u_L dd match the ideal
  // follower's (3-point Gauss–Legendre), so heading and distance are right to high order.
  FollowerState& f = followers_[i];
  const LimitBounds lim = limitBounds(spec_.vehicleTypes[f.type].limits);
  const int m = std::max(spec_.piecesPerStep,
                         static_cast<int>(std::min(4096.0, std::ceil((b - a) / spec_.maxPieceLength))));
  const double h = (b - a) / m;
  for (int k = 0; k < m; ++k) {
    const double pa = a + k * h;
    double length = 0.0, turn = 0.0;
    bool ok = true;
    for (int g = 0; g < 3 && ok; ++g) {
      const std::optional<Controls> c = unitControls(pa + kGaussX[g] * h);
      ok = c.has_value();
      if (ok) {
        length += kGaussW[g] * c->u * h;
        turn += kGaussW[g] * c->K * c->u * h;
      }
    }
    if (!ok || !(length > 0.0)) {
      // Safe command: keep the previous controls rather than stop or reverse.
      report(sink, EventKind::kSpeedRatioNonPositive, static_cast<int>(i), pa, 0.0);
      driveArc(sink, i, Controls{f.controls}, h / uL, lim);
      continue;
    }
    const Controls c{uL * length / h, turn / length};
    drive(sink, i, f.pose, f.controls, c, h / uL, lim, [&](Pose2& at) { at = geometry::advanceArc(at, c.K, length); });
  }
}

bool Team::advanceFollower(ChunkEvents* sink, std::size_t i, double dBegin, double L, double uL, double dt) noexcept {
  Hot& hot = hot_[i];
  Cold& cold = cold_[i];
  FollowerState& f = followers_[i];
  const double dEnd = dBegin + L;
  // Curves and switches are followed to second order, not exactly: from then on the
  // reacquire check watches this follower.
  if (hot.phase != Phase::kStatic) hot.exact = false;
  if (hot.acquiring()) {
    advanceAcquiring(sink, i, dBegin, L, uL, dt);
    return true;
  }
  if (hot.phase == Phase::kStatic) {
    // (advanceRange() gives the followers of an indexed row their row's pieces.)
    advanceStaticRange(sink, i, hot.slot, dBegin, dEnd, uL);
    f.reference = hot.slot;
    return rows_.rows[rows_.rowOf[i]].p == hot.slot.p;  // false: its slot changed since prepareRows() indexed them
  }
  const Switch& sw = cold.sw;
  if (dBegin < sw.d0) advanceStaticRange(sink, i, sw.from, dBegin, std::min(dEnd, sw.d0), uL);

  const double a = std::max(dBegin, sw.d0), b = std::min(dEnd, sw.d1);
  const control::SwitchProfile prof = profileOf(sw.d0, sw.d1, sw.from, sw.to, sw.profile);
  if (b > a) {
    advancePieces(sink, i, a, b, uL, [&](double dd) {
      const control::CurvilinearJet jet = prof.at(dd);
      return control::dynamicControls(1.0, path_.curvatureAt(dd + jet.p), jet);
    });
  }

  if (dEnd >= sw.d1) {
    const Slot target = sw.to;
    hot.slot = target;
    setPhase(i, Phase::kStatic, false);
    hot.cursor = path_.find(std::max(dBegin, sw.d1) + target.p);
    if (dEnd > sw.d1) advanceStaticRange(sink, i, target, std::max(dBegin, sw.d1), dEnd, uL);
    f.reference = target;
    return true;
  }
  const control::CurvilinearJet jet = prof.at(dEnd);
  f.reference = {jet.p, jet.q};
  return true;
}

void Team::advanceAcquiring(ChunkEvents* sink, std::size_t i, double dBegin, double L, double uL, double dt) noexcept {
  Hot& hot = hot_[i];
  Cold& cold = cold_[i];
  FollowerState& f = followers_[i];
  const control::VehicleLimits& lim = spec_.vehicleTypes[f.type].limits;
  f.reference = hot.slot;
  if (hot.phase == Phase::kStaged) {
    // Holding a staging slot (Eq. 9, as a static follower) until a curve into its slot is free.
    advanceStaticRange(sink, i, cold.stage, dBegin, dBegin + L, uL);
    return;
  }
  if (hot.phase != Phase::kOnCurve) {
    // Approaching the leader (no projection point yet) or waiting for a feasible/conflict-free
    // curve: drive by time with controls inside the limits.
    driveArc(sink, i, hot.phase == Phase::kFallback ? cold.fallback : waitingControls(i), dt, limitBounds(lim));
    return;
  }
  const control::AcquisitionPlan& plan = cold.plan;
  const double dEnd = dBegin + L, d1 = plan.d0 + plan.length;
  const double a = std::max(dBegin, plan.d0), b = std::min(dEnd, d1);
  if (b > a) {
    advancePieces(sink, i, a, b, uL, [&](double dd) {
      return control::hermiteControls(1.0, plan.curve, plan.length, (dd - plan.d0) / plan.length);
    });
  }
  if (dEnd >= d1) {
    // Error where the curve ends, at leader distance d1 (within this step).
    const Slot target{plan.p, plan.q};
    const double err = (f.pose.position() - path_.pointAt(d1 + target.p, target.q)).norm();
    if (err > kCompletionTolerance) {
      // The target moved under the curve (the leader turned and replans failed): plan again,
      // now a short correction (the target is then on the recorded path for any p < 0).
      report(sink, EventKind::kAcquireMissed, static_cast<int>(i), err, 0.0);
      setPhase(i, Phase::kWaiting, false);
      // The rest of the step on the controls the curve ended with (near the slot's motion, which
      // the curve's check covered), so that the follower keeps its speed.
      const Controls held = f.controls;
      if (dEnd > d1 && L > 0.0) driveArc(sink, i, held, dt * (dEnd - d1) / L, limitBounds(lim));
      return;
    }
    if (target.p != hot.slot.p || target.q != hot.slot.q) {
      // First segment of a two-segment approach done: hold the staging slot, plan the second.
      setPhase(i, Phase::kStaged, false);
      cold.stage = target;
      cold.retryIn = 0;
      hot.cursor = path_.find(d1 + target.p);
      if (dEnd > d1) advanceStaticRange(sink, i, target, d1, dEnd, uL);
      return;
    }
    setPhase(i, Phase::kStatic, false);
    hot.cursor = path_.find(d1 + hot.slot.p);
    if (dEnd > d1) advanceStaticRange(sink, i, hot.slot, d1, dEnd, uL);
    report(sink, EventKind::kAcquireCompleted, static_cast<int>(i), slotError(i).first, plan.length);
  }
}

}  // namespace formations
