#pragma once
/// @file
/// Leader controllers: where the reference agent's (u_L, K_L) come from.
#include <formations/control/limits.h>
#include <formations/geometry/pose.h>

#include <functional>
#include <vector>

namespace formations::control {

/// What a leader controller sees each step.
struct LeaderState {
  geometry::Pose2 pose;      ///< leader pose, world frame
  double d = 0.0;            ///< leader arc length, m
  double t = 0.0;            ///< simulated time at the step's start, s
  Controls last;             ///< controls applied over the previous step
  double curvatureBound = 0; ///< |K_L| the team admits now, 1/m (controllers may use it for anti-windup)
  double speedMin = 0;       ///< leader speed range the team admits on a straight line, m/s
  double speedMax = 0;       ///< m/s
};

/// A source of leader controls, asked once per fixed step. The team clamps what it returns
/// into the admissible set, so a controller may ask for anything finite.
class LeaderController {
 public:
  virtual ~LeaderController() = default;
  /// The requested controls for the step [t, t + dt] (dt in s).
  virtual Controls command(const LeaderState& state, double dt) noexcept = 0;
};

/// One piece of a script: hold (u, K) for `duration` seconds.
struct ScriptSegment {
  double duration = 0.0;  ///< s, > 0
  double u = 0.0;         ///< m/s
  double K = 0.0;         ///< 1/m
};

/// Piecewise-constant controls `[duration, u, K]`; after the last piece its controls are held.
/// A step takes the controls of the piece that contains the step's midpoint.
class ScriptController final : public LeaderController {
 public:
  /// `segments` must not be empty.
  explicit ScriptController(std::vector<ScriptSegment> segments);
  Controls command(const LeaderState& state, double dt) noexcept override;

 private:
  std::vector<ScriptSegment> segments_;
  std::vector<double> ends_;  // cumulative end times, s
  std::size_t cursor_ = 0;
};

/// Gains and radii of the paper's waypoint controller (Section IV).
struct WaypointParams {
  double kp = 0.02;               ///< curvature per radian of heading error, 1/(m·rad)
  double ki = 0.0;                ///< 1/(m·rad·s)
  double kd = 0.002;              ///< s/(m·rad); above about 1/u the derivative term oscillates step to step
  double arriveRadius = 0.0;      ///< m; a target is reached within it (0: 2 turning radii)
  double slowRadius = 0.0;        ///< m; full speed beyond it (0: 6 turning radii)
  bool loop = false;              ///< cycle through the targets instead of circling the last
};

/// The paper's PID waypoint controller (Section IV): steers to reduce the heading error to the
/// current target, drives fast far from it and slows near it; at the last target it circles it
/// (or loops back to the first target).
class WaypointController final : public LeaderController {
 public:
  /// `targets` (world, m) must not be empty.
  WaypointController(std::vector<Eigen::Vector2d> targets, WaypointParams params = {});
  Controls command(const LeaderState& state, double dt) noexcept override;
  /// Index of the target being steered to.
  std::size_t currentTarget() const noexcept { return current_; }

 private:
  std::vector<Eigen::Vector2d> targets_;
  WaypointParams params_;
  std::size_t current_ = 0;
  double integral_ = 0.0;
  double previousError_ = 0.0;
  bool started_ = false;
};

/// Leader controls from a user function, called once per step.
class CallbackController final : public LeaderController {
 public:
  /// Returns the leader's controls (u in m/s, K in 1/m) for its state (world frame) and the step dt, s.
  using Function = std::function<Controls(const LeaderState&, double dt)>;
  /// `fn` must be callable; it should not throw (an exception ends the program).
  explicit CallbackController(Function fn) : fn_(std::move(fn)) {}
  Controls command(const LeaderState& state, double dt) noexcept override { return fn_(state, dt); }

 private:
  Function fn_;
};

}  // namespace formations::control
