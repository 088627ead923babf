#pragma once
/// @file Independent truth from a telemetry file alone, with arc code of its own (not the
/// library's): the leader's path rebuilt from its rows, the ground-truth position of a slot on
/// it (paper IV.A), a point's curvilinear coordinates on it by brute force over the recorded
/// leader poses, and every vehicle's limits checked from its poses (tests/motion_check.h).
///
/// The path: row i's pose driven along an exact arc of length d[i+1] − d[i] and curvature
/// K[i+1] (the controls the leader applied over the step that ended at row i+1) must give row
/// i+1's pose (maxLeaderMismatch() says how well it does); before d[0] the path is the straight
/// line along the initial heading.
#include "demo_process.h"
#include "motion_check.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace formations::testing {

struct ArcPose {
  double x = 0, y = 0, theta = 0;
};

/// Pose after an arc of curvature K and length L from `a`, in the centre-of-rotation form (sin/cos
/// differences over K) with a series for small turns, unlike the library's chord form.
inline ArcPose arcFrom(const ArcPose& a, double K, double L) {
  const double phi = K * L;
  double fwd, side;  // displacement in the start frame
  if (std::abs(phi) < 1e-3) {
    const double p2 = phi * phi;
    fwd = L * (1.0 - p2 / 6.0 + p2 * p2 / 120.0);
    side = L * phi * (0.5 - p2 / 24.0 + p2 * p2 / 720.0);
  } else {
    fwd = std::sin(phi) / K;
    side = (1.0 - std::cos(phi)) / K;
  }
  const double c = std::cos(a.theta), s = std::sin(a.theta);
  return {a.x + c * fwd - s * side, a.y + s * fwd + c * side, a.theta + phi};
}

inline double wrapAngle(double a) {
  const double twoPi = 2.0 * std::acos(-1.0);
  a = std::fmod(a, twoPi);
  if (a <= -twoPi / 2) a += twoPi;
  if (a > twoPi / 2) a -= twoPi;
  return a;
}

/// The leader's path rebuilt from its telemetry rows.
class RebuiltPath {
 public:
  void add(double d, const ArcPose& pose, double K) {
    if (!d_.empty()) {
      const ArcPose rebuilt = arcFrom(pose_.back(), K, d - d_.back());
      mismatch_ = std::max(mismatch_, std::hypot(rebuilt.x - pose.x, rebuilt.y - pose.y));
      thetaMismatch_ = std::max(thetaMismatch_, std::abs(rebuilt.theta - pose.theta));
    }
    d_.push_back(d);
    pose_.push_back(pose);
    K_.push_back(K);
  }
  std::size_t size() const { return d_.size(); }
  double d(std::size_t i) const { return d_[i]; }
  const ArcPose& pose(std::size_t i) const { return pose_[i]; }
  double maxLeaderMismatch() const { return mismatch_; }
  double maxLeaderThetaMismatch() const { return thetaMismatch_; }

  /// Path pose at arc length s, using rows [0, last] only.
  ArcPose at(double s, std::size_t last) const {
    if (s <= d_[0]) return arcFrom(pose_[0], 0.0, s - d_[0]);  // straight prehistory
    const std::size_t k = static_cast<std::size_t>(std::upper_bound(d_.begin(), d_.begin() + last + 1, s) - d_.begin()) - 1;
    if (k >= last) return arcFrom(pose_[last], 0.0, s - d_[last]);
    return arcFrom(pose_[k], K_[k + 1], s - d_[k]);
  }
  /// γ(s) + q·n(s) on rows [0, last].
  void point(double s, double q, std::size_t last, double& x, double& y) const {
    const ArcPose g = at(s, last);
    x = g.x - q * std::sin(g.theta);
    y = g.y + q * std::cos(g.theta);
  }

  /// The curvilinear coordinates (s, q) of (x, y) on rows [0, last], by brute force: every
  /// recorded leader step (and the straight prehistory) whose normals at its two ends bracket
  /// the point, solved on that step's arc by bisection (up to a metre beyond the newest pose on
  /// the arc of the last step); the foot with the smallest |q| among those with s >= sMin.
  /// std::nullopt if no normal passes through the point.
  std::optional<std::pair<double, double>> project(double x, double y, double sMin, std::size_t last) const {
    auto along = [&](const ArcPose& g) { return (x - g.x) * std::cos(g.theta) + (y - g.y) * std::sin(g.theta); };
    auto across = [&](const ArcPose& g) { return -(x - g.x) * std::sin(g.theta) + (y - g.y) * std::cos(g.theta); };
    std::optional<std::pair<double, double>> best;
    auto consider = [&](double s, const ArcPose& g) {
      const double q = across(g);
      if (!best || std::abs(q) < std::abs(best->second)) best = std::make_pair(s, q);
    };
    if (along(pose_[0]) <= 0.0 && sMin <= d_[0]) {  // behind the start: on the straight prehistory
      const double s = d_[0] + along(pose_[0]);
      if (s >= sMin) consider(s, arcFrom(pose_[0], 0.0, s - d_[0]));
    }
    std::size_t k = static_cast<std::size_t>(std::lower_bound(d_.begin(), d_.begin() + last + 1, sMin) - d_.begin());
    k = k > 0 ? k - 1 : 0;
    for (; k < last; ++k) {
      const double f0 = along(pose_[k]), f1 = along(pose_[k + 1]);
      if (!(f0 >= 0.0 && f1 <= 0.0)) continue;
      double lo = 0.0, hi = d_[k + 1] - d_[k];
      for (int it = 0; it < 60; ++it) {
        const double mid = 0.5 * (lo + hi);
        (along(arcFrom(pose_[k], K_[k + 1], mid)) >= 0.0 ? lo : hi) = mid;
      }
      const double s = d_[k] + 0.5 * (lo + hi);
      if (s >= sMin) consider(s, arcFrom(pose_[k], K_[k + 1], s - d_[k]));
    }
    // Ahead of the leader's newest pose (a slot at p = 0 off by rounding): on the arc of its last
    // step continued, solved as above over the next metre.
    if (along(pose_[last]) >= 0.0) {
      const double K = last > 0 ? K_[last] : 0.0;
      double lo = 0.0, hi = 1.0;
      if (along(arcFrom(pose_[last], K, hi)) <= 0.0) {
        for (int it = 0; it < 60; ++it) {
          const double mid = 0.5 * (lo + hi);
          (along(arcFrom(pose_[last], K, mid)) >= 0.0 ? lo : hi) = mid;
        }
        const double s = d_[last] + 0.5 * (lo + hi);
        consider(s, arcFrom(pose_[last], K, s - d_[last]));
      }
    }
    return best;
  }

 private:
  std::vector<double> d_, K_;
  std::vector<ArcPose> pose_;
  double mismatch_ = 0.0, thetaMismatch_ = 0.0;
};

/// A demo run's telemetry split by step: rows[s·(n + 1)] is the leader's row of step s.
struct Recorded {
  std::vector<Row> rows;
  std::size_t followers = 0;
  std::size_t steps = 0;  ///< the last step (rows hold steps 0..steps)
  RebuiltPath path;
  const Row& leader(std::size_t s) const { return rows[s * (followers + 1)]; }
  const Row& follower(std::size_t s, std::size_t i) const { return rows[s * (followers + 1) + 1 + i]; }
  /// Distance of follower i at step s from the slot (p, q) on the rebuilt path.
  double slotError(std::size_t s, std::size_t i, double p, double q) const {
    const Row& f = follower(s, i);
    double x = 0, y = 0;
    path.point(f.d + p, q, s, x, y);
    return std::hypot(f.x - x, f.y - y);
  }
};

/// Reads a full telemetry file (every vehicle every step) of a team of `followers`.
inline Recorded readRecorded(const fs::path& csv, std::size_t followers) {
  Recorded r;
  r.rows = readTelemetry(csv);
  r.followers = followers;
  const std::size_t width = followers + 1;
  EXPECT_EQ(r.rows.size() % width, 0u) << csv;
  if (r.rows.empty() || r.rows.size() % width != 0) return r;
  r.steps = r.rows.size() / width - 1;
  for (std::size_t s = 0; s <= r.steps; ++s) {
    const Row& l = r.leader(s);
    EXPECT_EQ(l.id, "leader");
    EXPECT_EQ(l.step, static_cast<long long>(s));
    r.path.add(l.d, {l.x, l.y, l.theta}, l.K);
  }
  return r;
}

/// A slot (p, q), m.
struct SlotPQ {
  double p = 0, q = 0;
};

/// A scenario's formations and schedule as the tests read them (JSON), and the test's own
/// timing: a switch runs from `at` over `over` of leader distance (q along the smoothstep of
/// Eq. 10, p along it or linearly, Eq. 11 as corrected).
struct Schedule {
  struct Switch {
    double at, over;
    std::vector<SlotPQ> from, to;
    bool cubicP;
  };
  std::vector<SlotPQ> initial;
  std::vector<Switch> switches;

  explicit Schedule(const nlohmann::json& sc) {
    auto slots = [&](const std::string& name) {
      std::vector<SlotPQ> out;
      for (const auto& s : sc["formations"][name]) out.push_back({s[0].get<double>(), s[1].get<double>()});
      return out;
    };
    const auto& entries = sc["schedule"];
    initial = slots(entries[0]["formation"].get<std::string>());
    std::vector<SlotPQ> last = initial;
    for (std::size_t k = 1; k < entries.size(); ++k) {
      const auto& e = entries[k];
      std::vector<SlotPQ> to = slots(e["formation"].get<std::string>());
      switches.push_back({e["at"].get<double>(), e["over"].get<double>(), last, to,
                          !(e.contains("p_profile") && e["p_profile"] == "linear")});
      last = to;
    }
  }
  static double smooth(double t) { return t <= 0 ? 0 : t >= 1 ? 1 : t * t * (3 - 2 * t); }
  // Follower i's reference at leader distance d; `switching` says whether a switch runs there.
  SlotPQ at(double d, std::size_t i, bool& switching) const {
    SlotPQ s = initial[i];
    switching = false;
    for (const Switch& w : switches) {
      if (!(d > w.at)) break;
      const double tau = (d - w.at) / w.over;
      const SlotPQ a = w.from[i], b = w.to[i];
      s.q = a.q + (b.q - a.q) * smooth(tau);
      s.p = w.cubicP ? a.p + (b.p - a.p) * smooth(tau) : a.p + (b.p - a.p) * std::clamp(tau, 0.0, 1.0);
      switching = tau < 1;
    }
    return s;
  }
  // Whether d lies where the team may already have marked a switch as begun (it begins one
  // step of the leader's top speed early), so that the mode may read either way.
  bool nearStart(double d, double uMax, double dt) const {
    for (const Switch& w : switches)
      if (d > w.at - uMax * dt && d <= w.at) return true;
    return false;
  }
};

/// Every vehicle's limits from a scenario's JSON (leader first), read independently of the loader.
inline std::vector<MotionLimits> scenarioLimits(const nlohmann::json& sc) {
  auto of = [&](const std::string& type) {
    const auto& t = sc["vehicle_types"][type];
    return MotionLimits{t["u_min"].get<double>(), t["u_max"].get<double>(), t["K_max"].get<double>()};
  };
  std::vector<MotionLimits> out{of(sc["leader"]["type"].get<std::string>())};
  for (const auto& f : sc["followers"]) out.push_back(of(f["type"].get<std::string>()));
  return out;
}

/// The motion checker run over a recording; `exempt` (vehicle, step) pairs are not checked.
inline MotionChecker checkMotion(const Recorded& r, const nlohmann::json& sc,
                                 const std::vector<std::pair<int, std::int64_t>>& exempt = {}) {
  MotionChecker m(scenarioLimits(sc), sc["dt"].get<double>());
  for (const auto& [v, s] : exempt) m.exempt(v, s);
  std::vector<MotionPose> poses(r.followers + 1);
  for (std::size_t s = 0; s <= r.steps && !r.rows.empty(); ++s) {
    for (std::size_t v = 0; v <= r.followers; ++v) {
      const Row& row = r.rows[s * (r.followers + 1) + v];
      poses[v] = {row.x, row.y, row.theta};
    }
    m.observe(static_cast<std::int64_t>(s), poses);
  }
  return m;
}

}  // namespace formations::testing
