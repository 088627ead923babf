#pragma once
/// @file
/// Exact integration of the simple car (Eq. 1 of the paper) over constant controls.
#include <formations/geometry/pose.h>

namespace formations::geometry {

/// sin(x)/x, exact to machine precision near 0 (1 at x = 0).
double sinc(double x) noexcept;

/// Pose after driving an arc of curvature K (1/m) for arc length L (m) from `start`:
/// the exact solution of Eq. 1 with constant (u, K), written in the chord form
/// L·sinc(φ/2) along θ + φ/2, φ = K·L, which stays exact as K → 0 (docs/paper-notes.md, Eq. 3).
Pose2 advanceArc(const Pose2& start, double K, double L) noexcept;

/// Displacement (m) of an arc of curvature K and length s from the origin with heading 0,
/// plus a lateral offset q along the arc's left normal at its end: the follower position of
/// Eq. 3 in its singularity-free form (docs/paper-notes.md):
/// x = s·sinc φ − q·sin φ, y = s·sin(φ/2)·sinc(φ/2) + q·cos φ.
Eigen::Vector2d arcOffset(double K, double s, double q) noexcept;

}  // namespace formations::geometry
