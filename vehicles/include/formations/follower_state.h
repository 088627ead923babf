#pragma once
/// @file
/// A follower's mode and its state after a step.
#include <formations/control/limits.h>
#include <formations/geometry/pose.h>
#include <formations/team_spec.h>

#include <cstdint>
#include <limits>

namespace formations {

/// A follower's mode.
enum class FollowerMode : std::uint8_t { kStatic, kSwitching, kAcquiring };
/// Name of a mode as written in telemetry (`static`, `switching`, `acquiring`).
const char* toString(FollowerMode mode) noexcept;

/// A follower's state after a step.
struct FollowerState {
  geometry::Pose2 pose;       ///< world frame
  control::Controls controls; ///< controls at the end of the last step
  /// Static formation (Eq. 4), switching (Eqs. 5–11) or acquiring (Eqs. 12–14) during the last step.
  FollowerMode mode = FollowerMode::kStatic;
  Slot reference;             ///< reference (p, q) at the current leader distance, m
  int type = 0;               ///< index into the team's vehicle types
  int slot = 0;               ///< index of the slot it holds in every formation (its own index unless slots were assigned)
  /// cos and sin of pose.theta, valid only while headingOf == pose.theta (bit for bit): where a
  /// step already has them (followers sharing a row), so that writing body transforms needs no
  /// sincos of its own. NaN (never valid) elsewhere.
  double headingOf = std::numeric_limits<double>::quiet_NaN();
  double cosTheta = 1.0;      ///< cos(headingOf)
  double sinTheta = 0.0;      ///< sin(headingOf)
};

}  // namespace formations
