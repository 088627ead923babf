#pragma once
/// @file
/// Control limits of a simple car (Eq. 2 of the paper).
#include <cmath>

namespace formations::control {

/// Constant controls of a simple car over a piece of motion.
struct Controls {
  double u = 0.0;  ///< speed, m/s
  double K = 0.0;  ///< curvature, 1/m (positive turns left)
};

/// The limits of Eq. 2: |K| <= K_max, 0 < u_min <= u <= u_max.
struct VehicleLimits {
  double u_min = 1.0;   ///< m/s, > 0
  double u_max = 2.0;   ///< m/s, > u_min
  double K_max = 0.1;   ///< 1/m, > 0

  /// Whether `c` lies inside the limits, allowing a relative slack `rel` for rounding.
  bool admits(const Controls& c, double rel = 1e-9) const noexcept {
    return c.u >= u_min * (1.0 - rel) && c.u <= u_max * (1.0 + rel) &&
           (c.K <= K_max * (1.0 + rel)) && (c.K >= -K_max * (1.0 + rel));
  }
};

/// `c` moved into `limits` exactly: u into [u_min, u_max], K into [−K_max, K_max]. A NaN
/// component becomes the nearest admissible value to 0 (u_min, K = 0), so the result always
/// satisfies limits.admits(result, 0).
inline Controls clampToLimits(const VehicleLimits& limits, const Controls& c) noexcept {
  Controls r;
  r.u = c.u >= limits.u_min ? (c.u <= limits.u_max ? c.u : limits.u_max) : limits.u_min;
  r.K = c.K >= -limits.K_max ? (c.K <= limits.K_max ? c.K : limits.K_max) : (c.K < 0.0 ? -limits.K_max : 0.0);
  return r;
}

}  // namespace formations::control
