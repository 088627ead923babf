// formation_check end to end: every failure line (vehicle, time, value) against what the
// telemetry says, read independently; the exit codes; the same telemetry bytes as formation_demo.
#include "check_process.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <array>
#include <cmath>
#include <set>
#include <string>

namespace {

using namespace formations::testing;
using Json = nlohmann::json;

constexpr int kPass = 0, kRuntime = 1, kBadInput = 2, kContact = 3, kLimit = 4, kLate = 5, kErrorBound = 6;
constexpr double kDt = 1.0 / 60.0;

ProgramResult check(const TempDir& dir, const fs::path& scenario, std::vector<std::string> args) {
  args.insert(args.begin(), scenario.string());
  args.insert(args.end(), {"--out", "run"});
  return runProgram(FORMATIONS_CHECK_EXE, args, dir.path());
}

std::vector<Row> telemetry(const TempDir& dir) { return readTelemetry(dir.path() / "run" / "telemetry.csv"); }

// The FAIL lines of one check, in order.
std::vector<std::string> failLines(const std::string& out, const std::string& kind) {
  std::vector<std::string> lines;
  const std::string key = "formation_check: FAIL " + kind + ": ";
  for (std::size_t at = out.find(key); at != std::string::npos; at = out.find(key, at + 1))
    lines.push_back(out.substr(at + key.size(), out.find('\n', at) - at - key.size()));
  return lines;
}

// Whether two 4 m × 2 m rectangles at these poses overlap (separating axis test).
bool carsOverlap(const Row& a, const Row& b) {
  const double halfL = 2.0, halfW = 1.0;
  auto axes = [](const Row& r) {
    return std::array<std::array<double, 2>, 2>{{{std::cos(r.theta), std::sin(r.theta)}, {-std::sin(r.theta), std::cos(r.theta)}}};
  };
  const auto A = axes(a), B = axes(b);
  const double dx = b.x - a.x, dy = b.y - a.y;
  for (const auto& axis : {A[0], A[1], B[0], B[1]}) {
    auto radius = [&](const std::array<std::array<double, 2>, 2>& r) {
      return halfL * std::abs(r[0][0] * axis[0] + r[0][1] * axis[1]) + halfW * std::abs(r[1][0] * axis[0] + r[1][1] * axis[1]);
    };
    if (std::abs(dx * axis[0] + dy * axis[1]) >= radius(A) + radius(B)) return false;
  }
  return true;
}

TEST(Check, TelemetryIsTheDemosByteForByte) {
  TempDir dir;
  Json j = Json::parse(readFile(scene("vee_acquire.json")));
  j["disturbances"] = Json::parse(R"([{"t": 15, "follower": 1, "offset": [2, 1, -0.1]}])");
  writeFile(dir.path() / "scene.json", j.dump());
  const ProgramResult c = check(dir, dir.path() / "scene.json", {});
  ASSERT_EQ(c.exitCode, kPass) << c.out << c.err;
  const DemoResult d = runDemo({"scene.json", "--out", "demo", "--no-render"}, dir.path());
  ASSERT_EQ(d.exitCode, 0) << d.err;
  const std::string mine = readFile(dir.path() / "run" / "telemetry.csv");
  ASSERT_GT(mine.size(), 100000u);
  EXPECT_TRUE(mine == readFile(dir.path() / "demo" / "telemetry.csv"));
  const Json a = Json::parse(readFile(dir.path() / "run" / "summary.json"));
  const Json b = Json::parse(readFile(dir.path() / "demo" / "summary.json"));
  EXPECT_EQ(a["formation_time"], b["formation_time"]);
  EXPECT_EQ(a["max_err_pos_static"], b["max_err_pos_static"]);
  EXPECT_EQ(a["events"], b["events"]);
}

TEST(Check, PassesWhatHoldsAndNamesEachLateFollower) {
  TempDir dir;
  const fs::path s = scene("vee_acquire.json");
  ProgramResult r = check(dir, s, {"--no-contacts", "--formation-by", "14", "--max-static-error", "5e-3"});
  ASSERT_EQ(r.exitCode, kPass) << r.out << r.err;
  EXPECT_NE(r.out.find("formation_check: PASS vee-acquire (limits, no contacts, in formation by 14 s, static error <= 0.005 m)"),
            std::string::npos)
      << r.out;

  // From the telemetry: when each follower was last out of static mode.
  std::map<std::string, double> at;
  for (const auto& [id, rows] : followerRows(telemetry(dir))) at[id] = *lastNotStatic(rows);
  double lo = 1e9, hi = 0.0;
  for (const auto& [id, t] : at) lo = std::min(lo, t), hi = std::max(hi, t);
  ASSERT_LT(lo + 0.1, hi) << "the followers arrive together: the scene no longer tests this";
  const double by = 0.5 * (lo + hi);
  r = check(dir, s, {"--formation-by", g6(by)});
  ASSERT_EQ(r.exitCode, kLate) << r.out << r.err;
  std::set<std::string> expected, got;
  for (const auto& [id, t] : at)
    if (t > std::stod(g6(by)))
      expected.insert(id + " at t = " + g6(t) + " s: static in its slot only from t = " + g6(t) + " s, required from t = " + g6(by) + " s");
  for (const std::string& line : failLines(r.out, "formation")) got.insert(line);
  EXPECT_EQ(got, expected) << r.out;
  EXPECT_NE(r.out.find("formation_check: FAIL vee-acquire: exit 5 (formation): formation " + std::to_string(expected.size()) + "\n"),
            std::string::npos)
      << r.out;
  // Exactly at the formation time: passes (from then on every follower stays static).
  EXPECT_EQ(check(dir, s, {"--formation-by", g6(hi + 1e-4)}).exitCode, kPass);
}

TEST(Check, NotInFormationAtTheEndNamesTheModeLeft) {
  TempDir dir;
  Json j = Json::parse(readFile(scene("vee_acquire.json")));
  j["duration"] = 6;
  writeFile(dir.path() / "short.json", j.dump());
  const ProgramResult r = check(dir, dir.path() / "short.json", {"--formation-by", "100"});
  ASSERT_EQ(r.exitCode, kLate) << r.out << r.err;
  std::set<std::string> expected, got;
  for (const auto& [id, rows] : followerRows(telemetry(dir)))
    if (rows.back().mode != "static")
      expected.insert(id + " at t = " + g6(rows.back().t) + " s: not static in its slot at the end of the run (mode " +
                      rows.back().mode + "), required from t = 100 s");
  ASSERT_FALSE(expected.empty());
  for (const std::string& line : failLines(r.out, "formation")) got.insert(line);
  EXPECT_EQ(got, expected) << r.out;
}

TEST(Check, ErrorBoundsNameTheFollowerAndTheTimeOfItsLargestError) {
  TempDir dir;
  const fs::path s = scene("vee_to_line.json");
  ASSERT_EQ(check(dir, s, {}).exitCode, kPass);
  // From the telemetry: each follower's largest err_pos by mode, and the first row with it.
  struct Max {
    double value = -1.0, t = 0.0;
  };
  std::map<std::string, Max> statics, switching;
  for (const Row& row : telemetry(dir)) {
    if (row.role != "follower") continue;
    Max& m = (row.mode == "static" ? statics : switching)[row.id];
    if (row.errPos > m.value) m = {row.errPos, row.t};
  }
  ASSERT_EQ(switching.size(), 4u);
  for (auto* byMode : {&statics, &switching}) {
    const bool isStatic = byMode == &statics;
    double largest = 0.0;
    for (const auto& [id, m] : *byMode) largest = std::max(largest, m.value);
    ASSERT_GT(largest, 0.0);
    const double bound = 0.7 * largest;
    const ProgramResult r = check(dir, s, {isStatic ? "--max-static-error" : "--max-switch-error", g6(bound)});
    ASSERT_EQ(r.exitCode, kErrorBound) << r.out << r.err;
    std::set<std::string> expected, got;
    for (const auto& [id, m] : *byMode)
      if (m.value > std::stod(g6(bound)))
        expected.insert(id + " at t = " + g6(m.t) + " s: err_pos " + g6(m.value) + " m while " +
                        (isStatic ? "static" : "switching") + ", above the bound " + g6(bound) + " m");
    for (const std::string& line : failLines(r.out, isStatic ? "static error" : "switch error")) got.insert(line);
    EXPECT_EQ(got, expected) << r.out;
  }
}

TEST(Check, ContactNamesThePairAndWhenTheBodiesFirstOverlap) {
  TempDir dir;
  const fs::path s = scene("crossing.json");
  // Contacts are reported, and fail only when the user says so.
  ProgramResult r = check(dir, s, {});
  ASSERT_EQ(r.exitCode, kPass) << r.out << r.err;
  EXPECT_NE(r.out.find("contacts: pairs touched 1;"), std::string::npos) << r.out;
  r = check(dir, s, {"--no-contacts"});
  ASSERT_EQ(r.exitCode, kContact) << r.out << r.err;
  const std::vector<std::string> lines = failLines(r.out, "contact");
  ASSERT_EQ(lines.size(), 1u) << r.out;
  ASSERT_EQ(lines[0].rfind("f0 and f1 at t = ", 0), 0u) << lines[0];
  const double reported = std::stod(lines[0].substr(17));

  // The first telemetry step at which the two 4 m × 2 m bodies overlap, by exact geometry.
  std::optional<double> first;
  const auto by = followerRows(telemetry(dir));
  const auto& a = by.at("f0");
  const auto& b = by.at("f1");
  for (std::size_t k = 0; k < a.size() && !first; ++k)
    if (carsOverlap(a[k], b[k])) first = a[k].t;
  ASSERT_TRUE(first);
  EXPECT_NEAR(reported, *first, 2.5 * kDt) << lines[0];
  EXPECT_NE(r.out.find("formation_check: FAIL crossing: exit 3 (contact): contact 1\n"), std::string::npos) << r.out;
}

TEST(Check, ForcedLimitBreachNamesTheFirstStepOutOfTheShrunkLimits) {
  TempDir dir;
  const fs::path s = scene("vee_acquire.json");
  const ProgramResult r = check(dir, s, {"--debug-limits-scale", "0.1"});
  ASSERT_EQ(r.exitCode, kLimit) << r.out << r.err;
  // car: u in [2, 15] m/s, K_max 0.2 1/m; a tenth about the middle: u in [7.85, 9.15], |K| <= 0.02.
  const double uLo = 7.85, uHi = 9.15, kMax = 0.02, slack = 1e-9;
  std::set<std::string> expected, got;
  for (const auto& [id, rows] : followerRows(telemetry(dir))) {
    for (const Row& row : rows) {
      if (row.step == 0) continue;
      const bool low = row.u < uLo * (1 - slack), high = row.u > uHi * (1 + slack), bend = std::abs(row.K) > kMax * (1 + slack);
      if (!low && !high && !bend) continue;
      expected.insert(id + " at t = " + g6(row.t) + " s: " +
                      (low    ? "u = " + g6(row.u) + " m/s, below u_min = " + g6(uLo) + " m/s"
                       : high ? "u = " + g6(row.u) + " m/s, above u_max = " + g6(uHi) + " m/s"
                              : "K = " + g6(row.K) + " 1/m, outside |K| <= K_max = " + g6(kMax) + " 1/m"));
      break;
    }
  }
  ASSERT_EQ(expected.size(), 4u);
  for (std::string line : failLines(r.out, "limit")) got.insert(line.substr(0, line.find(" (limits scaled")));
  EXPECT_EQ(got, expected) << r.out;
  // Without the aid the same scene keeps its limits.
  EXPECT_EQ(check(dir, s, {}).exitCode, kPass);
}

TEST(Check, SeveralFailuresAllPrintedAndTheExitCodeFollowsTheDocumentedOrder) {
  TempDir dir;
  const fs::path s = scene("crossing.json");
  ProgramResult r = check(dir, s, {"--no-contacts", "--formation-by", "0", "--debug-limits-scale", "0.1"});
  EXPECT_EQ(r.exitCode, kLimit) << r.out;
  EXPECT_FALSE(failLines(r.out, "limit").empty());
  EXPECT_EQ(failLines(r.out, "contact").size(), 1u);
  EXPECT_EQ(failLines(r.out, "formation").size(), 2u);
  r = check(dir, s, {"--no-contacts", "--formation-by", "0"});
  EXPECT_EQ(r.exitCode, kContact) << r.out;
  r = check(dir, s, {"--formation-by", "0", "--max-static-error", "1e-12"});
  EXPECT_EQ(r.exitCode, kLate) << r.out;
  EXPECT_FALSE(failLines(r.out, "static error").empty());
}

// An earlier check's complete files in dir/run, as it left them.
struct EarlierRun {
  std::string telemetry, summary;
};
EarlierRun earlierCheck(const TempDir& dir) {
  const ProgramResult r = check(dir, scene("straight_line.json"), {});
  EXPECT_EQ(r.exitCode, kPass) << r.out << r.err;
  return {readFile(dir.path() / "run" / "telemetry.csv"), readFile(dir.path() / "run" / "summary.json")};
}

void expectUntouched(const TempDir& dir, const EarlierRun& e) {
  EXPECT_TRUE(readFile(dir.path() / "run" / "telemetry.csv") == e.telemetry) << "telemetry.csv replaced";
  EXPECT_TRUE(readFile(dir.path() / "run" / "summary.json") == e.summary) << "summary.json replaced";
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "partial")) << "no staging left behind";
}

TEST(Check, ABusyOutputFolderExitsTwoAndTouchesNothing) {
  TempDir dir;
  const EarlierRun e = earlierCheck(dir);
  ASSERT_FALSE(e.telemetry.empty());
  // Another run's hold on the folder, as formation_demo and formation_check take it.
  const int fd = ::open((dir.path() / "run" / ".lock").c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  ASSERT_GE(fd, 0);
  ASSERT_EQ(::flock(fd, LOCK_EX | LOCK_NB), 0);
  ASSERT_EQ(::ftruncate(fd, 0), 0);
  ASSERT_EQ(::pwrite(fd, "4242\n", 5, 0), 5);
  Json j = Json::parse(readFile(scene("straight_line.json")));
  j["name"] = "second";
  writeFile(dir.path() / "second.json", j.dump());
  const ProgramResult r = check(dir, dir.path() / "second.json", {"--write-golden", "second.golden"});
  ::close(fd);
  EXPECT_EQ(r.exitCode, kBadInput) << r.out << r.err;
  EXPECT_NE(r.err.find("output folder run is in use by another run (pid 4242)"), std::string::npos) << r.err;
  EXPECT_EQ(r.out.find("PASS"), std::string::npos) << r.out;
  expectUntouched(dir, e);
  EXPECT_FALSE(fs::exists(dir.path() / "second.golden")) << "no golden from a run that did not happen";
}

TEST(Check, AFailedCheckLeavesTheEarlierRunsFilesAlone) {
  TempDir dir;
  const EarlierRun e = earlierCheck(dir);
  Json j = Json::parse(readFile(scene("straight_line.json")));
  j["name"] = "second";
  j["duration"] = 3.0;
  writeFile(dir.path() / "second.json", j.dump());
  // The golden file cannot be written (a folder is in its place): the run fails after its last step.
  fs::create_directories(dir.path() / "in_the_way.golden");
  const ProgramResult r = check(dir, dir.path() / "second.json", {"--write-golden", "in_the_way.golden"});
  EXPECT_EQ(r.exitCode, kRuntime) << r.out << r.err;
  EXPECT_NE(r.err.find("in_the_way.golden"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("this run's outputs were discarded; run keeps what it held before"), std::string::npos) << r.err;
  expectUntouched(dir, e);

  // A full disk while rendering: a 40 kB file size limit that the first large frame exceeds.
  const std::string command = "cd '" + dir.path().string() + "' && ulimit -f 80 && trap '' XFSZ && exec '" +
                              std::string(FORMATIONS_CHECK_EXE) +
                              "' second.json --out run --frames --frames-only --width 2560 --height 1440 > c.stdout 2> c.stderr";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  const std::string err = readFile(dir.path() / "c.stderr");
  EXPECT_EQ(WEXITSTATUS(status), kRuntime) << err;
  expectUntouched(dir, e);
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "frames")) << "no frame of the failed run";
}

TEST(Check, AnInterruptedCheckCommitsItsFilesAndExits130) {
  TempDir dir;
  earlierCheck(dir);  // replaced: an interrupted run's files are whole
  Json j = Json::parse(readFile(scene("straight_line.json")));
  j["name"] = "long";
  j["duration"] = 36000.0;
  // f1 knocked 1 cm aside every second of the first hour: events keep coming when it stops.
  for (int k = 1; k <= 3600; ++k) j["disturbances"].push_back({{"t", k}, {"follower", 1}, {"offset", {0.0, k % 2 ? 0.01 : -0.01, 0.0}}});
  writeFile(dir.path() / "long.json", j.dump());
  const std::string command = "cd '" + dir.path().string() + "' && exec timeout --preserve-status -s INT 0.5 '" +
                              std::string(FORMATIONS_CHECK_EXE) + "' long.json --out run > c.stdout 2> c.stderr";
  const int status = std::system(command.c_str());
  ASSERT_TRUE(WIFEXITED(status));
  const std::string err = readFile(dir.path() / "c.stderr");
  ASSERT_EQ(WEXITSTATUS(status), 130) << err;
  EXPECT_NE(err.find("nothing checked"), std::string::npos) << err;
  // The interrupted run's own files, agreeing with each other and with the exit code.
  const Json summary = Json::parse(readFile(dir.path() / "run" / "summary.json"));
  EXPECT_EQ(summary["scenario"], "long");
  EXPECT_EQ(summary["interrupted"], true);
  const std::vector<Row> rows = telemetry(dir);
  ASSERT_FALSE(rows.empty());
  EXPECT_GT(rows.back().step, 0);
  EXPECT_EQ(rows.back().step, summary["steps"].get<std::int64_t>());
  EXPECT_LT(rows.back().step, 2160000);
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "partial"));
  // events.csv whole, with every event of the steps run: the disturbance at t = k s is reported
  // in the state of step 60 k and moves f1 in step 60 k + 1.
  const std::vector<EventRow> events = readEvents(dir.path() / "run" / "events.csv");
  long long expected = 0;
  for (long long k = 1; k <= 3600; ++k) expected += 60 * k + 1 <= rows.back().step;
  EXPECT_GT(expected, 0) << "stopped at step " << rows.back().step;
  EXPECT_EQ(static_cast<long long>(events.size()), expected) << "stopped at step " << rows.back().step;
  EXPECT_EQ(summary["events"]["disturbed"].get<long long>(), expected);
  for (const EventRow& e : events) EXPECT_EQ(e.kind + " " + e.vehicle, "disturbed f1") << "step " << e.step;
}

TEST(Check, ARunOverTheOutputBudgetExitsTwoAndTouchesNothing) {
  TempDir dir;
  const EarlierRun e = earlierCheck(dir);
  // straight_line: 1 + followers vehicles' rows for every step, about 170 bytes each.
  const ProgramResult r = check(dir, scene("straight_line.json"), {"--max-output-bytes", "10k"});
  EXPECT_EQ(r.exitCode, kBadInput) << r.out << r.err;
  EXPECT_NE(r.err.find("over --max-output-bytes 10 kB; fewer frames (--fps, --every, or no --frames)"), std::string::npos) << r.err;
  EXPECT_EQ(r.err.find("--telemetry-every"), std::string::npos) << "a flag formation_check does not have: " << r.err;
  expectUntouched(dir, e);
  EXPECT_EQ(runProgram(FORMATIONS_CHECK_EXE, {scene("straight_line.json").string(), "--max-output-bytes", "lots"}, dir.path()).exitCode,
            kBadInput);
}

TEST(Check, BadInputExitsTwoNamingWhatWouldBeValid) {
  TempDir dir;
  const fs::path s = scene("straight_line.json");
  struct Case {
    std::vector<std::string> args;
    std::string message;
  };
  writeFile(dir.path() / "bad.json", "{\"name\": 3}");
  const std::vector<Case> cases = {
      {{s.string(), "--formation-by", "-1"}, "--formation-by: must be a time >= 0 s, got '-1'"},
      {{s.string(), "--max-static-error", "0"}, "--max-static-error: must be a distance > 0 m, got '0'"},
      {{s.string(), "--max-switch-error", "1mm"}, "--max-switch-error: must be a distance > 0 m, got '1mm'"},
      {{s.string(), "--debug-limits-scale", "2"}, "--debug-limits-scale: must be a factor in (0, 1], got '2'"},
      {{s.string(), "--no-such-flag"}, "unknown option '--no-such-flag' (valid options: --no-contacts,"},
      {{"--no-contacts"}, "no scenario given"},
      {{s.string(), "--golden", "a", "--write-golden", "b"}, "--golden and --write-golden exclude each other"},
      {{s.string(), "--frames"}, "--frames and --plots need --out DIR"},
      {{s.string(), "--golden", (dir.path() / "missing.golden").string()}, "missing.golden: cannot read the golden file"},
      {{(dir.path() / "bad.json").string()}, "bad.json: dt: missing required key 'dt'"},
  };
  for (const Case& c : cases) {
    const ProgramResult r = runProgram(FORMATIONS_CHECK_EXE, c.args, dir.path());
    EXPECT_EQ(r.exitCode, kBadInput) << c.message << "\n" << r.err;
    EXPECT_NE(r.err.find(c.message), std::string::npos) << r.err;
  }
  const ProgramResult help = runProgram(FORMATIONS_CHECK_EXE, {"--help"}, dir.path());
  EXPECT_EQ(help.exitCode, kPass);
  for (const char* code : {"3 vehicle contact", "4 limit breach", "5 formation time missed", "6 position error bound",
                           "7 golden telemetry mismatch", "--debug-limits-scale F  TESTING AID"})
    EXPECT_NE(help.out.find(code), std::string::npos) << code;
}

TEST(Check, SameResultForEveryThreadCount) {
  TempDir one, two;
  // Threads are used from one follower on.
  Json j = Json::parse(readFile(scene("vee_acquire.json")));
  j["parallel_min_followers"] = 1;
  writeFile(one.path() / "scene.json", j.dump());
  const ProgramResult a = check(one, one.path() / "scene.json", {"--threads", "1"});
  const ProgramResult b = check(two, one.path() / "scene.json", {"--threads", "2"});
  ASSERT_EQ(a.exitCode, kPass);
  ASSERT_EQ(b.exitCode, kPass);
  EXPECT_TRUE(readFile(one.path() / "run" / "telemetry.csv") == readFile(two.path() / "run" / "telemetry.csv"));
}

}  // namespace
