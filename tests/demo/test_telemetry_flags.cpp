// formation_demo's --telemetry-every and --telemetry-vehicles, through the real binary: thinned
// and selected telemetry is exactly the matching lines of the full telemetry, the defaults are
// unchanged, and bad values exit with 2 naming the flag.
#include "demo_process.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <set>
#include <string>
#include <thread>
#include <vector>

namespace {

using namespace formations::testing;
using Json = nlohmann::json;

// Three static followers behind a turning leader; `duration` s at 60 Hz.
std::string scenario(double duration = 10.0) {
  Json j = Json::parse(R"({
    "name": "telemetry",
    "dt": 0.016666666666666666,
    "duration": 10,
    "vehicle_types": {"car": {"u_min": 2, "u_max": 20, "K_max": 0.2, "length": 4, "width": 2, "radius": 2.3}},
    "leader": {"type": "car", "pose": [10, -5, 0.3],
               "controller": {"kind": "script", "segments": [[0.5, 10, 0], [0.5, 10, 0.03], [0.5, 11, -0.04],
                              [0.5, 9, 0.02], [0.5, 10, 0], [0.5, 10, -0.03], [0.5, 12, 0.045], [0.5, 10, -0.01]]}},
    "formations": {"vee": [[-8, 6], [-8, -6], [-16, 12]]},
    "followers": [{"type": "car"}, {"type": "car"}, {"type": "car"}],
    "schedule": [{"at": 0, "formation": "vee"}]
  })");
  j["duration"] = duration;
  return j.dump(2);
}

constexpr long long kSteps = 600;  // of scenario(10)

std::vector<std::string> splitLines(const std::string& text) {
  std::vector<std::string> lines;
  std::size_t start = 0;
  while (start < text.size()) {
    const std::size_t end = text.find('\n', start);
    lines.push_back(text.substr(start, end == std::string::npos ? std::string::npos : end - start));
    if (end == std::string::npos) break;
    start = end + 1;
  }
  return lines;
}

// The step (first field) and id (third field) of a telemetry line.
std::pair<long long, std::string> stepAndId(const std::string& line) {
  const std::size_t c1 = line.find(','), c2 = line.find(',', c1 + 1), c3 = line.find(',', c2 + 1);
  return {std::stoll(line.substr(0, c1)), line.substr(c2 + 1, c3 - c2 - 1)};
}

// Runs the demo headless on scenario() in `dir` with `flags`, output to `dir/name`.
DemoResult run(const TempDir& dir, const std::string& name, std::vector<std::string> flags) {
  if (!fs::exists(dir.path() / "scenario.json")) writeFile(dir.path() / "scenario.json", scenario());
  std::vector<std::string> args{"scenario.json", "--no-render", "--out", name};
  args.insert(args.end(), flags.begin(), flags.end());
  return runDemo(args, dir.path());
}

// The lines of the full run that `keep` selects, header first.
template <class Keep>
std::string filtered(const std::string& full, Keep keep) {
  const std::vector<std::string> lines = splitLines(full);
  std::string out = lines.front() + "\n";
  for (std::size_t k = 1; k < lines.size(); ++k) {
    const auto [step, id] = stepAndId(lines[k]);
    if (keep(step, id)) out += lines[k] + "\n";
  }
  return out;
}

TEST(TelemetryFlags, ExplicitDefaultsAndEveryIdListedGiveTheDefaultFileByteForByte) {
  TempDir dir;
  const DemoResult base = run(dir, "base", {});
  ASSERT_EQ(base.exitCode, 0) << base.err;
  const std::string full = readFile(dir.path() / "base" / "telemetry.csv");
  EXPECT_EQ(splitLines(full).size(), 1 + (kSteps + 1) * 4);

  const DemoResult explicitAll = run(dir, "all", {"--telemetry-every", "1", "--telemetry-vehicles", "all"});
  ASSERT_EQ(explicitAll.exitCode, 0) << explicitAll.err;
  EXPECT_TRUE(readFile(dir.path() / "all" / "telemetry.csv") == full);

  // Every id listed (out of order) goes through the selecting writer: same bytes as the library's.
  const DemoResult listed = run(dir, "listed", {"--telemetry-vehicles=f2,leader,f0,f1"});
  ASSERT_EQ(listed.exitCode, 0) << listed.err;
  EXPECT_TRUE(readFile(dir.path() / "listed" / "telemetry.csv") == full);
}

TEST(TelemetryFlags, EveryNKeepsStep0TheMultiplesOfNAndTheLastStep) {
  TempDir dir;
  ASSERT_EQ(run(dir, "base", {}).exitCode, 0);
  const std::string full = readFile(dir.path() / "base" / "telemetry.csv");
  const DemoResult r = run(dir, "every7", {"--telemetry-every", "7"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const std::string thinned = readFile(dir.path() / "every7" / "telemetry.csv");
  EXPECT_TRUE(thinned == filtered(full, [](long long step, const std::string&) { return step % 7 == 0 || step == kSteps; }));
  // 0, 7, ..., 595 and 600, four vehicles each; the demo reports what it wrote.
  const std::size_t rows = (595 / 7 + 1 + 1) * 4;
  EXPECT_EQ(splitLines(thinned).size(), 1 + rows);
  EXPECT_NE(r.out.find("(" + std::to_string(rows) + " rows)"), std::string::npos) << r.out;
}

TEST(TelemetryFlags, EveryLongerThanTheRunKeepsFirstAndLastStep) {
  TempDir dir;
  const DemoResult r = run(dir, "run", {"--telemetry-every", "1000000000000"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const auto rows = readTelemetry(dir.path() / "run" / "telemetry.csv");
  ASSERT_EQ(rows.size(), 8u);
  EXPECT_EQ(rows.front().step, 0);
  EXPECT_EQ(rows.back().step, kSteps);
}

TEST(TelemetryFlags, VehicleSelectionKeepsTheTeamOrder) {
  TempDir dir;
  ASSERT_EQ(run(dir, "base", {}).exitCode, 0);
  const std::string full = readFile(dir.path() / "base" / "telemetry.csv");
  const DemoResult r = run(dir, "sel", {"--telemetry-vehicles", "f2,leader"});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(readFile(dir.path() / "sel" / "telemetry.csv") ==
              filtered(full, [](long long, const std::string& id) { return id == "leader" || id == "f2"; }));

  const DemoResult one = run(dir, "one", {"--telemetry-vehicles", "f1", "--telemetry-every", "250"});
  ASSERT_EQ(one.exitCode, 0) << one.err;
  const auto rows = readTelemetry(dir.path() / "one" / "telemetry.csv");
  ASSERT_EQ(rows.size(), 4u);
  const long long steps[] = {0, 250, 500, kSteps};
  for (std::size_t k = 0; k < rows.size(); ++k) {
    EXPECT_EQ(rows[k].id, "f1");
    EXPECT_EQ(rows[k].step, steps[k]);
  }
}

TEST(TelemetryFlags, SummaryDoesNotDependOnTheTelemetryFlags) {
  TempDir dir;
  ASSERT_EQ(run(dir, "base", {}).exitCode, 0);
  ASSERT_EQ(run(dir, "thin", {"--telemetry-every", "100", "--telemetry-vehicles", "leader"}).exitCode, 0);
  Json a = Json::parse(readFile(dir.path() / "base" / "summary.json"));
  Json b = Json::parse(readFile(dir.path() / "thin" / "summary.json"));
  a.erase("wall_time");
  b.erase("wall_time");
  EXPECT_EQ(a, b);
}

struct BadFlag {
  const char* name;
  std::vector<std::string> args;
  const char* flag;  // named in the message
  const char* detail;  // also in the message
};

class TelemetryBadFlag : public ::testing::TestWithParam<BadFlag> {};

TEST_P(TelemetryBadFlag, ExitsWith2NamingTheFlag) {
  TempDir dir;
  const DemoResult r = run(dir, "run", GetParam().args);
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find(GetParam().flag), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(GetParam().detail), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "telemetry.csv"));
}

INSTANTIATE_TEST_SUITE_P(
    Values, TelemetryBadFlag,
    ::testing::Values(
        BadFlag{"EveryZero", {"--telemetry-every", "0"}, "--telemetry-every", "'0'"},
        BadFlag{"EveryNegative", {"--telemetry-every=-3"}, "--telemetry-every", "'-3'"},
        BadFlag{"EveryNotANumber", {"--telemetry-every", "ten"}, "--telemetry-every", "whole number"},
        BadFlag{"EveryFraction", {"--telemetry-every", "1.5"}, "--telemetry-every", "'1.5'"},
        BadFlag{"EveryHuge", {"--telemetry-every", "99999999999999999999"}, "--telemetry-every", "1000000000000"},
        BadFlag{"EveryEmpty", {"--telemetry-every="}, "--telemetry-every", "non-empty"},
        BadFlag{"EveryMissing", {"--telemetry-every"}, "--telemetry-every", "needs a value"},
        BadFlag{"VehiclesUnknownId", {"--telemetry-vehicles", "leader,g1"}, "--telemetry-vehicles", "'g1'"},
        BadFlag{"VehiclesLeadingZero", {"--telemetry-vehicles", "f01"}, "--telemetry-vehicles", "'f01'"},
        BadFlag{"VehiclesBareF", {"--telemetry-vehicles", "f"}, "--telemetry-vehicles", "'f'"},
        BadFlag{"VehiclesCase", {"--telemetry-vehicles", "Leader"}, "--telemetry-vehicles", "'Leader'"},
        BadFlag{"VehiclesEmptyEntry", {"--telemetry-vehicles", "leader,,f1"}, "--telemetry-vehicles", "empty entry"},
        BadFlag{"VehiclesTrailingComma", {"--telemetry-vehicles", "f1,"}, "--telemetry-vehicles", "empty entry"},
        BadFlag{"VehiclesTwice", {"--telemetry-vehicles", "f1,f1"}, "--telemetry-vehicles", "twice"},
        BadFlag{"VehiclesAllAndMore", {"--telemetry-vehicles", "all,f1"}, "--telemetry-vehicles", "'all'"},
        BadFlag{"VehiclesNotInScenario", {"--telemetry-vehicles", "leader,f3"}, "--telemetry-vehicles", "f0..f2"}),
    [](const ::testing::TestParamInfo<BadFlag>& info) { return std::string(info.param.name); });

TEST(TelemetryFlags, HelpListsBoth) {
  TempDir dir;
  const DemoResult r = runDemo({"--help"}, dir.path());
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_NE(r.out.find("--telemetry-every N"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--telemetry-vehicles LIST"), std::string::npos) << r.out;
}

// An interrupted thinned run still ends its telemetry with the step it stopped at, the step
// summary.json reports.
TEST(TelemetryFlags, InterruptedRunWritesItsLastStep) {
  TempDir dir;
  writeFile(dir.path() / "long.json", scenario(3.6e6));  // 2.16e8 steps: far longer than the test waits, on any machine
  DemoProcess p({"long.json", "--no-render", "--out", "run", "--telemetry-every", "1000000"}, dir.path(), dir.path());
  // Stepping once the progress line shows (after a second of wall time).
  const fs::path err = dir.path() / "demo.stderr";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (readFile(err).find(" steps/s") == std::string::npos && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  p.sendSignal(SIGINT);
  const DemoResult r = p.wait();
  ASSERT_EQ(r.exitCode, 130) << r.err;
  const auto rows = readTelemetry(dir.path() / "run" / "telemetry.csv");
  const Json s = Json::parse(readFile(dir.path() / "run" / "summary.json"));
  const long long last = s["steps"].get<long long>();
  // Step 0, every millionth step a fast machine reached, and the last step; four vehicles each.
  ASSERT_EQ(rows.size(), 4u * static_cast<std::size_t>(last / 1000000 + 1 + (last % 1000000 != 0)));
  EXPECT_EQ(rows.front().step, 0);
  EXPECT_EQ(rows.back().step, last);
  EXPECT_GT(rows.back().step, 0);
}

}  // namespace
