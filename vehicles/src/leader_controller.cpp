#include <formations/control/leader_controller.h>

#include <algorithm>
#include <cassert>
#include <cmath>

namespace formations::control {

ScriptController::ScriptController(std::vector<ScriptSegment> segments)
    : segments_(std::move(segments)) {
  assert(!segments_.empty());
  double t = 0.0;
  for (const ScriptSegment& s : segments_) ends_.push_back(t += s.duration);
}

Controls ScriptController::command(const LeaderState& state, double dt) noexcept {
  // The midpoint decides, so a piece boundary that falls on a step boundary (up to rounding of
  // the accumulated time) is honoured exactly.
  const double tm = state.t + 0.5 * dt;
  if (cursor_ < ends_.size() && (cursor_ == 0 || ends_[cursor_ - 1] <= tm)) {
    while (cursor_ + 1 < ends_.size() && ends_[cursor_] <= tm) ++cursor_;
  } else {
    cursor_ = static_cast<std::size_t>(std::upper_bound(ends_.begin(), ends_.end(), tm) - ends_.begin());
    cursor_ = std::min(cursor_, ends_.size() - 1);
  }
  const ScriptSegment& s = segments_[cursor_];
  return {s.u, s.K};
}

WaypointController::WaypointController(std::vector<Eigen::Vector2d> targets, WaypointParams params)
    : targets_(std::move(targets)), params_(params) {
  assert(!targets_.empty());
}

Controls WaypointController::command(const LeaderState& state, double dt) noexcept {
  const double Kb = state.curvatureBound > 0.0 ? state.curvatureBound : 1e-3;
  const double turning = 1.0 / Kb;
  const double arrive = params_.arriveRadius > 0.0 ? params_.arriveRadius : 2.0 * turning;
  const double slow = std::max(params_.slowRadius > 0.0 ? params_.slowRadius : 6.0 * turning, arrive * 1.01);

  Eigen::Vector2d toTarget = targets_[current_] - state.pose.position();
  if (toTarget.norm() < arrive) {
    if (current_ + 1 < targets_.size()) {
      ++current_;
    } else if (params_.loop) {
      current_ = 0;
    }
    toTarget = targets_[current_] - state.pose.position();
  }
  const double dist = toTarget.norm();
  const double error = geometry::wrapAngle(std::atan2(toTarget.y(), toTarget.x()) - state.pose.theta);
  if (!started_) {
    previousError_ = error;
    started_ = true;
  }
  const double derivative = dt > 0.0 ? geometry::wrapAngle(error - previousError_) / dt : 0.0;
  previousError_ = error;
  double K = params_.kp * error + params_.ki * integral_ + params_.kd * derivative;
  // Anti-windup: integrate only while the command is not saturated.
  if (std::abs(K) < Kb) integral_ += error * dt;
  K = std::clamp(K, -Kb, Kb);

  // High speed far away, slowing down on approach (paper Section IV).
  const double lo = state.speedMin, hi = state.speedMax > lo ? state.speedMax : lo;
  const double w = std::clamp((dist - arrive) / (slow - arrive), 0.0, 1.0);
  return {lo + (hi - lo) * w, K};
}

}  // namespace formations::control
