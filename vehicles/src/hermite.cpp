#include <formations/control/hermite.h>
#include <formations/geometry/arc.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace formations::control {

Eigen::Vector2d HermiteCurve::point(double t) const noexcept {
  const double t2 = t * t, t3 = t2 * t;
  return (2 * t3 - 3 * t2 + 1) * P1 + (-2 * t3 + 3 * t2) * P4 + (t3 - 2 * t2 + t) * T1 + (t3 - t2) * T4;
}

Eigen::Vector2d HermiteCurve::tangent(double t) const noexcept {
  const double t2 = t * t;
  return (6 * t2 - 6 * t) * P1 + (-6 * t2 + 6 * t) * P4 + (3 * t2 - 4 * t + 1) * T1 + (3 * t2 - 2 * t) * T4;
}

Eigen::Vector2d HermiteCurve::second(double t) const noexcept {
  return (12 * t - 6) * P1 + (-12 * t + 6) * P4 + (6 * t - 4) * T1 + (6 * t - 2) * T4;
}

std::optional<Controls> hermiteControls(double uL, const HermiteCurve& c, double length, double tau) noexcept {
  const Eigen::Vector2d d1 = c.tangent(tau) / length;          // H'(τ)
  const Eigen::Vector2d d2 = c.second(tau) / length;           // H''(τ)
  const double m = d1.norm();                                  // M of Eq. 13
  if (!(m > 0.0)) return std::nullopt;
  const double cross = d1.x() * d2.y() - d1.y() * d2.x();
  return Controls{uL * m, cross / (length * m * m * m)};       // Eqs. 13, 14
}

geometry::Pose2 AcquisitionPlan::poseAt(double d) const noexcept {
  const double tau = std::clamp((d - d0) / length, 0.0, 1.0);
  const Eigen::Vector2d x = curve.point(tau), t = curve.tangent(tau);
  return {x.x(), x.y(), std::atan2(t.y(), t.x())};
}

geometry::Pose2 predictedSlot(const geometry::LeaderPath& path, double KL, double length, double p, double q,
                              double* N1) noexcept {
  // Target slot at d + Δd: on the recorded path if it is behind the leader now, else on the
  // leader's predicted arc of its current curvature.
  const double d0 = path.endS();
  const double ahead = length + p;
  geometry::Pose2 base;
  double K1;
  if (ahead <= 0.0) {
    base = path.poseAt(d0 + ahead);
    K1 = path.curvatureAt(d0 + ahead);
  } else {
    base = geometry::advanceArc(path.endPose(), KL, ahead);
    K1 = KL;
  }
  if (N1) *N1 = 1.0 - q * K1;
  const Eigen::Vector2d x = base.position() + q * base.normal();
  return {x.x(), x.y(), base.theta};
}

namespace {

struct Candidate {
  AcquisitionPlan plan;
  bool ok = false;
};

// The curve of Δd = `length` into the request's slot, checked at τ = k/samples (k = 0..samples).
// `failTau`: the τ where the last check failed, tried first (curves of nearby Δd mostly fail at
// the same τ), and updated on a failure; the result does not depend on it.
Candidate evaluate(const geometry::LeaderPath& path, const AcquisitionRequest& r, double length, int samples,
                   double& failTau) {
  Candidate c;
  AcquisitionPlan& plan = c.plan;
  const double d0 = path.endS();
  plan.d0 = d0;
  plan.length = length;
  plan.KL = r.KL;
  plan.r1Scale = r.r1Scale;
  plan.r4Scale = r.r4Scale;
  plan.p = r.p;
  plan.q = r.q;
  double N1 = 0.0;
  const geometry::Pose2 slot = predictedSlot(path, r.KL, length, r.p, r.q, &N1);
  if (!(N1 > 0.0)) return c;
  plan.curve.P1 = r.follower.position();
  plan.curve.P4 = slot.position();
  plan.curve.T1 = length * r.r1Scale * (r.followerSpeed / r.uL) * r.follower.tangent();
  plan.curve.T4 = length * r.r4Scale * N1 * slot.tangent();

  const double kLim = r.limits.K_max * (1.0 - kAcquisitionMargin);
  double hMin = std::numeric_limits<double>::infinity(), hMax = 0.0;
  auto admits = [&](int k) {
    const double tau = static_cast<double>(k) / samples;
    const auto u = hermiteControls(1.0, plan.curve, length, tau);
    if (!u || std::abs(u->K) > kLim) {
      failTau = tau;
      return false;
    }
    hMin = std::min(hMin, u->u);
    hMax = std::max(hMax, u->u);
    return true;
  };
  const int first = std::clamp(static_cast<int>(std::lround(failTau * samples)), 0, samples);
  if (!admits(first)) return c;
  for (int k = 0; k <= samples; ++k)
    if (k != first && !admits(k)) return c;
  plan.hMin = hMin;
  plan.hMax = hMax;
  // The current leader speed must keep the follower inside its speed limits all along.
  const double lo = r.limits.u_min * (1.0 + kAcquisitionMargin) / hMin;
  const double hi = r.limits.u_max * (1.0 - kAcquisitionMargin) / hMax;
  c.ok = lo <= r.uL && r.uL <= hi;
  return c;
}

}  // namespace

std::optional<AcquisitionPlan> planAcquisition(const geometry::LeaderPath& path, const AcquisitionRequest& r) noexcept {
  if (!(r.uL > 0.0) || !(r.minLength > 0.0)) return std::nullopt;
  constexpr int kCoarse = 32, kFine = 256;
  constexpr double kGrowth = 1.1;
  double prev = 0.0, failTau = 0.0;
  for (double length = r.minLength; length <= r.maxLength; prev = length, length *= kGrowth) {
    if (!evaluate(path, r, length, kCoarse, failTau).ok) continue;
    Candidate best = evaluate(path, r, length, kFine, failTau);
    if (!best.ok) continue;
    // Bisect towards the shortest feasible Δd between the last failure and this success.
    double lo = prev > 0.0 ? prev : length / kGrowth, hi = length;
    for (int it = 0; it < 12; ++it) {
      const double mid = 0.5 * (lo + hi);
      Candidate c = evaluate(path, r, mid, kFine, failTau);
      if (c.ok) {
        hi = mid;
        best = c;
      } else {
        lo = mid;
      }
    }
    return best.plan;
  }
  return std::nullopt;
}

}  // namespace formations::control
