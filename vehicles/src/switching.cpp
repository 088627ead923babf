#include <formations/control/switching.h>

#include <cmath>

namespace formations::control {

CurvilinearJet SwitchProfile::at(double d) const noexcept {
  CurvilinearJet j;
  const double tau = (d - d0) / length;
  if (tau < 0.0) {
    j.p = p0;
    j.q = q0;
    return j;
  }
  if (tau >= 1.0) {
    j.p = p1;
    j.q = q1;
    return j;
  }
  const double s = tau * tau * (3.0 - 2.0 * tau);      // Eq. 10
  const double ds = 6.0 * tau * (1.0 - tau) / length;
  const double dds = 6.0 * (1.0 - 2.0 * tau) / (length * length);
  const double dq = q1 - q0, dp = p1 - p0;
  j.q = q0 + dq * s;
  j.dq = dq * ds;
  j.ddq = dq * dds;
  if (cubicP) {
    j.p = p0 + dp * s;
    j.dp = dp * ds;
    j.ddp = dp * dds;
  } else {  // Eq. 11 with the offset p0 the printed equation drops
    j.p = p0 + dp * tau;
    j.dp = dp / length;
  }
  return j;
}

double speedFactor(double KL, const CurvilinearJet& j) noexcept {
  const double N = 1.0 - j.q * KL;
  const double a = (1.0 + j.dp) * N;
  return std::sqrt(j.dq * j.dq + a * a);
}

std::optional<Controls> dynamicControls(double uL, double KL, const CurvilinearJet& j) noexcept {
  const double N = 1.0 - j.q * KL;
  const double onePlusDp = 1.0 + j.dp;
  if (!(N > 0.0) || !(onePlusDp > 0.0)) return std::nullopt;
  const double Q = speedFactor(KL, j);
  if (!(Q > 0.0)) return std::nullopt;
  const double Q2 = Q * Q;
  const double K = onePlusDp / Q * (KL + (KL * j.dq * j.dq + N * j.ddq) / Q2) -
                   N * j.ddp * j.dq / (Q2 * Q);
  // A profile far too short for double precision (Δd² underflows) gives inf·0: no controls.
  if (!std::isfinite(K) || !std::isfinite(uL * Q)) return std::nullopt;
  return Controls{uL * Q, K};
}

}  // namespace formations::control
