// summary.json's formation_time and acquired_at against the telemetry, read independently: the
// t of the last row in which a follower's mode is not static. Through the real formation_demo.
#include "check_process.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <string>

namespace {

using namespace formations::testing;
using Json = nlohmann::json;

// The consumer's acquisition scene with a switch to a line after it and a disturbance after
// that (in runs longer than 22 s): the formation time is the end of the re-acquisition, not of
// the first acquisition.
std::string acquireSwitchDisturb(double duration) {
  Json j = Json::parse(readFile(scene("vee_acquire.json")));
  j["name"] = "acquire-switch-disturb";
  j["duration"] = duration;
  j["leader"]["controller"]["segments"] = Json::parse("[[12, 8, 0], [10, 8, 0.02], [8, 8, 0]]");
  j["formations"]["line"] = Json::parse("[[-10, 0], [-20, 0], [-30, 0], [-40, 0]]");
  j["schedule"].push_back({{"at", 110}, {"formation", "line"}, {"over", 40}});
  if (duration > 22.0) j["disturbances"] = Json::parse(R"([{"t": 22, "follower": 2, "offset": [3, -2, 0.2]}])");
  return j.dump(2);
}

struct DemoRun {
  DemoResult result;
  Json summary;
  std::vector<Row> rows;
};

DemoRun runDemoOn(const TempDir& dir, const std::string& text, const std::vector<std::string>& extra = {}) {
  writeFile(dir.path() / "scene.json", text);
  std::vector<std::string> args{"scene.json", "--out", "run", "--no-render"};
  args.insert(args.end(), extra.begin(), extra.end());
  DemoRun r;
  r.result = runDemo(args, dir.path());
  r.summary = Json::parse(readFile(dir.path() / "run" / "summary.json"));
  r.rows = readTelemetry(dir.path() / "run" / "telemetry.csv");
  return r;
}

// The demo's line "formation_demo: in formation at t = X s", X as printed.
std::string printedFormationTime(const std::string& err) {
  const std::string key = "formation_demo: in formation at t = ";
  const std::size_t at = err.find(key);
  if (at == std::string::npos) return "";
  const std::size_t end = err.find(" s\n", at);
  return err.substr(at + key.size(), end - at - key.size());
}

TEST(FormationTime, SummaryAgreesWithTheTelemetry) {
  TempDir dir;
  const DemoRun r = runDemoOn(dir, acquireSwitchDisturb(30.0));
  ASSERT_EQ(r.result.exitCode, 0) << r.result.err;
  const auto by = followerRows(r.rows);
  ASSERT_EQ(by.size(), 4u);
  double latest = r.rows.front().t;
  for (const auto& [id, rows] : by) {
    const std::optional<double> expected = lastNotStatic(rows);
    ASSERT_TRUE(expected) << id << " is not static at the end";
    const std::size_t i = std::stoul(id.substr(1));
    const Json& f = r.summary["followers"][i];
    ASSERT_EQ(f["id"], id);
    ASSERT_TRUE(f["acquired_at"].is_number()) << id;
    EXPECT_EQ(f["acquired_at"].get<double>(), *expected) << id;
    latest = std::max(latest, *expected);
  }
  ASSERT_TRUE(r.summary["formation_time"].is_number());
  EXPECT_EQ(r.summary["formation_time"].get<double>(), latest);
  // The disturbed follower re-acquired after t = 22 s, so it is the last one.
  EXPECT_GT(latest, 22.0);
  EXPECT_EQ(r.summary["followers"][2]["acquired_at"].get<double>(), latest);
  // Every row after it is static, the one at it is not (it is the last step out of formation).
  for (const Row& row : r.rows) {
    if (row.role != "follower") continue;
    if (row.t > latest) {
      EXPECT_EQ(row.mode, "static") << row.id << " at " << row.t;
    }
  }
  EXPECT_EQ(printedFormationTime(r.result.err), g6(latest)) << r.result.err;
}

TEST(FormationTime, NullWhileSomeFollowerIsStillAcquiring) {
  TempDir dir;
  const DemoRun r = runDemoOn(dir, acquireSwitchDisturb(9.5));
  ASSERT_EQ(r.result.exitCode, 0) << r.result.err;
  EXPECT_TRUE(r.summary["formation_time"].is_null());
  std::string busy;
  for (const auto& [id, rows] : followerRows(r.rows)) {
    const std::size_t i = std::stoul(id.substr(1));
    const Json& acquired = r.summary["followers"][i]["acquired_at"];
    if (const std::optional<double> expected = lastNotStatic(rows)) {
      ASSERT_TRUE(acquired.is_number()) << id;
      EXPECT_EQ(acquired.get<double>(), *expected) << id;
    } else {
      EXPECT_TRUE(acquired.is_null()) << id;
      busy += (busy.empty() ? "" : ", ") + id;
    }
  }
  ASSERT_FALSE(busy.empty()) << "every follower was in its slot at 9.5 s: the scene no longer tests this";
  EXPECT_NE(r.result.err.find("formation_demo: not in formation at the end of the run: " + busy + " not static\n"),
            std::string::npos)
      << r.result.err;
}

TEST(FormationTime, StartOfTheRunWhenEveryFollowerStartsInItsSlot) {
  TempDir dir;
  const DemoRun r = runDemoOn(dir, readFile(scene("straight_line.json")));
  ASSERT_EQ(r.result.exitCode, 0) << r.result.err;
  for (const Row& row : r.rows)
    if (row.role == "follower") {
      ASSERT_EQ(row.mode, "static");
    }
  EXPECT_EQ(r.summary["formation_time"].get<double>(), 0.0);
  for (const Json& f : r.summary["followers"]) EXPECT_EQ(f["acquired_at"].get<double>(), 0.0);
  EXPECT_EQ(printedFormationTime(r.result.err), "0");
}

TEST(FormationTime, EveryStepCountsWhateverTheTelemetryKeeps) {
  TempDir full, sparse;
  const DemoRun a = runDemoOn(full, acquireSwitchDisturb(30.0));
  const DemoRun b = runDemoOn(sparse, acquireSwitchDisturb(30.0), {"--telemetry-every", "7", "--telemetry-vehicles", "f0"});
  ASSERT_EQ(a.result.exitCode, 0);
  ASSERT_EQ(b.result.exitCode, 0) << b.result.err;
  ASSERT_LT(b.rows.size(), a.rows.size() / 20);
  EXPECT_EQ(b.summary["formation_time"], a.summary["formation_time"]);
  for (std::size_t i = 0; i < 4; ++i) EXPECT_EQ(b.summary["followers"][i]["acquired_at"], a.summary["followers"][i]["acquired_at"]);
}

TEST(FormationTime, ErrorPlotsMarkIt) {
  TempDir dir;
  const DemoRun r = runDemoOn(dir, acquireSwitchDisturb(30.0), {"--plots"});
  ASSERT_EQ(r.result.exitCode, 0) << r.result.err;
  if (r.result.err.find("plots skipped") != std::string::npos) GTEST_SKIP() << "gnuplot is not installed";
  const std::string gp = readFile(dir.path() / "run" / "plots" / "plots.gp");
  char t[40];
  std::snprintf(t, sizeof t, "%.17g", r.summary["formation_time"].get<double>());
  const std::string arrow = std::string("set arrow 1 from ") + t + ", graph 0 to " + t + ", graph 1 nohead";
  const std::size_t at = gp.find(arrow), errPos = gp.find("err_pos.png"), paths = gp.find("paths.png");
  ASSERT_NE(at, std::string::npos) << gp;
  EXPECT_NE(gp.find(std::string("set label 1 'in formation' at ") + t), std::string::npos) << gp;
  // On both error plots, not on the path plot.
  EXPECT_LT(at, errPos);
  const std::size_t unset = gp.find("unset arrow 1");
  ASSERT_NE(unset, std::string::npos);
  EXPECT_LT(unset, paths);
  EXPECT_GT(unset, gp.find("err_theta.png"));
  EXPECT_TRUE(fs::exists(dir.path() / "run" / "plots" / "err_pos.png"));
}

}  // namespace
