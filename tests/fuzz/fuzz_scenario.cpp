// libFuzzer target: the scenario loader on arbitrary text.
// Contract (plugin/include/formations/scenario/scenario.h): parseScenario either returns a
// scenario that builds a Team, or throws formations::scenario::ScenarioError. Anything else
// (another exception, a crash, a sanitizer report, a Team that does not build, a non-finite
// pose in the first steps) aborts, which libFuzzer records as a crash.
#include <formations/scenario/scenario.h>
#include <formations/team.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <memory>
#include <string>

namespace {

constexpr std::int64_t kMaxSteps = 64;        // steps taken on a scenario that loads
constexpr std::size_t kMaxSteppedFollowers = 64;  // larger teams are only loaded, to keep runs fast

[[noreturn]] void fail(const char* what, const std::string& detail) {
  std::fprintf(stderr, "fuzz_scenario: %s: %s\n", what, detail.c_str());
  std::abort();
}

bool finite(const formations::geometry::Pose2& p) {
  return std::isfinite(p.x) && std::isfinite(p.y) && std::isfinite(p.theta);
}

void stepScenario(const formations::scenario::Scenario& sc) {
  if (sc.team.followers.size() > kMaxSteppedFollowers) return;
  formations::TeamSpec spec = sc.freshTeamSpec();
  std::unique_ptr<formations::Team> team;
  try {
    team = std::make_unique<formations::Team>(std::move(spec));
  } catch (const formations::ConfigError& e) {
    fail("a scenario that parseScenario returned does not build a Team", e.what());
  }
  const std::int64_t steps = std::min<std::int64_t>(sc.steps(), kMaxSteps);
  for (std::int64_t k = 0; k < steps; ++k) {
    team->step(sc.dt);
    if (!finite(team->leaderPose())) fail("non-finite leader pose", "step " + std::to_string(k));
    for (std::size_t i = 0; i < team->followers().size(); ++i)
      if (!finite(team->followers()[i].pose))
        fail("non-finite follower pose", "follower " + std::to_string(i) + ", step " + std::to_string(k));
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    const formations::scenario::Scenario sc = formations::scenario::parseScenario(text, "fuzz.json");
    stepScenario(sc);
  } catch (const formations::scenario::ScenarioError& e) {
    // The one allowed outcome besides success; its message must name file and path.
    if (e.file() != "fuzz.json" || e.jsonPath().empty()) fail("ScenarioError without file or JSON path", e.what());
  } catch (const std::exception& e) {
    fail("parseScenario threw something other than ScenarioError", e.what());
  } catch (...) {
    fail("parseScenario threw a non-std exception", "(unknown)");
  }
  return 0;
}
