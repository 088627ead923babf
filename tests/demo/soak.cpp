// formations_soak: a long simulated run without rendering (scripts/soak). It loads a scenario
// (default assets/scenarios/paper_fig4.json: a static vee of five followers behind a waypoint
// leader that turns at every waypoint and loops), runs it as formation_demo --no-render does (a
// Bullet world stepped with one fixed substep per call, the team as a FormationAction) for
// --hours simulated hours, whatever the scenario's own duration, and prints after every
// simulated hour the process's resident memory (VmRSS of /proc/self/status) and the largest
// ground-truth position error (paper IV.A, scenario::groundTruth) of followers in static mode.
// --start-distance D starts the leader's arc length at D m (the schedule moved with it), as if
// the run had already gone that far: the motion is the same, only the arc-length values grow.
//
// Exit 0 when RSS at the end <= RSS at 1 h + --rss-slack-kib (default 1024) and the largest
// static error <= --max-error m (default 1e-6), and no follower control left its limits;
// 1 otherwise; 2 for bad arguments or a bad scenario.
#include <formations/bullet/formation_action.h>
#include <formations/scenario/scenario.h>
#include <formations/scenario/telemetry.h>

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

namespace {

constexpr const char* kProgram = "formations_soak";

// Resident set size of this process, KiB (VmRSS of /proc/self/status), or −1 if unreadable.
long residentKiB() {
  std::ifstream status("/proc/self/status");
  std::string line;
  while (std::getline(status, line))
    if (line.rfind("VmRSS:", 0) == 0) return std::strtol(line.c_str() + 6, nullptr, 10);
  return -1;
}

bool parseNumber(const char* text, double& out) {
  char* end = nullptr;
  out = std::strtod(text, &end);
  return end != text && *end == '\0' && std::isfinite(out);
}

int usage(const std::string& why) {
  std::fprintf(stderr,
               "%s: %s\nusage: %s [--scenario FILE] [--hours H] [--rss-slack-kib N] [--max-error M] [--start-distance D]\n"
               "  defaults: assets/scenarios/paper_fig4.json, 24 h, 1024 KiB, 1e-6 m, 0 m\n",
               kProgram, why.c_str(), kProgram);
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  std::string file = std::string(FORMATIONS_ASSETS_DIR) + "/scenarios/paper_fig4.json";
  double hours = 24.0, slackKiB = 1024.0, maxError = 1e-6, startDistance = 0.0;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return usage("unknown flag or missing value: " + a);
    const char* v = argv[++i];
    if (a == "--scenario") {
      file = v;
    } else if (a == "--hours") {
      if (!parseNumber(v, hours) || !(hours >= 1.0) || hours > 1e4) return usage("--hours: a number from 1 to 1e4");
    } else if (a == "--rss-slack-kib") {
      if (!parseNumber(v, slackKiB) || slackKiB < 0.0) return usage("--rss-slack-kib: a number >= 0");
    } else if (a == "--max-error") {
      if (!parseNumber(v, maxError) || maxError < 0.0) return usage("--max-error: a number >= 0, m");
    } else if (a == "--start-distance") {
      if (!parseNumber(v, startDistance) || std::abs(startDistance) > 1e9) return usage("--start-distance: a number in [-1e9, 1e9], m");
    } else {
      return usage("unknown flag: " + a);
    }
  }

  formations::scenario::Scenario sc;
  try {
    sc = formations::scenario::loadScenario(file);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s: %s\n", kProgram, e.what());
    return 2;
  }
  sc.team.leaderDistance = startDistance;
  for (std::size_t k = 1; k < sc.team.schedule.size(); ++k) sc.team.schedule[k].at += startDistance;
  const auto stepsPerHour = static_cast<std::int64_t>(std::llround(3600.0 / sc.dt));
  const auto hoursRun = static_cast<std::int64_t>(std::llround(hours));

  btDefaultCollisionConfiguration collisionConfig;
  btCollisionDispatcher dispatcher(&collisionConfig);
  btDbvtBroadphase broadphase;
  broadphase.setVelocityPrediction(0.5);  // as formation_demo
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &collisionConfig);
  world.setGravity(btVector3(0.0, 0.0, -9.81));
  formations::bullet::ActionOptions options;
  options.virtualLeader = sc.virtualLeader;
  options.fixedTimeStep = sc.dt;
  formations::bullet::FormationAction action(world, std::make_unique<formations::Team>(sc.team), options);
  const formations::Team& team = action.team();
  world.addAction(&action);

  std::printf("%s: %s, %zu followers, dt %.9g s, %lld h = %lld steps\n", kProgram, sc.name.c_str(),
              team.followers().size(), sc.dt, static_cast<long long>(hoursRun),
              static_cast<long long>(hoursRun * stepsPerHour));
  std::printf("%6s %12s %10s %14s %14s %12s %12s %14s %10s\n", "hour", "steps", "rss_kib", "max_static_m",
              "hour_static_m", "now_along_m", "now_across_m", "leader_d_m", "wall_s");
  const auto start = std::chrono::steady_clock::now();
  long rssAtHour1 = -1, rss = -1;
  double maxStatic = 0.0;
  std::int64_t nonStatic = 0;  // follower-steps outside static mode (the vee starts in its slots)
  for (std::int64_t hour = 1; hour <= hoursRun; ++hour) {
    double hourStatic = 0.0;
    for (std::int64_t k = 0; k < stepsPerHour; ++k) {
      world.stepSimulation(sc.dt, 1, sc.dt);
      const auto& fs = team.followers();
      for (std::size_t i = 0; i < fs.size(); ++i) {
        if (fs[i].mode != formations::FollowerMode::kStatic) {
          ++nonStatic;
          continue;
        }
        hourStatic = std::max(hourStatic, formations::scenario::groundTruth(team, i).errPos);
      }
    }
    action.team().clearEvents();  // the store is bounded anyway; totals stay
    maxStatic = std::max(maxStatic, hourStatic);
    // The worst follower now, its error split along and across the path at its reference
    // point (a drift along the path points at arc-length precision, across at the lateral law).
    double along = 0.0, across = 0.0, worst = -1.0;
    for (std::size_t i = 0; i < team.followers().size(); ++i) {
      const formations::FollowerState& f = team.followers()[i];
      const double sRef = team.leaderDistance() + f.reference.p;
      const Eigen::Vector2d truth = team.path().pointAt(sRef, f.reference.q);
      const double heading = team.path().poseAt(sRef).theta;
      const Eigen::Vector2d e = f.pose.position() - truth;
      if (e.norm() > worst) {
        worst = e.norm();
        along = e.x() * std::cos(heading) + e.y() * std::sin(heading);
        across = -e.x() * std::sin(heading) + e.y() * std::cos(heading);
      }
    }
    rss = residentKiB();
    if (hour == 1) rssAtHour1 = rss;
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
    std::printf("%6lld %12lld %10ld %14.3e %14.3e %12.3e %12.3e %14.6g %10.1f\n", static_cast<long long>(hour),
                static_cast<long long>(team.stepCount()), rss, maxStatic, hourStatic, along, across,
                team.leaderDistance(), wall);
    std::fflush(stdout);
  }
  world.removeAction(&action);

  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::int64_t violations = team.limitViolations();
  const bool rssOk = rssAtHour1 > 0 && rss > 0 && static_cast<double>(rss) <= static_cast<double>(rssAtHour1) + slackKiB;
  const bool errorOk = maxStatic <= maxError && nonStatic == 0;
  std::printf("%s: simulated %.6g s (%lld steps, leader distance %.6g m) in %.1f s wall\n", kProgram, team.time(),
              static_cast<long long>(team.stepCount()), team.leaderDistance(), wall);
  std::printf("%s: RSS %ld KiB at 1 h, %ld KiB at %lld h (limit %.0f KiB): %s\n", kProgram, rssAtHour1, rss,
              static_cast<long long>(hoursRun), static_cast<double>(rssAtHour1) + slackKiB, rssOk ? "flat" : "GREW");
  std::printf("%s: max static err_pos %.3e m (limit %.3g m), follower-steps not static %lld: %s\n", kProgram, maxStatic,
              maxError, static_cast<long long>(nonStatic), errorOk ? "ok" : "FAILED");
  std::printf("%s: limit violations %lld, vehicle contact substeps %lld\n", kProgram, static_cast<long long>(violations),
              static_cast<long long>(action.contactSteps()));
  return rssOk && errorOk && violations == 0 ? 0 : 1;
}
