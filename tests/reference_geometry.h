#pragma once
// Independent reference geometry for tests: written without the library's formulas (centre-of-
// turning form of the arc, RK4 of Eq. 1, series for tiny curvature), so that tests compare the
// library against a second method rather than against itself.
#include <cmath>
#include <cstddef>
#include <vector>

namespace formations::testing {

struct RefPose {
  double x = 0, y = 0, th = 0;
};

// Exact arc by the centre of turning (x0 − sinθ0/K, y0 + cosθ0/K); straight line for K = 0.
// For |K·L| < 1e-6 it uses a 4-term Taylor series of the motion instead (the centre form
// cancels there).
inline RefPose refArc(const RefPose& p, double K, double L) {
  const double phi = K * L;
  RefPose r;
  r.th = p.th + phi;
  if (std::abs(phi) < 1e-6) {
    // x(L) = ∫ cos(θ0 + K s) ds, Taylor in K.
    const double c = std::cos(p.th), s = std::sin(p.th);
    const double L2 = L * L, L3 = L2 * L, L4 = L3 * L;
    const double K2 = K * K, K3 = K2 * K;
    r.x = p.x + c * L - s * K * L2 / 2 - c * K2 * L3 / 6 + s * K3 * L4 / 24;
    r.y = p.y + s * L + c * K * L2 / 2 - s * K2 * L3 / 6 - c * K3 * L4 / 24;
    return r;
  }
  const double cx = p.x - std::sin(p.th) / K, cy = p.y + std::cos(p.th) / K;
  r.x = cx + std::sin(r.th) / K;
  r.y = cy - std::cos(r.th) / K;
  return r;
}

// RK4 integration of Eq. 1 with constant (u, K) over time T in n steps.
inline RefPose rk4(const RefPose& p, double u, double K, double T, int n) {
  RefPose s = p;
  const double h = T / n;
  auto f = [&](const RefPose& a) { return RefPose{u * std::cos(a.th), u * std::sin(a.th), u * K}; };
  for (int i = 0; i < n; ++i) {
    const RefPose k1 = f(s);
    const RefPose k2 = f({s.x + h / 2 * k1.x, s.y + h / 2 * k1.y, s.th + h / 2 * k1.th});
    const RefPose k3 = f({s.x + h / 2 * k2.x, s.y + h / 2 * k2.y, s.th + h / 2 * k2.th});
    const RefPose k4 = f({s.x + h * k3.x, s.y + h * k3.y, s.th + h * k3.th});
    s.x += h / 6 * (k1.x + 2 * k2.x + 2 * k3.x + k4.x);
    s.y += h / 6 * (k1.y + 2 * k2.y + 2 * k3.y + k4.y);
    s.th += h / 6 * (k1.th + 2 * k2.th + 2 * k3.th + k4.th);
  }
  return s;
}

// A leader path rebuilt from recorded (K, L) pieces, straight before its start.
class RefPath {
 public:
  RefPath(const RefPose& start, double s0) { starts_.push_back(start); s0_.push_back(s0); }
  void append(double K, double L) {
    Ks_.push_back(K);
    Ls_.push_back(L);
    starts_.push_back(refArc(starts_.back(), K, L));
    s0_.push_back(s0_.back() + L);
  }
  RefPose poseAt(double s) const {
    if (s <= s0_.front()) return refArc(starts_.front(), 0.0, s - s0_.front());
    std::size_t lo = 0, hi = Ks_.size();  // segment j covers [s0_[j], s0_[j+1])
    while (hi - lo > 1) {
      const std::size_t mid = (lo + hi) / 2;
      (s0_[mid] <= s ? lo : hi) = mid;
    }
    if (Ks_.empty()) return refArc(starts_.front(), 0.0, s - s0_.front());
    return refArc(starts_[lo], Ks_[lo], s - s0_[lo]);
  }
  // γ(s) + q·n(s)
  void pointAt(double s, double q, double& x, double& y) const {
    const RefPose p = poseAt(s);
    x = p.x - q * std::sin(p.th);
    y = p.y + q * std::cos(p.th);
  }

 private:
  std::vector<RefPose> starts_;
  std::vector<double> s0_, Ks_, Ls_;
};

inline double wrap(double a) {
  const double pi = 3.14159265358979323846;
  while (a > pi) a -= 2 * pi;
  while (a <= -pi) a += 2 * pi;
  return a;
}

}  // namespace formations::testing
