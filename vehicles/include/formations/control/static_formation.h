#pragma once
/// @file
/// The static formation control law (Eq. 9 of the paper).
#include <formations/control/limits.h>

#include <optional>

namespace formations::control {

/// N = 1 − q·K_L: the follower's speed ratio in a static formation (Eq. 6 with constant p, q).
inline double speedRatio(double q, double KL) noexcept { return 1.0 - q * KL; }

/// Eq. 9 of the paper: the controls that keep a follower at constant curvilinear offset q (m)
/// while the leader's projection point moves at u_L (m/s) on curvature K_L (1/m):
/// u = u_L·N, K = K_L/N. std::nullopt when N <= 0 (the follower is at or beyond the leader's
/// centre of turning and no forward motion keeps it in place).
inline std::optional<Controls> staticControls(double uL, double KL, double q) noexcept {
  const double N = speedRatio(q, KL);
  if (!(N > 0.0)) return std::nullopt;
  return Controls{uL * N, KL / N};
}

}  // namespace formations::control
