// Acceptance: run formation_demo on the shipped scenarios and recompute everything from the
// telemetry alone, with code of the tests (telemetry_truth.h, motion_check.h), not the library's:
// - the leader's path rebuilt from its rows, and each follower's error from the slot the
//   scenario and its schedule give at that leader distance (the test's own timing: a switch runs
//   from `at` over `over`), not from the (p, q) the telemetry reports;
// - the reported (p, q) against those slots, and, for static rows, the follower's own
//   curvilinear coordinates found by brute force over the recorded leader poses;
// - every vehicle's limits from its poses (implied speed, curvature, sideways slip per step).
#include "telemetry_truth.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>

namespace {

using namespace formations::testing;
using Json = nlohmann::json;

struct Errors {
  double maxStatic = 0.0, maxSwitching = 0.0, maxThetaStatic = 0.0;
  double maxReferenceMismatch = 0.0;  // |telemetry (p, q) − the schedule's|
  double maxProjectionError = 0.0;    // static rows: brute-force (p, q) of the pose vs the slot
  double maxColumnMismatch = 0.0;     // |recomputed − telemetry err_pos|
  double maxLeaderMismatch = 0.0, maxLeaderThetaMismatch = 0.0;
  std::size_t staticRows = 0, switchingRows = 0, projectedRows = 0, steps = 0;
  std::size_t limitViolations = 0;  // reported controls outside the limits (the self-report)
  std::string motion;                // tests/motion_check.h over every vehicle's poses
  bool motionOk = false;
  double seconds = 0.0;
};

Json loadScenario(const std::string& name) {
  return Json::parse(readFile(fs::path(FORMATIONS_ASSETS_DIR) / "scenarios" / name));
}

// Runs the demo on `scenarioName` and recomputes all errors.
Errors runAndCheck(const std::string& scenarioName, const fs::path& dir) {
  Errors e;
  const Json sc = loadScenario(scenarioName);
  writeFile(dir / scenarioName, sc.dump(2));
  const Schedule schedule(sc);
  const std::vector<MotionLimits> limits = scenarioLimits(sc);
  const std::size_t n = limits.size() - 1;
  double pMin = 0.0;
  for (const auto& [name, f] : sc["formations"].items())
    for (const auto& s : f) pMin = std::min(pMin, s[0].get<double>());

  const DemoResult r = runDemo({scenarioName, "--out", "run", "--no-render"}, dir);
  e.seconds = r.seconds;
  EXPECT_EQ(r.exitCode, 0) << r.err;
  const Json summary = Json::parse(readFile(dir / "run" / "summary.json"));
  EXPECT_EQ(summary["limit_violations"], 0);
  EXPECT_EQ(summary["vehicle_contacts"]["steps"], 0);
  // The schedule is feasible as written: nothing moved it (else the timing below would not hold).
  for (const char* kind : {"switch_delayed", "switch_lengthened", "switch_rejected"}) EXPECT_EQ(summary["events"][kind], 0) << kind;

  const Recorded rec = readRecorded(dir / "run" / "telemetry.csv", n);
  if (rec.rows.empty()) return e;
  e.steps = rec.steps;
  e.maxLeaderMismatch = rec.path.maxLeaderMismatch();
  e.maxLeaderThetaMismatch = rec.path.maxLeaderThetaMismatch();
  const double dt = sc["dt"].get<double>(), uMax = limits[0].uMax;

  for (std::size_t s = 0; s <= e.steps; ++s) {
    for (std::size_t i = 0; i < n; ++i) {
      const Row& f = rec.follower(s, i);
      bool switching = false;
      const SlotPQ ref = schedule.at(f.d, i, switching);
      e.maxReferenceMismatch = std::max({e.maxReferenceMismatch, std::abs(f.p - ref.p), std::abs(f.q - ref.q)});
      const double err = rec.slotError(s, i, ref.p, ref.q);
      double x = 0, y = 0;
      rec.path.point(f.d + f.p, f.q, s, x, y);
      e.maxColumnMismatch = std::max(e.maxColumnMismatch, std::abs(std::hypot(f.x - x, f.y - y) - f.errPos));
      if (!switching && f.mode == "static") {
        e.maxStatic = std::max(e.maxStatic, err);
        e.maxThetaStatic = std::max(e.maxThetaStatic, std::abs(wrapAngle(f.theta - rec.path.at(f.d + ref.p, s).theta)));
        ++e.staticRows;
        // The follower's own curvilinear coordinates, by brute force over the leader's poses
        // (every tenth step: the search is long).
        if (s % 10 == 0) {
          const auto pq = rec.path.project(f.x, f.y, f.d + pMin - 50.0, s);
          if (!pq) {
            ADD_FAILURE() << "no projection for f" << i << " at step " << s;
          } else {
            e.maxProjectionError = std::max({e.maxProjectionError, std::abs(pq->first - f.d - ref.p), std::abs(pq->second - ref.q)});
            ++e.projectedRows;
          }
        }
      } else if (switching && f.mode == "switching") {
        e.maxSwitching = std::max(e.maxSwitching, err);
        ++e.switchingRows;
      } else if (!(f.mode == "switching" && schedule.nearStart(f.d, uMax, dt))) {
        ADD_FAILURE() << "f" << i << " at step " << s << " (d " << f.d << ") is " << f.mode << "; the schedule says "
                      << (switching ? "switching" : "static");
      }
      // Step 0 holds no applied controls yet.
      const MotionLimits& lim = limits[1 + i];
      const double slack = 1e-9;
      if (s > 0 && (f.u < lim.uMin * (1 - slack) || f.u > lim.uMax * (1 + slack) || std::abs(f.K) > lim.KMax * (1 + slack)))
        ++e.limitViolations;
    }
  }
  const MotionChecker motion = checkMotion(rec, sc);
  e.motionOk = motion.ok();
  e.motion = motion.ok() ? motion.summary() : motion.report();
  EXPECT_EQ(motion.resolved(), static_cast<std::int64_t>(e.steps * (n + 1)));
  return e;
}

void print(const std::string& name, const Errors& e) {
  std::printf("[ acceptance ] %s: %zu steps in %.2f s wall; max err_pos static %.3g m (%zu rows), switching %.3g m (%zu rows); "
              "max |err_theta| static %.3g rad; (p, q) vs schedule %.3g m, vs brute-force projection %.3g m (%zu rows); "
              "leader rebuild mismatch %.3g m / %.3g rad; err_pos column mismatch %.3g m\n[ acceptance ] %s motion: %s\n",
              name.c_str(), e.steps, e.seconds, e.maxStatic, e.staticRows, e.maxSwitching, e.switchingRows, e.maxThetaStatic,
              e.maxReferenceMismatch, e.maxProjectionError, e.projectedRows, e.maxLeaderMismatch, e.maxLeaderThetaMismatch,
              e.maxColumnMismatch, name.c_str(), e.motion.c_str());
}

void expectCommon(const Errors& e) {
  EXPECT_LT(e.maxLeaderMismatch, 1e-8);
  EXPECT_LT(e.maxColumnMismatch, 1e-8);
  EXPECT_EQ(e.maxReferenceMismatch, 0.0) << "telemetry (p, q) differ from the scenario's slots and schedule";
  EXPECT_EQ(e.limitViolations, 0u);
  EXPECT_TRUE(e.motionOk) << e.motion;
  EXPECT_GT(e.projectedRows, 0u);
}

TEST(Acceptance, PaperFig4StaticErrorBelow1e6FromTelemetry) {
  TempDir dir;
  const Errors e = runAndCheck("paper_fig4.json", dir.path());
  print("paper_fig4", e);
  EXPECT_EQ(e.steps, 18000u);
  EXPECT_GT(e.staticRows, 0u);
  EXPECT_LE(e.maxStatic, 1e-6);
  EXPECT_LE(e.maxThetaStatic, 1e-9);
  EXPECT_LE(e.maxProjectionError, 1e-6);
  EXPECT_EQ(e.switchingRows, 0u);
  EXPECT_LT(e.maxLeaderThetaMismatch, 1e-10);
  expectCommon(e);
}

TEST(Acceptance, ScriptedTurnsTenMinutesStaticErrorBelow1e6FromTelemetry) {
  TempDir dir;
  const Errors e = runAndCheck("scripted_turns.json", dir.path());
  print("scripted_turns", e);
  EXPECT_EQ(e.steps, 36000u) << "10 simulated minutes at 60 Hz";
  EXPECT_LE(e.maxStatic, 1e-6);
  EXPECT_LE(e.maxThetaStatic, 1e-9);
  EXPECT_LE(e.maxProjectionError, 1e-6);
  EXPECT_LT(e.maxLeaderThetaMismatch, 1e-10);
  expectCommon(e);
}

TEST(Acceptance, PaperFig5SwitchesWithinIssue3Bounds) {
  TempDir dir;
  const Errors e = runAndCheck("paper_fig5.json", dir.path());
  print("paper_fig5", e);
  EXPECT_GT(e.switchingRows, 0u);
  EXPECT_LE(e.maxSwitching, 1e-3);
  EXPECT_LE(e.maxStatic, 1e-5);
  EXPECT_LE(e.maxProjectionError, 1e-5);
  expectCommon(e);
}

TEST(Acceptance, PaperFig1AcquireEndsInDistinctSlotsWithinLimitsFromTelemetry) {
  // Five aircraft assembling the vee from scattered poses (Hermite curves, collision checking,
  // waiting motions), one knocked out of its slot at t = 120 s and re-acquiring it.
  TempDir dir;
  const Json sc = loadScenario("paper_fig1_acquire.json");
  writeFile(dir.path() / "fig1.json", sc.dump());
  const DemoResult r = runDemo({"fig1.json", "--out", "run", "--no-render"}, dir.path());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::size_t n = sc["followers"].size();
  const Recorded rec = readRecorded(dir.path() / "run" / "telemetry.csv", n);
  ASSERT_EQ(rec.steps, 10800u);
  EXPECT_LT(rec.path.maxLeaderMismatch(), 1e-8);
  // The disturbance (t = 120 s, follower 2) is applied before step 7201.
  const auto& d = sc["disturbances"][0];
  ASSERT_EQ(d["follower"], 2);
  const std::int64_t disturbedStep = std::llround(d["t"].get<double>() / sc["dt"].get<double>()) + 1;
  const MotionChecker motion = checkMotion(rec, sc, {{3, disturbedStep}});
  EXPECT_TRUE(motion.ok()) << motion.report();
  // The curves that first plans bend around others are replaced by shorter, gentler ones once
  // free, so this scene turns at 0.83 K_max at most (Acquisition.PredictionStamp... and the
  // guarantee scenes drive fallback motions at K_max itself).
  EXPECT_GT(motion.maxCurvatureRatio(), 0.8) << "acquisition curves and waiting motions turn near K_max";
  std::printf("[ acceptance ] paper_fig1_acquire motion: %s\n", motion.summary().c_str());
  // Its static rows hold (p, q) of a vee slot and sit there (error below the 5 mm completion
  // tolerance plus what the curve's last step adds); at the end the five hold five distinct slots,
  // each found by brute-force projection of the follower's own pose.
  std::vector<SlotPQ> vee;
  for (const auto& s : sc["formations"]["vee"]) vee.push_back({s[0].get<double>(), s[1].get<double>()});
  double maxStatic = 0.0;
  std::size_t staticRows = 0, acquiringRows = 0;
  for (std::size_t s = 0; s <= rec.steps; ++s)
    for (std::size_t i = 0; i < n; ++i) {
      const Row& f = rec.follower(s, i);
      const auto slot = std::find_if(vee.begin(), vee.end(), [&](const SlotPQ& v) { return v.p == f.p && v.q == f.q; });
      ASSERT_NE(slot, vee.end()) << "f" << i << " step " << s << ": (p, q) = (" << f.p << ", " << f.q << ") is no vee slot";
      if (f.mode == "acquiring") ++acquiringRows;
      if (f.mode != "static") continue;
      ++staticRows;
      maxStatic = std::max(maxStatic, rec.slotError(s, i, slot->p, slot->q));
    }
  EXPECT_LE(maxStatic, 1e-2);
  EXPECT_GT(acquiringRows, 0u);
  EXPECT_GT(staticRows, 0u);
  std::vector<int> taken(vee.size(), 0);
  for (std::size_t i = 0; i < n; ++i) {
    const Row& f = rec.follower(rec.steps, i);
    EXPECT_EQ(f.mode, "static") << "f" << i;
    const auto pq = rec.path.project(f.x, f.y, f.d - 400.0, rec.steps);
    ASSERT_TRUE(pq.has_value()) << "f" << i;
    for (std::size_t k = 0; k < vee.size(); ++k)
      if (std::abs(pq->first - f.d - vee[k].p) <= 1e-2 && std::abs(pq->second - vee[k].q) <= 1e-2) ++taken[k];
  }
  for (std::size_t k = 0; k < vee.size(); ++k) EXPECT_EQ(taken[k], 1) << "vee slot " << k;
  std::printf("[ acceptance ] paper_fig1_acquire: %zu acquiring rows, %zu static rows within %.3g m of their slots\n",
              acquiringRows, staticRows, maxStatic);
}

}  // namespace
