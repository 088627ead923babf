// Every check of a TeamSpec, naming the bad field: checkSpec() for callers that only validate
// (the scenario loader), detail::checkSpecFacts() for Team's constructor, which is built from what
// the checks derive.
#include "team/spec_check.h"

#include <formations/spec_check.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <string>
#include <utility>
#include <vector>

namespace formations {

namespace {

void requirePositive(double v, const std::string& path, const char* what, double maxValue = 1e9, double minValue = 1e-9) {
  if (!finite(v) || !(v > 0.0)) throw ConfigError(path, std::string("must be a finite number > 0 (") + what + "), got " + num(v));
  // Tiny (e.g. denormal) values make ratios overflow: below this nothing physical is meant.
  if (v < minValue) throw ConfigError(path, std::string("must be >= ") + num(minValue) + " (" + what + "), got " + num(v));
  // Far beyond any vehicle, and far enough from overflow that products of them stay finite.
  if (v > maxValue) throw ConfigError(path, std::string("must be <= ") + num(maxValue) + " (" + what + "), got " + num(v));
}

void requireCoordinate(double v, const std::string& path, const char* what) {
  if (!finite(v) || std::abs(v) > 1e9)
    throw ConfigError(path, std::string("must be a finite number with |value| <= 1e9 (") + what + "), got " + num(v));
}

}  // namespace

namespace detail {

void checkThreads(int threads) {
  if (threads < 0 || threads > kMaxThreads)
    throw ConfigError("threads", "must be an integer in [0, " + std::to_string(kMaxThreads) +
                                     "] (threads that advance the followers; 0: one per hardware core), got " +
                                     std::to_string(threads));
}

SpecFacts checkSpecFacts(const TeamSpec& spec) {
  SpecFacts out;
  // --- vehicle types
  if (spec.vehicleTypes.empty()) throw ConfigError("vehicle_types", "at least one vehicle type is needed");
  std::map<std::string, int> typeIndex;
  for (std::size_t k = 0; k < spec.vehicleTypes.size(); ++k) {
    const VehicleType& t = spec.vehicleTypes[k];
    const std::string path = "vehicle_types." + t.name;
    if (t.name.empty()) throw ConfigError("vehicle_types", "a vehicle type needs a non-empty name");
    if (!typeIndex.emplace(t.name, static_cast<int>(k)).second) throw ConfigError(path, "duplicate vehicle type name");
    requirePositive(t.limits.u_min, path + ".u_min", "minimum speed, m/s", 1e5, 1e-6);
    requirePositive(t.limits.u_max, path + ".u_max", "maximum speed, m/s", 1e5, 1e-6);
    if (!(t.limits.u_max > t.limits.u_min))
      throw ConfigError(path + ".u_max", "must be > u_min = " + num(t.limits.u_min) + " (maximum speed, m/s), got " + num(t.limits.u_max));
    requirePositive(t.limits.K_max, path + ".K_max", "maximum curvature, 1/m", 1e3);
    requirePositive(t.length, path + ".length", "m", 1e5, 1e-6);
    requirePositive(t.width, path + ".width", "m", 1e5, 1e-6);
    requirePositive(t.height, path + ".height", "m", 1e5, 1e-6);
    requirePositive(t.radius, path + ".radius", "m", 1e5, 1e-6);
  }
  auto findType = [&](const std::string& name, const std::string& path) {
    auto it = typeIndex.find(name);
    if (it == typeIndex.end()) {
      std::string known;
      for (auto& [n, i] : typeIndex) known += (known.empty() ? "" : ", ") + n;
      throw ConfigError(path, "unknown vehicle type '" + name + "' (known: " + known + ")");
    }
    return it->second;
  };
  out.leaderType = findType(spec.leaderType, "leader.type");
  const Pose2& lp = spec.leaderPose;
  requireCoordinate(lp.x, "leader.pose[0]", "x, m");
  requireCoordinate(lp.y, "leader.pose[1]", "y, m");
  requireCoordinate(lp.theta, "leader.pose[2]", "heading, rad");
  requireCoordinate(spec.leaderDistance, "leader.distance", "leader arc length at t = 0, m");
  if (!spec.controller) throw ConfigError("leader.controller", "a leader controller is required");
  requirePositive(spec.historyMargin, "history_margin", "m", 1e7);
  if (spec.piecesPerStep < 1 || spec.piecesPerStep > 1024)
    throw ConfigError("pieces_per_step", "must be an integer in [1, 1024] (sub-pieces per step while switching), got " +
                                             std::to_string(spec.piecesPerStep));
  if (spec.planBudget < 1 || spec.planBudget > kMaxPlanBudget)
    throw ConfigError("plan_budget", "must be an integer in [1, " + std::to_string(kMaxPlanBudget) +
                                         "] (first-plan attempts per step), got " + std::to_string(spec.planBudget));
  requirePositive(spec.maxPieceLength, "max_piece_length", "m of leader distance", 1e6, 1e-6);
  checkThreads(spec.threads);

  // --- formations
  const std::size_t n = spec.followers.size();
  if (spec.formations.empty()) throw ConfigError("formations", "at least one formation is needed");
  std::map<std::string, int> formationIndex;
  for (std::size_t k = 0; k < spec.formations.size(); ++k) {
    const Formation& f = spec.formations[k];
    const std::string path = "formations." + f.name;
    if (f.name.empty()) throw ConfigError("formations", "a formation needs a non-empty name");
    if (!formationIndex.emplace(f.name, static_cast<int>(k)).second) throw ConfigError(path, "duplicate formation name");
    if (f.slots.size() < n)
      throw ConfigError(path, "has " + std::to_string(f.slots.size()) + " slots but there are " + std::to_string(n) +
                                  " followers (slot i belongs to follower i)");
    for (std::size_t i = 0; i < f.slots.size(); ++i) {
      const Slot& s = f.slots[i];
      const std::string sp = path + "[" + std::to_string(i) + "]";
      requireCoordinate(s.p, sp + "[0]", "p, m");
      requireCoordinate(s.q, sp + "[1]", "q, m");
      if (s.p > 0.0) throw ConfigError(sp + "[0]", "p must be <= 0 (behind the leader, m), got " + num(s.p));
    }
  }

  // --- followers
  out.types.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::string path = "followers[" + std::to_string(i) + "]";
    out.types[i] = findType(spec.followers[i].type, path + ".type");
    if (const auto& pose = spec.followers[i].pose) {
      requireCoordinate(pose->x, path + ".pose[0]", "x, m");
      requireCoordinate(pose->y, path + ".pose[1]", "y, m");
      requireCoordinate(pose->theta, path + ".pose[2]", "heading, rad");
    }
  }

  // --- schedule
  auto lookupFormation = [&](const std::string& name, const std::string& path) {
    auto it = formationIndex.find(name);
    if (it == formationIndex.end()) {
      std::string known;
      for (auto& [nm, i] : formationIndex) known += (known.empty() ? "" : ", ") + nm;
      throw ConfigError(path, "unknown formation '" + name + "' (known: " + known + ")");
    }
    return it->second;
  };
  out.formation = 0;
  for (std::size_t k = 0; k < spec.schedule.size(); ++k) {
    const ScheduleEntry& e = spec.schedule[k];
    const std::string path = "schedule[" + std::to_string(k) + "]";
    const int f = lookupFormation(e.formation, path + ".formation");
    requireCoordinate(e.at, path + ".at", "leader distance, m");
    if (!finite(e.over) || e.over < 0.0 || e.over > 1e9) throw ConfigError(path + ".over", "must be a distance in [0, 1e9], m");
    if (e.over > 0.0 && e.over < kMinSwitchLength)
      throw ConfigError(path + ".over", "must be 0 or >= " + num(kMinSwitchLength) + " (leader distance, m), got " + num(e.over));
    if (k == 0) {
      if (e.at != 0.0 || e.over != 0.0)
        throw ConfigError(path, "the first entry picks the initial formation: it needs at = 0 and no 'over'");
      out.formation = f;
      continue;
    }
    const ScheduleEntry& prev = spec.schedule[k - 1];
    if (!(e.over > 0.0)) throw ConfigError(path + ".over", "a switch needs over > 0 (leader distance, m)");
    if (e.at < prev.at + prev.over)
      throw ConfigError(path + ".at", "must be >= " + num(prev.at + prev.over) +
                                          " (the previous switch ends there; overlapping switches are not supported)");
    out.pending.push_back({e, f, false});
  }

  // --- slots whose vehicles' footprints overlap on a straight path (boxes along the heading)
  for (const Formation& f : spec.allowOverlappingSlots ? std::vector<Formation>{} : spec.formations) {
    const VehicleType& lt = spec.vehicleTypes[out.leaderType];
    struct Body {
      double p, q, length, width;
      int slot;  // -1: the leader
    };
    std::vector<Body> bodies;
    if (spec.leaderBody) bodies.push_back({0.0, 0.0, lt.length, lt.width, -1});
    double longest = lt.length, widest = spec.leaderBody ? lt.width : 0.0, maxAbsQ = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      const VehicleType& t = spec.vehicleTypes[out.types[i]];
      bodies.push_back({f.slots[i].p, f.slots[i].q, t.length, t.width, static_cast<int>(i)});
      longest = std::max(longest, t.length);
      widest = std::max(widest, t.width);
      maxAbsQ = std::max(maxAbsQ, std::abs(f.slots[i].q));
    }
    std::sort(bodies.begin(), bodies.end(), [](const Body& x, const Body& y) { return x.p > y.p || (x.p == y.p && x.slot < y.slot); });
    const std::string path = "formations." + f.name;
    auto name = [&](const Body& b) { return b.slot < 0 ? std::string("the leader (slot [0, 0])") : path + "[" + std::to_string(b.slot) + "]"; };
    auto overlap = [&](std::size_t x, std::size_t y) {
      const Body& a = bodies[x];
      const Body& b = bodies[y];
      const double dp = std::abs(a.p - b.p), dq = std::abs(a.q - b.q);
      return dp < 0.5 * (a.length + b.length) && dq < 0.5 * (a.width + b.width);
    };
    // The first overlapping pair (x, y) in the order of a walk over every y > x up to `longest`
    // behind x, found in columns of q: bodies whose |Δq| is below the widest width lie in the
    // same or a neighbouring column (columns a little wider than that, and wide enough that
    // q / width rounds to far less than a column).
    const double column = std::max(widest, 1e-6 * maxAbsQ) * (1.0 + 1e-6);
    std::vector<std::pair<long long, std::size_t>> byColumn;
    byColumn.reserve(bodies.size());
    for (std::size_t y = 0; y < bodies.size(); ++y) byColumn.push_back({static_cast<long long>(std::floor(bodies[y].q / column)), y});
    std::sort(byColumn.begin(), byColumn.end());
    for (std::size_t x = 0; x < bodies.size(); ++x) {
      const std::size_t yEnd = static_cast<std::size_t>(
          std::partition_point(bodies.begin() + static_cast<std::ptrdiff_t>(x + 1), bodies.end(),
                               [&](const Body& b) { return bodies[x].p - b.p < longest; }) -
          bodies.begin());
      std::size_t first = yEnd;
      const long long c = static_cast<long long>(std::floor(bodies[x].q / column));
      for (long long k = c - 1; k <= c + 1; ++k) {
        auto it = std::lower_bound(byColumn.begin(), byColumn.end(), std::pair<long long, std::size_t>{k, x + 1});
        for (; it != byColumn.end() && it->first == k && it->second < first; ++it)
          if (overlap(x, it->second)) {
            first = it->second;
            break;
          }
      }
      if (first == yEnd) continue;
      const Body& a = bodies[x];
      const Body& b = bodies[first];
      const double dp = std::abs(a.p - b.p), dq = std::abs(a.q - b.q);
      const double needP = 0.5 * (a.length + b.length), needQ = 0.5 * (a.width + b.width);
      const Body& later = a.slot < b.slot ? b : a;
      const Body& other = a.slot < b.slot ? a : b;
      throw ConfigError(name(later), "the footprints of its vehicle and of " + name(other) +
                                         " overlap: their centres are " + num(std::hypot(dp, dq)) + " m apart (|Δp| = " +
                                         num(dp) + " m, |Δq| = " + num(dq) + " m); they need |Δp| >= " + num(needP) +
                                         " m or |Δq| >= " + num(needQ) + " m (half their lengths, widths)");
    }
  }

  // --- admissible set over every slot a follower can hold (any formation, and by monotonicity
  // of the smoothstep any q between two of them)
  std::vector<control::AdmissibleMember> members;
  for (const Formation& f : spec.formations)
    for (std::size_t i = 0; i < n; ++i) members.push_back({f.slots[i].q, spec.vehicleTypes[out.types[i]].limits});
  const control::VehicleLimits& leaderLimits = spec.vehicleTypes[out.leaderType].limits;
  out.admissible = control::AdmissibleLeaderSet(leaderLimits, members);
  if (!out.admissible.feasible())
    throw ConfigError("followers", "no leader speed keeps every follower within its speed limits even on a straight line "
                                   "(the speed ranges of the leader and follower types do not overlap)");
  if (!(out.admissible.curvatureBound() > 0.0))
    throw ConfigError("formations", "the leader could not turn at all without some follower leaving its limits "
                                    "(a slot is too far out for its vehicle type); bring |q| in");

  // --- clearance: curvilinear slots crowd on the inside of a turn, and the bodies turn with
  // the path; the leader may turn only as far as no two footprints of a formation meet.
  out.clearance.limitK = out.admissible.curvatureBound();
  for (std::size_t fi = 0; fi < spec.formations.size(); ++fi) {
    const Formation& f = spec.formations[fi];
    const VehicleType& lt = spec.vehicleTypes[out.leaderType];
    // The leader (if it has a body) is member 0, follower i member i + first.
    const int first = spec.leaderBody ? 1 : 0;
    std::vector<control::ClearanceMember> members;
    const double gap = control::kClearanceGap;
    if (spec.leaderBody) members.push_back({0.0, 0.0, lt.length + gap, lt.width + gap});
    for (std::size_t i = 0; i < n; ++i) {
      const VehicleType& t = spec.vehicleTypes[out.types[i]];
      members.push_back({f.slots[i].p, f.slots[i].q, t.length + gap, t.width + gap});
    }
    const control::ClearanceBound b = control::clearanceBound(members, std::min(out.clearance.K, out.clearance.limitK), spec.allowOverlappingSlots);
    if (b.K < out.clearance.K) {
      out.clearance.K = b.K;
      out.clearance.formation = static_cast<int>(fi);
      out.clearance.a = b.a - first;
      out.clearance.b = b.b - first;
      if (out.clearance.a > out.clearance.b) std::swap(out.clearance.a, out.clearance.b);
      out.clearance.contactK = b.contactK;
    }
  }
  if (out.clearance.formation >= 0) {
    const TeamClearance& c = out.clearance;
    const std::string where = "formations." + spec.formations[c.formation].name;
    const std::string first = c.a < 0 ? std::string("the leader (slot [0, 0])") : where + "[" + std::to_string(c.a) + "]";
    if (!(c.K > 0.0))
      throw ConfigError(where + "[" + std::to_string(c.b) + "]",
                        "the footprints of " + first + " and this slot touch: the leader could not turn at all "
                        "without them meeting; move the slots apart");
    out.admissible.narrowCurvature(c.K);
  }

  out.minP = 0.0;
  for (const Formation& f : spec.formations)
    for (std::size_t i = 0; i < n; ++i) out.minP = std::min(out.minP, f.slots[i].p);
  return out;
}

}  // namespace detail

void checkSpec(const TeamSpec& spec) { (void)detail::checkSpecFacts(spec); }

}  // namespace formations
