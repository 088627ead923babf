#include <formations/control/assignment.h>
#include <formations/control/static_formation.h>
#include <formations/control/switching.h>
#include <formations/geometry/arc.h>
#include <formations/team.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <cstdio>
#include <iterator>
#include <limits>
#include <thread>

namespace formations {
namespace {

using control::Controls;
using geometry::Pose2;

constexpr std::size_t kEventCapacity = 4096;
constexpr double kLimitSlack = 1e-9;  // relative, for rounding in limit checks
constexpr double kPlanMargin = 1e-6;  // relative, switch plans keep this far inside the limits
constexpr int kRetrySteps = 30;       // steps between acquisition planning attempts after a failure
constexpr int kMaxWaitSteps = 1200;   // longest a follower waits for earlier ones before planning anyway
constexpr int kSwapSteps = 600;      // steps of failed curve searches after which a follower may trade slots with a static neighbour
constexpr double kSwapReach = 1.75;  // slots at most this many times the nearest-slot distance from a follower's own are its neighbours for swapSlots
constexpr int kTrappedSteps = 3600;   // steps waiting for a curve after which a follower drifts back out of a gap
constexpr double kCompletionTolerance = 5e-3;  // m: a curve that ends farther from its slot is followed by another
constexpr int kPlanBudget = 6;  // first-plan attempts (tryPlan) per step; the rest wait a step while their motion is safe

bool finite(double v) { return std::isfinite(v); }

// sin and cos of x (rad): below 0.1 (the turns within one step) their Taylor series to x⁹ and
// x¹⁰, whose next terms are below 3e-18 relative, as sinc's in arc.cpp; std::sin/cos beyond.
inline void smallSinCos(double x, double& s, double& c) noexcept {
  if (std::abs(x) < 0.1) {
    const double x2 = x * x;
    s = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362880.0)))));
    c = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40320.0 + x2 * (-1.0 / 3628800.0)))));
    return;
  }
  s = std::sin(x);
  c = std::cos(x);
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

void requirePositive(double v, const std::string& path, const char* what, double maxValue = 1e9, double minValue = 1e-9) {
  if (!finite(v) || !(v > 0.0)) throw ConfigError(path, std::string("must be a finite number > 0 (") + what + "), got " + num(v));
  // Tiny (e.g. denormal) values make ratios overflow: below this nothing physical is meant.
  if (v < minValue) throw ConfigError(path, std::string("must be >= ") + num(minValue) + " (" + what + "), got " + num(v));
  // Far beyond any vehicle, and far enough from overflow that products of them stay finite.
  if (v > maxValue) throw ConfigError(path, std::string("must be <= ") + num(maxValue) + " (" + what + "), got " + num(v));
}

// Shortest switch accepted (leader distance, m): far below anything physical, far above the
// lengths whose squares underflow in the profile's second derivatives.
constexpr double kMinSwitchLength = 1e-6;

void requireCoordinate(double v, const std::string& path, const char* what) {
  if (!finite(v) || std::abs(v) > 1e9)
    throw ConfigError(path, std::string("must be a finite number with |value| <= 1e9 (") + what + "), got " + num(v));
}

// Gauss–Legendre nodes and weights on [0, 1], 3 points (exact for degree 5).
constexpr double kGaussX[3] = {0.5 - 0.3872983346207417, 0.5, 0.5 + 0.3872983346207417};
constexpr double kGaussW[3] = {5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0};

// Chunks per thread of the parallel advance: more than one, so that a thread that starts late
// (a loaded machine) leaves its share to the others.
constexpr std::size_t kChunksPerThread = 4;
constexpr int kMaxThreads = 256;

// Where report() puts the events of the chunk this thread is advancing (nullptr: straight into
// the team's store). Set only around a chunk of Team::advanceChunk.
thread_local void* tlsChunkEvents = nullptr;

control::SwitchProfile profileOf(double d0, double d1, const Slot& a, const Slot& b, PProfile pr) {
  return {a.p, a.q, b.p, b.q, d0, d1 - d0, pr == PProfile::kCubic};
}

}  // namespace

const char* toString(EventKind kind) noexcept {
  switch (kind) {
    case EventKind::kLeaderClamped: return "leader_clamped";
    case EventKind::kLeaderCommandInvalid: return "leader_command_invalid";
    case EventKind::kLimitViolation: return "limit_violation";
    case EventKind::kSpeedRatioNonPositive: return "speed_ratio_non_positive";
    case EventKind::kSwitchStarted: return "switch_started";
    case EventKind::kSwitchEnded: return "switch_ended";
    case EventKind::kSwitchLengthened: return "switch_lengthened";
    case EventKind::kSwitchRejected: return "switch_rejected";
    case EventKind::kSwitchDelayed: return "switch_delayed";
    case EventKind::kLockStarted: return "lock_started";
    case EventKind::kLockEnded: return "lock_ended";
    case EventKind::kLockHeld: return "lock_held";
    case EventKind::kNoProjection: return "no_projection";
    case EventKind::kAcquireStarted: return "acquire_started";
    case EventKind::kAcquireReplanned: return "acquire_replanned";
    case EventKind::kAcquireCompleted: return "acquire_completed";
    case EventKind::kAcquireInfeasible: return "acquire_infeasible";
    case EventKind::kAcquireConflict: return "acquire_conflict";
    case EventKind::kConflictResolved: return "conflict_resolved";
    case EventKind::kConflictUnresolved: return "conflict_unresolved";
    case EventKind::kDisturbed: return "disturbed";
    case EventKind::kReacquire: return "reacquire";
    case EventKind::kAcquireMissed: return "acquire_missed";
    case EventKind::kInvalidStep: return "invalid_step";
    case EventKind::kSlotsSwapped: return "slots_swapped";
    case EventKind::kFollowerClamped: return "follower_clamped";
    case EventKind::kLeaderDiverted: return "leader_diverted";
    case EventKind::kCount: break;
  }
  return "unknown";
}

const char* toString(FollowerMode mode) noexcept {
  switch (mode) {
    case FollowerMode::kStatic: return "static";
    case FollowerMode::kSwitching: return "switching";
    case FollowerMode::kAcquiring: return "acquiring";
  }
  return "unknown";
}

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
  leaderType_ = findType(spec_.leaderType, "leader.type");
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
  formation_ = 0;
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
      formation_ = f;
      continue;
    }
    const ScheduleEntry& prev = spec_.schedule[k - 1];
    if (!(e.over > 0.0)) throw ConfigError(path + ".over", "a switch needs over > 0 (leader distance, m)");
    if (e.at < prev.at + prev.over)
      throw ConfigError(path + ".at", "must be >= " + num(prev.at + prev.over) +
                                          " (the previous switch ends there; overlapping switches are not supported)");
    pending_.push_back({e, f, false});
  }

  // --- slots whose vehicles' footprints overlap on a straight path (boxes along the heading)
  for (const Formation& f : spec_.allowOverlappingSlots ? std::vector<Formation>{} : spec_.formations) {
    const VehicleType& lt = spec_.vehicleTypes[leaderType_];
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
  const control::VehicleLimits& leaderLimits = spec_.vehicleTypes[leaderType_].limits;
  admissible_ = control::AdmissibleLeaderSet(leaderLimits, members);
  if (!admissible_.feasible())
    throw ConfigError("followers", "no leader speed keeps every follower within its speed limits even on a straight line "
                                   "(the speed ranges of the leader and follower types do not overlap)");
  if (!(admissible_.curvatureBound() > 0.0))
    throw ConfigError("formations", "the leader could not turn at all without some follower leaving its limits "
                                    "(a slot is too far out for its vehicle type); bring |q| in");

  // --- clearance: curvilinear slots crowd on the inside of a turn, and the bodies turn with
  // the path; the leader may turn only as far as no two footprints of a formation meet.
  clearance_.limitK = admissible_.curvatureBound();
  for (std::size_t fi = 0; fi < spec_.formations.size(); ++fi) {
    const Formation& f = spec_.formations[fi];
    const VehicleType& lt = spec_.vehicleTypes[leaderType_];
    // The leader (if it has a body) is member 0, follower i member i + first.
    const int first = spec_.leaderBody ? 1 : 0;
    std::vector<control::ClearanceMember> members;
    const double gap = control::kClearanceGap;
    if (spec_.leaderBody) members.push_back({0.0, 0.0, lt.length + gap, lt.width + gap});
    for (std::size_t i = 0; i < n; ++i) {
      const VehicleType& t = spec_.vehicleTypes[followers_[i].type];
      members.push_back({f.slots[i].p, f.slots[i].q, t.length + gap, t.width + gap});
    }
    const control::ClearanceBound b = control::clearanceBound(members, std::min(clearance_.K, clearance_.limitK), spec_.allowOverlappingSlots);
    if (b.K < clearance_.K) {
      clearance_.K = b.K;
      clearance_.formation = static_cast<int>(fi);
      clearance_.a = b.a - first;
      clearance_.b = b.b - first;
      if (clearance_.a > clearance_.b) std::swap(clearance_.a, clearance_.b);
      clearance_.contactK = b.contactK;
    }
  }
  if (clearance_.formation >= 0) {
    const TeamClearance& c = clearance_;
    const std::string where = "formations." + spec_.formations[c.formation].name;
    const std::string first = c.a < 0 ? std::string("the leader (slot [0, 0])") : where + "[" + std::to_string(c.a) + "]";
    if (!(c.K > 0.0))
      throw ConfigError(where + "[" + std::to_string(c.b) + "]",
                        "the footprints of " + first + " and this slot touch: the leader could not turn at all "
                        "without them meeting; move the slots apart");
    admissible_.narrowCurvature(c.K);
  }

  minP_ = 0.0;
  for (const Formation& f : spec_.formations)
    for (std::size_t i = 0; i < n; ++i) minP_ = std::min(minP_, f.slots[i].p);

  // --- initial state: the leader drove straight before t = 0, every follower sits in its slot
  const double dStart = spec_.leaderDistance;
  path_ = geometry::LeaderPath(lp, dStart);
  const Formation& f0 = spec_.formations[formation_];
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
  leaderControls_ = {admissible_.straightSpeeds().lo, 0.0};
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
  events_.reserve(kEventCapacity);
  for (std::size_t i = 0; i < n; ++i) nonStatic_ += internal_[i].acquiring ? 1 : 0;
  typeOffsets_.resize(spec_.vehicleTypes.size());

  setThreads(spec_.threads);
}

void Team::setThreads(int threads) {
  if (threads < 0 || threads > kMaxThreads)
    throw ConfigError("threads", "must be an integer in [0, " + std::to_string(kMaxThreads) +
                                     "] (0: one per hardware core), got " + std::to_string(threads));
  spec_.threads = threads;
  if (threads == 0) threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  // Threads only where a step has enough followers to share out.
  const std::size_t n = followers_.size();
  if (threads <= 1 || n < std::max<std::size_t>(spec_.parallelMinFollowers, 2)) threads = 1;
  if (threads != pool_.threads()) pool_ = detail::WorkerPool(threads);
  const std::size_t chunks = std::min(n, kChunksPerThread * static_cast<std::size_t>(pool_.threads()));
  chunkEvents_.resize(pool_.threads() > 1 ? chunks : 0);
  for (ChunkEvents& ce : chunkEvents_) ce.events.reserve(256);  // grows (to kEventCapacity at most) only in steps with many events
}

void Team::report(EventKind kind, int follower, double a, double b) noexcept {
  Event e;
  e.kind = kind;
  e.step = step_;
  e.t = t_;
  e.follower = follower;
  e.value[0] = a;
  e.value[1] = b;
  if (tlsChunkEvents) {
    // Inside a chunk of the parallel advance: kept aside, merged in follower order after the join.
    ChunkEvents& ce = *static_cast<ChunkEvents*>(tlsChunkEvents);
    if (ce.events.size() >= kEventCapacity) {
      ++ce.overflow[static_cast<int>(kind)];
    } else {
      ce.events.push_back(e);
    }
    return;
  }
  ++totals_[static_cast<int>(kind)];
  if (events_.size() >= kEventCapacity) {
    ++dropped_;
  } else {
    events_.push_back(e);
  }
}


void Team::requestSwitch(const ScheduleEntry& entry) {
  int f = -1;
  for (std::size_t k = 0; k < spec_.formations.size(); ++k)
    if (spec_.formations[k].name == entry.formation) f = static_cast<int>(k);
  if (f < 0) throw ConfigError("formation", "unknown formation '" + entry.formation + "'");
  if (!finite(entry.at)) throw ConfigError("at", "must be a finite leader distance, m");
  if (!finite(entry.over) || !(entry.over >= kMinSwitchLength) || entry.over > 1e9)
    throw ConfigError("over", "must be a finite distance in [" + num(kMinSwitchLength) + ", 1e9], m; got " + num(entry.over));
  // Only formations known at construction are covered by the admissible set, so the request
  // names one of them; it queues behind every switch already pending.
  pending_.push_back({entry, f, false});
}

double Team::minSlotP(int formation) const noexcept {
  double m = 0.0;
  const Formation& f = spec_.formations[formation];
  for (const FollowerState& fs : followers_) m = std::min(m, f.slots[fs.slot].p);
  return m;
}

bool Team::curvatureConstant(double sa, double sb, double K) const noexcept {
  for (auto j = path_.find(sa); j < path_.endIndex(); ++j) {
    const geometry::PathSegment seg = path_.segment(j);
    if (j >= path_.firstIndex() && seg.s0 >= sb) break;
    if (seg.K != K) return false;
  }
  return true;
}

void Team::delayPending(std::size_t k, double newAt) noexcept {
  report(EventKind::kSwitchDelayed, -1, pending_[k].entry.at, newAt);
  pending_[k].entry.at = newAt;
}

void Team::updateSchedule(double dt) noexcept {
  const double d = path_.endS();
  const bool havePending = nextPending_ < pending_.size();
  const double lockStart = havePending ? pending_[nextPending_].entry.at + minSlotP(formation_) : 0.0;

  // The lock ends once no switching follower's projection can reach new path: d >= d1 + max p1.
  if (lock_.active && d >= lock_.end) {
    if (havePending && d >= lockStart && !pending_[nextPending_].locked) {
      pending_[nextPending_].locked = true;  // the next switch inherits the held curvature
      lock_.end = std::numeric_limits<double>::infinity();
    } else {
      lock_.active = false;
      report(EventKind::kLockEnded, -1, d, lock_.K);
    }
  }
  if (switchRunning_ || !havePending) return;

  PendingSwitch& p = pending_[nextPending_];
  // A switch that should have begun already starts now: its profile cannot reach into the past.
  if (p.entry.at < d) delayPending(nextPending_, d);
  const double start = p.entry.at + minSlotP(formation_);
  const double uMax = spec_.vehicleTypes[leaderType_].limits.u_max;
  // Lock at the last step start before the lock region, so that a zero lead (min p = 0) does
  // not make the switch late.
  if (!p.locked && d + uMax * dt >= start) {
    if (!lock_.active && !curvatureConstant(start, d, leaderControls_.K)) {
      // The leader turned under the projection points before the lock could begin: the
      // lock starts now and the switch moves back by the lock's lead.
      delayPending(nextPending_, d - minSlotP(formation_));
    }
    if (!lock_.active) {
      lock_.active = true;
      lock_.K = leaderControls_.K;
      lockHeldReported_ = false;
      report(EventKind::kLockStarted, -1, d, lock_.K);
    }
    lock_.end = std::numeric_limits<double>::infinity();
    p.locked = true;
  }
  if (p.locked && p.entry.at - d <= uMax * dt) {
    beginSwitch(p);
    ++nextPending_;
  }
}

void Team::beginSwitch(PendingSwitch& pending) noexcept {
  const Formation& to = spec_.formations[pending.formation];
  const control::VehicleLimits& leaderLimits = spec_.vehicleTypes[leaderType_].limits;
  const double KL = lock_.K;
  const double d0 = pending.entry.at;
  const std::size_t n = followers_.size();
  constexpr int kSamples = 2048;

  // Feasible when every follower's curvature stays inside its limit over the whole profile and
  // one leader speed keeps every follower's speed u_L·Q inside its limits at every τ.
  auto feasible = [&](double length, bool store) {
    control::SpeedInterval speeds{leaderLimits.u_min, leaderLimits.u_max};
    for (std::size_t i = 0; i < n; ++i) {
      if (internal_[i].acquiring) continue;  // it retargets instead
      const control::VehicleLimits& lim = spec_.vehicleTypes[followers_[i].type].limits;
      const control::SwitchProfile prof = profileOf(d0, d0 + length, internal_[i].slot, to.slots[followers_[i].slot], pending.entry.profile);
      // Both static ends are part of the motion (the step that holds d0 or d1 has them too).
      double qLo = 1.0 - prof.q0 * KL, qHi = qLo;
      const double n1 = 1.0 - prof.q1 * KL;
      qLo = std::min(qLo, n1);
      qHi = std::max(qHi, n1);
      for (int k = 0; k <= kSamples; ++k) {
        const double dd = d0 + length * (k < kSamples ? k / double(kSamples) : 1.0 - 1e-12);
        const auto c = control::dynamicControls(1.0, KL, prof.at(dd));
        if (!c || !(std::abs(c->K) <= lim.K_max * (1.0 - kPlanMargin))) return false;  // NaN: infeasible
        qLo = std::min(qLo, c->u);
        qHi = std::max(qHi, c->u);
      }
      speeds.restrictBy({lim.u_min * (1.0 + kPlanMargin), lim.u_max * (1.0 - kPlanMargin), lim.K_max}, qLo, qHi);
      if (speeds.empty()) return false;
      if (store) {
        internal_[i].qMin = qLo;
        internal_[i].qMax = qHi;
      }
    }
    return true;
  };

  double length = pending.entry.over;
  bool ok = false;
  for (int it = 0; it < 100 && !(ok = feasible(length, false)); ++it) length *= 1.25;
  if (!ok) {
    report(EventKind::kSwitchRejected, -1, d0, pending.entry.over);
    lock_.end = path_.endS();  // released at the next step
    return;
  }
  feasible(length, true);
  if (length != pending.entry.over) report(EventKind::kSwitchLengthened, -1, pending.entry.over, length);

  double maxP1 = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < n; ++i) {
    Internal& in = internal_[i];
    if (in.acquiring) {
      // It plans again, for the new slot, in this step's acquisition pass; its fallback motion
      // was checked against the static motion the others now leave, so it is chosen again too.
      in.slot = to.slots[followers_[i].slot];
      in.planned = false;
      in.neighbour = -1.0;
      in.retryIn = 0;
      in.safeUntil = -std::numeric_limits<double>::infinity();
      continue;
    }
    in.sw = {true, d0, d0 + length, in.slot, to.slots[followers_[i].slot], pending.entry.profile};
    followers_[i].mode = FollowerMode::kSwitching;
    maxP1 = std::max(maxP1, to.slots[followers_[i].slot].p);
  }
  if (n == 0) maxP1 = 0.0;
  lock_.end = d0 + length + maxP1;
  switchRunning_ = true;
  switchTarget_ = pending.formation;
  switchEnd_ = d0 + length;
  report(EventKind::kSwitchStarted, -1, d0, length);
  for (std::size_t k = nextPending_ + 1; k < pending_.size(); ++k)
    if (pending_[k].entry.at < switchEnd_) delayPending(k, switchEnd_);
}

std::pair<double, double> Team::curvatureRange(geometry::LeaderPath::Index first, double sb, double Knew,
                                               double dNew) const noexcept {
  // Extreme leader curvatures from segment `first` up to arc length sb, and the segment laid this
  // step (curvature Knew, from dNew) where sb reaches past its start.
  double kLo = std::numeric_limits<double>::infinity(), kHi = -kLo;
  if (sb > dNew) kLo = kHi = Knew;
  for (auto j = first; j < path_.endIndex(); ++j) {
    // Before the retained segments: the straight prehistory (K = 0), whatever sb.
    const double K = j < path_.firstIndex() ? 0.0 : path_.retained(j).K;
    if (j >= path_.firstIndex() && path_.retained(j).s0 >= sb) break;
    kLo = std::min(kLo, K);
    kHi = std::max(kHi, K);
  }
  return {kLo, kHi};
}

void Team::restrictStatic(control::SpeedInterval& iv, std::size_t i, const Slot& slot, double da,
                          double db, double Knew, double dNew) const noexcept {
  const auto [kLo, kHi] = curvatureRange(path_.find(da + slot.p, internal_[i].cursor), db + slot.p, Knew, dNew);
  const double n1 = 1.0 - slot.q * kLo, n2 = 1.0 - slot.q * kHi;
  iv.restrictBy(spec_.vehicleTypes[followers_[i].type].limits, std::min(n1, n2), std::max(n1, n2));
}

bool Team::clampStaticFast(control::SpeedInterval& iv, double d, double dMax, double K) noexcept {
  // Every follower static (none acquiring, none switching, no switch begun this step): the
  // interval restrictStatic() leaves for one follower depends on its vehicle type, its q and
  // the curvatures under [d + p, dMax + p]. For followers that share p and type (a row) the
  // curvatures are the same, and the interval depends only on the row's extreme q (u_min/N and
  // u_max/N are monotone in q for each curvature, and N = 1 − q·K is), so the bound is found
  // per row, bit for bit as the per-follower loop would find it. Where the curvature is the
  // same K under the whole formation, per vehicle type.
  const bool allStatic = nonStatic_ == 0 && acquiringOrder_.empty() && !switchRunning_;
  if (!allStatic) {
    offsetsValid_ = false;
    return false;
  }
  if (followers_.empty()) return true;
  if (!offsetsValid_) {
    // Recomputed once per stretch of all-static steps: slots change only by a switch or an
    // acquisition, and either ends the stretch.
    for (TypeOffsets& t : typeOffsets_) t = TypeOffsets{};
    staticPMin_ = std::numeric_limits<double>::infinity();
    rowOffsets_.clear();
    for (std::size_t i = 0; i < followers_.size(); ++i) {
      const Slot& slot = internal_[i].slot;
      TypeOffsets& t = typeOffsets_[followers_[i].type];
      t.qMin = t.any ? std::min(t.qMin, slot.q) : slot.q;
      t.qMax = t.any ? std::max(t.qMax, slot.q) : slot.q;
      t.any = true;
      staticPMin_ = std::min(staticPMin_, slot.p);
      rowOffsets_.push_back({slot.p, followers_[i].type, slot.q, slot.q, std::numeric_limits<geometry::LeaderPath::Index>::min()});
    }
    std::sort(rowOffsets_.begin(), rowOffsets_.end(), [](const RowOffsets& a, const RowOffsets& b) {
      return a.p != b.p ? a.p < b.p : a.type != b.type ? a.type < b.type : a.qMin < b.qMin;
    });
    std::size_t rows = 0;
    for (const RowOffsets& r : rowOffsets_) {
      if (rows > 0 && rowOffsets_[rows - 1].p == r.p && rowOffsets_[rows - 1].type == r.type) {
        rowOffsets_[rows - 1].qMax = r.qMax;  // sorted by q within the row
      } else {
        rowOffsets_[rows++] = r;
      }
    }
    rowOffsets_.resize(rows);
    offsetsValid_ = true;
  }
  control::SpeedInterval out = iv;
  // The window [d + min p, dMax + max p) lies on segments of curvature runK_ (appended since
  // runStart_; before the retained path the prehistory is straight) and on the new segment (K).
  const double sa = d + staticPMin_;
  if (K == runK_ && sa >= runStart_ && (sa >= path_.beginS() || runK_ == 0.0)) {
    for (std::size_t k = 0; k < typeOffsets_.size(); ++k) {
      const TypeOffsets& t = typeOffsets_[k];
      if (!t.any) continue;
      const double n1 = 1.0 - t.qMin * K, n2 = 1.0 - t.qMax * K;
      const double nLo = std::min(n1, n2), nHi = std::max(n1, n2);
      if (!(nLo > 0.0)) return false;  // N <= 0 somewhere: the per-follower path decides
      out.restrictBy(spec_.vehicleTypes[k].limits, nLo, nHi);
    }
    iv = out;
    return true;
  }
  for (RowOffsets& r : rowOffsets_) {
    // As restrictStatic(), once per row.
    r.cursor = path_.find(d + r.p, r.cursor);
    const auto [kLo, kHi] = curvatureRange(r.cursor, dMax + r.p, K, d);
    const double a1 = 1.0 - r.qMin * kLo, a2 = 1.0 - r.qMin * kHi;
    const double b1 = 1.0 - r.qMax * kLo, b2 = 1.0 - r.qMax * kHi;
    const double nLo = std::min(std::min(a1, a2), std::min(b1, b2)), nHi = std::max(std::max(a1, a2), std::max(b1, b2));
    if (!(nLo > 0.0)) return false;
    out.restrictBy(spec_.vehicleTypes[r.type].limits, nLo, nHi);
  }
  iv = out;
  return true;
}

Controls Team::clampLeader(Controls req, double dt) noexcept {
  const control::VehicleLimits& leaderLimits = spec_.vehicleTypes[leaderType_].limits;
  Controls c = req;
  if (lock_.active) {
    if (req.K != lock_.K) {
      if (!lockHeldReported_) report(EventKind::kLockHeld, -1, req.K, lock_.K);
      lockHeldReported_ = true;
      ++lockHeldSteps_;
    }
    c.K = lock_.K;
  } else {
    const double Kc = admissible_.curvatureBound();
    c.K = std::clamp(req.K, -Kc, Kc);
  }

  // Leader speeds that keep every follower inside its limits over every piece it may drive
  // this step, whatever the step's length up to the leader's top speed.
  const double d = path_.endS(), dMax = d + leaderLimits.u_max * dt;
  control::SpeedInterval iv{leaderLimits.u_min, leaderLimits.u_max};
  const bool fast = clampStaticFast(iv, d, dMax, c.K);
  for (std::size_t i = 0; i < followers_.size() && !fast; ++i) {
    const Internal& in = internal_[i];
    if (in.acquiring) {
      // A committed curve needs u_L·|H'| inside the limits; the plan sampled |H'| with a
      // margin of kAcquisitionMargin, of which half is kept here for the unsampled extremes.
      const control::VehicleLimits& lim = spec_.vehicleTypes[followers_[i].type].limits;
      if (in.planned) {
        continue;  // after the hard constraints, below
      } else if (iv.lo <= lim.u_max * (1.0 - spec_.acquireSpeedHeadroom)) {
        // Leave it room to catch up with its slot (it drives by time, not bound to u_L).
        iv.hi = std::min(iv.hi, lim.u_max * (1.0 - spec_.acquireSpeedHeadroom));
      }
      continue;
    }
    if (!in.sw.active) {
      restrictStatic(iv, i, in.slot, d, dMax, c.K, d);
      continue;
    }
    // The plan sampled Q densely; its extremes may lie between samples, so keep the same
    // relative margin inside the limits that the plan was checked with.
    const control::VehicleLimits& lim = spec_.vehicleTypes[followers_[i].type].limits;
    const control::VehicleLimits inner{lim.u_min * (1.0 + kPlanMargin), lim.u_max * (1.0 - kPlanMargin), lim.K_max};
    if (d < in.sw.d1 && dMax > in.sw.d0) iv.restrictBy(inner, in.qMin, in.qMax);
    if (d < in.sw.d0) restrictStatic(iv, i, in.sw.from, d, std::min(dMax, in.sw.d0), c.K, d);
    if (dMax > in.sw.d1) restrictStatic(iv, i, in.sw.to, std::max(d, in.sw.d1), dMax, c.K, d);
  }
  // Committed curves come after the hard constraints (the leader's, static and switching
  // followers'): a curve whose speed range no longer fits is replanned for the chosen speed
  // (in step()) instead of being driven outside its limits.
  const double m = 0.5 * control::kAcquisitionMargin;
  for (std::size_t i : acquiringOrder_) {
    Internal& in = internal_[i];
    in.speedMismatch = false;
    if (!in.acquiring || !in.planned) continue;
    const control::VehicleLimits& lim = spec_.vehicleTypes[followers_[i].type].limits;
    control::SpeedInterval narrowed = iv;
    narrowed.restrictBy({lim.u_min * (1.0 + m), lim.u_max * (1.0 - m), lim.K_max}, in.plan.hMin, in.plan.hMax);
    if (narrowed.empty() || iv.empty()) {
      in.speedMismatch = true;
    } else {
      iv = narrowed;
    }
  }
  c.u = iv.empty() ? iv.lo : std::clamp(req.u, iv.lo, iv.hi);

  const bool clamped = std::abs(c.u - req.u) > 1e-12 * std::max(1.0, std::abs(req.u)) ||
                       (!lock_.active && c.K != req.K);
  if (clamped) {
    ++clampedSteps_;
    if (!clamping_) report(EventKind::kLeaderClamped, -1, req.u, req.K);
  }
  clamping_ = clamped;
  return c;
}

Team::LimitBounds Team::limitBounds(const control::VehicleLimits& lim) noexcept {
  return {lim, lim.u_min * (1.0 - kLimitSlack), lim.u_max * (1.0 + kLimitSlack), -lim.K_max * (1.0 + kLimitSlack),
          lim.K_max * (1.0 + kLimitSlack)};
}

template <class Exact>
inline void Team::drive(std::size_t i, Pose2& pose, Controls& controls, const Controls& c, double time,
                        const LimitBounds& lim, Exact&& exact) noexcept {
  // Every control law is meant to stay inside the limits (the admissible set, the checked
  // switch and acquisition plans), but a plan is checked at samples and the leader's speed is
  // chosen from sampled ranges: between samples a piece may leave the limits by a little. The
  // guarantee is this gate, not those checks.
  const Controls inside = control::clampToLimits(lim.exact, c);
  if (c.u >= lim.uLo && c.u <= lim.uHi && c.K >= lim.kLo && c.K <= lim.kHi) {
    exact(pose);  // inside up to rounding: the producer's own motion, bit for bit
  } else {
    report(EventKind::kFollowerClamped, static_cast<int>(i), c.u, c.K);
    internal_[i].exact = false;
    pose = geometry::advanceArc(pose, inside.K, inside.u * time);
  }
  controls = inside;
  if (!lim.exact.admits(inside, 0.0)) report(EventKind::kLimitViolation, static_cast<int>(i), inside.u, inside.K);
}

void Team::driveArc(std::size_t i, const Controls& c, double time, const LimitBounds& lim) noexcept {
  FollowerState& f = followers_[i];
  drive(i, f.pose, f.controls, c, time, lim, [&](Pose2& pose) { pose = geometry::advanceArc(pose, c.K, c.u * time); });
}

inline void Team::applyStaticPiece(std::size_t i, Pose2& pose, Controls& controls, double q, double uL,
                                   const StaticPiece& piece, const LimitBounds& lim) noexcept {
  if (piece.len != 0.0) {
    // Eq. 9 over one piece of constant leader curvature K: an exact arc of curvature K/N and
    // length N·ℓ (turn K·ℓ), which keeps the follower at (p, q) for any past path.
    const double N = control::speedRatio(q, piece.K);
    if (N > 0.0) {
      const Controls c{uL * N, piece.K / N};
      drive(i, pose, controls, c, piece.len / uL, lim, [&](Pose2& at) {
        const double chord = (piece.len * N) * piece.sincHalf;
        double dx = piece.c, dy = piece.s;
        // A follower whose heading is not the path's (it acquired its slot, or was disturbed):
        // the chord direction turned by the difference.
        const double off = at.theta - piece.theta;
        if (off != 0.0) {
          double so = 0.0, co = 1.0;
          smallSinCos(off, so, co);
          dx = piece.c * co - piece.s * so;
          dy = piece.s * co + piece.c * so;
        }
        at.x += chord * dx;
        at.y += chord * dy;
        at.theta += piece.dTheta;
      });
    } else {
      // Safe command: keep the previous controls rather than stop or reverse.
      report(EventKind::kSpeedRatioNonPositive, static_cast<int>(i), piece.K, q);
      const Controls held = controls;
      const double time = piece.len / uL;
      drive(i, pose, controls, held, time, lim, [&](Pose2& at) { at = geometry::advanceArc(at, held.K, held.u * time); });
      internal_[i].exact = false;
    }
  }
  if (piece.kink != 0.0) {
    const double rx = pose.x - piece.px, ry = pose.y - piece.py;
    pose.x -= piece.kink * ry;
    pose.y += piece.kink * rx;
  }
}

void Team::advanceStaticRange(std::size_t i, const Slot& slot, double da, double db, double uL) noexcept {
  FollowerState& f = followers_[i];
  const LimitBounds lim = limitBounds(spec_.vehicleTypes[f.type].limits);
  Internal& in = internal_[i];
  in.cursor = walkStatic(da + slot.p, db + slot.p, in.cursor, [&](const StaticPiece& piece) {
    applyStaticPiece(i, f.pose, f.controls, slot.q, uL, piece, lim);
  });
}

template <class Fn>
geometry::LeaderPath::Index Team::walkStatic(double sa, double sb, geometry::LeaderPath::Index hint,
                                             Fn&& emit) const noexcept {
  // Eq. 9 makes a follower in its slot move exactly along the slot curve of the leader's
  // recorded path, which pointAt()/poseAt() evaluate in closed form per segment: from the
  // segment's start pose and the arc length s − s0 into it. The follower's pose is integrated
  // (arcs), so three roundings of the recorded path must enter it as they enter that closed
  // form, or they accumulate over a long run (a 24 h soak drifted by 5.8e-4 m):
  //  - arc length: the next segment starts at s0 + length rounded to the grid of s0 (an ulp is
  //    1e-9 m at 8e6 m), so pieces are measured inside the segment and a segment is left at
  //    its own length, not at the rounded s0 + length;
  //  - heading: the path's heading at σ into a segment is θ0 + K·σ rounded (θ is not wrapped,
  //    its ulp grows with every turn of a loop), so the follower turns by the difference of
  //    those rounded values, which keeps an exact follower's heading bit-equal to the path's;
  //  - the heading's rounding at a segment end turns the next segment (and with it the slot at
  //    offset q) about the path point: the follower turns by the same angle about that point.
  // (This relies on a·b + c being rounded twice, as in arc.cpp: no FMA contraction, no -ffast-math.)
  // The pieces depend on the window [sa, sb] only, not on q: every follower of a row (same p)
  // drives the same ones (prepareRows). One sincos per window: the chord directions of its
  // pieces are the first piece's start heading turned by small angles (series, smallSinCos).
  double s = sa;
  auto j = path_.find(s, hint);
  bool first = true;
  double theta0 = 0.0, c0 = 1.0, s0 = 0.0;
  geometry::PathSegment outside;  // the straight prehistory or extension, when j is not retained
  while (s < sb) {
    const bool retained = j >= path_.firstIndex() && j < path_.endIndex();
    if (!retained) outside = path_.segment(j);
    const geometry::PathSegment& seg = retained ? path_.retained(j) : outside;
    const bool last = j + 1 >= path_.endIndex();
    // Arc length where the next segment begins (the prehistory ends where the retained path begins).
    const double segEnd = j < path_.firstIndex() ? path_.beginS() : seg.endS();
    const bool leaves = !last && sb >= segEnd;
    // Arc lengths into the segment (exact differences, Sterbenz); inside one segment
    // b − a equals sb − s.
    const double a = s - seg.s0, b = leaves ? seg.length : sb - seg.s0;
    StaticPiece piece;
    piece.K = seg.K;
    // ℓ < 0 by at most half an ulp of s when the previous step ended past the segment's exact end.
    piece.len = b - a;
    piece.theta = seg.start.theta + seg.K * a;
    piece.dTheta = (seg.start.theta + seg.K * b) - piece.theta;
    if (piece.len != 0.0) {
      const double half = 0.5 * (seg.K * piece.len);
      piece.sincHalf = geometry::sinc(half);
      if (first) {
        theta0 = piece.theta;
        c0 = std::cos(theta0);
        s0 = std::sin(theta0);
        first = false;
      }
      double sr = 0.0, cr = 1.0;
      smallSinCos((piece.theta - theta0) + half, sr, cr);
      piece.c = c0 * cr - s0 * sr;
      piece.s = s0 * cr + c0 * sr;
    }
    if (leaves && seg.K != 0.0) {
      // The next segment's heading θ0 + K·L as rounded, minus its exact value (TwoSum, fma):
      // a turn of some 1e-13 rad about the next segment's start, applied to first order.
      const double turn = seg.K * seg.length, turnError = std::fma(seg.K, seg.length, -turn);
      const double next = seg.start.theta + turn, back = next - seg.start.theta;
      const double sumError = (seg.start.theta - (next - back)) + (turn - back);
      piece.kink = -(sumError + turnError);
      if (piece.kink != 0.0) {
        const Pose2& pivot = path_.retained(j + 1).start;  // j + 1 < endIndex(): not the last
        piece.px = pivot.x;
        piece.py = pivot.y;
      }
    }
    emit(piece);
    if (!leaves) break;
    s = segEnd;
    ++j;
  }
  return j;
}

void Team::prepareRows(double dBegin, double dEnd) noexcept {
  // The pieces of every row for this step, before the followers (and the threads) run: a
  // follower of a row only applies them (advanceRange), with the same bits as walking its
  // own window. Only where rows are shared; a formation of distinct p's walks per follower.
  const std::size_t n = followers_.size();
  if (!rowsValid_) {
    // Only when slots have changed (a switch or an acquisition ended): this allocates.
    std::vector<double> ps;
    ps.reserve(n);
    for (const Internal& in : internal_) ps.push_back(in.slot.p);
    std::sort(ps.begin(), ps.end());
    ps.erase(std::unique(ps.begin(), ps.end()), ps.end());
    rows_.clear();
    rows_.shrink_to_fit();
    rows_.reserve(ps.size());
    for (double p : ps) rows_.push_back(StaticRow{p, 0, 0, path_.find(dBegin + p)});
    rowOf_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double p = internal_[i].slot.p;
      const auto it = std::lower_bound(rows_.begin(), rows_.end(), p, [](const StaticRow& r, double v) { return r.p < v; });
      rowOf_[i] = static_cast<std::uint32_t>(it - rows_.begin());
    }
    rowPieces_.reserve(4 * rows_.size());
    rowsValid_ = true;
  }
  rowsActive_ = n >= 4 && 2 * rows_.size() <= n;
  if (!rowsActive_) return;
  typeBounds_.resize(spec_.vehicleTypes.size());
  for (std::size_t k = 0; k < typeBounds_.size(); ++k) typeBounds_[k] = limitBounds(spec_.vehicleTypes[k].limits);
  rowPieces_.clear();
  for (StaticRow& r : rows_) {
    r.first = rowPieces_.size();
    r.cursor = walkStatic(dBegin + r.p, dEnd + r.p, r.cursor, [&](const StaticPiece& piece) { rowPieces_.push_back(piece); });
    r.count = rowPieces_.size() - r.first;
    // The heading an exact follower of the row ends the step with, for FollowerState::cosTheta.
    r.thetaEnd = std::numeric_limits<double>::quiet_NaN();
    if (r.count > 0) {
      const StaticPiece& back = rowPieces_.back();
      r.thetaEnd = back.theta + back.dTheta;
      r.cosEnd = std::cos(r.thetaEnd);
      r.sinEnd = std::sin(r.thetaEnd);
    }
  }
}

template <class Fn>
void Team::advancePieces(std::size_t i, double a, double b, double uL, Fn&& unitControls) noexcept {
  // Where the controls vary continuously, split [a, b] (leader distance) into sub-pieces and
  // give each the constant arc whose length ∫u/u_L dd and turn ∫K·u/u_L dd match the ideal
  // follower's (3-point Gauss–Legendre), so heading and distance are right to high order.
  FollowerState& f = followers_[i];
  const LimitBounds lim = limitBounds(spec_.vehicleTypes[f.type].limits);
  const int m = std::max(spec_.piecesPerStep,
                         static_cast<int>(std::min(4096.0, std::ceil((b - a) / spec_.maxPieceLength))));
  const double h = (b - a) / m;
  for (int k = 0; k < m; ++k) {
    const double pa = a + k * h;
    double length = 0.0, turn = 0.0;
    bool ok = true;
    for (int g = 0; g < 3 && ok; ++g) {
      const std::optional<Controls> c = unitControls(pa + kGaussX[g] * h);
      ok = c.has_value();
      if (ok) {
        length += kGaussW[g] * c->u * h;
        turn += kGaussW[g] * c->K * c->u * h;
      }
    }
    if (!ok || !(length > 0.0)) {
      // Safe command: keep the previous controls rather than stop or reverse.
      report(EventKind::kSpeedRatioNonPositive, static_cast<int>(i), pa, 0.0);
      driveArc(i, Controls{f.controls}, h / uL, lim);
      continue;
    }
    const Controls c{uL * length / h, turn / length};
    drive(i, f.pose, f.controls, c, h / uL, lim, [&](Pose2& at) { at = geometry::advanceArc(at, c.K, length); });
  }
}

Team::AdvanceCounts Team::advanceRange(std::size_t begin, std::size_t end) noexcept {
  const double dBegin = job_.dBegin, L = job_.L, uL = job_.uL, dt = job_.dt;
  AdvanceCounts counts;
  for (std::size_t i = begin; i < end; ++i) {
    Internal& in = internal_[i];
    if (rowsActive_ && !in.acquiring && !in.sw.active && rows_[rowOf_[i]].p == in.slot.p) {
      // A static follower of an indexed row: its row's pieces (prepareRows), the same bits as
      // advanceStaticRange() walking its own window.
      const StaticRow& row = rows_[rowOf_[i]];
      FollowerState& f = followers_[i];
      const LimitBounds& lim = typeBounds_[f.type];
      Pose2 pose = f.pose;
      Controls controls = f.controls;
      const double q = in.slot.q;
      const StaticPiece* piece = rowPieces_.data() + row.first;
      for (std::size_t k = 0; k < row.count; ++k) applyStaticPiece(i, pose, controls, q, uL, piece[k], lim);
      f.pose = pose;
      f.controls = controls;
      f.reference = in.slot;
      if (pose.theta == row.thetaEnd) {
        f.headingOf = pose.theta;
        f.cosTheta = row.cosEnd;
        f.sinTheta = row.sinEnd;
      }
      in.cursor = row.cursor;
      counts.watched += in.exact ? 0 : 1;
      continue;
    }
    counts.rowMisses += advanceFollower(i, dBegin, L, uL, dt) ? 0 : 1;
    counts.nonStatic += in.acquiring || in.sw.active ? 1 : 0;
    counts.watched += in.acquiring || !in.exact ? 1 : 0;
  }
  return counts;
}

void Team::advanceChunk(void* team, std::size_t chunk) noexcept {
  Team& t = *static_cast<Team*>(team);
  ChunkEvents& ce = t.chunkEvents_[chunk];
  ce.events.clear();
  ce.overflow.fill(0);
  const std::size_t n = t.followers_.size(), chunks = t.chunkEvents_.size();
  const std::size_t begin = chunk * n / chunks, end = (chunk + 1) * n / chunks;
  tlsChunkEvents = &ce;
  ce.counts = t.advanceRange(begin, end);
  tlsChunkEvents = nullptr;
}

void Team::advanceAll(double dBegin, double L, double uL, double dt) noexcept {
  // Followers are independent given the leader's path: each advance reads the path, the spec
  // and its own state and writes only its own state (and events). Chunks run on the pool; their
  // events are merged in follower order, so the result is the same for any thread count.
  const std::size_t n = followers_.size();
  prepareRows(dBegin, dBegin + L);
  job_ = {dBegin, L, uL, dt};
  if (chunkEvents_.empty()) {
    const AdvanceCounts c = advanceRange(0, n);
    nonStatic_ = c.nonStatic;
    allExact_ = c.watched == 0;
    if (c.rowMisses > 0) rowsValid_ = false;  // a slot changed: index the rows again next step
    return;
  }
  pool_.run(&Team::advanceChunk, this, chunkEvents_.size());
  nonStatic_ = 0;
  std::size_t watched = 0;
  for (const ChunkEvents& ce : chunkEvents_) {
    for (const Event& e : ce.events) {
      ++totals_[static_cast<int>(e.kind)];
      if (events_.size() >= kEventCapacity) {
        ++dropped_;
      } else {
        events_.push_back(e);
      }
    }
    // A chunk overflowed only after kEventCapacity events of its own: the store is full by now.
    for (std::size_t k = 0; k < ce.overflow.size(); ++k) {
      totals_[k] += ce.overflow[k];
      dropped_ += ce.overflow[k];
    }
    nonStatic_ += ce.counts.nonStatic;
    watched += ce.counts.watched;
    if (ce.counts.rowMisses > 0) rowsValid_ = false;
  }
  allExact_ = watched == 0;
}

bool Team::advanceFollower(std::size_t i, double dBegin, double L, double uL, double dt) noexcept {
  Internal& in = internal_[i];
  FollowerState& f = followers_[i];
  const double dEnd = dBegin + L;
  // Curves and switches are followed to second order, not exactly: from then on the
  // reacquire check watches this follower.
  if (in.acquiring || in.sw.active) in.exact = false;
  if (in.acquiring) {
    advanceAcquiring(i, dBegin, L, uL, dt);
    return true;
  }
  if (!in.sw.active) {
    // (advanceRange() gives the followers of an indexed row their row's pieces.)
    advanceStaticRange(i, in.slot, dBegin, dEnd, uL);
    f.reference = in.slot;
    return rows_[rowOf_[i]].p == in.slot.p;  // false: its slot changed since prepareRows() indexed them
  }
  const Switch& sw = in.sw;
  if (dBegin < sw.d0) advanceStaticRange(i, sw.from, dBegin, std::min(dEnd, sw.d0), uL);

  const double a = std::max(dBegin, sw.d0), b = std::min(dEnd, sw.d1);
  const control::SwitchProfile prof = profileOf(sw.d0, sw.d1, sw.from, sw.to, sw.profile);
  if (b > a) {
    advancePieces(i, a, b, uL, [&](double dd) {
      const control::CurvilinearJet jet = prof.at(dd);
      return control::dynamicControls(1.0, path_.curvatureAt(dd + jet.p), jet);
    });
  }

  if (dEnd >= sw.d1) {
    const Slot target = sw.to;
    in.sw.active = false;
    in.slot = target;
    f.mode = FollowerMode::kStatic;
    in.cursor = path_.find(std::max(dBegin, sw.d1) + target.p);
    if (dEnd > sw.d1) advanceStaticRange(i, target, std::max(dBegin, sw.d1), dEnd, uL);
    f.reference = target;
    return true;
  }
  const control::CurvilinearJet jet = prof.at(dEnd);
  f.reference = {jet.p, jet.q};
  return true;
}

void Team::advanceAcquiring(std::size_t i, double dBegin, double L, double uL, double dt) noexcept {
  Internal& in = internal_[i];
  FollowerState& f = followers_[i];
  const control::VehicleLimits& lim = spec_.vehicleTypes[f.type].limits;
  f.reference = in.slot;
  if (!in.planned && in.staged) {
    // Holding a staging slot (Eq. 9, as a static follower) until a curve into its slot is free.
    advanceStaticRange(i, in.stage, dBegin, dBegin + L, uL);
    return;
  }
  if (!in.planned) {
    // Approaching the leader (no projection point yet) or waiting for a feasible/conflict-free
    // curve: drive by time with controls inside the limits.
    driveArc(i, in.holdFallback ? in.fallback : waitingControls(i), dt, limitBounds(lim));
    return;
  }
  const control::AcquisitionPlan& plan = in.plan;
  const double dEnd = dBegin + L, d1 = plan.d0 + plan.length;
  const double a = std::max(dBegin, plan.d0), b = std::min(dEnd, d1);
  if (b > a) {
    advancePieces(i, a, b, uL, [&](double dd) {
      return control::hermiteControls(1.0, plan.curve, plan.length, (dd - plan.d0) / plan.length);
    });
  }
  if (dEnd >= d1) {
    in.planned = false;
    // Error where the curve ends, at leader distance d1 (within this step).
    const Slot target{plan.p, plan.q};
    const double err = (f.pose.position() - path_.pointAt(d1 + target.p, target.q)).norm();
    if (err > kCompletionTolerance) {
      // The target moved under the curve (the leader turned and replans failed): plan again,
      // now a short correction (the target is then on the recorded path for any p < 0).
      report(EventKind::kAcquireMissed, static_cast<int>(i), err, 0.0);
      // The rest of the step on the controls the curve ended with (near the slot's motion, which
      // the curve's check covered), so that the follower keeps its speed.
      const Controls held = f.controls;
      if (dEnd > d1 && L > 0.0) driveArc(i, held, dt * (dEnd - d1) / L, limitBounds(lim));
      return;
    }
    if (target.p != in.slot.p || target.q != in.slot.q) {
      // First segment of a two-segment approach done: hold the staging slot, plan the second.
      in.staged = true;
      in.stage = target;
      in.holdFallback = false;
      in.retryIn = 0;
      in.cursor = path_.find(d1 + target.p);
      if (dEnd > d1) advanceStaticRange(i, target, d1, dEnd, uL);
      return;
    }
    in.acquiring = false;
    f.mode = FollowerMode::kStatic;
    in.cursor = path_.find(d1 + in.slot.p);
    if (dEnd > d1) advanceStaticRange(i, in.slot, d1, dEnd, uL);
    report(EventKind::kAcquireCompleted, static_cast<int>(i), slotError(i).first, plan.length);
  }
}

double Team::slotSpacing(std::size_t i) noexcept {
  Internal& in = internal_[i];
  if (in.neighbour < 0.0) {
    const FollowerState& f = followers_[i];
    in.neighbour = std::numeric_limits<double>::infinity();
    const Formation& fm = spec_.formations[formation_];
    for (const FollowerState& o : followers_) {
      if (&o == &f) continue;
      const Slot& os = fm.slots[o.slot];
      in.neighbour = std::min(in.neighbour, std::hypot(os.p - in.slot.p, os.q - in.slot.q));
    }
    if (!std::isfinite(in.neighbour)) in.neighbour = 4.0 * spec_.vehicleTypes[f.type].length;
  }
  return in.neighbour;
}

Controls Team::waitingControls(std::size_t i) noexcept {
  Internal& in = internal_[i];
  const FollowerState& f = followers_[i];
  const control::VehicleLimits& lim = spec_.vehicleTypes[f.type].limits;
  auto pursue = [&](const Eigen::Vector2d& target) {
    const Eigen::Vector2d to = target - f.pose.position();
    const double alpha = geometry::wrapAngle(std::atan2(to.y(), to.x()) - f.pose.theta);
    return 2.0 * std::sin(alpha) / std::max(to.norm(), 1e-9);  // pure-pursuit curvature
  };
  Controls c;
  if (!path_.project(f.pose.position(), -std::numeric_limits<double>::infinity(), path_.endS())) {
    // No projection point: pure pursuit of the leader's position at the slowest speed, so
    // that the leader comes closer and passes it (paper III.B, "moves towards the leader").
    c = {lim.u_min, pursue(path_.endPose().position())};
  } else {
    // No curve yet (limits or conflicts): home on the corridor beside and behind the slot,
    // half the distance to the nearest other slot off to the follower's side, so that it
    // neither waits in line behind the follower in the next slot back nor ploughs through the
    // rows; the next plan then starts short and clear. Speed: the slot's plus a catch-up term.
    const double spacing = slotSpacing(i);
    const geometry::Pose2 slot = slotPose(path_.endS() + in.slot.p, in.slot.q);
    const double side = (f.pose.position() - slot.position()).dot(slot.normal()) >= 0.0 ? 1.0 : -1.0;
    const Eigen::Vector2d corridor = slot.position() + 0.5 * spacing * (side * slot.normal() - slot.tangent());
    const Eigen::Vector2d aim = corridor + slot.tangent() / lim.K_max;
    const double along = (corridor - f.pose.position()).dot(slot.tangent());
    const double N = 1.0 - in.slot.q * leaderControls_.K;
    c = {leaderControls_.u * std::max(N, 0.0) + 0.05 * along, pursue(aim)};
  }
  return {std::clamp(c.u, lim.u_min, lim.u_max), std::clamp(c.K, -lim.K_max, lim.K_max)};
}

void Team::chooseFallback(std::size_t i) noexcept {
  // While it waits, a follower drives a constant motion that the checker found free of the
  // others' predicted motion over the next few seconds: the waiting motion itself, else the
  // first of a few simple manoeuvres, else the one whose first conflict comes latest.
  const TouchOnExit touched{*this, i};  // its prediction changes below
  Internal& in = internal_[i];
  const bool held = in.holdFallback;
  in.holdFallback = false;
  in.safeUntil = std::numeric_limits<double>::infinity();
  if (!checker_ || in.staged) return;  // a staged follower holds its staging slot (others plan around it)
  const control::VehicleLimits& lim = spec_.vehicleTypes[followers_[i].type].limits;
  const Controls hold{std::clamp(followers_[i].controls.u, lim.u_min, lim.u_max),
                      std::clamp(followers_[i].controls.K, -lim.K_max, lim.K_max)};
  // Moving like the formation (Eq. 9 at its current offset) keeps its place among the
  // followers that hold slots; steering towards the path heading aligns it for the next plan.
  const FollowerState& f = followers_[i];
  const auto proj = path_.project(f.pose.position(), -std::numeric_limits<double>::infinity(), path_.endS());
  const double q = proj ? proj->q : 0.0;
  const double N = std::max(1.0 - q * leaderControls_.K, 1e-3);
  const double pathHeading = proj ? path_.poseAt(proj->s).theta : path_.endPose().theta;
  const double headingError = geometry::wrapAngle(pathHeading - f.pose.theta);
  const Controls like{std::clamp(leaderControls_.u * N, lim.u_min, lim.u_max),
                      std::clamp(leaderControls_.K / N, -lim.K_max, lim.K_max)};
  const Controls align{like.u, std::clamp(leaderControls_.K / N + headingError * lim.K_max, -lim.K_max, lim.K_max)};
  const double uMid = 0.5 * (lim.u_min + lim.u_max), kHalf = 0.5 * lim.K_max;
  // The motion it already drives comes second: usually still free, it saves most checks. A
  // follower that has waited kTrappedSteps is likely trapped in a gap of the formation, where
  // moving like it is free for ever: when its slot lies behind, it tries next to drift back
  // along the path at the slowest speed (aligned), out of the gap and into reach of a curve.
  Controls options[] = {waitingControls(i),      held ? in.fallback : align, align,
                        like,                    hold,                   {lim.u_min, lim.K_max},
                        {lim.u_min, -lim.K_max},
                        {lim.u_min, 0.0},        {lim.u_max, 0.0},       {lim.u_max, lim.K_max},
                        {lim.u_max, -lim.K_max}, {uMid, 0.0},            {uMid, lim.K_max},
                        {uMid, -lim.K_max},      {lim.u_min, kHalf},     {lim.u_min, -kHalf},
                        {lim.u_max, kHalf},      {lim.u_max, -kHalf},    {uMid, kHalf},
                        {uMid, -kHalf},          {}};
  std::size_t count = std::size(options) - 1;
  if (in.waited >= kTrappedSteps && proj && in.neighbour > 0.0) {
    const double dp = in.slot.p - (proj->s - path_.endS());  // m along the path, + ahead of the follower
    double qLo = std::numeric_limits<double>::infinity(), qHi = -qLo;
    for (const FollowerState& o : followers_) {
      const Slot& os = spec_.formations[formation_].slots[static_cast<std::size_t>(o.slot)];
      qLo = std::min(qLo, os.q);
      qHi = std::max(qHi, os.q);
    }
    if (dp < -0.5 * in.neighbour && q > qLo && q < qHi) {
      // Second, before the motion it already drives (the rest move down one place).
      std::copy_backward(options + 1, options + count, options + count + 1);
      options[1] = {lim.u_min, align.K};
      ++count;
    }
  }
  const double uL = std::max(leaderControls_.u, 1e-9);
  const double horizon = fallbackHorizon();
  const double now = path_.endS();
  double latest = -1.0;
  int other = 0;
  for (std::size_t k = 0; k < count; ++k) {
    const Controls& c = options[k];
    const auto conflict = checkMotion(i, c, horizon);
    if (!conflict) {
      latest = std::numeric_limits<double>::infinity();
      in.fallback = c;
      break;
    }
    if (conflict->second > latest) {
      latest = conflict->second;
      other = conflict->first;
      in.fallback = c;
    }
  }
  in.safeUntil = std::isfinite(latest) ? latest : now + horizon;
  if (std::isfinite(latest)) {
    // Every motion meets someone within the horizon: choose again well before the overlap
    // (half the time to it), and name the pair when it is too close to avoid.
    const double steps = (latest - now) / (uL * lastDt_);
    in.retryIn = std::clamp(static_cast<int>(0.5 * steps), 0, std::min(in.retryIn, kRetrySteps));
    if (steps < 3.0) report(EventKind::kConflictUnresolved, static_cast<int>(i), other, latest);
  }
  in.holdFallback = true;
  in.fallbackLeader = leaderControls_;
  // predictPose extrapolates the current controls: followers choosing after this one in the
  // same step must see the motion it has just committed to.
  followers_[i].controls = in.fallback;
}

Controls Team::divertLeader(Controls req) noexcept {
  // The followers check their own motion against the leader's predicted one; the leader's is
  // the user's. A leader whose path turns back over its formation (static followers hold slots
  // on its recorded path) would run into it, and nothing else could prevent that: with a body
  // and checking on, its motion at the curvature it asks for is checked against every follower
  // whenever that curvature changes, and at least every half horizon. If it meets someone, the
  // leader drives the nearest curvature that is free (straight, the bound either way, half of
  // it); if none is, what it asked for, reported once.
  if (!checker_ || !spec_.leaderBody || lock_.active || followers_.empty()) return req;
  const double Kb = admissible_.curvatureBound();
  const double K0 = std::clamp(req.K, -Kb, Kb);
  const double d = path_.endS();
  if (K0 == leaderCheckedK_ && d < leaderCheckedUntil_) return req;
  const double horizon = std::max(fallbackHorizon(), Kb > 0.0 ? 3.14159265358979 / Kb : 0.0);
  const Controls saved = leaderControls_;
  auto conflictAt = [&](double K) {
    // The followers' slots ahead of the recorded path lie on the leader's curvature.
    leaderControls_ = {saved.u, K};
    newGeneration();
    const std::int64_t w0 = checker_->work();
    auto conflict = checker_->firstConflictLeader(*this, leaderControls_, horizon);
    ++stepChecks_;
    stepWork_ += checker_->work() - w0;
    return conflict;
  };
  auto first = conflictAt(K0);
  double chosen = K0;
  if (first) {
    double options[] = {0.0, Kb, -Kb, 0.5 * Kb, -0.5 * Kb};
    std::stable_sort(std::begin(options), std::end(options),
                     [&](double a, double b) { return std::abs(a - K0) < std::abs(b - K0); });
    bool found = false;
    for (double K : options) {
      if (K == K0 || conflictAt(K)) continue;
      chosen = K;
      found = true;
      break;
    }
    if (found) {
      report(EventKind::kLeaderDiverted, -1, req.K, chosen);
      leaderConflictReported_ = false;
    } else if (!leaderConflictReported_) {
      report(EventKind::kConflictUnresolved, -1, first->first, first->second);
      leaderConflictReported_ = true;
    }
  } else {
    leaderConflictReported_ = false;
  }
  leaderControls_ = saved;
  newGeneration();
  leaderCheckedK_ = chosen;
  leaderCheckedUntil_ = first && chosen == K0 ? d : d + 0.5 * horizon;  // unresolved: look again next step
  if (chosen != K0) req.K = chosen;
  return req;
}

double Team::fallbackHorizon() const noexcept {
  return (4.0 * kRetrySteps * lastDt_ + 2.0) * std::max(leaderControls_.u, 1e-9);  // m of leader distance
}

void Team::recheckFallback(std::size_t i) noexcept {
  // A fallback is a motion in time, checked against the others' motion in leader distance d at
  // the leader's controls of that moment: its speed maps time to d, its curvature places the
  // slots ahead of the recorded path. New leader controls void that check, so check the motion
  // again (the others' committed motions are checked against it only through this one), and
  // choose a new one as soon as it meets someone within its horizon, while there is most room.
  Internal& in = internal_[i];
  if (!checker_ || !in.acquiring || in.planned || in.staged || !in.holdFallback) return;
  if (in.fallbackLeader.u == leaderControls_.u && in.fallbackLeader.K == leaderControls_.K) return;
  if (!checkMotion(i, in.fallback, fallbackHorizon())) {
    in.fallbackLeader = leaderControls_;
    return;
  }
  chooseFallback(i);
}

std::optional<std::pair<int, double>> Team::checkPlan(std::size_t i, const control::AcquisitionPlan& plan) noexcept {
  const std::int64_t w0 = checker_->work();
  auto conflict = checker_->firstConflict(*this, i, plan);
  ++stepChecks_;
  stepWork_ += checker_->work() - w0;
  return conflict;
}

std::optional<std::pair<int, double>> Team::checkMotion(std::size_t i, const Controls& c, double horizon) noexcept {
  const std::int64_t w0 = checker_->work();
  auto conflict = checker_->firstConflictMotion(*this, i, c, horizon);
  ++stepChecks_;
  stepWork_ += checker_->work() - w0;
  return conflict;
}

geometry::Pose2 Team::slotPose(double s, double q) const noexcept {
  // Behind the leader the recorded path; ahead of it the arc of the leader's current controls.
  geometry::Pose2 base = s <= path_.endS() ? path_.poseAt(s)
                                           : geometry::advanceArc(path_.endPose(), leaderControls_.K, s - path_.endS());
  const Eigen::Vector2d x = base.position() + q * base.normal();
  return {x.x(), x.y(), base.theta};
}

std::pair<double, double> Team::slotError(std::size_t i) const noexcept {
  const FollowerState& f = followers_[i];
  const double s = path_.endS() + f.reference.p;
  const Eigen::Vector2d x = path_.pointAt(s, f.reference.q);
  return {(f.pose.position() - x).norm(), geometry::wrapAngle(f.pose.theta - path_.poseAt(s).theta)};
}

const control::AcquisitionPlan* Team::acquisition(std::size_t i) const noexcept {
  return internal_[i].acquiring && internal_[i].planned ? &internal_[i].plan : nullptr;
}

geometry::Pose2 Team::predictPose(int v, double d) const noexcept {
  const double now = path_.endS();
  if (v < 0) return geometry::advanceArc(path_.endPose(), leaderControls_.K, d - now);
  const std::size_t i = static_cast<std::size_t>(v);
  const Internal& in = internal_[i];
  const FollowerState& f = followers_[i];
  if (in.acquiring) {
    if (in.planned) {
      if (d <= in.plan.d0 + in.plan.length) return in.plan.poseAt(d);
      return slotPose(d + in.plan.p, in.plan.q);  // its slot, or the staging slot it then holds
    }
    if (in.staged) return slotPose(d + in.stage.p, in.stage.q);
    const double uL = std::max(leaderControls_.u, 1e-9);
    return geometry::advanceArc(f.pose, f.controls.K, f.controls.u * (d - now) / uL);
  }
  if (in.sw.active) {
    const control::CurvilinearJet jet = profileOf(in.sw.d0, in.sw.d1, in.sw.from, in.sw.to, in.sw.profile).at(d);
    return slotPose(d + jet.p, jet.q);
  }
  return slotPose(d + in.slot.p, in.slot.q);
}

void Team::disturb(std::size_t i, double dx, double dy, double dtheta) noexcept {
  if (i >= followers_.size() || !finite(dx) || !finite(dy) || !finite(dtheta)) return;
  followers_[i].pose.x += dx;
  followers_[i].pose.y += dy;
  followers_[i].pose.theta += dtheta;
  Internal& in = internal_[i];
  in.exact = false;
  allExact_ = false;
  if (in.acquiring) {
    // A curve or a held staging slot starts from where the follower was: plan again from here.
    in.planned = false;
    in.staged = false;
    in.holdFallback = false;
    in.retryIn = 0;
  }
  touch(i);
  report(EventKind::kDisturbed, static_cast<int>(i), dx, dy);
}

Team::PlanResult Team::tryPlan(std::size_t i, bool replan) noexcept {
  const TouchOnExit touched{*this, i};  // its prediction may change below
  Internal& in = internal_[i];
  FollowerState& f = followers_[i];
  const double d = path_.endS();
  if (!path_.project(f.pose.position(), -std::numeric_limits<double>::infinity(), d)) {
    if (!in.episodeReported) report(EventKind::kNoProjection, static_cast<int>(i), f.pose.x, f.pose.y);
    in.episodeReported = true;
    in.planned = false;
    return PlanResult::kNoProjection;
  }
  control::AcquisitionRequest r;
  r.follower = f.pose;
  const control::VehicleLimits& lim = spec_.vehicleTypes[f.type].limits;
  // Speed continuity at τ = 0, kept just inside the plan's margin so that a follower at a
  // speed limit can still plan (a jump of at most 2·kAcquisitionMargin relative).
  const double m2 = 2.0 * control::kAcquisitionMargin;
  const double lo = lim.u_min * (1.0 + m2), hi = lim.u_max * (1.0 - m2);
  // A speed range narrower than the margins leaves no inner interval: take its middle.
  r.followerSpeed = lo <= hi ? std::clamp(f.controls.u, lo, hi) : 0.5 * (lim.u_min + lim.u_max);
  r.limits = lim;
  r.p = in.slot.p;
  r.q = in.slot.q;
  r.uL = leaderControls_.u;
  r.KL = leaderControls_.K;
  r.minLength = 1.0;
  // Long curves around a turning leader only loop: look no farther than 30 times the distance
  // to the slot (plus a floor for nearby slots).
  const Eigen::Vector2d slotNow = path_.pointAt(d + in.slot.p, in.slot.q);
  r.maxLength = 500.0 + 30.0 * (slotNow - f.pose.position()).norm();
  const auto base = control::planAcquisition(path_, r);
  if (!base) {
    if (!in.episodeReported) report(EventKind::kAcquireInfeasible, static_cast<int>(i), in.slot.p, in.slot.q);
    in.episodeReported = true;
    if (!replan) in.planned = false;
    return PlanResult::kInfeasible;
  }
  // Collision resolution: reshape the curve (|R1|, |R4|) and lengthen Δd, in this order, and
  // take the first variant that conflicts with nobody.
  struct Variant { double r1, r4, stretch; };
  static constexpr Variant kVariants[] = {{1, 1, 1},     {1, 1, 1.5},   {0.6, 1, 1},   {1.6, 1, 1},
                                          {1, 0.6, 1},   {1, 1.6, 1},   {1, 1, 2.5},   {0.6, 0.6, 1.5},
                                          {1.6, 1.6, 1.5}, {1, 1, 4},   {0.6, 1.6, 2.5}, {1, 1, 6}};
  std::optional<std::pair<int, double>> firstConflict;
  std::optional<control::AcquisitionPlan> chosen;
  int variant = 0;
  for (const Variant& v : kVariants) {
    std::optional<control::AcquisitionPlan> plan = base;
    if (variant > 0) {
      r.r1Scale = v.r1;
      r.r4Scale = v.r4;
      r.minLength = base->length * v.stretch;
      plan = control::planAcquisition(path_, r);
    }
    if (plan) {
      const auto conflict = checker_ ? checkPlan(i, *plan) : std::nullopt;
      if (!conflict) {
        chosen = plan;
        break;
      }
      if (!firstConflict) firstConflict = conflict;
    }
    if (!checker_) break;
    ++variant;
  }
  int staging = -1;
  if (!chosen && checker_ && !in.staged) {
    // Two-segment approach: the direct curve is blocked (typically by followers already in the
    // slots around its own), so first acquire a staging slot in the gaps of the formation just
    // behind or beside its slot (half the slot spacing off, where every neighbour is at least
    // that far), hold it in static mode, and enter the slot from there by a second, short
    // curve. Both are ordinary plans (Eqs. 12–14, limits, checked). Staging slots stay within
    // the formation's q range, where the admissible leader set keeps static motion in limits,
    // and within the kept path history.
    const Formation& fm = spec_.formations[formation_];
    double qLo = std::numeric_limits<double>::infinity(), qHi = -qLo, pLo = 0.0;
    for (const FollowerState& o : followers_) {
      if (o.type != f.type) continue;
      const Slot& os = fm.slots[static_cast<std::size_t>(o.slot)];
      qLo = std::min(qLo, os.q);
      qHi = std::max(qHi, os.q);
      pLo = std::min(pLo, os.p);
    }
    const double h = 0.5 * std::min(slotSpacing(i), 4.0 * spec_.vehicleTypes[f.type].length);
    const double pMin = std::max(pLo - h, minP_ - 0.5 * spec_.historyMargin);
    const geometry::Pose2 slotPoseNow = slotPose(d + in.slot.p, in.slot.q);
    const double side = (f.pose.position() - slotPoseNow.position()).dot(slotPoseNow.normal()) >= 0.0 ? 1.0 : -1.0;
    Slot candidates[7];
    int nc = 0;
    if (replan && in.planned && (in.plan.p != in.slot.p || in.plan.q != in.slot.q)) candidates[nc++] = {in.plan.p, in.plan.q};
    const Slot offsets[] = {{-h, 0.0}, {-h, side * h}, {-h, -side * h}, {0.0, side * h}, {0.0, -side * h}, {-2.0 * h, 0.0}};
    for (const Slot& o : offsets) candidates[nc++] = {in.slot.p + o.p, in.slot.q + o.q};
    for (int k = 0; k < nc && !chosen; ++k) {
      const Slot& c = candidates[k];
      if (c.q < qLo || c.q > qHi || c.p < pMin || c.p >= 0.0) continue;
      r.p = c.p;
      r.q = c.q;
      r.r1Scale = r.r4Scale = 1.0;
      r.minLength = 1.0;
      const auto plan = control::planAcquisition(path_, r);
      if (!plan) continue;
      const auto conflict = checkPlan(i, *plan);
      if (!conflict) {
        chosen = plan;
        staging = k;
      } else if (!firstConflict) {
        firstConflict = conflict;
      }
    }
  }
  if (!chosen) {
    // Stagger: keep the current motion (or the curve already committed) and try again later.
    if (!in.conflictReported) {
      report(EventKind::kAcquireConflict, static_cast<int>(i), firstConflict ? firstConflict->first : 0,
             firstConflict ? firstConflict->second : d);
      report(EventKind::kConflictUnresolved, static_cast<int>(i), firstConflict ? firstConflict->first : 0,
             firstConflict ? firstConflict->second : d);
    }
    in.conflictReported = true;
    return PlanResult::kConflict;
  }
  if (firstConflict) report(EventKind::kAcquireConflict, static_cast<int>(i), firstConflict->first, firstConflict->second);
  // Variant: the index of the reshaped/lengthened curve, or 100 + k for the k-th staging slot.
  if (firstConflict)
    report(EventKind::kConflictResolved, static_cast<int>(i), staging >= 0 ? 100 + staging : variant, chosen->length);
  in.plan = *chosen;
  in.planned = true;
  in.staged = false;
  in.episodeReported = false;
  in.conflictReported = false;
  report(replan ? EventKind::kAcquireReplanned : EventKind::kAcquireStarted, static_cast<int>(i), chosen->d0,
         chosen->length);
  return PlanResult::kPlanned;
}

void Team::swapSlots(std::size_t i) noexcept {
  // Follower i has searched for a conflict-free curve into its slot for kSwapSteps and found
  // none: typically it is outside a dense formation, beside or behind a row whose slots are
  // held, and every way in passes a neighbour. It takes instead the slot of a static neighbour
  // of its type next to its own in its row or column (at most kSwapReach slot spacings away)
  // that is nearer to it, and that neighbour moves one slot over into the freed slot: first
  // holding its old slot as a staging slot (static, Eq. 9), then by an ordinary checked curve.
  // i's target comes one slot nearer; repeated, it works outwards until a curve is free.
  Internal& in = internal_[i];
  in.swapMark = in.waited;
  if (switchRunning_) return;
  FollowerState& f = followers_[i];
  const double spacing = slotSpacing(i);
  const double d = path_.endS();
  const Eigen::Vector2d mine = slotPose(d + in.slot.p, in.slot.q).position();
  const double own = (mine - f.pose.position()).norm();
  std::size_t best = i;
  double bestDistance = own - 0.5 * spacing;  // a real step nearer, not a tie
  for (std::size_t j = 0; j < followers_.size(); ++j) {
    const Internal& o = internal_[j];
    if (j == i || o.acquiring || o.sw.active || followers_[j].type != f.type) continue;
    // Only along a row or a column: a diagonal move would cross the lanes of two other slots.
    if (o.slot.p != in.slot.p && o.slot.q != in.slot.q) continue;
    if (std::hypot(o.slot.p - in.slot.p, o.slot.q - in.slot.q) > kSwapReach * spacing) continue;
    const Eigen::Vector2d theirs = slotPose(d + o.slot.p, o.slot.q).position();
    const double dist = (theirs - f.pose.position()).norm();
    // The neighbour's slot must lie between i and i's slot (i beyond it, seen from i's slot):
    // its move into i's slot then leads away from i, not through it.
    const Eigen::Vector2d across = theirs - mine;
    if (!((f.pose.position() - mine).dot(across) > across.squaredNorm())) continue;
    if (dist < bestDistance) {
      best = j;
      bestDistance = dist;
    }
  }
  if (best == i) return;
  Internal& o = internal_[best];
  FollowerState& of = followers_[best];
  std::swap(f.slot, of.slot);
  std::swap(in.slot, o.slot);
  in.neighbour = -1.0;
  o.neighbour = -1.0;
  in.conflictReported = false;
  in.episodeReported = false;
  // The neighbour holds where it is (its old slot) as a staging slot, then plans into i's old slot.
  o.acquiring = true;
  o.staged = true;
  o.stage = in.slot;
  o.planned = false;
  o.holdFallback = false;
  o.exact = false;
  o.retryIn = 0;
  o.waited = 0;
  o.swapMark = 0;
  o.episodeReported = false;
  o.conflictReported = false;
  o.cursor = path_.find(d + o.stage.p);
  of.mode = FollowerMode::kAcquiring;
  touch(best);
  touch(i);
  report(EventKind::kSlotsSwapped, static_cast<int>(i), static_cast<double>(best),
         std::hypot(o.slot.p - in.slot.p, o.slot.q - in.slot.q));
}

bool Team::tradeStages(std::size_t i) noexcept {
  // Two followers each holding, as a staging slot, the slot the other is to take (after a swap,
  // one may stage in the slot the other then heads for): neither can enter while the other is
  // there. They trade slots and are in them already: both static from here.
  Internal& in = internal_[i];
  for (std::size_t j = 0; j < followers_.size(); ++j) {
    Internal& o = internal_[j];
    if (j == i || !o.acquiring || !o.staged || o.planned) continue;
    if (o.stage.p != in.slot.p || o.stage.q != in.slot.q || in.stage.p != o.slot.p || in.stage.q != o.slot.q) continue;
    std::swap(followers_[i].slot, followers_[j].slot);
    std::swap(in.slot, o.slot);
    const double d = path_.endS();
    for (std::size_t k : {i, j}) {
      Internal& x = internal_[k];
      x.acquiring = false;
      x.staged = false;
      x.holdFallback = false;
      x.neighbour = -1.0;
      x.cursor = path_.find(d + x.slot.p);
      followers_[k].mode = FollowerMode::kStatic;
      touch(k);
    }
    report(EventKind::kSlotsSwapped, static_cast<int>(i), static_cast<double>(j),
           std::hypot(in.slot.p - o.slot.p, in.slot.q - o.slot.q));
    return true;
  }
  return false;
}

void Team::updateAcquisitions() noexcept {
  const double d = path_.endS();
  const bool reacquire = spec_.reacquireDistance > 0.0 || spec_.reacquireHeading > 0.0;
  acquiringOrder_.clear();
  // Every follower exact and none acquiring after the last advance (and none disturbed since):
  // the loop below would find nothing to check or plan.
  if (allExact_) return;
  for (std::size_t i = 0; i < followers_.size(); ++i) {
    Internal& in = internal_[i];
    FollowerState& f = followers_[i];
    // A follower that has driven only exact Eq. 9 arcs from its slot is in it (to rounding).
    if (reacquire && !in.exact && !in.acquiring && !in.sw.active) {
      const auto [ep, et] = slotError(i);
      if ((spec_.reacquireDistance > 0.0 && ep > spec_.reacquireDistance) ||
          (spec_.reacquireHeading > 0.0 && std::abs(et) > spec_.reacquireHeading)) {
        report(EventKind::kReacquire, static_cast<int>(i), ep, et);
        in.acquiring = true;
        in.planned = false;
        in.staged = false;
        in.episodeReported = false;
        in.waited = 0;
        in.swapMark = 0;
        f.mode = FollowerMode::kAcquiring;
        touch(i);
      }
    }
    if (in.acquiring) acquiringOrder_.push_back(i);
  }
  if (acquiringOrder_.empty()) return;
  // Staggered starts: slots nearer the front of the formation are taken first, so that later
  // curves into rear slots need not pass through rows that are already held. A follower waits
  // while one before it in this order has no curve yet (at most kMaxWaitSteps).
  std::sort(acquiringOrder_.begin(), acquiringOrder_.end(), [&](std::size_t a, std::size_t b) {
    const Slot& sa = internal_[a].slot;
    const Slot& sb = internal_[b].slot;
    if (sa.p != sb.p) return sa.p > sb.p;
    if (std::abs(sa.q) != std::abs(sb.q)) return std::abs(sa.q) < std::abs(sb.q);
    return a < b;
  });
  bool earlierWaiting = false;
  int budget = kPlanBudget;
  const double soon = 3.0 * std::max(leaderControls_.u, 1e-9) * lastDt_;  // m of leader distance
  for (std::size_t i : acquiringOrder_) {
    Internal& in = internal_[i];
    if (!in.acquiring) continue;  // static again since the order was made (tradeStages)
    if (in.retryIn > 0) {
      --in.retryIn;
      in.waited += 1;
      earlierWaiting = earlierWaiting || (!in.planned && in.blocking);
      continue;
    }
    if (!in.planned) {
      // After a failure, planning is retried every kRetrySteps steps, not every step, and
      // meanwhile the follower drives a checked constant motion.
      PlanResult r = PlanResult::kPlanned;
      if (earlierWaiting && in.waited < kMaxWaitSteps) {
        r = PlanResult::kConflict;  // staggered: not its turn yet
      } else if (budget <= 0 && (in.staged || (in.holdFallback && in.safeUntil > d + soon))) {
        // Planning budget of this step spent (at most kPlanBudget curves are searched per
        // step, so that a large team never makes one step slow): try next step.
        in.waited += 1;
        earlierWaiting = earlierWaiting || in.blocking;
        continue;
      } else {
        --budget;
        r = tryPlan(i, false);
        // Its search found curves, all in conflict, and so has every search for kSwapSteps.
        if (r == PlanResult::kConflict && !in.staged && in.waited - in.swapMark >= kSwapSteps) swapSlots(i);
        // Held in a staging slot that another follower, staged in this one's slot, is to take.
        if (r == PlanResult::kConflict && in.staged && tradeStages(i)) continue;
      }
      if (r != PlanResult::kPlanned) {
        in.retryIn = kRetrySteps;
        in.blocking = r != PlanResult::kNoProjection;
        chooseFallback(i);
        earlierWaiting = earlierWaiting || in.blocking;
      } else {
        in.holdFallback = false;
      }
    } else if (in.plan.KL != leaderControls_.K) {
      // The leader's curvature changed, so its predicted path moved under the target: replan
      // from the current pose (III.B) once the target has moved by more than a tolerance that
      // shrinks with the predicted distance (to 1 mm once the target lies on the recorded path).
      const double remaining = in.plan.d0 + in.plan.length - d;
      const double ahead = remaining + in.plan.p;
      const geometry::Pose2 target = control::predictedSlot(path_, leaderControls_.K, remaining, in.plan.p, in.plan.q);
      const double tolerance = std::max(1e-3, 5e-4 * ahead);
      // The end heading matters as much: an error δ there becomes δ·distance in static mode.
      const double planHeading = std::atan2(in.plan.curve.T4.y(), in.plan.curve.T4.x());
      const double headingTolerance = std::max(1e-9, 5e-7 * ahead);
      if ((target.position() - in.plan.curve.P4).norm() > tolerance ||
          std::abs(geometry::wrapAngle(target.theta - planHeading)) > headingTolerance) {
        // No new curve: the committed one was checked against the others' motion on the old
        // curvature. Keep it only while it is still free; else leave it for a checked motion.
        if (tryPlan(i, true) != PlanResult::kPlanned && checker_ && checkPlan(i, in.plan)) {
          in.planned = false;
          in.retryIn = kRetrySteps;
          in.blocking = true;
          chooseFallback(i);
        }
      }
    }
  }
}

void Team::step(double dt) noexcept {
  if (!(dt > 0.0) || !finite(dt)) {
    report(EventKind::kInvalidStep, -1, dt, 0.0);  // nothing sensible to do: nothing moves
    return;
  }
  ++step_;
  // Time as base + count·dt while dt stays fixed (as Bullet's fixed substeps are), so it does
  // not drift by a rounding per step.
  if (dt != lastDt_) {
    tBase_ = t_;
    stepBase_ = step_ - 1;
    lastDt_ = dt;
  }
  const double t0 = t_;
  t_ = tBase_ + static_cast<double>(step_ - stepBase_) * dt;
  updateSchedule(dt);
  stepChecks_ = 0;
  stepWork_ = 0;
  newGeneration();  // the switch schedule and the last advance changed predictions
  updateAcquisitions();

  control::LeaderState st;
  st.pose = path_.endPose();
  st.d = path_.endS();
  st.t = t0;
  st.last = leaderControls_;
  st.curvatureBound = admissible_.curvatureBound();
  st.speedMin = admissible_.straightSpeeds().lo;
  st.speedMax = admissible_.straightSpeeds().hi;
  Controls req = spec_.controller->command(st, dt);
  if (!finite(req.u) || !finite(req.K)) {
    report(EventKind::kLeaderCommandInvalid, -1, req.u, req.K);
    req = leaderControls_;
  }
  req = divertLeader(req);
  const Controls c = clampLeader(req, dt);
  leaderControls_ = c;
  newGeneration();  // predictions extrapolate the leader's controls
  for (std::size_t i : acquiringOrder_) {
    Internal& in = internal_[i];
    if (!in.speedMismatch) continue;
    // Replan for the leader speed just chosen; failing that, leave the curve and wait.
    if (tryPlan(i, true) != PlanResult::kPlanned) {
      in.planned = false;
      in.retryIn = kRetrySteps;
      chooseFallback(i);
    }
    in.speedMismatch = false;
  }
  for (std::size_t i : acquiringOrder_) recheckFallback(i);
  const double dBegin = path_.endS(), L = c.u * dt;
  path_.append(c.K, L, c.u);
  if (c.K != runK_) {
    runK_ = c.K;
    runStart_ = dBegin;
  }
  advanceAll(dBegin, L, c.u, dt);

  if (switchRunning_ && path_.endS() >= switchEnd_) {
    switchRunning_ = false;
    formation_ = switchTarget_;
    report(EventKind::kSwitchEnded, -1, path_.endS(), 0.0);
  }
  path_.trimBefore(path_.endS() + minP_ - spec_.historyMargin);
  newGeneration();  // everything moved
}

}  // namespace formations
