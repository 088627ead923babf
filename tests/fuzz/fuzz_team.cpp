// libFuzzer target: the C++ team-building API with arbitrary numbers.
// The input decides a TeamSpec (vehicle types, leader, controller, formations, followers,
// schedule, tuning) whose numbers are either plausible or hostile (NaN, ±inf, huge, tiny,
// zero, negative). Contract (vehicles/include/formations/team.h): Team's constructor and
// requestSwitch throw only formations::ConfigError; once built, a few hundred steps keep every
// pose and control finite, and every vehicle within its limits: the team's own count
// (Team::limitViolations(), which team.h says must stay 0) and, independently, the poses of
// every step (tests/motion_check.h: implied speed, curvature and sideways slip). Anything else
// aborts, which libFuzzer records as a crash. FORMATIONS_FUZZ_LIMITS=0 in the environment turns
// both limit checks off (to look for other crashes past a known limit defect).
// FORMATIONS_FUZZ_VERBOSE=1 prints the decoded spec and what happens (to reproduce a crash:
// formations_fuzz_team FILE).
#include <formations/control/leader_controller.h>
#include <formations/team.h>

#include <fuzzer/FuzzedDataProvider.h>

#include "motion_check.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <iterator>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace {

using formations::ConfigError;
using formations::Team;
using formations::TeamSpec;
using formations::control::Controls;

constexpr int kSteps = 300;
constexpr double kDts[] = {1.0 / 60.0, 1.0 / 120.0, 0.01, 0.05, 0.1, 1.0 / 30.0};

[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_team: %s: %s\n", what, detail.c_str());
  std::abort();
}

// A number for a field whose plausible values lie in [lo, hi]. Selector values 0..7 (and an
// exhausted input, which reads as 0) give a plausible value, 8..15 a hostile one.
double number(FuzzedDataProvider& in, double lo, double hi) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  switch (in.ConsumeIntegralInRange<int>(0, 15)) {
    case 8: return std::numeric_limits<double>::quiet_NaN();
    case 9: return in.ConsumeBool() ? kInf : -kInf;
    case 10: return in.ConsumeBool() ? 0.0 : -0.0;
    case 11: return in.ConsumeBool() ? std::numeric_limits<double>::max() : std::numeric_limits<double>::lowest();
    case 12: return in.ConsumeBool() ? 1e300 : -1e300;
    case 13: return in.ConsumeBool() ? std::numeric_limits<double>::denorm_min() : 1e-300;
    case 14: return -in.ConsumeFloatingPointInRange<double>(lo, hi);  // sign flipped
    case 15: return in.ConsumeFloatingPoint<double>();                // anything
    default: return in.ConsumeFloatingPointInRange<double>(lo, hi);
  }
}

// A name from a small pool, so that references (types, formations) match often but not always.
std::string name(FuzzedDataProvider& in, const char* prefix, int count) {
  const int k = in.ConsumeIntegralInRange<int>(0, count);  // `count`: a name nobody defined
  if (k == count && in.ConsumeBool()) return {};
  return prefix + std::to_string(k);
}

bool finite(const formations::geometry::Pose2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}
bool finite(const Controls& c) { return std::isfinite(c.u) && std::isfinite(c.K); }

bool verbose() {
  static const bool v = [] {
    const char* e = std::getenv("FORMATIONS_FUZZ_VERBOSE");
    return e != nullptr && std::string(e) == "1";
  }();
  return v;
}

std::string describeController;  // for FORMATIONS_FUZZ_VERBOSE

std::shared_ptr<formations::control::LeaderController> controller(FuzzedDataProvider& in) {
  using namespace formations::control;
  char buf[160];
  describeController.clear();
  switch (in.ConsumeIntegralInRange<int>(0, 3)) {
    case 0: {
      std::vector<ScriptSegment> segments(in.ConsumeIntegralInRange<std::size_t>(1, 4));
      for (ScriptSegment& s : segments) {
        // Durations are the one documented precondition (> 0): keep them positive and finite.
        const double d = number(in, 0.01, 10.0);
        s.duration = std::isfinite(d) && d > 0.0 ? d : 1.0;
        s.u = number(in, 0.0, 150.0);
        s.K = number(in, -0.5, 0.5);
        std::snprintf(buf, sizeof buf, " [%.17g, %.17g, %.17g]", s.duration, s.u, s.K);
        describeController += buf;
      }
      describeController = "script" + describeController;
      return std::make_shared<ScriptController>(std::move(segments));
    }
    case 1: {
      std::vector<Eigen::Vector2d> targets(in.ConsumeIntegralInRange<std::size_t>(1, 3));
      for (Eigen::Vector2d& t : targets) t = {number(in, -2000.0, 2000.0), number(in, -2000.0, 2000.0)};
      WaypointParams params;
      params.kp = number(in, 0.0, 0.1);
      params.ki = number(in, 0.0, 0.01);
      params.kd = number(in, 0.0, 0.1);
      params.arriveRadius = number(in, 0.0, 500.0);
      params.slowRadius = number(in, 0.0, 2000.0);
      params.loop = in.ConsumeBool();
      describeController = "waypoints";
      for (const Eigen::Vector2d& t : targets) {
        std::snprintf(buf, sizeof buf, " [%.17g, %.17g]", t.x(), t.y());
        describeController += buf;
      }
      std::snprintf(buf, sizeof buf, " gains [%.17g, %.17g, %.17g] arrive %.17g slow %.17g loop %d", params.kp, params.ki,
                    params.kd, params.arriveRadius, params.slowRadius, params.loop ? 1 : 0);
      describeController += buf;
      return std::make_shared<WaypointController>(std::move(targets), params);
    }
    case 2: {
      // Controls that change every step, cycling through a table read from the input.
      std::vector<Controls> table(in.ConsumeIntegralInRange<std::size_t>(1, 8));
      describeController = "callback cycling";
      for (Controls& c : table) {
        c = {number(in, 0.0, 150.0), number(in, -0.5, 0.5)};
        std::snprintf(buf, sizeof buf, " (%.17g, %.17g)", c.u, c.K);
        describeController += buf;
      }
      return std::make_shared<CallbackController>(
          [table, k = std::size_t{0}](const LeaderState&, double) mutable { return table[k++ % table.size()]; });
    }
    default:
      describeController = "none";
      return nullptr;  // must be rejected with ConfigError
  }
}

TeamSpec makeSpec(FuzzedDataProvider& in) {
  TeamSpec spec;
  const int types = in.ConsumeIntegralInRange<int>(1, 3);
  for (int k = 0; k < types; ++k) {
    formations::VehicleType t;
    t.name = in.ConsumeIntegralInRange<int>(0, 7) == 7 ? name(in, "type", types) : "type" + std::to_string(k);
    t.limits.u_min = number(in, 0.1, 50.0);
    t.limits.u_max = in.ConsumeBool() ? t.limits.u_min + number(in, 0.1, 100.0) : number(in, 0.1, 150.0);
    t.limits.K_max = number(in, 1e-4, 1.0);
    t.length = number(in, 0.5, 30.0);
    t.width = number(in, 0.5, 30.0);
    t.height = number(in, 0.5, 10.0);
    t.radius = number(in, 0.5, 20.0);
    spec.vehicleTypes.push_back(t);
  }
  spec.leaderType = name(in, "type", types);
  spec.leaderPose = {number(in, -1000.0, 1000.0), number(in, -1000.0, 1000.0), number(in, -10.0, 10.0)};
  spec.controller = controller(in);

  const int followers = in.ConsumeIntegralInRange<int>(0, 5);
  const int formationCount = in.ConsumeIntegralInRange<int>(1, 3);
  for (int k = 0; k < formationCount; ++k) {
    formations::Formation f;
    f.name = in.ConsumeIntegralInRange<int>(0, 7) == 7 ? name(in, "f", formationCount) : "f" + std::to_string(k);
    const int slots = std::max(0, followers + in.ConsumeIntegralInRange<int>(0, 3) - (in.ConsumeIntegralInRange<int>(0, 7) == 7 ? 2 : 0));
    for (int i = 0; i < slots; ++i) f.slots.push_back({-number(in, 0.0, 300.0), number(in, -200.0, 200.0)});
    spec.formations.push_back(f);
  }
  for (int i = 0; i < followers; ++i) {
    formations::FollowerSpec f;
    f.type = in.ConsumeIntegralInRange<int>(0, 7) == 7 ? name(in, "type", types) : "type" + std::to_string(i % types);
    if (in.ConsumeIntegralInRange<int>(0, 3) == 3)
      f.pose = formations::geometry::Pose2{number(in, -1000.0, 1000.0), number(in, -1000.0, 1000.0), number(in, -10.0, 10.0)};
    spec.followers.push_back(f);
  }
  const int entries = in.ConsumeIntegralInRange<int>(0, 3);
  double at = 0.0;
  for (int k = 0; k < entries; ++k) {
    formations::ScheduleEntry e;
    e.formation = name(in, "f", formationCount);
    if (k == 0 && in.ConsumeIntegralInRange<int>(0, 7) != 7) {
      e.at = 0.0;
      e.over = 0.0;
    } else {
      e.at = in.ConsumeBool() ? at + number(in, 0.0, 500.0) : number(in, 0.0, 2000.0);
      e.over = number(in, 1.0, 500.0);
    }
    e.profile = in.ConsumeBool() ? formations::PProfile::kCubic : formations::PProfile::kLinear;
    at = e.at + e.over;
    spec.schedule.push_back(e);
  }
  spec.historyMargin = in.ConsumeBool() ? spec.historyMargin : number(in, 1.0, 200.0);
  spec.piecesPerStep = in.ConsumeBool() ? spec.piecesPerStep
                       : in.ConsumeIntegralInRange<int>(0, 15) == 15 ? in.ConsumeIntegral<int>()
                                                                     : in.ConsumeIntegralInRange<int>(1, 64);
  spec.maxPieceLength = in.ConsumeBool() ? spec.maxPieceLength : number(in, 1e-3, 1.0);
  spec.assignSlots = !in.ConsumeBool();  // an exhausted input keeps the default (true)
  spec.reacquireDistance = in.ConsumeBool() ? spec.reacquireDistance : number(in, -1.0, 20.0);
  spec.reacquireHeading = in.ConsumeBool() ? spec.reacquireHeading : number(in, -1.0, 3.0);
  return spec;
}

void print(const TeamSpec& spec, const char* controllerKind) {
  std::fprintf(stderr, "spec: leader type '%s' pose (%.17g, %.17g, %.17g), controller %s\n", spec.leaderType.c_str(),
               spec.leaderPose.x, spec.leaderPose.y, spec.leaderPose.theta, controllerKind);
  for (const formations::VehicleType& t : spec.vehicleTypes)
    std::fprintf(stderr, "  type '%s': u_min %.17g u_max %.17g K_max %.17g length %.17g width %.17g height %.17g radius %.17g\n",
                 t.name.c_str(), t.limits.u_min, t.limits.u_max, t.limits.K_max, t.length, t.width, t.height, t.radius);
  for (const formations::Formation& f : spec.formations) {
    std::fprintf(stderr, "  formation '%s':", f.name.c_str());
    for (const formations::Slot& sl : f.slots) std::fprintf(stderr, " [%.17g, %.17g]", sl.p, sl.q);
    std::fprintf(stderr, "\n");
  }
  for (const formations::FollowerSpec& f : spec.followers) {
    if (f.pose)
      std::fprintf(stderr, "  follower '%s' at (%.17g, %.17g, %.17g)\n", f.type.c_str(), f.pose->x, f.pose->y, f.pose->theta);
    else
      std::fprintf(stderr, "  follower '%s' in its slot\n", f.type.c_str());
  }
  for (const formations::ScheduleEntry& e : spec.schedule)
    std::fprintf(stderr, "  schedule: at %.17g formation '%s' over %.17g %s\n", e.at, e.formation.c_str(), e.over,
                 e.profile == formations::PProfile::kCubic ? "cubic" : "linear");
  std::fprintf(stderr, "  history_margin %.17g pieces_per_step %d max_piece_length %.17g assign_slots %d reacquire %.17g m %.17g rad\n",
               spec.historyMargin, spec.piecesPerStep, spec.maxPieceLength, spec.assignSlots ? 1 : 0,
               spec.reacquireDistance, spec.reacquireHeading);
}

void check(const Team& team, int step) {
  const auto at = [&](const char* who) { return std::string(who) + " after step " + std::to_string(step); };
  if (!finite(team.leaderPose())) fail("non-finite leader pose", at("leader"));
  if (!finite(team.leaderControls())) fail("non-finite leader controls", at("leader"));
  for (std::size_t i = 0; i < team.followers().size(); ++i) {
    const formations::FollowerState& f = team.followers()[i];
    if (!finite(f.pose)) fail("non-finite follower pose", at(("follower " + std::to_string(i)).c_str()));
    if (!finite(f.controls)) fail("non-finite follower controls", at(("follower " + std::to_string(i)).c_str()));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const bool strictLimits = [] {
    const char* v = std::getenv("FORMATIONS_FUZZ_LIMITS");
    return v == nullptr || std::string(v) != "0";
  }();
  FuzzedDataProvider in(data, size);
  std::unique_ptr<Team> team;
  std::vector<formations::testing::MotionLimits> limits;
  try {
    TeamSpec spec = makeSpec(in);
    if (verbose()) print(spec, describeController.c_str());
    limits = formations::testing::limitsOf(spec);  // from the spec, before the team has it
    team = std::make_unique<Team>(std::move(spec));
  } catch (const ConfigError& e) {
    if (e.path().empty()) fail("ConfigError without a path", e.what());
    if (verbose()) std::fprintf(stderr, "ConfigError: %s\n", e.what());
    return 0;
  } catch (const std::exception& e) {
    fail("Team's constructor threw something other than ConfigError", e.what());
  } catch (...) {
    fail("Team's constructor threw a non-std exception", "(unknown)");
  }

  const double dt = kDts[in.ConsumeIntegralInRange<std::size_t>(0, std::size(kDts) - 1)];
  const int switchAt = in.ConsumeIntegralInRange<int>(-1, kSteps - 1);  // -1: no request
  const int disturbAt = in.ConsumeIntegralInRange<int>(-1, kSteps - 1);
  if (verbose()) std::fprintf(stderr, "built; dt %.17g, switch request at step %d, disturbance at step %d\n", dt, switchAt, disturbAt);
  formations::testing::MotionChecker motion(limits, dt);
  motion.observe(0, formations::testing::posesOf(*team));
  for (int k = 0; k < kSteps; ++k) {
    if (k == switchAt) {
      formations::ScheduleEntry e;
      e.formation = name(in, "f", static_cast<int>(team->formations().size()));
      e.at = team->leaderDistance() + number(in, 0.0, 500.0);
      e.over = number(in, 1.0, 500.0);
      e.profile = in.ConsumeBool() ? formations::PProfile::kCubic : formations::PProfile::kLinear;
      if (verbose())
        std::fprintf(stderr, "step %d: requestSwitch at %.17g formation '%s' over %.17g\n", k, e.at, e.formation.c_str(), e.over);
      try {
        team->requestSwitch(e);
      } catch (const ConfigError&) {
      } catch (const std::exception& ex) {
        fail("requestSwitch threw something other than ConfigError", ex.what());
      }
    }
    if (k == disturbAt && !team->followers().empty()) {
      const std::size_t i = in.ConsumeIntegralInRange<std::size_t>(0, team->followers().size() - 1);
      team->disturb(i, in.ConsumeFloatingPointInRange<double>(-50.0, 50.0),
                    in.ConsumeFloatingPointInRange<double>(-50.0, 50.0), in.ConsumeFloatingPointInRange<double>(-3.0, 3.0));
      motion.exempt(static_cast<int>(i) + 1, k + 1);  // moved from outside: not a motion of its own
    }
    team->step(dt);
    if (verbose())
      std::fprintf(stderr, "step %d: leader (%.17g, %.17g, %.17g) u %.17g K %.17g d %.17g\n", k, team->leaderPose().x,
                   team->leaderPose().y, team->leaderPose().theta, team->leaderControls().u, team->leaderControls().K,
                   team->leaderDistance());
    check(*team, k);
    motion.observe(k + 1, formations::testing::posesOf(*team));
  }
  if (strictLimits && team->limitViolations() > 0)
    fail("follower controls left their limits", std::to_string(team->limitViolations()) + " limit_violation events");
  if (strictLimits && !motion.ok()) fail("a vehicle's poses left its limits", motion.report());
  if (verbose()) std::fprintf(stderr, "motion: %s\n", motion.summary().c_str());
  return 0;
}
