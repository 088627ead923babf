// formation_demo --residency through the real binary: a shipped acquisition scenario and a scene
// with a vehicle contact give byte-identical telemetry, the same summary (but for the wall time)
// and the same exit code with all and near, and bad values exit with 2 naming the flag.
#include "demo_process.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <string>

namespace {

using namespace formations::testing;
using Json = nlohmann::json;

Json summaryWithoutWallTime(const fs::path& file) {
  Json j = Json::parse(readFile(file));
  EXPECT_TRUE(j.contains("wall_time"));
  j.erase("wall_time");
  return j;
}

// Runs `scenario` with --residency all and near; both must exit with `exitCode`.
void expectSameOutput(const std::string& scenario, int exitCode) {
  TempDir dir;
  writeFile(dir.path() / "scenario.json", scenario);
  std::string telemetry;
  Json summary;
  for (const char* residency : {"all", "near"}) {
    SCOPED_TRACE(std::string("--residency ") + residency);
    const std::string out = std::string("r_") + residency;
    const DemoResult r = runDemo({"scenario.json", "--no-render", "--out", out, "--residency", residency}, dir.path());
    ASSERT_EQ(r.exitCode, exitCode) << r.err;
    const std::string csv = readFile(dir.path() / out / "telemetry.csv");
    const Json s = summaryWithoutWallTime(dir.path() / out / "summary.json");
    if (telemetry.empty()) {
      telemetry = csv;
      summary = s;
      EXPECT_GT(csv.size(), 1000u);
      continue;
    }
    EXPECT_TRUE(csv == telemetry) << "telemetry.csv differs";
    EXPECT_EQ(s, summary);
  }
}

TEST(DemoResidency, AShippedAcquisitionGivesTheSameOutputWithAllAndNear) {
  expectSameOutput(readFile(fs::path(FORMATIONS_ASSETS_DIR) / "scenarios" / "paper_fig1_acquire.json"), 0);
}

TEST(DemoResidency, AContactIsFoundWithAllAndNear) {
  // Two cars in overlapping slots (the testing aid allow_overlapping_slots) and one far off.
  Json j = twoCarsScenario(2.0);
  j["formations"]["vee"] = Json::parse("[[-8, 1], [-8, 0], [-40, 30]]");
  j["followers"].push_back({{"type", "car"}});
  j["allow_overlapping_slots"] = true;
  expectSameOutput(j.dump(), 3);
}

TEST(DemoResidency, BadValuesExitWith2NamingTheFlag) {
  TempDir dir;
  writeFile(dir.path() / "scenario.json", twoCarsScenario(0.5).dump());
  for (const char* bad : {"", "All", "nearby", "1"}) {
    SCOPED_TRACE(bad);
    const DemoResult r = runDemo({"scenario.json", "--no-render", "--out", "o", "--residency", bad}, dir.path());
    EXPECT_EQ(r.exitCode, 2);
    EXPECT_NE(r.err.find("--residency"), std::string::npos) << r.err;
    EXPECT_NE(r.err.find("all"), std::string::npos) << r.err;  // says what is valid
  }
}

}  // namespace
