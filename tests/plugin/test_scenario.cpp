// Scenario loading and validation (one test per class of bad input), the shipped assets, and
// telemetry round-trips.
#include <formations/scenario/scenario.h>
#include <formations/scenario/telemetry.h>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

namespace {

namespace fs = std::filesystem;
using formations::scenario::parseScenario;
using formations::scenario::ScenarioError;
using Json = nlohmann::ordered_json;

constexpr const char* kFile = "bad_scenario.json";

// A small valid scenario; each test breaks one thing in it.
Json validScenario() {
  return Json::parse(R"({
    "name": "unit",
    "dt": 0.016666666666666666,
    "duration": 5,
    "vehicle_types": {
      "aircraft": {"u_min": 30, "u_max": 120, "K_max": 0.01, "length": 17, "width": 17, "radius": 8.5}
    },
    "leader": {"type": "aircraft", "pose": [0, 0, 0],
               "controller": {"kind": "script", "segments": [[1, 60, 0], [2, 60, 0.002], [1, 60, -0.002]]}},
    "formations": {
      "vee":  [[-60, 60], [-60, -60], [-120, 120], [-120, -120]],
      "line": [[-60, 0], [-120, 0], [-180, 0], [-240, 0]]
    },
    "followers": [{"type": "aircraft"}, {"type": "aircraft"}, {"type": "aircraft"}, {"type": "aircraft"}],
    "schedule": [{"at": 0, "formation": "vee"}, {"at": 400, "formation": "line", "over": 300}]
  })");
}

// Parses `text` and expects a ScenarioError at `path` whose message names the file, the path
// and contains `fragment`.
void expectTextError(const std::string& text, const std::string& path, const std::string& fragment = "") {
  try {
    parseScenario(text, kFile);
    ADD_FAILURE() << "no error; expected one at " << path;
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.jsonPath(), path) << e.what();
    EXPECT_EQ(e.file(), kFile);
    const std::string what = e.what();
    EXPECT_EQ(what.rfind(std::string(kFile) + ": " + path + ": ", 0), 0u) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << "one line: " << what;
    if (!fragment.empty()) {
      EXPECT_NE(what.find(fragment), std::string::npos) << what;
    }
  }
}
void expectError(const Json& j, const std::string& path, const std::string& fragment = "") {
  expectTextError(j.dump(2), path, fragment);
}

TEST(ScenarioParse, ValidScenarioLoads) {
  const auto sc = parseScenario(validScenario().dump(), "ok.json");
  EXPECT_EQ(sc.name, "unit");
  EXPECT_EQ(sc.dt, 0.016666666666666666);
  EXPECT_EQ(sc.duration, 5.0);
  EXPECT_EQ(sc.steps(), 300);
  EXPECT_EQ(sc.file, fs::path("ok.json"));
  EXPECT_FALSE(sc.virtualLeader);
  ASSERT_EQ(sc.team.vehicleTypes.size(), 1u);
  EXPECT_EQ(sc.team.vehicleTypes[0].limits.u_min, 30.0);
  EXPECT_EQ(sc.team.vehicleTypes[0].limits.K_max, 0.01);
  ASSERT_EQ(sc.team.formations.size(), 2u);
  EXPECT_EQ(sc.team.formations[0].name, "vee");  // file order is kept
  EXPECT_EQ(sc.team.formations[0].slots[3].q, -120.0);
  ASSERT_EQ(sc.team.schedule.size(), 2u);
  EXPECT_EQ(sc.team.schedule[1].profile, formations::PProfile::kCubic);  // the default
  EXPECT_EQ(sc.team.schedule[1].over, 300.0);
  ASSERT_TRUE(sc.team.controller);
}

TEST(ScenarioParse, OptionalFieldsAreRead) {
  Json j = validScenario();
  j["seed"] = 42;
  j["pieces_per_step"] = 8;
  j["history_margin"] = 80.5;
  j["leader"]["virtual"] = true;
  j["vehicle_types"]["aircraft"]["height"] = 4;
  j["vehicle_types"]["aircraft"]["mesh"] = "aircraft.obj";
  j["schedule"][1]["p_profile"] = "linear";
  const auto sc = parseScenario(j.dump(), kFile);
  EXPECT_EQ(sc.seed, 42u);
  EXPECT_EQ(sc.team.piecesPerStep, 8);
  EXPECT_EQ(sc.team.historyMargin, 80.5);
  EXPECT_TRUE(sc.virtualLeader);
  EXPECT_EQ(sc.team.vehicleTypes[0].height, 4.0);
  EXPECT_EQ(sc.team.vehicleTypes[0].mesh, "aircraft.obj");
  EXPECT_EQ(sc.team.schedule[1].profile, formations::PProfile::kLinear);
}

TEST(ScenarioParse, WaypointControllerWithGains) {
  Json j = validScenario();
  j["leader"]["controller"] = Json::parse(R"({"kind": "waypoints", "targets": [[1000, 0], [1000, 1000]],
      "loop": true, "gains": [0.02, 0.001, 0.002], "arrive_radius": 300, "slow_radius": 900})");
  const auto sc = parseScenario(j.dump(), kFile);
  ASSERT_TRUE(sc.team.controller);
  formations::Team team(sc.freshTeamSpec());
  for (int k = 0; k < 60; ++k) team.step(sc.dt);
  EXPECT_GT(team.leaderDistance(), 0.0);
}

TEST(ScenarioParse, FreshTeamSpecHasItsOwnController) {
  const auto sc = parseScenario(validScenario().dump(), kFile);
  const formations::TeamSpec a = sc.freshTeamSpec(), b = sc.freshTeamSpec();
  EXPECT_NE(a.controller, b.controller);
  EXPECT_NE(a.controller, sc.team.controller);
  // Two teams from one scenario run identically (no shared controller state).
  formations::Team t1(a), t2(b);
  for (int k = 0; k < 200; ++k) t1.step(sc.dt);
  for (int k = 0; k < 200; ++k) t2.step(sc.dt);
  EXPECT_EQ(t1.leaderPose().x, t2.leaderPose().x);
  EXPECT_EQ(t1.leaderPose().theta, t2.leaderPose().theta);
}

// ---------------------------------------------------------------- one test per class of bad input

TEST(ScenarioErrors, SyntaxErrorGivesLineAndColumn) {
  // The value on line 3 lacks its ':'; the parser stops at the end of the token "0.1".
  expectTextError("{\n  \"name\": \"x\",\n  \"dt\" 0.1\n}", "dt", "line 3, column 10");
  expectTextError("{\"name\": \"x\",\n \"formations\": {\"vee\": [[0, 1] [2, 3]]}}", "formations.vee[1]", "line 2");
  expectTextError("", "(root)", "line 1, column 1");
  expectTextError("{\"name\": \"x\"", "(root)", "unexpected end of input");
}

TEST(ScenarioErrors, NonFiniteNumbersAreRejected) {
  // JSON has no NaN or infinity literals, and a number beyond the double range is no number.
  expectTextError("{\"name\": \"x\", \"dt\": NaN}", "dt", "syntax error");
  expectTextError("{\"name\": \"x\", \"dt\": Infinity}", "dt", "syntax error");
  expectTextError("{\"name\": \"x\", \"dt\": 1e400}", "dt", "number overflow");
}

TEST(ScenarioErrors, NonFiniteAndHugeNumbersWrittenAsStringsOrValues) {
  // Written as strings: rejected as strings, naming the path and what was given.
  for (const char* text : {"NaN", "nan", "inf", "-Infinity", "1e999"}) {
    Json j = validScenario();
    j["vehicle_types"]["aircraft"]["u_max"] = text;
    expectError(j, "vehicle_types.aircraft.u_max", std::string("got string \"") + text + "\"");
  }
  // Finite but absurd: bounded where they are read.
  Json j = validScenario();
  j["vehicle_types"]["aircraft"]["length"] = 1e300;
  expectError(j, "vehicle_types.aircraft.length");
  j = validScenario();
  j["vehicle_types"]["aircraft"]["u_max"] = 1e300;
  expectError(j, "vehicle_types.aircraft.u_max");
  j = validScenario();
  j["leader"]["pose"][0] = -1.7e308;
  expectError(j, "leader.pose[0]");
  j = validScenario();
  j["dt"] = 1e-300;
  expectError(j, "duration", "1e9 steps");
}

TEST(ScenarioErrors, DuplicateNames) {
  // Vehicle types and formations are named by their keys: a repeated name is a duplicate key.
  std::string text = validScenario().dump(2);
  text.insert(text.find("\"line\""), "\"vee\": [[-1, 1], [-1, -1], [-2, 2], [-2, -2]],\n");
  expectTextError(text, "formations.vee", "duplicate key");
  text = validScenario().dump(2);
  text.insert(text.find("\"aircraft\": {"), "\"aircraft\": {\"u_min\": 1, \"u_max\": 2, \"K_max\": 1, \"length\": 1, \"width\": 1, \"radius\": 1},\n");
  expectTextError(text, "vehicle_types.aircraft", "duplicate key");
}

TEST(ScenarioErrors, MeshPathsMustStayInTheAssetsFolder) {
  for (const char* mesh : {"../aircraft.obj", "meshes/../../secret.obj", "/etc/passwd", "", ".."}) {
    Json j = validScenario();
    j["vehicle_types"]["aircraft"]["mesh"] = mesh;
    expectError(j, "vehicle_types.aircraft.mesh", "relative to the assets folder");
  }
  for (const char* mesh : {"aircraft.obj", "meshes/car.obj", "a..b.obj"}) {
    Json j = validScenario();
    j["vehicle_types"]["aircraft"]["mesh"] = mesh;
    EXPECT_EQ(parseScenario(j.dump(), kFile).team.vehicleTypes[0].mesh, mesh);
  }
}

TEST(ScenarioErrors, DuplicateKey) {
  std::string text = validScenario().dump(2);
  text.insert(text.find("\"duration\""), "\"dt\": 0.01,\n");
  expectTextError(text, "dt", "duplicate key");
}

TEST(ScenarioErrors, MissingKey) {
  Json j = validScenario();
  j.erase("dt");
  expectError(j, "dt", "missing required key 'dt'");
  j = validScenario();
  j["vehicle_types"]["aircraft"].erase("K_max");
  expectError(j, "vehicle_types.aircraft.K_max", "missing");
  j = validScenario();
  j["schedule"][1].erase("over");
  expectError(j, "schedule[1].over", "missing");
}

TEST(ScenarioErrors, UnknownKey) {
  Json j = validScenario();
  j["dtt"] = 0.1;
  expectError(j, "dtt", "did you mean 'dt'");
  j = validScenario();
  j["vehicle_types"]["aircraft"]["colour"] = "red";
  expectError(j, "vehicle_types.aircraft.colour", "unknown key");
  j = validScenario();
  j["leader"]["controller"]["loop"] = true;  // a waypoint key in a script controller
  expectError(j, "leader.controller.loop", "unknown key");
  j = validScenario();
  j["leader"]["two\nlines"] = 1;  // the message stays on one line
  expectError(j, "leader.two\\nlines", "unknown key");
}

TEST(ScenarioErrors, WrongType) {
  Json j = validScenario();
  j["followers"] = Json::object();
  expectError(j, "followers", "must be an array");
  j = validScenario();
  j["leader"]["virtual"] = "yes";
  expectError(j, "leader.virtual", "true or false");
  j = validScenario();
  j["leader"]["pose"] = Json::array({0, 0});
  expectError(j, "leader.pose", "3 numbers");
  j = validScenario();
  j["pieces_per_step"] = 2.5;
  expectError(j, "pieces_per_step", "integer");
}

TEST(ScenarioErrors, StringInsteadOfNumber) {
  Json j = validScenario();
  j["vehicle_types"]["aircraft"]["u_min"] = "30";
  expectError(j, "vehicle_types.aircraft.u_min", "got string \"30\"");
  j = validScenario();
  j["leader"]["controller"]["segments"][2][0] = "1";
  expectError(j, "leader.controller.segments[2][0]", "must be a number");
}

TEST(ScenarioErrors, DtNotPositive) {
  Json j = validScenario();
  j["dt"] = 0;
  expectError(j, "dt", "> 0");
  j["dt"] = -0.01;
  expectError(j, "dt", "> 0");
}

TEST(ScenarioErrors, HugeDuration) {
  Json j = validScenario();
  j["duration"] = 1e12;
  expectError(j, "duration", "1e9 steps");
  j["duration"] = 0.001;  // less than one step
  expectError(j, "duration", "at least one step");
  // "max_steps" moves the limit either way.
  j = validScenario();
  j["duration"] = 3.2e7;  // 1.92e9 steps of 1/60 s
  expectError(j, "duration", "\"max_steps\" up to 1e12 allows more");
  j["max_steps"] = 2000000000;
  EXPECT_EQ(parseScenario(j.dump(), kFile).steps(), 1920000000);
  j = validScenario();
  j["max_steps"] = 100;  // 5 s of 1/60 s are 300 steps
  expectError(j, "duration", "at most 100 steps (\"max_steps\")");
  for (const Json& bad : {Json(0), Json(2.5), Json(1e13), Json("1e10"), Json(-5)}) {
    j["max_steps"] = bad;
    expectError(j, "max_steps", "from 1 to 1e12");
  }
}

TEST(ScenarioErrors, UMinNotPositive) {
  Json j = validScenario();
  j["vehicle_types"]["aircraft"]["u_min"] = 0;
  expectError(j, "vehicle_types.aircraft.u_min", "> 0");
}

TEST(ScenarioErrors, UMinNotBelowUMax) {
  Json j = validScenario();
  j["vehicle_types"]["aircraft"]["u_min"] = 120;
  expectError(j, "vehicle_types.aircraft.u_max", "must be > u_min");
}

TEST(ScenarioErrors, KMaxNotPositive) {
  Json j = validScenario();
  j["vehicle_types"]["aircraft"]["K_max"] = -0.01;
  expectError(j, "vehicle_types.aircraft.K_max", "> 0");
}

TEST(ScenarioErrors, PositiveP) {
  Json j = validScenario();
  j["formations"]["vee"][3][0] = 5;
  expectError(j, "formations.vee[3][0]", "p must be <= 0");
}

TEST(ScenarioErrors, FewerSlotsThanFollowers) {
  Json j = validScenario();
  j["formations"]["line"].erase(3);
  expectError(j, "formations.line", "3 slots but there are 4 followers");
}

TEST(ScenarioErrors, UnknownVehicleType) {
  Json j = validScenario();
  j["followers"][2]["type"] = "boat";
  expectError(j, "followers[2].type", "unknown vehicle type 'boat'");
  j = validScenario();
  j["leader"]["type"] = "boat";
  expectError(j, "leader.type", "unknown vehicle type");
}

TEST(ScenarioErrors, UnknownFormationInSchedule) {
  Json j = validScenario();
  j["schedule"][1]["formation"] = "wedge";
  expectError(j, "schedule[1].formation", "unknown formation 'wedge'");
}

TEST(ScenarioErrors, ScheduleOutOfOrder) {
  Json j = validScenario();
  j["schedule"].push_back({{"at", 500}, {"formation", "vee"}, {"over", 300}});  // starts before 400 + 300
  expectError(j, "schedule[2].at", "must be >= 700");
  j = validScenario();
  j["schedule"][0]["at"] = 10;
  expectError(j, "schedule[0]", "at = 0");
}

TEST(ScenarioErrors, NonOverlappingSpeedRanges) {
  Json j = validScenario();
  j["vehicle_types"]["boat"] = {{"u_min", 1}, {"u_max", 10}, {"K_max", 0.1}, {"length", 5}, {"width", 2}, {"radius", 3}};
  j["followers"][1]["type"] = "boat";
  expectError(j, "followers", "do not overlap");
}

TEST(ScenarioErrors, BadControllerAndSchedulePieces) {
  Json j = validScenario();
  j["leader"]["controller"]["kind"] = "joystick";
  expectError(j, "leader.controller.kind", "valid kinds");
  j = validScenario();
  j["leader"]["controller"]["segments"][2][0] = 0;
  expectError(j, "leader.controller.segments[2][0]", "> 0");
  j = validScenario();
  j["leader"]["controller"]["segments"] = Json::array();
  expectError(j, "leader.controller.segments", "must not be empty");
  j = validScenario();
  j["schedule"][1]["p_profile"] = "quintic";
  expectError(j, "schedule[1].p_profile", "\"linear\"");
  j = validScenario();
  j["pieces_per_step"] = 0;
  expectError(j, "pieces_per_step", "[1, 1024]");
  j = validScenario();
  j["leader"]["controller"] = Json::parse(R"({"kind": "waypoints", "targets": [[1, 2, 3]]})");
  expectError(j, "leader.controller.targets[0]", "[x, y]");
}

TEST(ScenarioErrors, UnreadableFile) {
  try {
    formations::scenario::loadScenario("/nonexistent/scenario.json");
    ADD_FAILURE() << "no error";
  } catch (const ScenarioError& e) {
    EXPECT_EQ(e.file(), "/nonexistent/scenario.json");
    EXPECT_NE(std::string(e.what()).find("cannot open"), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------- the shipped assets

TEST(ScenarioAssets, EveryAssetLoadsAndRuns) {
  const fs::path dir = fs::path(FORMATIONS_ASSETS_DIR) / "scenarios";
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().extension() == ".json") files.push_back(e.path());
  ASSERT_GE(files.size(), 4u) << dir;
  for (const fs::path& f : files) {
    SCOPED_TRACE(f.string());
    formations::scenario::Scenario sc;
    ASSERT_NO_THROW(sc = formations::scenario::loadScenario(f));
    EXPECT_EQ(sc.file, f);
    formations::Team team(sc.freshTeamSpec());
    for (int k = 0; k < 120; ++k) team.step(sc.dt);
    EXPECT_EQ(team.limitViolations(), 0);
  }
}

// ---------------------------------------------------------------- telemetry

fs::path tempDir(const std::string& tag) {
  fs::path p = fs::temp_directory_path() / ("formations_" + tag + "_" + std::to_string(::getpid()));
  fs::remove_all(p);
  fs::create_directories(p);
  return p;
}

std::vector<std::string> splitCsv(const std::string& line) {
  std::vector<std::string> out;
  std::size_t start = 0;
  for (;;) {
    const std::size_t c = line.find(',', start);
    out.push_back(line.substr(start, c == std::string::npos ? std::string::npos : c - start));
    if (c == std::string::npos) return out;
    start = c + 1;
  }
}

// Bit-exact double parse check: the text must read back as exactly `expected`.
::testing::AssertionResult sameBits(const std::string& text, double expected) {
  char* end = nullptr;
  const double v = std::strtod(text.c_str(), &end);
  if (end != text.c_str() + text.size()) return ::testing::AssertionFailure() << "not a number: '" << text << "'";
  if (std::memcmp(&v, &expected, sizeof v) != 0)
    return ::testing::AssertionFailure() << "'" << text << "' reads as " << v << ", recorded " << expected;
  return ::testing::AssertionSuccess();
}

struct Recorded {
  std::int64_t step;
  double t, d;
  formations::geometry::Pose2 leader;
  formations::control::Controls leaderControls;
  std::vector<formations::FollowerState> followers;
  std::vector<formations::scenario::GroundTruth> truth;
};

Recorded record(const formations::Team& team) {
  Recorded r{team.stepCount(), team.time(), team.leaderDistance(), team.leaderPose(), team.leaderControls(), team.followers(), {}};
  for (std::size_t i = 0; i < team.followers().size(); ++i) r.truth.push_back(formations::scenario::groundTruth(team, i));
  return r;
}

TEST(Telemetry, CsvRoundTripsTheTeamStateBitExactly) {
  // Curvature changes every few steps and a switch runs, so rows hold static and switching modes.
  Json j = validScenario();
  j["leader"]["controller"]["segments"] = Json::parse("[[0.1, 60, 0.0021], [0.05, 61.5, -0.0013], [0.2, 58, 0.0007], [5, 60, 0]]");
  j["schedule"][1]["at"] = 200;
  j["schedule"][1]["over"] = 100;
  const auto sc = parseScenario(j.dump(), "telemetry.json");
  formations::Team team(sc.freshTeamSpec());
  const fs::path dir = tempDir("telemetry");
  const fs::path csv = dir / "telemetry.csv";
  const int steps = 300;
  std::vector<Recorded> states;
  {
    formations::scenario::TelemetryWriter writer(csv);
    EXPECT_TRUE(fs::exists(dir / "telemetry.csv.tmp"));
    EXPECT_FALSE(fs::exists(csv)) << "the final name appears only when complete";
    writer.write(team);
    states.push_back(record(team));
    for (int k = 0; k < steps; ++k) {
      team.step(sc.dt);
      writer.write(team);
      states.push_back(record(team));
    }
    writer.close();
    writer.close();  // safe twice
    EXPECT_EQ(writer.rows(), (steps + 1) * 5);
  }
  EXPECT_FALSE(fs::exists(dir / "telemetry.csv.tmp"));

  std::ifstream in(csv);
  std::string line;
  ASSERT_TRUE(std::getline(in, line));
  EXPECT_EQ(line, "step,t,id,role,mode,x,y,theta,u,K,d,p,q,err_pos,err_theta");
  EXPECT_EQ(line, formations::scenario::kTelemetryHeader);
  std::size_t rows = 0;
  bool sawSwitching = false;
  const std::size_t n = team.followers().size();
  while (std::getline(in, line)) {
    const auto f = splitCsv(line);
    ASSERT_EQ(f.size(), 15u) << line;
    const std::size_t s = rows / (n + 1), v = rows % (n + 1);
    ASSERT_LT(s, states.size());
    const Recorded& r = states[s];
    EXPECT_EQ(f[0], std::to_string(r.step));
    EXPECT_TRUE(sameBits(f[1], r.t));
    EXPECT_TRUE(sameBits(f[10], r.d));
    if (v == 0) {
      EXPECT_EQ(f[2], "leader");
      EXPECT_EQ(f[3], "leader");
      EXPECT_EQ(f[4], "leader");
      EXPECT_TRUE(sameBits(f[5], r.leader.x));
      EXPECT_TRUE(sameBits(f[6], r.leader.y));
      EXPECT_TRUE(sameBits(f[7], r.leader.theta));
      EXPECT_TRUE(sameBits(f[8], r.leaderControls.u));
      EXPECT_TRUE(sameBits(f[9], r.leaderControls.K));
      for (int c = 11; c < 15; ++c) EXPECT_EQ(f[c], "0");
    } else {
      const formations::FollowerState& fs = r.followers[v - 1];
      EXPECT_EQ(f[2], "f" + std::to_string(v - 1));
      EXPECT_EQ(f[3], "follower");
      EXPECT_EQ(f[4], formations::toString(fs.mode));
      sawSwitching |= fs.mode == formations::FollowerMode::kSwitching;
      EXPECT_TRUE(sameBits(f[5], fs.pose.x));
      EXPECT_TRUE(sameBits(f[6], fs.pose.y));
      EXPECT_TRUE(sameBits(f[7], fs.pose.theta));
      EXPECT_TRUE(sameBits(f[8], fs.controls.u));
      EXPECT_TRUE(sameBits(f[9], fs.controls.K));
      EXPECT_TRUE(sameBits(f[11], fs.reference.p));
      EXPECT_TRUE(sameBits(f[12], fs.reference.q));
      EXPECT_TRUE(sameBits(f[13], r.truth[v - 1].errPos));
      EXPECT_TRUE(sameBits(f[14], r.truth[v - 1].errTheta));
    }
    ++rows;
  }
  EXPECT_EQ(rows, (steps + 1) * (n + 1));
  EXPECT_TRUE(sawSwitching);
  fs::remove_all(dir);
}

TEST(Telemetry, UnwritablePathThrowsNamingIt) {
  try {
    formations::scenario::TelemetryWriter writer("/nonexistent/dir/telemetry.csv");
    ADD_FAILURE() << "no error";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("/nonexistent/dir/telemetry.csv.tmp"), std::string::npos) << e.what();
  }
}

TEST(Telemetry, GroundTruthIsZeroInTheInitialSlotsAndSmallAfterARun) {
  const auto sc = parseScenario(validScenario().dump(), kFile);
  formations::Team team(sc.freshTeamSpec());
  for (std::size_t i = 0; i < team.followers().size(); ++i) {
    EXPECT_EQ(formations::scenario::groundTruth(team, i).errPos, 0.0);
    EXPECT_EQ(formations::scenario::groundTruth(team, i).errTheta, 0.0);
  }
  for (int k = 0; k < 240; ++k) team.step(sc.dt);  // before the switch at 400 m
  for (std::size_t i = 0; i < team.followers().size(); ++i) {
    EXPECT_LT(formations::scenario::groundTruth(team, i).errPos, 1e-9);
    EXPECT_LT(std::abs(formations::scenario::groundTruth(team, i).errTheta), 1e-12);
  }
}

TEST(Summary, WritesEveryFieldAtomically) {
  Json js = validScenario();
  js["duration"] = 14;  // 840 m: the switch at 400 m over 300 m completes
  const auto sc = parseScenario(js.dump(), kFile);
  formations::Team team(sc.freshTeamSpec());
  formations::scenario::SummaryBuilder summary;
  summary.observe(team);
  for (std::int64_t k = 0; k < sc.steps(); ++k) {
    team.step(sc.dt);
    summary.observe(team);
  }
  const fs::path dir = tempDir("summary");
  summary.write(dir / "summary.json", team, sc.name, 3, 7, 0.25, true);
  EXPECT_FALSE(fs::exists(dir / "summary.json.tmp"));
  std::ifstream in(dir / "summary.json");
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j["scenario"], "unit");
  EXPECT_EQ(j["interrupted"], true);
  EXPECT_EQ(j["steps"], sc.steps());
  EXPECT_EQ(j["simulated_time"].get<double>(), team.time());
  EXPECT_EQ(j["wall_time"].get<double>(), 0.25);
  EXPECT_EQ(j["vehicle_contacts"]["steps"], 3);
  EXPECT_EQ(j["vehicle_contacts"]["pairs"], 7);
  EXPECT_EQ(j["limit_violations"], 0);
  EXPECT_EQ(j["leader_clamped_steps"], team.clampedSteps());
  EXPECT_EQ(j["lock_held_steps"], team.lockHeldSteps());
  for (int k = 0; k < static_cast<int>(formations::EventKind::kCount); ++k) {
    const auto kind = static_cast<formations::EventKind>(k);
    ASSERT_TRUE(j["events"].contains(formations::toString(kind))) << formations::toString(kind);
    EXPECT_EQ(j["events"][formations::toString(kind)], team.eventTotal(kind));
  }
  EXPECT_GE(j["events"]["switch_started"].get<int>(), 1);
  ASSERT_EQ(j["followers"].size(), team.followers().size());
  for (std::size_t i = 0; i < team.followers().size(); ++i) {
    const auto& f = j["followers"][i];
    EXPECT_EQ(f["id"], "f" + std::to_string(i));
    EXPECT_EQ(f["final_err_pos"].get<double>(), formations::scenario::groundTruth(team, i).errPos);
    EXPECT_GE(f["max_err_pos"].get<double>(), f["final_err_pos"].get<double>());
    EXPECT_GE(f["max_err_pos"].get<double>(), f["max_err_pos_static"].get<double>());
    EXPECT_GE(f["max_err_pos"].get<double>(), f["max_err_pos_switching"].get<double>());
    EXPECT_LT(f["max_err_pos"].get<double>(), 1e-3);
    EXPECT_GT(f["max_err_pos_switching"].get<double>(), 0.0);  // a switch ran
  }
  EXPECT_EQ(j["max_err_pos_static"].get<double>(), summary.maxErrPos(formations::FollowerMode::kStatic));
  EXPECT_EQ(j["max_err_theta_static"].get<double>(), summary.maxErrThetaStatic());
  EXPECT_LT(summary.maxErrThetaStatic(), 1e-9);
  EXPECT_GT(summary.maxErrTheta(), 0.01) << "followers turn away from the path heading while switching";
  fs::remove_all(dir);
}

}  // namespace
