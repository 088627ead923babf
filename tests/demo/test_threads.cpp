// formation_demo --threads through the real binary: shipped multi-follower scenarios (with an
// acquisition and disturbances, with switches) give byte-identical telemetry and events and the same
// summary (but for the wall time) with 1, 2 and 3 threads, and bad values exit with 2 naming
// the flag or the scenario field.
#include "demo_process.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <string>
#include <vector>

namespace {

using namespace formations::testing;
using Json = nlohmann::json;

// A shipped scenario, made to use the threads even with its few followers.
std::string parallelCopy(const std::string& name) {
  Json j = Json::parse(readFile(fs::path(FORMATIONS_ASSETS_DIR) / "scenarios" / name));
  j["parallel_min_followers"] = 1;
  return j.dump(2);
}

Json summaryWithoutWallTime(const fs::path& file) {
  Json j = Json::parse(readFile(file));
  EXPECT_TRUE(j.contains("wall_time"));
  j.erase("wall_time");
  return j;
}

class DemoThreads : public ::testing::TestWithParam<const char*> {};

TEST_P(DemoThreads, TelemetryEventsAndSummaryAreTheSameForEveryThreadCount) {
  TempDir dir;
  writeFile(dir.path() / "scenario.json", parallelCopy(GetParam()));
  std::string telemetry, events;
  Json summary;
  for (const char* threads : {"1", "2", "3"}) {
    SCOPED_TRACE(std::string("--threads ") + threads);
    const std::string out = std::string("t") + threads;
    const DemoResult r = runDemo({"scenario.json", "--no-render", "--out", out, "--threads", threads}, dir.path());
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const std::string csv = readFile(dir.path() / out / "telemetry.csv");
    const std::string ev = readFile(dir.path() / out / "events.csv");
    const Json s = summaryWithoutWallTime(dir.path() / out / "summary.json");
    if (telemetry.empty()) {
      telemetry = csv;
      events = ev;
      summary = s;
      EXPECT_GT(csv.size(), 100000u);
      EXPECT_GT(std::count(ev.begin(), ev.end(), '\n'), 2) << "events beyond the header";
      continue;
    }
    EXPECT_TRUE(csv == telemetry) << "telemetry.csv differs";
    EXPECT_TRUE(ev == events) << "events.csv differs";
    EXPECT_EQ(s, summary);
  }
}

INSTANTIATE_TEST_SUITE_P(Shipped, DemoThreads, ::testing::Values("paper_fig1_acquire.json", "paper_fig5.json"),
                         [](const ::testing::TestParamInfo<const char*>& i) {
                           std::string n = i.param;
                           n = n.substr(0, n.find('.'));
                           n.erase(std::remove(n.begin(), n.end(), '_'), n.end());
                           return n;
                         });

TEST(DemoThreads, BadValuesExitWith2NamingTheFlag) {
  TempDir dir;
  writeFile(dir.path() / "scenario.json", parallelCopy("paper_fig5.json"));
  for (const char* bad : {"-1", "x", "257", "2.5", "1e3"}) {
    SCOPED_TRACE(bad);
    const DemoResult r = runDemo({"scenario.json", "--no-render", "--out", "o", "--threads", bad}, dir.path());
    EXPECT_EQ(r.exitCode, 2);
    EXPECT_NE(r.err.find("--threads"), std::string::npos) << r.err;
  }
}

TEST(DemoThreads, BadScenarioFieldExitsWith2NamingIt) {
  TempDir dir;
  Json j = Json::parse(parallelCopy("paper_fig5.json"));
  j["threads"] = 300;
  writeFile(dir.path() / "scenario.json", j.dump());
  DemoResult r = runDemo({"scenario.json", "--no-render", "--out", "o"}, dir.path());
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("threads: must be an integer in [0, 256]"), std::string::npos) << r.err;
  j["threads"] = 2;
  j["parallel_min_followers"] = 0;
  writeFile(dir.path() / "scenario.json", j.dump());
  r = runDemo({"scenario.json", "--no-render", "--out", "o"}, dir.path());
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("parallel_min_followers"), std::string::npos) << r.err;
  // A valid field is taken, and --threads overrides it.
  j["parallel_min_followers"] = 1;
  j["duration"] = 2;
  writeFile(dir.path() / "scenario.json", j.dump());
  r = runDemo({"scenario.json", "--no-render", "--out", "o", "--threads", "1"}, dir.path());
  EXPECT_EQ(r.exitCode, 0) << r.err;
}

}  // namespace
