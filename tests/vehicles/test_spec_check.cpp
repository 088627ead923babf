// checkSpec: the checks of Team's constructor without building a team. Each broken spec breaks
// one field, named here by hand (the truth), and both checkSpec and Team must name it; a valid
// spec passes checkSpec without starting a thread, where building the team starts them.
#include <formations/spec_check.h>

#include <filesystem>
#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <string>
#include <vector>

#include "team_fixture.h"

namespace formations {
namespace {

TeamSpec validSpec() {
  return testing::basicSpec(std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1.0, 60.0, 0.0}}));
}

// Threads of this process, from /proc/self/task (Linux); -1 where there is none.
int processThreads() {
  std::error_code ec;
  int n = 0;
  for (std::filesystem::directory_iterator it("/proc/self/task", ec), end; !ec && it != end; it.increment(ec)) ++n;
  return ec ? -1 : n;
}

std::string pathOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.path();
  }
  return "(accepted)";
}

TEST(SpecCheck, NamesTheBrokenFieldAsTeamDoes) {
  struct Case {
    const char* field;
    std::function<void(TeamSpec&)> breakIt;
  };
  const std::vector<Case> cases = {
      {"vehicle_types", [](TeamSpec& s) { s.vehicleTypes.clear(); }},
      {"vehicle_types.aircraft.u_max", [](TeamSpec& s) { s.vehicleTypes[0].limits.u_max = 20.0; }},
      {"leader.type", [](TeamSpec& s) { s.leaderType = "glider"; }},
      {"leader.controller", [](TeamSpec& s) { s.controller = nullptr; }},
      {"pieces_per_step", [](TeamSpec& s) { s.piecesPerStep = 0; }},
      {"plan_budget", [](TeamSpec& s) { s.planBudget = 0; }},
      {"plan_budget", [](TeamSpec& s) { s.planBudget = kMaxPlanBudget + 1; }},
      {"threads", [](TeamSpec& s) { s.threads = 300; }},
      {"formations.vee", [](TeamSpec& s) { s.formations[0].slots.pop_back(); }},
      {"formations.vee[1][0]", [](TeamSpec& s) { s.formations[0].slots[1].p = 5.0; }},
      {"formations.vee[1]", [](TeamSpec& s) { s.formations[0].slots[1] = s.formations[0].slots[0]; }},
      {"followers[2].type", [](TeamSpec& s) { s.followers[2].type = "glider"; }},
      {"schedule[0].formation", [](TeamSpec& s) { s.schedule[0].formation = "wedge"; }},
      {"schedule[1].over", [](TeamSpec& s) { s.schedule.push_back({100.0, "vee", 0.0, PProfile::kCubic}); }},
  };
  for (const Case& c : cases) {
    TeamSpec spec = validSpec();
    c.breakIt(spec);
    EXPECT_EQ(pathOf([&] { checkSpec(spec); }), c.field);
    EXPECT_EQ(pathOf([&] { const Team team(spec); }), c.field);
  }
  const TeamSpec spec = validSpec();
  EXPECT_EQ(pathOf([&] { checkSpec(spec); }), "(accepted)");
}

TEST(SpecCheck, StartsNoThreads) {
  TeamSpec spec = validSpec();
  spec.threads = 4;
  spec.parallelMinFollowers = 1;
  const int before = processThreads();
  if (before <= 0) GTEST_SKIP() << "no /proc/self/task to count threads in";
  checkSpec(spec);
  EXPECT_EQ(processThreads(), before);
  // The same spec as a team runs on a pool of 4 threads (3 workers): the count sees them.
  const Team team(spec);
  ASSERT_EQ(team.threads(), 4);
  EXPECT_EQ(processThreads(), before + 3);
}

// Slots whose footprints overlap on a straight path: the check names the pair a walk over every
// pair meets first (bodies by p from the front, then by slot; the later slot of the pair is the
// field), found here by brute force over all n² pairs. Rows of many slots at one p, jittered,
// two sizes, and a few slots dropped onto others.
TEST(SpecCheck, OverlappingSlotsNameThePairABruteForceFindsFirst) {
  std::mt19937_64 rng(5);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  VehicleType car = testing::aircraftType(), van = car;
  car.name = "car";
  car.length = 4.0;
  car.width = 2.0;
  van.name = "van";
  van.length = 6.5;
  van.width = 2.6;
  int rejected = 0, accepted = 0;
  for (int scene = 0; scene < 40; ++scene) {
    TeamSpec spec = validSpec();
    spec.vehicleTypes = {car, van};
    spec.leaderType = scene % 3 == 0 ? "van" : "car";
    spec.leaderBody = scene % 5 != 0;
    const int cols = 30, n = 300;
    Formation f{"rows", {}};
    spec.followers.clear();
    const int dropped = scene % 4;  // slots put (partly) over another one
    for (int i = 0; i < n; ++i) {
      const int r = i / cols, c = i % cols;
      const bool jitter = scene % 2 == 1;
      f.slots.push_back({-9.0 * (r + 1) + (jitter ? uni(-1.0, 1.0) : 0.0),
                         4.0 * (c - 0.5 * (cols - 1)) + (jitter ? uni(-0.6, 0.6) : 0.0)});
      spec.followers.push_back({uni(0.0, 1.0) < 0.2 ? "van" : "car", std::nullopt});
    }
    for (int k = 0; k < dropped; ++k) {
      const Slot& on = f.slots[static_cast<std::size_t>(uni(0.0, n - 1))];
      f.slots[static_cast<std::size_t>(uni(0.0, n - 1))] = {std::min(0.0, on.p + uni(-3.0, 3.0)), on.q + uni(-1.5, 1.5)};
    }
    spec.formations = {f};
    spec.schedule = {{0.0, "rows", 0.0, PProfile::kCubic}};

    struct Body {
      double p, q, length, width;
      int slot;
    };
    std::vector<Body> bodies;
    const VehicleType& lt = spec.leaderType == "van" ? van : car;
    if (spec.leaderBody) bodies.push_back({0.0, 0.0, lt.length, lt.width, -1});
    for (int i = 0; i < n; ++i) {
      const VehicleType& t = spec.followers[i].type == "van" ? van : car;
      bodies.push_back({f.slots[i].p, f.slots[i].q, t.length, t.width, i});
    }
    std::stable_sort(bodies.begin(), bodies.end(), [](const Body& x, const Body& y) { return x.p > y.p || (x.p == y.p && x.slot < y.slot); });
    auto name = [](const Body& b) { return b.slot < 0 ? std::string("the leader (slot [0, 0])") : "formations.rows[" + std::to_string(b.slot) + "]"; };
    std::string field, other;
    for (std::size_t x = 0; x < bodies.size() && field.empty(); ++x)
      for (std::size_t y = x + 1; y < bodies.size() && field.empty(); ++y) {
        const Body &a = bodies[x], &b = bodies[y];
        if (std::abs(a.p - b.p) < 0.5 * (a.length + b.length) && std::abs(a.q - b.q) < 0.5 * (a.width + b.width)) {
          field = name(a.slot < b.slot ? b : a);
          other = name(a.slot < b.slot ? a : b);
        }
      }

    std::string gotField = "(accepted)", message;
    try {
      checkSpec(spec);
    } catch (const ConfigError& e) {
      gotField = e.path();
      message = e.what();
    }
    if (field.empty()) {
      EXPECT_EQ(message.find(" overlap: "), std::string::npos) << "scene " << scene << ": " << message;
      ++accepted;
      continue;
    }
    ++rejected;
    EXPECT_EQ(gotField, field) << "scene " << scene << ": " << message;
    EXPECT_NE(message.find("the footprints of its vehicle and of " + other + " overlap: "), std::string::npos)
        << "scene " << scene << ": " << message << " (expected " << other << ")";
  }
  EXPECT_GT(rejected, 10);
  EXPECT_GT(accepted, 5);
}

}  // namespace
}  // namespace formations
