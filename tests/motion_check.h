#pragma once
// An independent check of "limits never left" for tests: it reads poses alone (telemetry rows,
// or FollowerState per step) and never the controls the library reports, nor its
// limitViolations() self-count. Written without the library's formulas.
//
// For every vehicle and every step it takes the two poses (x0, y0, θ0) and (x1, y1, θ1) and
// derives what a simple car must have done between them:
//   chord c = |(x1 − x0, y1 − y0)|, its direction α, the heading change φ = θ1 − θ0 (headings
//   are not wrapped, in Team and in telemetry);
//   an exact arc of length L and turn φ has the chord L·sinc(φ/2) in direction θ0 + φ/2, so
//   the implied arc length is L = c / sinc(φ/2), the implied speed u = L/dt and the implied
//   curvature K = φ/L.
// and checks, with the tolerances below:
//   u_min ≤ u ≤ u_max,  |K| ≤ K_max,
//   no sideways slip: α lies among the headings passed through. A curve of length L with
//   |K| ≤ K_max from θ0 to θ1 has headings within ±K_max·L/2 of the midpoint θ0 + φ/2, and its
//   chord direction (a mean of those headings) within K_max·L/4·(1 − (φ/(K_max·L))²) of it;
//   a single exact arc has α = θ0 + φ/2 exactly.
//   and always (whatever the step): c ≤ u_max·dt and |φ| ≤ K_max·u_max·dt.
//
// Tolerances (all stated, none tuned to pass):
// - kRelative = 1e-9 on every limit (the rounding slack the library documents for its checks);
// - a step made of several arcs (switching, acquiring, a leader segment change under a static
//   follower) has no single (u, K): the implied values are its means, and the arc inversion is
//   off by at most (K_max·L)²/8 relative (the chord of a curve whose headings stay within
//   ±K_max·L/2 of the mean is between L·(1 − (K_max·L)²/8) and L); that is added to the limits'
//   tolerance. Means hide peaks inside a step: the checker finds breaches that last a step, not
//   every sub-step breach, but it never reports one that did not happen;
// - rounding of the recorded poses: kPoseRounding·(|x| + |y|) m on the chord and
//   kPoseRounding·|θ| on the heading change (a step adds up to a few thousand pieces, each
//   rounded to an ulp);
// - the fine checks need the inversion to be well conditioned: they run where
//   K_max·u_max·dt <= kResolvableTurn (0.5 rad per step); elsewhere only the coarse bounds.
// A step marked with exempt() (a disturbance moved the vehicle from outside) is not checked.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace formations::testing {

/// The limits of one vehicle (Eq. 2 of the paper), as the test configured them.
struct MotionLimits {
  double uMin = 0.0, uMax = 0.0, KMax = 0.0;
};

/// A recorded pose: world frame, m and rad (heading not wrapped).
struct MotionPose {
  double x = 0.0, y = 0.0, theta = 0.0;
};

/// What a step implies.
struct StepMotion {
  double chord = 0.0;      ///< m
  double phi = 0.0;        ///< heading change, rad
  double length = 0.0;     ///< implied arc length L = c / sinc(φ/2), m
  double u = 0.0;          ///< L / dt, m/s
  double K = 0.0;          ///< φ / L, 1/m
  double slip = 0.0;       ///< chord direction minus θ0 + φ/2, rad (0 for a zero chord)
  double slipBound = 0.0;  ///< largest |slip| a curve within the limits allows, rad
};

/// One breach found.
struct MotionBreach {
  int vehicle = 0;          ///< 0 = leader, i + 1 = follower i
  std::int64_t step = 0;    ///< the step that ended at the second pose
  std::string what;         ///< which limit
  double value = 0.0;       ///< the implied value
  double bound = 0.0;       ///< the bound it exceeds (tolerance included)
};

namespace motion_detail {

inline double wrap(double a) {
  const double pi = 3.14159265358979323846;
  a = std::fmod(a, 2.0 * pi);
  if (a > pi) a -= 2.0 * pi;
  if (a <= -pi) a += 2.0 * pi;
  return a;
}

// sin(x)/x: series below 1e-3 (next term under 1e-19), the quotient above.
inline double sinc(double x) {
  if (std::abs(x) < 1e-3) {
    const double x2 = x * x;
    return 1.0 - x2 / 6.0 + x2 * x2 / 120.0;
  }
  return std::sin(x) / x;
}

}  // namespace motion_detail

/// Checks poses step by step against each vehicle's limits (see the file comment).
class MotionChecker {
 public:
  static constexpr double kRelative = 1e-9;
  static constexpr double kPoseRounding = 1e-12;
  static constexpr double kResolvableTurn = 0.5;
  static constexpr std::size_t kKeptBreaches = 64;

  /// Vehicle v has `limits[v]` (0: the leader, i + 1: follower i); steps last `dt` seconds.
  MotionChecker(std::vector<MotionLimits> limits, double dt) : limits_(std::move(limits)), dt_(dt) {
    stats_.assign(limits_.size(), Stats{});
  }

  /// Step `step` of `vehicle` is not checked (a disturbance moved it before that step).
  void exempt(int vehicle, std::int64_t step) { exempt_.push_back({vehicle, step}); }

  /// The poses of every vehicle after step `step` (leader first). The first call only records.
  void observe(std::int64_t step, const std::vector<MotionPose>& poses) {
    if (!last_.empty() && poses.size() == last_.size()) {
      for (std::size_t v = 0; v < poses.size() && v < limits_.size(); ++v) {
        if (isExempt(static_cast<int>(v), step)) continue;
        check(static_cast<int>(v), step, last_[v], poses[v]);
      }
    }
    last_ = poses;
  }

  /// The motion a simple car needs between two poses dt apart (no limits involved).
  static StepMotion derive(const MotionPose& a, const MotionPose& b, double dt) {
    StepMotion m;
    const double dx = b.x - a.x, dy = b.y - a.y;
    m.chord = std::hypot(dx, dy);
    m.phi = b.theta - a.theta;
    const double s = motion_detail::sinc(0.5 * m.phi);
    m.length = s > 0.0 ? m.chord / s : std::numeric_limits<double>::infinity();
    m.u = m.length / dt;
    m.K = m.length > 0.0 ? m.phi / m.length : (m.phi == 0.0 ? 0.0 : std::numeric_limits<double>::infinity());
    m.slip = m.chord > 0.0 ? motion_detail::wrap(std::atan2(dy, dx) - (a.theta + 0.5 * m.phi)) : 0.0;
    return m;
  }

  bool ok() const { return breachCount_ == 0; }
  std::int64_t breachCount() const { return breachCount_; }
  const std::vector<MotionBreach>& breaches() const { return breaches_; }
  /// Vehicle-steps checked (coarse or fine) and those that got the fine checks.
  std::int64_t checked() const { return checked_; }
  std::int64_t resolved() const { return resolved_; }
  /// Over the fine-checked steps of every vehicle: largest u/u_max, smallest u/u_min, largest
  /// |K|/K_max and largest |slip|/bound (so that a test can show the check was not vacuous).
  double maxSpeedRatio() const { return over([](const Stats& s) { return s.maxU; }, true); }
  double minSpeedRatio() const { return over([](const Stats& s) { return s.minU; }, false); }
  double maxCurvatureRatio() const { return over([](const Stats& s) { return s.maxK; }, true); }
  double maxSlipRatio() const { return over([](const Stats& s) { return s.maxSlip; }, true); }
  /// The same for one vehicle.
  double maxCurvatureRatio(int vehicle) const { return stats_[static_cast<std::size_t>(vehicle)].maxK; }

  /// The first breaches, one per line (for a failure message).
  std::string report(std::size_t max = 5) const {
    std::string s = std::to_string(breachCount_) + " motion breaches";
    for (std::size_t k = 0; k < breaches_.size() && k < max; ++k) {
      const MotionBreach& b = breaches_[k];
      char buf[200];
      std::snprintf(buf, sizeof buf, "\n  %s step %lld: %s %.17g beyond %.17g",
                    b.vehicle == 0 ? "leader" : ("f" + std::to_string(b.vehicle - 1)).c_str(),
                    static_cast<long long>(b.step), b.what.c_str(), b.value, b.bound);
      s += buf;
    }
    return s;
  }

  /// A line of statistics for the test log.
  std::string summary() const {
    char buf[240];
    std::snprintf(buf, sizeof buf,
                  "%lld vehicle-steps checked (%lld fine): u/u_max <= %.9g, u/u_min >= %.9g, |K|/K_max <= %.9g, "
                  "|slip|/bound <= %.3g, %lld breaches",
                  static_cast<long long>(checked_), static_cast<long long>(resolved_), maxSpeedRatio(),
                  minSpeedRatio(), maxCurvatureRatio(), maxSlipRatio(), static_cast<long long>(breachCount_));
    return buf;
  }

 private:
  struct Stats {
    double maxU = 0.0, minU = std::numeric_limits<double>::infinity(), maxK = 0.0, maxSlip = 0.0;
  };
  struct Exempt {
    int vehicle;
    std::int64_t step;
  };

  bool isExempt(int v, std::int64_t step) const {
    return std::any_of(exempt_.begin(), exempt_.end(), [&](const Exempt& e) { return e.vehicle == v && e.step == step; });
  }

  template <class Get>
  double over(Get get, bool largest) const {
    double r = largest ? 0.0 : std::numeric_limits<double>::infinity();
    for (const Stats& s : stats_) r = largest ? std::max(r, get(s)) : std::min(r, get(s));
    return r;
  }

  void breach(int v, std::int64_t step, const char* what, double value, double bound) {
    ++breachCount_;
    if (breaches_.size() < kKeptBreaches) breaches_.push_back({v, step, what, value, bound});
  }

  void check(int v, std::int64_t step, const MotionPose& a, const MotionPose& b) {
    const MotionLimits& lim = limits_[static_cast<std::size_t>(v)];
    const StepMotion m = derive(a, b, dt_);
    ++checked_;
    const double ec = kPoseRounding * (std::abs(a.x) + std::abs(a.y) + std::abs(b.x) + std::abs(b.y)) + 1e-300;
    const double ephi = kPoseRounding * (std::abs(a.theta) + std::abs(b.theta)) + 1e-300;
    const double lMax = lim.uMax * dt_;
    // Coarse: whatever the step, no curve within the limits goes farther or turns more.
    if (!(m.chord <= lMax * (1.0 + kRelative) + ec)) breach(v, step, "chord (m) longer than u_max*dt", m.chord, lMax);
    if (!(std::abs(m.phi) <= lim.KMax * lMax * (1.0 + kRelative) + ephi))
      breach(v, step, "|heading change| (rad) larger than K_max*u_max*dt", std::abs(m.phi), lim.KMax * lMax);
    if (!(lim.KMax * lMax <= kResolvableTurn) || !std::isfinite(m.length)) return;
    ++resolved_;
    // Fine: the arc inversion, with the composite-step term (K_max·L)²/8 in the tolerance.
    const double lb = 1.1 * std::max(m.length, m.chord);
    const double tol = kRelative + 0.125 * (lim.KMax * lb) * (lim.KMax * lb);
    const double uTol = ec / dt_;
    if (!(m.u <= lim.uMax * (1.0 + tol) + uTol)) breach(v, step, "implied speed (m/s) above u_max", m.u, lim.uMax * (1.0 + tol) + uTol);
    if (!(m.u >= lim.uMin * (1.0 - tol) - uTol)) breach(v, step, "implied speed (m/s) below u_min", m.u, lim.uMin * (1.0 - tol) - uTol);
    const double ke = lim.KMax * (1.0 + tol);
    if (!(std::abs(m.phi) <= ke * m.length + ephi + lim.KMax * ec))
      breach(v, step, "implied |curvature| (1/m) above K_max", std::abs(m.K), ke);
    // Sideways slip: the chord among the headings passed through (small-angle mean, widened by
    // (K_max·L)² for the difference between a mean of angles and the angle of a mean).
    if (m.chord > 1e3 * ec) {
      const double span = ke * lb, r = span > 0.0 ? m.phi / span : 1.0;
      const double bound = 0.25 * span * std::max(0.0, 1.0 - r * r) * (1.0 + span * span) + ec / m.chord + ephi + 1e-15;
      if (!(std::abs(m.slip) <= bound)) breach(v, step, "sideways slip (rad) beyond the headings passed", std::abs(m.slip), bound);
      Stats& st = stats_[static_cast<std::size_t>(v)];
      st.maxSlip = std::max(st.maxSlip, std::abs(m.slip) / bound);
    }
    Stats& st = stats_[static_cast<std::size_t>(v)];
    st.maxU = std::max(st.maxU, m.u / lim.uMax);
    st.minU = std::min(st.minU, m.u / lim.uMin);
    st.maxK = std::max(st.maxK, std::abs(m.K) / lim.KMax);
  }

  std::vector<MotionLimits> limits_;
  double dt_;
  std::vector<MotionPose> last_;
  std::vector<Exempt> exempt_;
  std::vector<Stats> stats_;
  std::vector<MotionBreach> breaches_;
  std::int64_t breachCount_ = 0, checked_ = 0, resolved_ = 0;
};

/// The poses of a team (anything with leaderPose() and followers()[i].pose): leader first.
template <class TeamT>
std::vector<MotionPose> posesOf(const TeamT& team) {
  std::vector<MotionPose> p;
  p.reserve(team.followers().size() + 1);
  p.push_back({team.leaderPose().x, team.leaderPose().y, team.leaderPose().theta});
  for (const auto& f : team.followers()) p.push_back({f.pose.x, f.pose.y, f.pose.theta});
  return p;
}

/// Each vehicle's limits taken from the spec the test built (types looked up by name): leader
/// first, then followers in order.
template <class SpecT>
std::vector<MotionLimits> limitsOf(const SpecT& spec) {
  auto of = [&](const std::string& type) {
    for (const auto& t : spec.vehicleTypes)
      if (t.name == type) return MotionLimits{t.limits.u_min, t.limits.u_max, t.limits.K_max};
    return MotionLimits{};
  };
  std::vector<MotionLimits> out{of(spec.leaderType)};
  for (const auto& f : spec.followers) out.push_back(of(f.type));
  return out;
}

}  // namespace formations::testing
