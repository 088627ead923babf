#include "sweep_run.h"

#include "scenario_run.h"

#include <time.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <set>
#include <utility>
#include <vector>

namespace formations::demo {

namespace {

struct Point {
  double x, y;
};
using Corners = std::array<Point, 4>;

Corners cornersOf(const geometry::Pose2& p, double length, double width) noexcept {
  const double c = std::cos(p.theta), s = std::sin(p.theta), hx = length / 2, hy = width / 2;
  Corners k{};
  const double sx[4] = {1, -1, -1, 1}, sy[4] = {1, 1, -1, -1};
  for (int i = 0; i < 4; ++i) k[i] = {p.x + sx[i] * hx * c - sy[i] * hy * s, p.y + sx[i] * hx * s + sy[i] * hy * c};
  return k;
}

double pointSegment(const Point& p, const Point& a, const Point& b) noexcept {
  const double ex = b.x - a.x, ey = b.y - a.y, l2 = ex * ex + ey * ey;
  const double t = l2 > 0 ? std::clamp(((p.x - a.x) * ex + (p.y - a.y) * ey) / l2, 0.0, 1.0) : 0.0;
  return std::hypot(p.x - a.x - t * ex, p.y - a.y - t * ey);
}

// Whether some edge normal of `a` separates the two convex quadrilaterals.
bool separatedByEdgeOf(const Corners& a, const Corners& b) noexcept {
  for (int i = 0; i < 4; ++i) {
    const Point& p = a[i];
    const Point& q = a[(i + 1) % 4];
    const double nx = q.y - p.y, ny = p.x - q.x;  // outward for counter-clockwise corners
    bool allOutside = true;
    for (const Point& v : b) allOutside = allOutside && (v.x - p.x) * nx + (v.y - p.y) * ny > 0;
    if (allOutside) return true;
  }
  return false;
}

double cpuSeconds() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

}  // namespace

double footprintDistance(const geometry::Pose2& a, double lengthA, double widthA, const geometry::Pose2& b, double lengthB,
                         double widthB) noexcept {
  const Corners ka = cornersOf(a, lengthA, widthA), kb = cornersOf(b, lengthB, widthB);
  if (!separatedByEdgeOf(ka, kb) && !separatedByEdgeOf(kb, ka)) return 0.0;  // two rectangles meet unless an edge separates them
  // Apart: the distance is reached at a corner of one and an edge of the other.
  double best = std::numeric_limits<double>::infinity();
  for (int i = 0; i < 4; ++i)
    for (int e = 0; e < 4; ++e) {
      best = std::min(best, pointSegment(ka[i], kb[e], kb[(e + 1) % 4]));
      best = std::min(best, pointSegment(kb[i], ka[e], ka[(e + 1) % 4]));
    }
  return best;
}

double smallestClearance(const Team& team, bool virtualLeader) {
  struct Body {
    geometry::Pose2 pose;
    double length, width, reach;  // reach: half the diagonal, m
  };
  std::vector<Body> bodies;
  auto add = [&](const geometry::Pose2& pose, int type) {
    const VehicleType& v = team.vehicleTypes()[type];
    bodies.push_back({pose, v.length, v.width, 0.5 * std::hypot(v.length, v.width)});
  };
  if (!virtualLeader) add(team.leaderPose(), team.leaderType());
  for (const FollowerState& f : team.followers()) add(f.pose, f.type);
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < bodies.size(); ++i)
    for (std::size_t j = i + 1; j < bodies.size(); ++j) {
      const Body &a = bodies[i], &b = bodies[j];
      // The centres' distance less both reaches is a lower bound: skip pairs that cannot beat `best`.
      if (std::hypot(a.pose.x - b.pose.x, a.pose.y - b.pose.y) - a.reach - b.reach >= best) continue;
      best = std::min(best, footprintDistance(a.pose, a.length, a.width, b.pose, b.length, b.width));
    }
  return best;
}

SweepOutcome runSweepScene(const scenario::Scenario& sc, const char* program) {
  SweepOutcome out;
  RunWorld world(sc, program);
  bullet::FormationAction& action = world.action();
  const Team& team = world.team();
  if (world.checker()) out.inflation = world.checker()->inflation();
  scenario::FormationTime formation;
  std::set<std::pair<int, int>> pairs;
  auto countContacts = [&] {
    if (!action.contacts().empty()) ++out.contactSteps;
    for (const bullet::VehicleContact& c : action.contacts()) pairs.insert({c.a, c.b});
  };
  formation.observe(team);
  out.minClearance = smallestClearance(team, sc.virtualLeader);
  action.team().clearEvents();
  const std::int64_t steps = sc.steps();
  for (std::int64_t k = 0; k < steps; ++k) {
    if (receivedSignal()) {
      out.interrupted = true;
      break;
    }
    const double cpu = cpuSeconds();
    world.step();
    out.worstStepCpuMs = std::max(out.worstStepCpuMs, 1e3 * (cpuSeconds() - cpu));
    out.worstStepQueries = std::max(out.worstStepQueries, team.stepChecks());
    formation.observe(team);
    countContacts();  // the pass of this step, over the poses the previous step wrote
    out.minClearance = std::min(out.minClearance, smallestClearance(team, sc.virtualLeader));
    action.team().clearEvents();
  }
  action.detectContactsNow();  // the final poses, which no step's pass saw
  countContacts();
  world.stop();
  out.formationTime = formation.formationTime();
  out.contactPairs = static_cast<std::int64_t>(pairs.size());
  return out;
}

}  // namespace formations::demo
