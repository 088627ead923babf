// The switch schedule: pending switches, the curvature lock that precedes them, and the start
// of a switch (its feasible length and every follower's profile).
#include "team/internal.h"

namespace formations {

double Team::minSlotP(int formation) const noexcept {
  double m = 0.0;
  const Formation& f = spec_.formations[formation];
  for (const FollowerState& fs : followers_) m = std::min(m, f.slots[fs.slot].p);
  return m;
}

bool Team::curvatureConstant(double sa, double sb, double K) const noexcept {
  for (auto j = path_.find(sa); j < path_.endIndex(); ++j) {
    const geometry::PathSegment seg = path_.segment(j);
    if (j >= path_.firstIndex() && seg.s0 >= sb) break;
    if (seg.K != K) return false;
  }
  return true;
}

void Team::delayPending(std::size_t k, double newAt) noexcept {
  report(EventKind::kSwitchDelayed, -1, schedule_.pending[k].entry.at, newAt);
  schedule_.pending[k].entry.at = newAt;
}

void Team::updateSchedule(double dt) noexcept {
  const double d = path_.endS();
  const bool havePending = schedule_.next < schedule_.pending.size();
  const double lockStart = havePending ? schedule_.pending[schedule_.next].entry.at + minSlotP(schedule_.formation) : 0.0;

  // The lock ends once no switching follower's projection can reach new path: d >= d1 + max p1.
  if (schedule_.lock.active && d >= schedule_.lock.end) {
    if (havePending && d >= lockStart && !schedule_.pending[schedule_.next].locked) {
      schedule_.pending[schedule_.next].locked = true;  // the next switch inherits the held curvature
      schedule_.lock.end = std::numeric_limits<double>::infinity();
    } else {
      schedule_.lock.active = false;
      report(EventKind::kLockEnded, -1, d, schedule_.lock.K);
    }
  }
  if (schedule_.running || !havePending) return;

  PendingSwitch& p = schedule_.pending[schedule_.next];
  // A switch that should have begun already starts now: its profile cannot reach into the past.
  if (p.entry.at < d) delayPending(schedule_.next, d);
  const double start = p.entry.at + minSlotP(schedule_.formation);
  const double uMax = spec_.vehicleTypes[bounds_.leaderType].limits.u_max;
  // Lock at the last step start before the lock region, so that a zero lead (min p = 0) does
  // not make the switch late.
  if (!p.locked && d + uMax * dt >= start) {
    if (!schedule_.lock.active && !curvatureConstant(start, d, leaderControls_.K)) {
      // The leader turned under the projection points before the lock could begin: the
      // lock starts now and the switch moves back by the lock's lead.
      delayPending(schedule_.next, d - minSlotP(schedule_.formation));
    }
    if (!schedule_.lock.active) {
      schedule_.lock.active = true;
      schedule_.lock.K = leaderControls_.K;
      schedule_.lockHeldReported = false;
      report(EventKind::kLockStarted, -1, d, schedule_.lock.K);
    }
    schedule_.lock.end = std::numeric_limits<double>::infinity();
    p.locked = true;
  }
  if (p.locked && p.entry.at - d <= uMax * dt) {
    beginSwitch(p);
    ++schedule_.next;
  }
}

// Switch checking. Every follower that is not acquiring moves along its profile, and two
// profiles can cross (a slot on the left in one formation and on the right in the next). Each
// switching follower's profile is checked, as Team::predictPose gives it, against the leader
// and the other switching followers (acquiring ones check their own curves against it). A
// conflict is reported (kSwitchConflict, naming both and the leader distance), and resolved in
// this order:
//  - a longer switch, where every follower stays within its limits: the profiles turn less
//    sharply, so bodies that meet only by the swing of their headings pass (in curvilinear
//    coordinates every follower still moves along the same straight line from slot to slot);
//  - else the follower found in conflict, the rear-most first (by target p, then the outer
//    |q|), leaves the switch and acquires its new slot by a checked Hermite curve
//    (kSwitchRerouted), as an acquiring follower does when a switch starts. Each reroute takes
//    one follower out of the switch, so this ends, at worst with every follower rerouted; the
//    acquisition planner's own checks and checked waiting motions then keep them apart.
template <class Feasible>
double Team::checkSwitch(double d0, double length, const Formation& to, PProfile profile, Feasible&& feasible) noexcept {
  const std::size_t n = followers_.size();
  auto assign = [&](double L) {
    for (std::size_t i = 0; i < n; ++i) {
      Hot& hot = hot_[i];
      Cold& cold = cold_[i];
      if (hot.acquiring()) continue;
      cold.sw = {d0, d0 + L, hot.slot, to.slots[followers_[i].slot], profile};
      setPhase(i, Phase::kSwitching);
    }
  };
  assign(length);
  if (!acquisition_.checker) return length;
  std::vector<std::size_t> order;
  for (std::size_t i = 0; i < n; ++i)
    if (hot_[i].phase == Phase::kSwitching) order.push_back(i);
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    const Slot& sa = cold_[a].sw.to;
    const Slot& sb = cold_[b].sw.to;
    if (sa.p != sb.p) return sa.p < sb.p;
    if (std::abs(sa.q) != std::abs(sb.q)) return std::abs(sa.q) > std::abs(sb.q);
    return a < b;
  });
  // A follower whose inflated box meets another's before the switch starts (d <= d0, where
  // both still hold their slots: slots closer than the checker's inflation, in a turn) cannot
  // be told apart by the checker; it is reported once and keeps its profile, as rerouting it
  // out of a tight slot would only be worse.
  std::vector<char> unchecked(n, 0);
  std::size_t who = 0;
  auto firstConflict = [&](double L) -> std::optional<std::pair<int, double>> {
    for (std::size_t i : order) {
      if (hot_[i].phase != Phase::kSwitching || unchecked[i]) continue;
      if (auto c = checkPredicted(i, d0 + L)) {
        if (c->second <= d0) {
          unchecked[i] = 1;
          report(EventKind::kSwitchConflict, static_cast<int>(i), c->first, c->second);
          continue;
        }
        who = i;
        return c;
      }
    }
    return std::nullopt;
  };
  auto conflict = firstConflict(length);
  if (!conflict) return length;
  const std::size_t first = who;
  const auto firstFound = conflict;
  report(EventKind::kSwitchConflict, static_cast<int>(who), conflict->first, conflict->second);
  for (const double stretch : {1.5, 2.5}) {
    const double L = length * stretch;
    if (!feasible(L, false)) continue;
    assign(L);
    if (!firstConflict(L)) {
      feasible(L, true);
      report(EventKind::kSwitchLengthened, -1, length, L);
      return L;
    }
  }
  assign(length);
  who = first;
  conflict = firstFound;
  while (conflict) {
    Hot& hot = hot_[who];
    Cold& cold = cold_[who];
    FollowerState& f = followers_[who];
    report(EventKind::kSwitchRerouted, static_cast<int>(who), conflict->first, conflict->second);
    hot.slot = to.slots[f.slot];
    hot.exact = false;
    cold.episodeReported = false;
    cold.conflictReported = false;
    cold.retryIn = 0;
    cold.waited = 0;
    cold.swapMark = 0;
    cold.neighbour = -1.0;
    cold.safeUntil = -std::numeric_limits<double>::infinity();
    setPhase(who, Phase::kWaiting);
    advance_.allExact = false;
    conflict = firstConflict(length);
  }
  return length;
}

void Team::beginSwitch(PendingSwitch& pending) noexcept {
  const Formation& to = spec_.formations[pending.formation];
  const control::VehicleLimits& leaderLimits = spec_.vehicleTypes[bounds_.leaderType].limits;
  const double KL = schedule_.lock.K;
  const double d0 = pending.entry.at;
  const std::size_t n = followers_.size();
  constexpr int kSamples = 2048;

  // Feasible when every follower's curvature stays inside its limit over the whole profile and
  // one leader speed keeps every follower's speed u_L·Q inside its limits at every τ.
  auto feasible = [&](double length, bool store) {
    control::SpeedInterval speeds{leaderLimits.u_min, leaderLimits.u_max};
    for (std::size_t i = 0; i < n; ++i) {
      if (hot_[i].acquiring()) continue;  // it retargets instead
      const control::VehicleLimits& lim = spec_.vehicleTypes[followers_[i].type].limits;
      const control::SwitchProfile prof = profileOf(d0, d0 + length, hot_[i].slot, to.slots[followers_[i].slot], pending.entry.profile);
      // Both static ends are part of the motion (the step that holds d0 or d1 has them too).
      double qLo = 1.0 - prof.q0 * KL, qHi = qLo;
      const double n1 = 1.0 - prof.q1 * KL;
      qLo = std::min(qLo, n1);
      qHi = std::max(qHi, n1);
      for (int k = 0; k <= kSamples; ++k) {
        const double dd = d0 + length * (k < kSamples ? k / double(kSamples) : 1.0 - 1e-12);
        const auto c = control::dynamicControls(1.0, KL, prof.at(dd));
        if (!c || !(std::abs(c->K) <= lim.K_max * (1.0 - kPlanMargin))) return false;  // NaN: infeasible
        qLo = std::min(qLo, c->u);
        qHi = std::max(qHi, c->u);
      }
      speeds.restrictBy({lim.u_min * (1.0 + kPlanMargin), lim.u_max * (1.0 - kPlanMargin), lim.K_max}, qLo, qHi);
      if (speeds.empty()) return false;
      if (store) {
        cold_[i].qMin = qLo;
        cold_[i].qMax = qHi;
      }
    }
    return true;
  };

  double length = pending.entry.over;
  bool ok = false;
  for (int it = 0; it < 100 && !(ok = feasible(length, false)); ++it) length *= 1.25;
  if (!ok) {
    report(EventKind::kSwitchRejected, -1, d0, pending.entry.over);
    schedule_.lock.end = path_.endS();  // released at the next step
    return;
  }
  feasible(length, true);
  if (length != pending.entry.over) report(EventKind::kSwitchLengthened, -1, pending.entry.over, length);

  for (std::size_t i = 0; i < n; ++i) {
    Hot& hot = hot_[i];
    Cold& cold = cold_[i];
    if (!hot.acquiring()) continue;
    // It plans again, for the new slot, in this step's acquisition pass; its fallback motion
    // was checked against the static motion the others now leave, so it is chosen again too.
    hot.slot = to.slots[followers_[i].slot];
    dropCurve(i);
    cold.neighbour = -1.0;
    cold.retryIn = 0;
    cold.safeUntil = -std::numeric_limits<double>::infinity();
  }
  length = checkSwitch(d0, length, to, pending.entry.profile, feasible);
  double maxP1 = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i)
    if (hot_[i].phase == Phase::kSwitching) maxP1 = std::max(maxP1, to.slots[followers_[i].slot].p);
  if (n == 0) maxP1 = 0.0;
  schedule_.lock.end = d0 + length + maxP1;
  schedule_.running = true;
  schedule_.target = pending.formation;
  schedule_.end = d0 + length;
  report(EventKind::kSwitchStarted, -1, d0, length);
  for (std::size_t k = schedule_.next + 1; k < schedule_.pending.size(); ++k)
    if (schedule_.pending[k].entry.at < schedule_.end) delayPending(k, schedule_.end);
}

}  // namespace formations
