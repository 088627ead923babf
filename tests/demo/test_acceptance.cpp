// Acceptance: run formation_demo on the shipped scenarios and recompute every follower's error
// from the telemetry alone, with arc code of this file (not the library's).
//
// The leader's path is rebuilt from its rows: row i's pose driven along an exact arc of length
// d[i+1] − d[i] and curvature K[i+1] (the controls the leader applied over the step that ended at
// row i+1) must give row i+1's pose. A follower row (d, p, q) then has the ground truth
// γ(d+p) + q·n(d+p) (paper IV.A), with γ before d = 0 the straight line along the initial heading.
#include "demo_process.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

namespace {

using namespace formations::testing;
using Json = nlohmann::json;

struct Pose {
  double x, y, theta;
};

// Pose after an arc of curvature K and length L from `a`, written in the centre-of-rotation form
// (sin/cos differences over K) with a series for small turns, unlike the library's chord form.
Pose arc(const Pose& a, double K, double L) {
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

double wrap(double a) {
  const double twoPi = 2.0 * std::acos(-1.0);
  a = std::fmod(a, twoPi);
  if (a <= -twoPi / 2) a += twoPi;
  if (a > twoPi / 2) a -= twoPi;
  return a;
}

// The leader's path rebuilt from its telemetry rows.
class RebuiltPath {
 public:
  void add(double d, const Pose& pose, double K) {
    d_.push_back(d);
    pose_.push_back(pose);
    K_.push_back(K);
  }
  std::size_t size() const { return d_.size(); }
  double d(std::size_t i) const { return d_[i]; }
  const Pose& pose(std::size_t i) const { return pose_[i]; }
  double K(std::size_t i) const { return K_[i]; }

  // Path pose at arc length s, using rows [0, last] only.
  Pose at(double s, std::size_t last) const {
    if (s <= d_[0]) return arc(pose_[0], 0.0, s - d_[0]);  // straight prehistory
    // The row with the largest d <= s.
    const std::size_t k = static_cast<std::size_t>(std::upper_bound(d_.begin(), d_.begin() + last + 1, s) - d_.begin()) - 1;
    if (k >= last) return arc(pose_[last], 0.0, s - d_[last]);
    return arc(pose_[k], K_[k + 1], s - d_[k]);
  }

 private:
  std::vector<double> d_, K_;
  std::vector<Pose> pose_;
};

struct Limits {
  double uMin, uMax, KMax;
};

struct Errors {
  double maxStatic = 0.0, maxSwitching = 0.0, maxThetaStatic = 0.0;
  double maxColumnMismatch = 0.0;  // |recomputed − telemetry err_pos|
  double maxLeaderMismatch = 0.0;  // rebuilt vs recorded leader position, m
  double maxLeaderThetaMismatch = 0.0;
  std::size_t staticRows = 0, switchingRows = 0, steps = 0;
  std::size_t limitViolations = 0;
  double seconds = 0.0;
};

// Runs the demo on `scenario` (optionally with a shorter duration) and recomputes all errors.
Errors runAndCheck(const std::string& scenarioName, const fs::path& dir, std::optional<double> duration = std::nullopt) {
  Errors e;
  const fs::path source = fs::path(FORMATIONS_ASSETS_DIR) / "scenarios" / scenarioName;
  Json sc = Json::parse(readFile(source));
  if (duration) sc["duration"] = *duration;
  const fs::path file = dir / scenarioName;
  writeFile(file, sc.dump(2));

  // Limits straight from the JSON, independently of the loader.
  std::map<std::string, Limits> types;
  for (auto& [name, t] : sc["vehicle_types"].items())
    types[name] = {t["u_min"].get<double>(), t["u_max"].get<double>(), t["K_max"].get<double>()};
  std::vector<Limits> followerLimits;
  for (auto& f : sc["followers"]) followerLimits.push_back(types.at(f["type"].get<std::string>()));
  const std::size_t n = followerLimits.size();

  const DemoResult r = runDemo({file.filename().string(), "--out", "run", "--no-render"}, dir);
  e.seconds = r.seconds;
  EXPECT_EQ(r.exitCode, 0) << r.err;
  const auto rows = readTelemetry(dir / "run" / "telemetry.csv");
  EXPECT_EQ(rows.size() % (n + 1), 0u);
  if (rows.size() % (n + 1) != 0 || rows.empty()) return e;
  e.steps = rows.size() / (n + 1) - 1;

  RebuiltPath path;
  for (std::size_t s = 0; s <= e.steps; ++s) {
    const Row& L = rows[s * (n + 1)];
    EXPECT_EQ(L.id, "leader");
    EXPECT_EQ(L.step, static_cast<long long>(s));
    path.add(L.d, {L.x, L.y, L.theta}, L.K);
    if (s > 0) {
      const Pose rebuilt = arc(path.pose(s - 1), L.K, L.d - path.d(s - 1));
      e.maxLeaderMismatch = std::max(e.maxLeaderMismatch, std::hypot(rebuilt.x - L.x, rebuilt.y - L.y));
      e.maxLeaderThetaMismatch = std::max(e.maxLeaderThetaMismatch, std::abs(rebuilt.theta - L.theta));
    }
  }

  for (std::size_t s = 0; s <= e.steps; ++s) {
    for (std::size_t i = 0; i < n; ++i) {
      const Row& f = rows[s * (n + 1) + 1 + i];
      const double sp = f.d + f.p;
      const Pose g = path.at(sp, s);
      const double tx = g.x - f.q * std::sin(g.theta), ty = g.y + f.q * std::cos(g.theta);
      const double err = std::hypot(f.x - tx, f.y - ty);
      e.maxColumnMismatch = std::max(e.maxColumnMismatch, std::abs(err - f.errPos));
      if (f.mode == "static") {
        e.maxStatic = std::max(e.maxStatic, err);
        e.maxThetaStatic = std::max(e.maxThetaStatic, std::abs(wrap(f.theta - g.theta)));
        ++e.staticRows;
      } else if (f.mode == "switching") {
        e.maxSwitching = std::max(e.maxSwitching, err);
        ++e.switchingRows;
      } else {
        ADD_FAILURE() << "unexpected mode " << f.mode << " at step " << s;
      }
      // Step 0 holds no applied controls yet.
      const Limits& lim = followerLimits[i];
      const double slack = 1e-9;
      if (s > 0 && (f.u < lim.uMin * (1 - slack) || f.u > lim.uMax * (1 + slack) || std::abs(f.K) > lim.KMax * (1 + slack)))
        ++e.limitViolations;
    }
  }
  const Json summary = Json::parse(readFile(dir / "run" / "summary.json"));
  EXPECT_EQ(summary["limit_violations"], 0);
  EXPECT_EQ(summary["vehicle_contacts"]["steps"], 0);
  return e;
}

void print(const std::string& name, const Errors& e) {
  std::printf("[ acceptance ] %s: %zu steps in %.2f s wall; max err_pos static %.3g m (%zu rows), switching %.3g m (%zu rows); "
              "max |err_theta| static %.3g rad; leader rebuild mismatch %.3g m / %.3g rad; err_pos column mismatch %.3g m\n",
              name.c_str(), e.steps, e.seconds, e.maxStatic, e.staticRows, e.maxSwitching, e.switchingRows, e.maxThetaStatic,
              e.maxLeaderMismatch, e.maxLeaderThetaMismatch, e.maxColumnMismatch);
}

TEST(Acceptance, PaperFig4StaticErrorBelow1e6FromTelemetry) {
  TempDir dir;
  const Errors e = runAndCheck("paper_fig4.json", dir.path());
  print("paper_fig4", e);
  EXPECT_EQ(e.steps, 18000u);
  EXPECT_GT(e.staticRows, 0u);
  EXPECT_LE(e.maxStatic, 1e-6);
  EXPECT_LE(e.maxThetaStatic, 1e-9);
  EXPECT_EQ(e.switchingRows, 0u);
  EXPECT_LT(e.maxLeaderMismatch, 1e-8);
  EXPECT_LT(e.maxLeaderThetaMismatch, 1e-10);
  EXPECT_LT(e.maxColumnMismatch, 1e-8);
  EXPECT_EQ(e.limitViolations, 0u);
}

TEST(Acceptance, ScriptedTurnsTenMinutesStaticErrorBelow1e6FromTelemetry) {
  TempDir dir;
  const Errors e = runAndCheck("scripted_turns.json", dir.path());
  print("scripted_turns", e);
  EXPECT_EQ(e.steps, 36000u) << "10 simulated minutes at 60 Hz";
  EXPECT_LE(e.maxStatic, 1e-6);
  EXPECT_LE(e.maxThetaStatic, 1e-9);
  EXPECT_LT(e.maxLeaderMismatch, 1e-8);
  EXPECT_LT(e.maxLeaderThetaMismatch, 1e-10);
  EXPECT_LT(e.maxColumnMismatch, 1e-8);
  EXPECT_EQ(e.limitViolations, 0u);
}

TEST(Acceptance, PaperFig5SwitchesWithinIssue3Bounds) {
  TempDir dir;
  const Errors e = runAndCheck("paper_fig5.json", dir.path());
  print("paper_fig5", e);
  EXPECT_GT(e.switchingRows, 0u);
  EXPECT_LE(e.maxSwitching, 1e-3);
  EXPECT_LE(e.maxStatic, 1e-5);
  EXPECT_LT(e.maxLeaderMismatch, 1e-8);
  EXPECT_LT(e.maxColumnMismatch, 1e-8);
  EXPECT_EQ(e.limitViolations, 0u);
}

}  // namespace
