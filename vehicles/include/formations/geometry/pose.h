#pragma once
/// @file
/// Planar poses of simple cars.
#include <Eigen/Core>
#include <cmath>

namespace formations::geometry {

/// Planar pose in the world frame: position (m) and heading (rad, counter-clockwise from +x).
struct Pose2 {
  double x = 0.0;      ///< m, world frame
  double y = 0.0;      ///< m, world frame
  double theta = 0.0;  ///< rad, world frame, not wrapped

  /// Position as a vector, m, world frame.
  Eigen::Vector2d position() const { return {x, y}; }
  /// Unit heading vector (cos θ, sin θ), world frame.
  Eigen::Vector2d tangent() const { return {std::cos(theta), std::sin(theta)}; }
  /// Unit left normal (−sin θ, cos θ), world frame (docs/paper-notes.md, Conventions).
  Eigen::Vector2d normal() const { return {-std::sin(theta), std::cos(theta)}; }
};

/// π, to double precision.
inline constexpr double kPi = 3.14159265358979323846;

/// Wraps an angle (rad) into (−π, π].
inline double wrapAngle(double a) noexcept {
  a = std::remainder(a, 2.0 * kPi);  // in [−π, π]
  return a <= -kPi ? a + 2.0 * kPi : a;
}

}  // namespace formations::geometry
