// checkSpec: the checks of Team's constructor without building a team. Each broken spec breaks
// one field, named here by hand (the truth), and both checkSpec and Team must name it; a valid
// spec passes checkSpec without starting a thread, where building the team starts them.
#include <formations/spec_check.h>

#include <filesystem>
#include <functional>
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

}  // namespace
}  // namespace formations
