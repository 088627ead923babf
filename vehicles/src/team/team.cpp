// Team's facade: step() as the pipeline of its stages, the thread setting, requests from
// outside (switches, disturbances) and the predictions a plan checker reads.
#include "team/spec_check.h"

#include <thread>

namespace formations {

const char* toString(FollowerMode mode) noexcept {
  switch (mode) {
    case FollowerMode::kStatic: return "static";
    case FollowerMode::kSwitching: return "switching";
    case FollowerMode::kAcquiring: return "acquiring";
  }
  return "unknown";
}

void Team::setThreads(int threads) {
  detail::checkThreads(threads);
  spec_.threads = threads;
  if (threads == 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // Threads only where a step has enough followers to share out.
  const std::size_t n = followers_.size();
  if (threads <= 1 || n < std::max<std::size_t>(spec_.parallelMinFollowers, 2)) threads = 1;
  if (threads != advance_.pool.threads()) advance_.pool = detail::WorkerPool(threads);
  const std::size_t chunks = std::min(n, kChunksPerThread * static_cast<std::size_t>(advance_.pool.threads()));
  log_.chunks.resize(advance_.pool.threads() > 1 ? chunks : 0);
  for (ChunkEvents& ce : log_.chunks) ce.events.reserve(256);  // grows (to kEventCapacity at most) only in steps with many events
}

void Team::requestSwitch(const ScheduleEntry& entry) {
  int f = -1;
  for (std::size_t k = 0; k < spec_.formations.size(); ++k)
    if (spec_.formations[k].name == entry.formation) f = static_cast<int>(k);
  if (f < 0) throw ConfigError("formation", "unknown formation '" + entry.formation + "'");
  if (!finite(entry.at)) throw ConfigError("at", "must be a finite leader distance, m");
  if (!finite(entry.over) || !(entry.over >= kMinSwitchLength) || entry.over > 1e9)
    throw ConfigError("over", "must be a finite distance in [" + num(kMinSwitchLength) + ", 1e9], m; got " + num(entry.over));
  // Only formations known at construction are covered by the admissible set, so the request
  // names one of them; it queues behind every switch already pending.
  schedule_.pending.push_back({entry, f, false});
}

geometry::Pose2 Team::slotPose(double s, double q) const noexcept {
  // Behind the leader the recorded path; ahead of it the arc of the leader's current controls.
  geometry::Pose2 base = s <= path_.endS() ? path_.poseAt(s)
                                           : geometry::advanceArc(path_.endPose(), leaderControls_.K, s - path_.endS());
  const Eigen::Vector2d x = base.position() + q * base.normal();
  return {x.x(), x.y(), base.theta};
}

std::pair<double, double> Team::slotError(std::size_t i) const noexcept {
  const FollowerState& f = followers_[i];
  const double s = path_.endS() + f.reference.p;
  const Eigen::Vector2d x = path_.pointAt(s, f.reference.q);
  return {(f.pose.position() - x).norm(), geometry::wrapAngle(f.pose.theta - path_.poseAt(s).theta)};
}

void Team::setPhase(std::size_t i, Phase phase, bool stamp) noexcept {
  hot_[i].phase = phase;
  followers_[i].mode = phase == Phase::kStatic      ? FollowerMode::kStatic
                       : phase == Phase::kSwitching ? FollowerMode::kSwitching
                                                    : FollowerMode::kAcquiring;
  if (stamp) touch(i);
}

const control::AcquisitionPlan* Team::acquisition(std::size_t i) const noexcept {
  return hot_[i].phase == Phase::kOnCurve ? &cold_[i].plan : nullptr;
}

geometry::Pose2 Team::predictPose(int v, double d) const noexcept {
  const double now = path_.endS();
  if (v < 0) return geometry::advanceArc(path_.endPose(), leaderControls_.K, d - now);
  const std::size_t i = static_cast<std::size_t>(v);
  const Hot& hot = hot_[i];
  const Cold& cold = cold_[i];
  const FollowerState& f = followers_[i];
  if (hot.acquiring()) {
    if (hot.phase == Phase::kOnCurve) {
      if (d <= cold.plan.d0 + cold.plan.length) return cold.plan.poseAt(d);
      return slotPose(d + cold.plan.p, cold.plan.q);  // its slot, or the staging slot it then holds
    }
    if (hot.phase == Phase::kStaged) return slotPose(d + cold.stage.p, cold.stage.q);
    const double uL = std::max(leaderControls_.u, 1e-9);
    return geometry::advanceArc(f.pose, f.controls.K, f.controls.u * (d - now) / uL);
  }
  if (hot.phase == Phase::kSwitching) {
    const control::CurvilinearJet jet = profileOf(cold.sw.d0, cold.sw.d1, cold.sw.from, cold.sw.to, cold.sw.profile).at(d);
    geometry::Pose2 pose = slotPose(d + jet.p, jet.q);
    // Its own heading: dX/dd = (1 + p')·N·t + q'·n (Eq. 6), N = 1 − q·K at the projection point.
    const double s = d + jet.p;
    const double K = s <= now ? path_.curvatureAt(s) : leaderControls_.K;
    pose.theta += std::atan2(jet.dq, (1.0 + jet.dp) * (1.0 - jet.q * K));
    return pose;
  }
  return slotPose(d + hot.slot.p, hot.slot.q);
}

std::pair<double, double> Team::slotHeldFrom(int v) const noexcept {
  const double now = path_.endS();
  if (v < 0) return {now, 0.0};
  const Hot& hot = hot_[static_cast<std::size_t>(v)];
  const Cold& cold = cold_[static_cast<std::size_t>(v)];
  switch (hot.phase) {
    case Phase::kStatic: return {now, hot.slot.p};
    case Phase::kStaged: return {now, cold.stage.p};
    case Phase::kOnCurve: return {cold.plan.d0 + cold.plan.length, cold.plan.p};
    default: return {std::numeric_limits<double>::infinity(), 0.0};
  }
}

void Team::disturb(std::size_t i, double dx, double dy, double dtheta) noexcept {
  if (i >= followers_.size() || !finite(dx) || !finite(dy) || !finite(dtheta)) return;
  followers_[i].pose.x += dx;
  followers_[i].pose.y += dy;
  followers_[i].pose.theta += dtheta;
  Hot& hot = hot_[i];
  Cold& cold = cold_[i];
  hot.exact = false;
  advance_.allExact = false;
  if (hot.acquiring()) {
    // A curve or a held staging slot starts from where the follower was: plan again from here.
    setPhase(i, Phase::kWaiting);
    cold.retryIn = 0;
  }
  touch(i);
  report(EventKind::kDisturbed, static_cast<int>(i), dx, dy);
}

void Team::step(double dt) noexcept {
  if (!(dt > 0.0) || !finite(dt)) {
    report(EventKind::kInvalidStep, -1, dt, 0.0);  // nothing sensible to do: nothing moves
    return;
  }
  ++clock_.step;
  // Time as base + count·dt while dt stays fixed (as Bullet's fixed substeps are), so it does
  // not drift by a rounding per step.
  if (dt != clock_.lastDt) {
    clock_.tBase = clock_.t;
    clock_.stepBase = clock_.step - 1;
    clock_.lastDt = dt;
  }
  const double t0 = clock_.t;
  clock_.t = clock_.tBase + static_cast<double>(clock_.step - clock_.stepBase) * dt;
  acquisition_.stepChecks = 0;
  acquisition_.stepWork = 0;
  updateSchedule(dt);  // checks a switch that starts
  newGeneration();  // the switch schedule and the last advance changed predictions
  updateAcquisitions();

  control::LeaderState st;
  st.pose = path_.endPose();
  st.d = path_.endS();
  st.t = t0;
  st.last = leaderControls_;
  st.curvatureBound = bounds_.admissible.curvatureBound();
  st.speedMin = bounds_.admissible.straightSpeeds().lo;
  st.speedMax = bounds_.admissible.straightSpeeds().hi;
  Controls req = spec_.controller->command(st, dt);
  if (!finite(req.u) || !finite(req.K)) {
    report(EventKind::kLeaderCommandInvalid, -1, req.u, req.K);
    req = leaderControls_;
  }
  req = divertLeader(req);
  const Controls c = clampLeader(req, dt);
  leaderControls_ = c;
  newGeneration();  // predictions extrapolate the leader's controls
  for (std::size_t i : acquisition_.order) {
    Cold& cold = cold_[i];
    if (!cold.speedMismatch) continue;
    // Replan for the leader speed just chosen; failing that, leave the curve and wait.
    if (tryPlan(i, true) != PlanResult::kPlanned) {
      setPhase(i, Phase::kWaiting);
      cold.retryIn = kRetrySteps;
      chooseFallback(i);
    }
    cold.speedMismatch = false;
  }
  for (std::size_t i : acquisition_.order) recheckFallback(i);
  const double dBegin = path_.endS(), L = c.u * dt;
  path_.append(c.K, L, c.u);
  if (c.K != governor_.runK) {
    governor_.runK = c.K;
    governor_.runStart = dBegin;
  }
  advanceAll(dBegin, L, c.u, dt);

  if (schedule_.running && path_.endS() >= schedule_.end) {
    schedule_.running = false;
    schedule_.formation = schedule_.target;
    report(EventKind::kSwitchEnded, -1, path_.endS(), 0.0);
  }
  path_.trimBefore(path_.endS() + bounds_.minP - spec_.historyMargin);
  newGeneration();  // everything moved
}

}  // namespace formations
