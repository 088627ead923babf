// Fallback motions: the checked constant controls a follower drives while it waits for a curve.
#include "team/internal.h"

#include <iterator>

namespace formations {

Controls Team::waitingControls(std::size_t i) noexcept {
  Hot& hot = hot_[i];
  const FollowerState& f = followers_[i];
  const control::VehicleLimits& lim = spec_.vehicleTypes[f.type].limits;
  auto pursue = [&](const Eigen::Vector2d& target) {
    const Eigen::Vector2d to = target - f.pose.position();
    const double alpha = geometry::wrapAngle(std::atan2(to.y(), to.x()) - f.pose.theta);
    return 2.0 * std::sin(alpha) / std::max(to.norm(), 1e-9);  // pure-pursuit curvature
  };
  Controls c;
  if (!path_.project(f.pose.position(), -std::numeric_limits<double>::infinity(), path_.endS())) {
    // No projection point: pure pursuit of the leader's position at the slowest speed, so
    // that the leader comes closer and passes it (paper III.B, "moves towards the leader").
    c = {lim.u_min, pursue(path_.endPose().position())};
  } else {
    // No curve yet (limits or conflicts): home on the corridor beside and behind the slot,
    // half the distance to the nearest other slot off to the follower's side, so that it
    // neither waits in line behind the follower in the next slot back nor ploughs through the
    // rows; the next plan then starts short and clear. Speed: the slot's plus a catch-up term.
    const double spacing = slotSpacing(i);
    const geometry::Pose2 slot = slotPose(path_.endS() + hot.slot.p, hot.slot.q);
    const double side = (f.pose.position() - slot.position()).dot(slot.normal()) >= 0.0 ? 1.0 : -1.0;
    const Eigen::Vector2d corridor = slot.position() + 0.5 * spacing * (side * slot.normal() - slot.tangent());
    const Eigen::Vector2d aim = corridor + slot.tangent() / lim.K_max;
    const double along = (corridor - f.pose.position()).dot(slot.tangent());
    const double N = 1.0 - hot.slot.q * leaderControls_.K;
    c = {leaderControls_.u * std::max(N, 0.0) + 0.05 * along, pursue(aim)};
  }
  return {std::clamp(c.u, lim.u_min, lim.u_max), std::clamp(c.K, -lim.K_max, lim.K_max)};
}

void Team::chooseFallback(std::size_t i) noexcept {
  // While it waits, a follower drives a constant motion that the checker found free of the
  // others' predicted motion over the next few seconds: the waiting motion itself, else the
  // first of a few simple manoeuvres, else the one whose first conflict comes latest.
  const TouchOnExit touched{*this, i};  // its prediction changes below
  Hot& hot = hot_[i];
  Cold& cold = cold_[i];
  const bool held = hot.phase == Phase::kFallback;
  cold.safeUntil = std::numeric_limits<double>::infinity();
  if (!acquisition_.checker || hot.phase == Phase::kStaged) {
    // A staged follower holds its staging slot (others plan around it); without a checker, it waits.
    if (held) setPhase(i, Phase::kWaiting);
    return;
  }
  const control::VehicleLimits& lim = spec_.vehicleTypes[followers_[i].type].limits;
  const Controls hold{std::clamp(followers_[i].controls.u, lim.u_min, lim.u_max),
                      std::clamp(followers_[i].controls.K, -lim.K_max, lim.K_max)};
  // Moving like the formation (Eq. 9 at its current offset) keeps its place among the
  // followers that hold slots; steering towards the path heading aligns it for the next plan.
  const FollowerState& f = followers_[i];
  const auto proj = path_.project(f.pose.position(), -std::numeric_limits<double>::infinity(), path_.endS());
  const double q = proj ? proj->q : 0.0;
  const double N = std::max(1.0 - q * leaderControls_.K, 1e-3);
  const double pathHeading = proj ? path_.poseAt(proj->s).theta : path_.endPose().theta;
  const double headingError = geometry::wrapAngle(pathHeading - f.pose.theta);
  const Controls like{std::clamp(leaderControls_.u * N, lim.u_min, lim.u_max),
                      std::clamp(leaderControls_.K / N, -lim.K_max, lim.K_max)};
  const Controls align{like.u, std::clamp(leaderControls_.K / N + headingError * lim.K_max, -lim.K_max, lim.K_max)};
  const double uMid = 0.5 * (lim.u_min + lim.u_max), kHalf = 0.5 * lim.K_max;
  // The motion it already drives comes second: usually still free, it saves most checks. A
  // follower that has waited kTrappedSteps is likely trapped in a gap of the formation, where
  // moving like it is free for ever: when its slot lies behind, it tries next to drift back
  // along the path at the slowest speed (aligned), out of the gap and into reach of a curve.
  Controls options[] = {waitingControls(i),      held ? cold.fallback : align, align,
                        like,                    hold,                   {lim.u_min, lim.K_max},
                        {lim.u_min, -lim.K_max},
                        {lim.u_min, 0.0},        {lim.u_max, 0.0},       {lim.u_max, lim.K_max},
                        {lim.u_max, -lim.K_max}, {uMid, 0.0},            {uMid, lim.K_max},
                        {uMid, -lim.K_max},      {lim.u_min, kHalf},     {lim.u_min, -kHalf},
                        {lim.u_max, kHalf},      {lim.u_max, -kHalf},    {uMid, kHalf},
                        {uMid, -kHalf},          {}};
  std::size_t count = std::size(options) - 1;
  if (cold.waited >= kTrappedSteps && proj && cold.neighbour > 0.0) {
    const double dp = hot.slot.p - (proj->s - path_.endS());  // m along the path, + ahead of the follower
    double qLo = std::numeric_limits<double>::infinity(), qHi = -qLo;
    for (const FollowerState& o : followers_) {
      const Slot& os = spec_.formations[schedule_.formation].slots[static_cast<std::size_t>(o.slot)];
      qLo = std::min(qLo, os.q);
      qHi = std::max(qHi, os.q);
    }
    if (dp < -0.5 * cold.neighbour && q > qLo && q < qHi) {
      // Second, before the motion it already drives (the rest move down one place).
      std::copy_backward(options + 1, options + count, options + count + 1);
      options[1] = {lim.u_min, align.K};
      ++count;
    }
  }
  const double uL = std::max(leaderControls_.u, 1e-9);
  const double horizon = fallbackHorizon();
  const double now = path_.endS();
  double latest = -1.0;
  int other = 0;
  std::pair<int, double> met[std::size(options)];  // whom option k meets first, and at which d
  for (std::size_t k = 0; k < count; ++k) {
    const Controls& c = options[k];
    const auto conflict = checkMotion(i, c, horizon);
    if (!conflict) {
      latest = std::numeric_limits<double>::infinity();
      cold.fallback = c;
      break;
    }
    met[k] = *conflict;
    if (conflict->second > latest) {
      latest = conflict->second;
      other = conflict->first;
      cold.fallback = c;
    }
  }
  if (std::isfinite(latest) && !acquisition_.yielding && (latest - now) / (uL * clock_.lastDt) < kYieldSteps) {
    // Every motion meets someone, and soon. Where the first vehicle an option meets is another
    // follower (static, on a curve or on a motion of its own), that one may have room to give
    // way (yieldTo): try the options in their order.
    for (std::size_t k = 0; k < count; ++k) {
      if (!yieldTo(i, options[k], met[k])) continue;
      latest = std::numeric_limits<double>::infinity();
      cold.fallback = options[k];
      break;
    }
  }
  cold.safeUntil = std::isfinite(latest) ? latest : now + horizon;
  if (std::isfinite(latest)) {
    // Every motion meets someone within the horizon: choose again well before the overlap
    // (half the time to it), and name the pair when it is too close to avoid.
    const double steps = (latest - now) / (uL * clock_.lastDt);
    cold.retryIn = std::clamp(static_cast<int>(0.5 * steps), 0, std::min(cold.retryIn, kRetrySteps));
    if (steps < 3.0) report(EventKind::kConflictUnresolved, static_cast<int>(i), other, latest);
  }
  setPhase(i, Phase::kFallback);
  cold.fallbackLeader = leaderControls_;
  // predictPose extrapolates the current controls: followers choosing after this one in the
  // same step must see the motion it has just committed to.
  followers_[i].controls = cold.fallback;
}

bool Team::yieldTo(std::size_t i, const Controls& c, std::pair<int, double> met) noexcept {
  // Follower i would drive c, which first meets follower j at leader distance met.second. j
  // (static in its slot, on a curve or on a fallback motion; not the leader, not one holding a
  // staging slot or switching) chooses a checked motion again with i's c committed, leaving its
  // slot or curve. If c then meets another follower, that one is asked too, up to kYieldChain
  // followers in all. Kept only if every one's new motion is free and c is then free of
  // everyone; else each gets back exactly what it had.
  struct Saved {
    std::size_t j;
    Phase phase;
    bool exact;
    Controls controls;
    Cold cold;
  };
  Saved saved[kYieldChain];
  int n = 0;
  const Phase iPhase = hot_[i].phase;
  const Controls iControls = followers_[i].controls;
  // predictPose extrapolates the controls of a follower without a curve: the others must see c.
  followers_[i].controls = c;
  setPhase(i, Phase::kFallback);
  const double horizon = fallbackHorizon();
  bool freed = false;
  for (std::optional<std::pair<int, double>> next = met; next && n < kYieldChain;) {
    if (next->first < 0 || static_cast<std::size_t>(next->first) == i) break;
    const std::size_t j = static_cast<std::size_t>(next->first);
    Hot& jHot = hot_[j];
    const Phase phase = jHot.phase;
    if (phase != Phase::kStatic && phase != Phase::kOnCurve && phase != Phase::kFallback && phase != Phase::kWaiting) break;
    saved[n++] = {j, phase, jHot.exact, followers_[j].controls, cold_[j]};
    if (phase != Phase::kFallback) {
      jHot.exact = false;
      cold_[j].retryIn = kRetrySteps;
      cold_[j].blocking = true;
      cold_[j].waited = 0;
      cold_[j].swapMark = 0;
      setPhase(j, Phase::kWaiting);
    }
    acquisition_.yielding = true;
    chooseFallback(j);
    acquisition_.yielding = false;
    if (checkMotion(j, cold_[j].fallback, horizon)) break;
    next = checkMotion(i, c, horizon);
    freed = !next;
  }
  if (freed) {
    for (int k = 0; k < n; ++k) report(EventKind::kYielded, static_cast<int>(saved[k].j), static_cast<double>(i), met.second);
    return true;
  }
  for (int k = n - 1; k >= 0; --k) {
    const Saved& x = saved[k];
    cold_[x.j] = x.cold;
    followers_[x.j].controls = x.controls;
    hot_[x.j].exact = x.exact;
    setPhase(x.j, x.phase);
  }
  followers_[i].controls = iControls;
  setPhase(i, iPhase);
  return false;
}

double Team::fallbackHorizon() const noexcept {
  return (4.0 * kRetrySteps * clock_.lastDt + 2.0) * std::max(leaderControls_.u, 1e-9);  // m of leader distance
}

void Team::recheckFallback(std::size_t i) noexcept {
  // A fallback is a motion in time, checked against the others' motion in leader distance d at
  // the leader's controls of that moment: its speed maps time to d, its curvature places the
  // slots ahead of the recorded path. New leader controls void that check, so check the motion
  // again (the others' committed motions are checked against it only through this one), and
  // choose a new one as soon as it meets someone within its horizon, while there is most room.
  Hot& hot = hot_[i];
  Cold& cold = cold_[i];
  if (!acquisition_.checker || hot.phase != Phase::kFallback) return;
  if (cold.fallbackLeader.u == leaderControls_.u && cold.fallbackLeader.K == leaderControls_.K) return;
  if (!checkMotion(i, cold.fallback, fallbackHorizon())) {
    cold.fallbackLeader = leaderControls_;
    return;
  }
  chooseFallback(i);
}

}  // namespace formations
