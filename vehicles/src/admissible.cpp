#include <formations/control/admissible.h>

#include <algorithm>
#include <cmath>

namespace formations::control {

bool AdmissibleLeaderSet::boundHolds(const VehicleLimits& leader,
                                     const std::vector<AdmissibleMember>& followers,
                                     double Kc) noexcept {
  if (Kc > leader.K_max) return false;
  SpeedInterval speeds{leader.u_min, leader.u_max};
  for (const AdmissibleMember& m : followers) {
    const double aq = std::abs(m.q);
    const double nLo = 1.0 - aq * Kc, nHi = 1.0 + aq * Kc;
    if (!(nLo > 0.0)) return false;
    // |K/(1 − qK)| is largest on the side that turns towards the follower.
    if (Kc > m.limits.K_max * nLo) return false;
    speeds.restrictBy(m.limits, nLo, nHi);
  }
  return !speeds.empty();
}

AdmissibleLeaderSet::AdmissibleLeaderSet(const VehicleLimits& leader,
                                         const std::vector<AdmissibleMember>& followers) {
  straight_ = {leader.u_min, leader.u_max};
  for (const AdmissibleMember& m : followers) straight_.restrictBy(m.limits, 1.0, 1.0);
  feasible_ = !straight_.empty() && boundHolds(leader, followers, 0.0);
  if (!feasible_) return;
  // The condition is monotone in Kc (every constraint only tightens as Kc grows): bisect.
  double lo = 0.0, hi = leader.K_max;
  if (boundHolds(leader, followers, hi)) {
    lo = hi;
  } else {
    for (int i = 0; i < 200 && hi - lo > 1e-15 * hi; ++i) {
      const double mid = 0.5 * (lo + hi);
      (boundHolds(leader, followers, mid) ? lo : hi) = mid;
    }
  }
  curvatureBound_ = lo;
  limitBound_ = lo;
}

}  // namespace formations::control
