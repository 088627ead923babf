#pragma once
/// @file
/// The leader controls for which every follower's controls stay inside its limits.
#include <formations/control/limits.h>

#include <vector>

namespace formations::control {

/// One follower as the admissible set sees it: its lateral offset and its limits.
struct AdmissibleMember {
  double q = 0.0;        ///< curvilinear offset, m
  VehicleLimits limits;  ///< the follower's own limits (Eq. 2)
};

/// Speed interval of the leader, m/s; empty when lo > hi.
struct SpeedInterval {
  double lo = 0.0;  ///< m/s
  double hi = 0.0;  ///< m/s
  /// True when no leader speed is admissible (lo > hi, or either is NaN).
  bool empty() const noexcept { return !(lo <= hi); }
  /// Narrows the interval so that u·N stays in [limits.u_min, limits.u_max] for every speed
  /// ratio N in [nLo, nHi] (both > 0).
  void restrictBy(const VehicleLimits& limits, double nLo, double nHi) noexcept {
    if (limits.u_min / nLo > lo) lo = limits.u_min / nLo;
    if (limits.u_max / nHi < hi) hi = limits.u_max / nHi;
  }
};

/// The leader's admissible controls for a static formation (docs/paper-notes.md, "The
/// leader's admissible controls", after the authors' MIG 2010 limits, made to hold for every mix
/// of past curvatures).
///
/// curvatureBound() is the largest Kc such that whenever every curvature under every follower's
/// projection point lies in [−Kc, Kc]: N = 1 − q·K > 0, |K/N| <= K_max for each follower, and a
/// common leader speed exists with u_min <= u_L·N <= u_max for all followers at once, whatever
/// curvature each of them is over. The leader's own limits count as a member with q = 0.
class AdmissibleLeaderSet {
 public:
  /// Builds the set for a leader with `leader` limits and the given followers.
  AdmissibleLeaderSet(const VehicleLimits& leader, const std::vector<AdmissibleMember>& followers);
  AdmissibleLeaderSet() = default;

  /// False when no leader speed keeps every follower within limits even on a straight line.
  bool feasible() const noexcept { return feasible_; }
  /// Kc above, 1/m (0 when infeasible).
  double curvatureBound() const noexcept { return curvatureBound_; }
  /// The curvature bound from the limits alone, 1/m (before narrowCurvature()).
  double limitCurvatureBound() const noexcept { return limitBound_; }
  /// Narrows curvatureBound() to `Kc` (1/m) when that is smaller: a bound from outside the
  /// limits, such as the formation's clearance (control::clearanceBound).
  void narrowCurvature(double Kc) noexcept {
    if (Kc < curvatureBound_) curvatureBound_ = Kc > 0.0 ? Kc : 0.0;
  }
  /// Leader speeds (m/s) that suit every member on a straight line (K = 0).
  SpeedInterval straightSpeeds() const noexcept { return straight_; }

  /// Whether a curvature bound Kc (1/m) satisfies the guarantee above for these members.
  static bool boundHolds(const VehicleLimits& leader, const std::vector<AdmissibleMember>& followers,
                         double Kc) noexcept;

 private:
  bool feasible_ = false;
  double curvatureBound_ = 0.0;
  double limitBound_ = 0.0;
  SpeedInterval straight_;
};

}  // namespace formations::control
