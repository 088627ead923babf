// Team's constructor: validates the spec (naming the bad field), assigns slots and sets the
// initial state.
#include "team/internal.h"

#include <map>
#include <thread>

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

Team::Team(TeamSpec spec) : spec_(std::move(spec)) {
  // --- vehicle types
  if (spec_.vehicleTypes.empty()) throw ConfigError("vehicle_types", "at least one vehicle type is needed");
  std::map<std::string, int> typeIndex;
  for (std::size_t k = 0; k < spec_.vehicleTypes.size(); ++k) {
    const VehicleType& t = spec_.vehicleTypes[k];
    const std::string path = "vehicle_types." + t.name;
    if (t.name.empty()) throw ConfigError("vehicle_types", "a vehicle type needs a non-empty name");
    if (!typeIndex.emplace(t.name, static_cast<int>(k)).second) throw ConfigError(path, "duplicate vehicle type name");
    requirePositive(t.limits.u_min, path + ".u_min", "minimum speed, m/s", 1e5, 1e-6);
    requirePositive(t.limits.u_max, path + ".u_max", "maximum speed, m/s", 1e5, 1e-6);
    if (!(t.limits.u_max > t.limits.u_min))
      throw ConfigError(path + ".u_max", "must be > u_min = " + num(t.limits.u_min) + ", got " + num(t.limits.u_max));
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
  bounds_.leaderType = findType(spec_.leaderType, "leader.type");
  const Pose2& lp = spec_.leaderPose;
  requireCoordinate(lp.x, "leader.pose[0]", "x, m");
  requireCoordinate(lp.y, "leader.pose[1]", "y, m");
  requireCoordinate(lp.theta, "leader.pose[2]", "heading, rad");
  requireCoordinate(spec_.leaderDistance, "leader.distance", "leader arc length at t = 0, m");
  if (!spec_.controller) throw ConfigError("leader.controller", "a leader controller is required");
  requirePositive(spec_.historyMargin, "history_margin", "m", 1e7);
  if (spec_.piecesPerStep < 1 || spec_.piecesPerStep > 1024)
    throw ConfigError("pieces_per_step", "must be an integer in [1, 1024], got " + std::to_string(spec_.piecesPerStep));
  requirePositive(spec_.maxPieceLength, "max_piece_length", "m of leader distance", 1e6, 1e-6);
  if (spec_.threads < 0 || spec_.threads > kMaxThreads) setThreads(spec_.threads);  // throws, naming the field

  // --- formations
  const std::size_t n = spec_.followers.size();
  if (spec_.formations.empty()) throw ConfigError("formations", "at least one formation is needed");
  std::map<std::string, int> formationIndex;
  for (std::size_t k = 0; k < spec_.formations.size(); ++k) {
    const Formation& f = spec_.formations[k];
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
      if (s.p > 0.0) throw ConfigError(sp + "[0]", "p must be <= 0 (behind the leader), got " + num(s.p));
    }
  }

  // --- followers
  followers_.resize(n);
  internal_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::string path = "followers[" + std::to_string(i) + "]";
    followers_[i].type = findType(spec_.followers[i].type, path + ".type");
    if (const auto& pose = spec_.followers[i].pose) {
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
  schedule_.formation = 0;
  for (std::size_t k = 0; k < spec_.schedule.size(); ++k) {
    const ScheduleEntry& e = spec_.schedule[k];
    const std::string path = "schedule[" + std::to_string(k) + "]";
    const int f = lookupFormation(e.formation, path + ".formation");
    requireCoordinate(e.at, path + ".at", "leader distance, m");
    if (!finite(e.over) || e.over < 0.0 || e.over > 1e9) throw ConfigError(path + ".over", "must be a distance in [0, 1e9], m");
    if (e.over > 0.0 && e.over < kMinSwitchLength)
      throw ConfigError(path + ".over", "must be 0 or >= " + num(kMinSwitchLength) + " (leader distance, m), got " + num(e.over));
    if (k == 0) {
      if (e.at != 0.0 || e.over != 0.0)
        throw ConfigError(path, "the first entry picks the initial formation: it needs at = 0 and no 'over'");
      schedule_.formation = f;
      continue;
    }
    const ScheduleEntry& prev = spec_.schedule[k - 1];
    if (!(e.over > 0.0)) throw ConfigError(path + ".over", "a switch needs over > 0 (leader distance, m)");
    if (e.at < prev.at + prev.over)
      throw ConfigError(path + ".at", "must be >= " + num(prev.at + prev.over) +
                                          " (the previous switch ends there; overlapping switches are not supported)");
    schedule_.pending.push_back({e, f, false});
  }

  // --- slots whose vehicles' footprints overlap on a straight path (boxes along the heading)
  for (const Formation& f : spec_.allowOverlappingSlots ? std::vector<Formation>{} : spec_.formations) {
    const VehicleType& lt = spec_.vehicleTypes[bounds_.leaderType];
    struct Body {
      double p, q, length, width;
      int slot;  // -1: the leader
    };
    std::vector<Body> bodies;
    if (spec_.leaderBody) bodies.push_back({0.0, 0.0, lt.length, lt.width, -1});
    double longest = lt.length;
    for (std::size_t i = 0; i < n; ++i) {
      const VehicleType& t = spec_.vehicleTypes[followers_[i].type];
      bodies.push_back({f.slots[i].p, f.slots[i].q, t.length, t.width, static_cast<int>(i)});
      longest = std::max(longest, t.length);
    }
    std::sort(bodies.begin(), bodies.end(), [](const Body& x, const Body& y) { return x.p > y.p || (x.p == y.p && x.slot < y.slot); });
    const std::string path = "formations." + f.name;
    auto name = [&](const Body& b) { return b.slot < 0 ? std::string("the leader (slot [0, 0])") : path + "[" + std::to_string(b.slot) + "]"; };
    for (std::size_t x = 0; x < bodies.size(); ++x)
      for (std::size_t y = x + 1; y < bodies.size() && bodies[x].p - bodies[y].p < longest; ++y) {
        const Body& a = bodies[x];
        const Body& b = bodies[y];
        const double dp = std::abs(a.p - b.p), dq = std::abs(a.q - b.q);
        const double needP = 0.5 * (a.length + b.length), needQ = 0.5 * (a.width + b.width);
        if (!(dp < needP && dq < needQ)) continue;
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
  for (const Formation& f : spec_.formations)
    for (std::size_t i = 0; i < n; ++i) members.push_back({f.slots[i].q, spec_.vehicleTypes[followers_[i].type].limits});
  const control::VehicleLimits& leaderLimits = spec_.vehicleTypes[bounds_.leaderType].limits;
  bounds_.admissible = control::AdmissibleLeaderSet(leaderLimits, members);
  if (!bounds_.admissible.feasible())
    throw ConfigError("followers", "no leader speed keeps every follower within its speed limits even on a straight line "
                                   "(the speed ranges of the leader and follower types do not overlap)");
  if (!(bounds_.admissible.curvatureBound() > 0.0))
    throw ConfigError("formations", "the leader could not turn at all without some follower leaving its limits "
                                    "(a slot is too far out for its vehicle type); bring |q| in");

  // --- clearance: curvilinear slots crowd on the inside of a turn, and the bodies turn with
  // the path; the leader may turn only as far as no two footprints of a formation meet.
  bounds_.clearance.limitK = bounds_.admissible.curvatureBound();
  for (std::size_t fi = 0; fi < spec_.formations.size(); ++fi) {
    const Formation& f = spec_.formations[fi];
    const VehicleType& lt = spec_.vehicleTypes[bounds_.leaderType];
    // The leader (if it has a body) is member 0, follower i member i + first.
    const int first = spec_.leaderBody ? 1 : 0;
    std::vector<control::ClearanceMember> members;
    const double gap = control::kClearanceGap;
    if (spec_.leaderBody) members.push_back({0.0, 0.0, lt.length + gap, lt.width + gap});
    for (std::size_t i = 0; i < n; ++i) {
      const VehicleType& t = spec_.vehicleTypes[followers_[i].type];
      members.push_back({f.slots[i].p, f.slots[i].q, t.length + gap, t.width + gap});
    }
    const control::ClearanceBound b = control::clearanceBound(members, std::min(bounds_.clearance.K, bounds_.clearance.limitK), spec_.allowOverlappingSlots);
    if (b.K < bounds_.clearance.K) {
      bounds_.clearance.K = b.K;
      bounds_.clearance.formation = static_cast<int>(fi);
      bounds_.clearance.a = b.a - first;
      bounds_.clearance.b = b.b - first;
      if (bounds_.clearance.a > bounds_.clearance.b) std::swap(bounds_.clearance.a, bounds_.clearance.b);
      bounds_.clearance.contactK = b.contactK;
    }
  }
  if (bounds_.clearance.formation >= 0) {
    const TeamClearance& c = bounds_.clearance;
    const std::string where = "formations." + spec_.formations[c.formation].name;
    const std::string first = c.a < 0 ? std::string("the leader (slot [0, 0])") : where + "[" + std::to_string(c.a) + "]";
    if (!(c.K > 0.0))
      throw ConfigError(where + "[" + std::to_string(c.b) + "]",
                        "the footprints of " + first + " and this slot touch: the leader could not turn at all "
                        "without them meeting; move the slots apart");
    bounds_.admissible.narrowCurvature(c.K);
  }

  bounds_.minP = 0.0;
  for (const Formation& f : spec_.formations)
    for (std::size_t i = 0; i < n; ++i) bounds_.minP = std::min(bounds_.minP, f.slots[i].p);

  // --- initial state: the leader drove straight before t = 0, every follower sits in its slot
  const double dStart = spec_.leaderDistance;
  path_ = geometry::LeaderPath(lp, dStart);
  const Formation& f0 = spec_.formations[schedule_.formation];
  for (std::size_t i = 0; i < n; ++i) followers_[i].slot = static_cast<int>(i);
  if (spec_.assignSlots) {
    // Followers that start away from their slots trade slots within their vehicle type so that
    // the total distance to the slots is least: their curves then cross as little as possible.
    for (std::size_t t = 0; t < spec_.vehicleTypes.size(); ++t) {
      std::vector<std::size_t> group;
      for (std::size_t i = 0; i < n; ++i)
        if (spec_.followers[i].pose && followers_[i].type == static_cast<int>(t)) group.push_back(i);
      if (group.size() < 2) continue;
      std::vector<std::vector<double>> cost(group.size(), std::vector<double>(group.size()));
      for (std::size_t r = 0; r < group.size(); ++r)
        for (std::size_t c = 0; c < group.size(); ++c) {
          const Slot& s = f0.slots[group[c]];
          cost[r][c] = (path_.pointAt(dStart + s.p, s.q) - spec_.followers[group[r]].pose->position()).norm();
        }
      const std::vector<int> assigned = control::minimumCostAssignment(cost);
      for (std::size_t r = 0; r < group.size(); ++r) followers_[group[r]].slot = static_cast<int>(group[assigned[r]]);
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    const Slot s = f0.slots[followers_[i].slot];
    internal_[i].slot = s;
    const Eigen::Vector2d x = path_.pointAt(dStart + s.p, s.q);
    followers_[i].pose = {x.x(), x.y(), path_.poseAt(dStart + s.p).theta};
    followers_[i].reference = s;
    followers_[i].mode = FollowerMode::kStatic;
    internal_[i].cursor = path_.firstIndex() - 1;
  }
  leaderControls_ = {bounds_.admissible.straightSpeeds().lo, 0.0};
  for (std::size_t i = 0; i < n; ++i) {
    // In its slot on the straight prehistory: Eq. 9 with K = 0.
    const control::VehicleLimits& lim = spec_.vehicleTypes[followers_[i].type].limits;
    followers_[i].controls = control::clampToLimits(lim, {leaderControls_.u, 0.0});
    if (!spec_.followers[i].pose) continue;
    // Starts elsewhere: acquires its slot (Hermite curve) from its first step on.
    followers_[i].pose = *spec_.followers[i].pose;
    followers_[i].mode = FollowerMode::kAcquiring;
    internal_[i].acquiring = true;
    internal_[i].exact = false;
  }
  log_.events.reserve(kEventCapacity);
  for (std::size_t i = 0; i < n; ++i) advance_.nonStatic += internal_[i].acquiring ? 1 : 0;
  governor_.typeOffsets.resize(spec_.vehicleTypes.size());

  setThreads(spec_.threads);
}

}  // namespace formations
