#pragma once
/// @file
/// Dynamic formations: switching p and q together (Eqs. 5–11 of the paper, with the
/// corrections of docs/paper-notes.md).
#include <formations/control/limits.h>

#include <cstdint>
#include <optional>

namespace formations::control {

/// Curvilinear coordinates and their derivatives with respect to the leader's arc length d.
struct CurvilinearJet {
  /// p, m, along the leader's path; dp = dp/dd (1) and ddp = d²p/dd² (1/m) follow.
  double p = 0.0, dp = 0.0, ddp = 0.0;  ///< m, 1, 1/m
  /// q, m, along the left normal; dq = dq/dd (1) and ddq = d²q/dd² (1/m) follow.
  double q = 0.0, dq = 0.0, ddq = 0.0;  ///< m, 1, 1/m
  /** @var dp
      dp/dd, the rate of p per metre of leader distance, dimensionless. */
  /** @var dq
      dq/dd, the rate of q per metre of leader distance, dimensionless. */
};

/// A transition of one follower from (p0, q0) to (p1, q1) while the leader travels from d0 to
/// d0 + Δd. q follows the cubic smoothstep of Eq. 10; p either the same cubic or the linear
/// profile of Eq. 11 (corrected in docs/paper-notes.md: p0 + (p1 − p0)·τ). Constant outside [d0, d0 + Δd].
struct SwitchProfile {
  /// Start slot p0, m along the leader's path (q0, m along its left normal, follows).
  double p0 = 0.0, q0 = 0.0;  ///< start slot, m
  /// End slot p1, m along the leader's path (q1, m along its left normal, follows).
  double p1 = 0.0, q1 = 0.0;  ///< end slot, m
  double d0 = 0.0;            ///< leader distance at the start, m
  double length = 1.0;        ///< Δd, m (> 0)
  bool cubicP = true;         ///< p cubic (true) or linear (false)

  /// p, q and their d-derivatives at leader distance d (m). Second derivatives are one-sided
  /// (right-continuous) at the ends, where they jump.
  CurvilinearJet at(double d) const noexcept;
};

/// Eqs. 5, 6 and the corrected Eq. 8 (docs/paper-notes.md): the follower's controls for leader speed u_L
/// (m/s) and the leader's curvature K_L (1/m) at the projection point, held constant there:
///   N = 1 − q·K_L, Q = sqrt(q'² + (1+p')²·N²), u = u_L·Q,
///   K = (1+p')/Q·(K_L + (K_L·q'² + N·q'')/Q²) − N·p''·q'/Q³.
/// std::nullopt when N <= 0, 1 + p' <= 0 or Q = 0 (no forward motion tracks the profile), or
/// when u or K is not finite (a profile too short for double precision).
std::optional<Controls> dynamicControls(double uL, double KL, const CurvilinearJet& j) noexcept;

/// The factor Q of Eq. 6 (follower speed over leader speed) for K_L and the jet j.
double speedFactor(double KL, const CurvilinearJet& j) noexcept;

}  // namespace formations::control
