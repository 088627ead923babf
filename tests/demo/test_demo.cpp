// formation_demo end to end: the real binary on small scenarios written by the tests.
#include "telemetry_truth.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <string>
#include <thread>

namespace {

using namespace formations::testing;
using Json = nlohmann::json;
constexpr const char* kHeader = "step,t,id,role,mode,x,y,theta,u,K,d,p,q,err_pos,err_theta";

// A small static scenario: 3 followers, 10 s, the curvature changing every half second.
std::string smallScenario(double duration = 10.0, int followers = 3) {
  Json j = Json::parse(R"({
    "name": "small",
    "dt": 0.016666666666666666,
    "duration": 10,
    "vehicle_types": {"car": {"u_min": 2, "u_max": 20, "K_max": 0.2, "length": 4, "width": 2, "radius": 2.3}},
    "leader": {"type": "car", "pose": [10, -5, 0.3],
               "controller": {"kind": "script", "segments": [[0.5, 10, 0], [0.5, 10, 0.03], [0.5, 11, -0.04],
                              [0.5, 9, 0.02], [0.5, 10, 0], [0.5, 10, -0.03], [0.5, 12, 0.045], [0.5, 10, -0.01]]}},
    "formations": {"vee": [[-8, 6], [-8, -6], [-16, 12], [-16, -12]]},
    "followers": [],
    "schedule": [{"at": 0, "formation": "vee"}]
  })");
  j["duration"] = duration;
  for (int i = 0; i < followers; ++i) j["followers"].push_back({{"type", "car"}});
  return j.dump(2);
}

std::size_t countLines(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

TEST(Demo, SmallScenarioEndToEnd) {
  TempDir dir;
  writeFile(dir.path() / "small.json", smallScenario());
  const DemoResult r = runDemo({"small.json", "--out", "run", "--no-render"}, dir.path());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const fs::path out = dir.path() / "run";
  ASSERT_TRUE(fs::exists(out / "telemetry.csv"));
  ASSERT_TRUE(fs::exists(out / "summary.json"));
  EXPECT_FALSE(fs::exists(out / "telemetry.csv.tmp"));
  EXPECT_FALSE(fs::exists(out / "summary.json.tmp"));
  EXPECT_NE(r.out.find((out / "telemetry.csv").string().substr(dir.path().string().size() + 1)), std::string::npos) << r.out;

  std::string header;
  const auto rows = readTelemetry(out / "telemetry.csv", &header);
  EXPECT_EQ(header, kHeader);
  const std::size_t steps = 600, vehicles = 4;
  ASSERT_EQ(rows.size(), (steps + 1) * vehicles);
  for (std::size_t k = 0; k < rows.size(); ++k) {
    const Row& row = rows[k];
    EXPECT_EQ(row.step, static_cast<long long>(k / vehicles));
    const std::size_t v = k % vehicles;
    EXPECT_EQ(row.id, v == 0 ? std::string("leader") : "f" + std::to_string(v - 1));
    EXPECT_EQ(row.role, v == 0 ? "leader" : "follower");
    EXPECT_EQ(row.mode, v == 0 ? "leader" : "static");
  }
  // Errors from the scenario's slots on the leader's path rebuilt from its rows (not the
  // err_pos column, which is the library's own ground truth), and limits from the poses.
  const Json sc = Json::parse(smallScenario());
  const Recorded rec = readRecorded(out / "telemetry.csv", 3);
  EXPECT_LT(rec.path.maxLeaderMismatch(), 1e-9);
  double maxErr = 0.0, maxTheta = 0.0;
  for (std::size_t s = 0; s <= rec.steps; ++s)
    for (std::size_t i = 0; i < 3; ++i) {
      const double p = sc["formations"]["vee"][i][0].get<double>(), q = sc["formations"]["vee"][i][1].get<double>();
      maxErr = std::max(maxErr, rec.slotError(s, i, p, q));
      maxTheta = std::max(maxTheta, std::abs(wrapAngle(rec.follower(s, i).theta - rec.path.at(rec.follower(s, i).d + p, s).theta)));
    }
  EXPECT_LT(maxErr, 1e-6);
  EXPECT_LT(maxTheta, 1e-9);
  const MotionChecker motion = checkMotion(rec, sc);
  EXPECT_TRUE(motion.ok()) << motion.report();
  // Initial state at step 0: the leader where the scenario put it.
  EXPECT_EQ(rows[0].x, 10.0);
  EXPECT_EQ(rows[0].y, -5.0);
  EXPECT_EQ(rows[0].theta, 0.3);

  const Json s = Json::parse(readFile(out / "summary.json"));
  EXPECT_EQ(s["scenario"], "small");
  EXPECT_EQ(s["steps"], 600);
  EXPECT_EQ(s["interrupted"], false);
  EXPECT_EQ(s["limit_violations"], 0);
  EXPECT_EQ(s["vehicle_contacts"]["steps"], 0);
  EXPECT_EQ(s["followers"].size(), 3u);
  EXPECT_LT(s["max_err_pos"].get<double>(), 1e-6);
  EXPECT_NEAR(s["simulated_time"].get<double>(), 10.0, 1e-9);
  EXPECT_TRUE(s["events"].contains("leader_clamped"));
}

TEST(Demo, BadScenarioExitsWith2NamingFileAndPath) {
  TempDir dir;
  Json j = Json::parse(smallScenario());
  j["formations"]["vee"][1][0] = 3.5;
  writeFile(dir.path() / "broken.json", j.dump(2));
  const DemoResult r = runDemo({"broken.json", "--out", "run"}, dir.path());
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("broken.json"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("formations.vee[1][0]"), std::string::npos) << r.err;
  EXPECT_EQ(countLines(r.err), 1u) << "one line: " << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "telemetry.csv"));
}

// One bad input of each class: the demo exits with 2 and names the JSON path.
struct BadInput {
  const char* name;
  const char* path;  // expected JSON path in the message
  void (*edit)(Json&);
};

class DemoBadScenario : public ::testing::TestWithParam<BadInput> {};

TEST_P(DemoBadScenario, ExitsWith2NamingThePath) {
  TempDir dir;
  Json j = Json::parse(smallScenario(1.0));
  GetParam().edit(j);
  writeFile(dir.path() / "bad.json", j.dump(2));
  const DemoResult r = runDemo({"bad.json", "--out", "run"}, dir.path());
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("bad.json: " + std::string(GetParam().path) + ": "), std::string::npos) << r.err;
  EXPECT_EQ(countLines(r.err), 1u) << r.err;
}

INSTANTIATE_TEST_SUITE_P(
    Classes, DemoBadScenario,
    ::testing::Values(
        BadInput{"MissingKey", "duration", [](Json& j) { j.erase("duration"); }},
        BadInput{"UnknownKey", "leader.colour", [](Json& j) { j["leader"]["colour"] = "red"; }},
        BadInput{"WrongType", "schedule", [](Json& j) { j["schedule"] = 1; }},
        BadInput{"StringForNumber", "vehicle_types.car.u_max", [](Json& j) { j["vehicle_types"]["car"]["u_max"] = "20"; }},
        BadInput{"DtNotPositive", "dt", [](Json& j) { j["dt"] = 0; }},
        BadInput{"HugeDuration", "duration", [](Json& j) { j["duration"] = 1e300; }},
        BadInput{"UMinNotPositive", "vehicle_types.car.u_min", [](Json& j) { j["vehicle_types"]["car"]["u_min"] = -1; }},
        BadInput{"UMinNotBelowUMax", "vehicle_types.car.u_max", [](Json& j) { j["vehicle_types"]["car"]["u_max"] = 2; }},
        BadInput{"KMaxNotPositive", "vehicle_types.car.K_max", [](Json& j) { j["vehicle_types"]["car"]["K_max"] = 0; }},
        BadInput{"PositiveP", "formations.vee[3][0]", [](Json& j) { j["formations"]["vee"][3][0] = 1; }},
        BadInput{"FewerSlots", "formations.vee", [](Json& j) { j["formations"]["vee"] = Json::parse("[[-8, 6], [-8, -6]]"); }},
        BadInput{"UnknownVehicleType", "followers[1].type", [](Json& j) { j["followers"][1]["type"] = "tank"; }},
        BadInput{"UnknownFormation", "schedule[1].formation",
                 [](Json& j) { j["schedule"].push_back({{"at", 5}, {"formation", "wedge"}, {"over", 20}}); }},
        BadInput{"ScheduleOutOfOrder", "schedule[2].at",
                 [](Json& j) {
                   j["formations"]["line"] = Json::parse("[[-8, 0], [-16, 0], [-24, 0]]");
                   j["schedule"].push_back({{"at", 50}, {"formation", "line"}, {"over", 40}});
                   j["schedule"].push_back({{"at", 60}, {"formation", "vee"}, {"over", 40}});
                 }},
        BadInput{"NoCommonSpeed", "followers",
                 [](Json& j) {
                   j["vehicle_types"]["slow"] = {{"u_min", 0.1}, {"u_max", 1}, {"K_max", 0.5}, {"length", 1}, {"width", 1}, {"radius", 1}};
                   j["followers"][0]["type"] = "slow";
                 }},
        BadInput{"NaNString", "vehicle_types.car.u_max", [](Json& j) { j["vehicle_types"]["car"]["u_max"] = "NaN"; }},
        BadInput{"InfString", "dt", [](Json& j) { j["dt"] = "inf"; }},
        BadInput{"HugeNumber", "vehicle_types.car.length", [](Json& j) { j["vehicle_types"]["car"]["length"] = 1e300; }},
        BadInput{"HugeCoordinate", "leader.pose[1]", [](Json& j) { j["leader"]["pose"][1] = 1e300; }},
        BadInput{"NegativeDt", "dt", [](Json& j) { j["dt"] = -0.01; }},
        BadInput{"BillionsOfSteps", "duration", [](Json& j) { j["duration"] = 3.2e7; }},  // 1.9e9 steps of 1/60 s
        BadInput{"BeyondItsOwnStepLimit", "duration", [](Json& j) { j["max_steps"] = 30; }},  // 60 steps
        BadInput{"BadStepLimit", "max_steps", [](Json& j) { j["max_steps"] = 1e13; }},
        BadInput{"MeshEscapesAssets", "vehicle_types.car.mesh", [](Json& j) { j["vehicle_types"]["car"]["mesh"] = "../../etc/passwd"; }},
        BadInput{"AbsoluteMesh", "vehicle_types.car.mesh", [](Json& j) { j["vehicle_types"]["car"]["mesh"] = "/etc/passwd"; }}),
    [](const ::testing::TestParamInfo<BadInput>& info) { return std::string(info.param.name); });

// Bad inputs that only raw text can hold: the demo exits with 2 and names the JSON path (or,
// for a file that is no JSON, where the parser stopped).
struct BadText {
  const char* name;
  const char* path;       // expected JSON path in the message
  const char* fragment;   // expected in the message too
  std::string (*edit)(std::string);
};

class DemoBadText : public ::testing::TestWithParam<BadText> {};

TEST_P(DemoBadText, ExitsWith2NamingThePath) {
  TempDir dir;
  writeFile(dir.path() / "bad.json", GetParam().edit(smallScenario(1.0)));
  const DemoResult r = runDemo({"bad.json", "--out", "run"}, dir.path());
  EXPECT_EQ(r.exitCode, 2) << r.err;
  EXPECT_NE(r.err.find("bad.json: " + std::string(GetParam().path) + ": "), std::string::npos) << r.err;
  EXPECT_NE(r.err.find(GetParam().fragment), std::string::npos) << r.err;
  EXPECT_EQ(countLines(r.err), 1u) << r.err;
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "telemetry.csv"));
}

INSTANTIATE_TEST_SUITE_P(
    Classes, DemoBadText,
    ::testing::Values(
        BadText{"Truncated", "(root)", "unexpected end of input",
                [](std::string t) { return t.substr(0, t.find("\"formations\"")); }},
        BadText{"TruncatedInsideAnArray", "leader.controller.segments[1][2]", "unexpected end of input",
                [](std::string t) { return t.substr(0, t.find("0.03")); }},
        BadText{"DuplicateFormationName", "formations.vee", "duplicate key",
                [](std::string t) { return t.insert(t.find("\"vee\""), "\"vee\": [[-1, 1], [-1, -1], [-2, 2]],\n"); }},
        BadText{"DuplicateVehicleTypeName", "vehicle_types.car", "duplicate key",
                [](std::string t) {
                  return t.insert(t.find("\"car\": {"), "\"car\": {\"u_min\": 1, \"u_max\": 2, \"K_max\": 1, \"length\": 1, \"width\": 1, \"radius\": 1},\n");
                }},
        BadText{"NumberOverflow", "dt", "number overflow",
                [](std::string t) { return t.replace(t.find("0.016666666666666666"), 20, "1e999"); }},
        BadText{"NaNLiteral", "dt", "syntax error",
                [](std::string t) { return t.replace(t.find("0.016666666666666666"), 20, "NaN"); }}),
    [](const ::testing::TestParamInfo<BadText>& info) { return std::string(info.param.name); });

TEST(Demo, SyntaxErrorExitsWith2) {
  TempDir dir;
  writeFile(dir.path() / "syntax.json", "{\n  \"name\": \"x\",\n  \"dt\": 0.1,,\n}\n");
  const DemoResult r = runDemo({"syntax.json"}, dir.path());
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("line 3"), std::string::npos) << r.err;
}

TEST(Demo, MissingScenarioFileExitsWith2) {
  TempDir dir;
  const DemoResult r = runDemo({"does_not_exist.json"}, dir.path());
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("does_not_exist.json"), std::string::npos) << r.err;
}

TEST(Demo, UnknownFlagExitsWith2NamingItAndTheValidOnes) {
  TempDir dir;
  const DemoResult r = runDemo({"--frobnicate"}, dir.path());
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("--frobnicate"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--out"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--no-render"), std::string::npos) << r.err;
}

TEST(Demo, MissingOptionValueExitsWith2) {
  TempDir dir;
  const DemoResult r = runDemo({"--out"}, dir.path());
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("--out"), std::string::npos) << r.err;
  const DemoResult r2 = runDemo({"a.json", "b.json"}, dir.path());
  EXPECT_EQ(r2.exitCode, 2);
  const DemoResult r3 = runDemo({"--no-render=yes"}, dir.path());
  EXPECT_EQ(r3.exitCode, 2);
}

TEST(Demo, HelpExitsWith0) {
  TempDir dir;
  const DemoResult r = runDemo({"--help"}, dir.path());
  EXPECT_EQ(r.exitCode, 0);
  EXPECT_NE(r.out.find("usage: formation_demo"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--out DIR"), std::string::npos) << r.out;
}

TEST(Demo, UnusableOutputFolderExitsWith2) {
  TempDir dir;
  writeFile(dir.path() / "small.json", smallScenario(1.0));
  writeFile(dir.path() / "a_file", "not a folder");
  const DemoResult r = runDemo({"small.json", "--out", "a_file/sub"}, dir.path());
  EXPECT_EQ(r.exitCode, 2);
  EXPECT_NE(r.err.find("a_file/sub"), std::string::npos) << r.err;
  const DemoResult r2 = runDemo({"small.json", "--out", "a_file"}, dir.path());
  EXPECT_EQ(r2.exitCode, 2);
  EXPECT_NE(r2.err.find("a_file"), std::string::npos) << r2.err;
  // A folder nobody can write, root included (procfs takes no new entries).
  const DemoResult r3 = runDemo({"small.json", "--out", "/proc/self/formations_out"}, dir.path());
  EXPECT_EQ(r3.exitCode, 2);
  EXPECT_NE(r3.err.find("/proc/self/formations_out"), std::string::npos) << r3.err;
  EXPECT_EQ(countLines(r3.err), 1u) << r3.err;
}

TEST(Demo, BuiltInDefaultScenarioRuns) {
  TempDir dir;
  const DemoResult r = runDemo({}, dir.path());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir.path() / "out" / "default" / "telemetry.csv"));
  const Json s = Json::parse(readFile(dir.path() / "out" / "default" / "summary.json"));
  EXPECT_GE(s["events"]["switch_started"].get<int>(), 1) << "the default scenario shows a switch";
  EXPECT_LT(s["max_err_pos"].get<double>(), 1e-3);
  // The switching error recomputed from the telemetry: the schedule's own timing and slots on
  // the leader's path rebuilt from its rows. The summary must report that value, and it is a real
  // (nonzero, small) error.
  const Json sc = Json::parse(readFile(fs::path(FORMATIONS_ASSETS_DIR) / "scenarios" / "default.json"));
  const Schedule schedule(sc);
  const Recorded rec = readRecorded(dir.path() / "out" / "default" / "telemetry.csv", sc["followers"].size());
  double switchingErr = 0.0;
  std::size_t switchingRows = 0;
  for (std::size_t t = 0; t <= rec.steps; ++t)
    for (std::size_t i = 0; i < rec.followers; ++i) {
      if (rec.follower(t, i).mode != "switching") continue;
      bool switching = false;
      const SlotPQ ref = schedule.at(rec.follower(t, i).d, i, switching);
      switchingErr = std::max(switchingErr, rec.slotError(t, i, ref.p, ref.q));
      ++switchingRows;
    }
  EXPECT_GT(switchingRows, 1000u);
  EXPECT_GT(switchingErr, 0.0);
  EXPECT_LT(switchingErr, 1e-3);
  EXPECT_NEAR(s["max_err_pos_switching"].get<double>(), switchingErr, 1e-8);
}

TEST(Demo, AssetsFolderFromEnvironment) {
  TempDir dir;
  fs::create_directories(dir.path() / "assets" / "scenarios");
  Json j = Json::parse(smallScenario(1.0));
  j["name"] = "from env";
  writeFile(dir.path() / "assets" / "scenarios" / "default.json", j.dump());
  const DemoResult r = runDemo({"--no-render"}, dir.path(), std::nullopt, {"FORMATIONS_ASSETS_DIR=" + (dir.path() / "assets").string()});
  ASSERT_EQ(r.exitCode, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir.path() / "out" / "from_env" / "telemetry.csv"));
}

TEST(Demo, SameScenarioTwiceGivesIdenticalTelemetry) {
  TempDir dir;
  writeFile(dir.path() / "small.json", smallScenario());
  const DemoResult a = runDemo({"small.json", "--out", "a", "--no-render"}, dir.path());
  const DemoResult b = runDemo({"small.json", "--out", "b", "--no-render"}, dir.path());
  ASSERT_EQ(a.exitCode, 0) << a.err;
  ASSERT_EQ(b.exitCode, 0) << b.err;
  const std::string ta = readFile(dir.path() / "a" / "telemetry.csv"), tb = readFile(dir.path() / "b" / "telemetry.csv");
  EXPECT_GT(ta.size(), 1000u);
  EXPECT_TRUE(ta == tb) << "telemetry differs between two runs of the same binary";
}

TEST(Demo, VehicleContactExitsWith3) {
  TempDir dir;
  Json j = Json::parse(smallScenario(2.0, 2));
  j["formations"]["vee"][0] = Json::array({-8, 1});  // two 4 m x 2 m cars 1 m apart sideways
  j["formations"]["vee"][1] = Json::array({-8, 0});
  j["allow_overlapping_slots"] = true;  // the testing aid: such slots are refused otherwise
  writeFile(dir.path() / "crash.json", j.dump());
  const DemoResult r = runDemo({"crash.json", "--out", "run", "--no-render"}, dir.path());
  EXPECT_EQ(r.exitCode, 3) << r.err;
  EXPECT_NE(r.err.find("VEHICLE CONTACT"), std::string::npos) << r.err;
  const Json s = Json::parse(readFile(dir.path() / "run" / "summary.json"));
  EXPECT_GT(s["vehicle_contacts"]["steps"].get<int>(), 0);
}

TEST(Demo, VirtualLeaderHasNoBody) {
  // A follower in the leader's own place touches the leader's body, unless the leader is virtual.
  TempDir dir;
  Json j = Json::parse(smallScenario(1.0, 1));
  j["formations"]["vee"][0] = Json::array({0, 0});
  j["allow_overlapping_slots"] = true;  // the testing aid: such slots are refused otherwise
  writeFile(dir.path() / "real.json", j.dump());
  j["leader"]["virtual"] = true;
  writeFile(dir.path() / "virtual.json", j.dump());
  const DemoResult real = runDemo({"real.json", "--out", "real", "--no-render"}, dir.path());
  EXPECT_EQ(real.exitCode, 3) << real.err;
  const DemoResult virt = runDemo({"virtual.json", "--out", "virtual", "--no-render"}, dir.path());
  EXPECT_EQ(virt.exitCode, 0) << virt.err;
}

TEST(Demo, DisturbancesAndReacquireFromTheScenario) {
  // Follower 1 knocked 0.58 m and 0.05 rad out of its slot at t = 2 s: the scenario's
  // "disturbances" move it before step 121 (when t + dt/2 has passed 2 s), and its "reacquire"
  // distance decides whether it then re-acquires the slot.
  for (const bool reacquire : {true, false}) {
    TempDir dir;
    Json j = Json::parse(smallScenario(4.0));
    j["disturbances"] = Json::parse(R"([{"t": 2, "follower": 1, "offset": [0.5, -0.3, 0.05]}])");
    if (reacquire) j["reacquire"] = Json::parse(R"({"distance": 0.3})");
    writeFile(dir.path() / "d.json", j.dump());
    const DemoResult r = runDemo({"d.json", "--out", "run", "--no-render"}, dir.path());
    ASSERT_EQ(r.exitCode, 0) << r.err;
    const Json s = Json::parse(readFile(dir.path() / "run" / "summary.json"));
    EXPECT_EQ(s["events"]["disturbed"], 1);
    EXPECT_EQ(s["events"]["reacquire"], reacquire ? 1 : 0);
    const Recorded rec = readRecorded(dir.path() / "run" / "telemetry.csv", 3);
    ASSERT_EQ(rec.steps, 240u);
    // The poses alone show the jump: the only motion no car could make is f1's at step 121.
    const MotionChecker strict = checkMotion(rec, j);
    ASSERT_FALSE(strict.ok());
    for (const MotionBreach& b : strict.breaches()) {
      EXPECT_EQ(b.vehicle, 2) << b.what;
      EXPECT_EQ(b.step, 121) << b.what;
    }
    const MotionChecker exempt = checkMotion(rec, j, {{2, 121}});
    EXPECT_TRUE(exempt.ok()) << exempt.report();
    EXPECT_EQ(rec.follower(120, 1).mode, "static");
    EXPECT_EQ(rec.follower(121, 1).mode, reacquire ? "acquiring" : "static");
    // Off its slot by about the offset right after the jump.
    const double p = j["formations"]["vee"][1][0].get<double>(), q = j["formations"]["vee"][1][1].get<double>();
    EXPECT_LT(rec.slotError(120, 1, p, q), 1e-6);
    EXPECT_NEAR(rec.slotError(121, 1, p, q), std::hypot(0.5, 0.3), 0.05);
  }
}

TEST(Demo, CollisionCheckingFieldDecidesWhetherCrossingCurvesCollide) {
  // Two aircraft mirrored about the leader's line, each heading for the slot on the other side
  // (no slot assignment): their shortest curves cross at the same time. Unchecked they touch
  // (exit 3); checked, the second waits or reshapes and both arrive (exit 0).
  const Json base = Json::parse(R"({
    "name": "crossing", "dt": 0.016666666666666666, "duration": 60,
    "vehicle_types": {"aircraft": {"u_min": 30, "u_max": 120, "K_max": 0.01, "length": 17, "width": 17, "radius": 12.1}},
    "leader": {"type": "aircraft", "pose": [0, 0, 0], "controller": {"kind": "script", "segments": [[1, 60, 0]]}},
    "formations": {"pair": [[-60, -60], [-60, 60]]},
    "followers": [{"type": "aircraft", "pose": [-300, 120, -0.6]}, {"type": "aircraft", "pose": [-300, -120, 0.6]}],
    "schedule": [{"at": 0, "formation": "pair"}],
    "assign_slots": false
  })");
  for (const bool checking : {false, true}) {
    TempDir dir;
    Json j = base;
    j["collision_checking"] = checking;
    writeFile(dir.path() / "c.json", j.dump());
    const DemoResult r = runDemo({"c.json", "--out", "run", "--no-render"}, dir.path());
    EXPECT_EQ(r.exitCode, checking ? 0 : 3) << r.err;
    const Json s = Json::parse(readFile(dir.path() / "run" / "summary.json"));
    if (checking) {
      EXPECT_GE(s["events"]["acquire_conflict"].get<int>(), 1);
      EXPECT_EQ(s["events"]["acquire_completed"], 2);
    } else {
      EXPECT_EQ(s["events"]["acquire_conflict"], 0) << "nothing checks the curves";
      EXPECT_GT(s["vehicle_contacts"]["steps"].get<int>(), 0);
    }
  }
}

// Starts a long run, waits until it is stepping (its telemetry has reached the disk), and
// sends `signo`; the demo must stop at the next step and leave complete files. The follower is
// knocked 1 cm aside every second of the first hour, so that events keep coming when it stops.
void interruptLongRun(int signo, int expectedExit) {
  TempDir dir;
  Json scene = Json::parse(smallScenario(360000.0, 1));  // 2.16e7 steps: far longer than the test waits
  constexpr int kDisturbances = 3600;
  for (int j = 1; j <= kDisturbances; ++j)
    scene["disturbances"].push_back({{"t", j}, {"follower", 0}, {"offset", {0.0, j % 2 ? 0.01 : -0.01, 0.0}}});
  writeFile(dir.path() / "long.json", scene.dump());
  DemoProcess p({"long.json", "--out", "run", "--no-render"}, dir.path(), dir.path());
  // The run writes into run/partial/ until it commits.
  const fs::path tmp = dir.path() / "run" / "partial" / "telemetry.csv.tmp";
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  std::error_code ec;
  while (!(fs::exists(tmp, ec) && fs::file_size(tmp, ec) > 0) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  ASSERT_TRUE(fs::exists(tmp, ec)) << "the run did not start writing within 30 s";
  p.sendSignal(signo);
  const DemoResult r = p.wait();
  EXPECT_EQ(r.exitCode, expectedExit) << r.err;
  EXPECT_NE(r.err.find("interrupted"), std::string::npos) << r.err;

  const fs::path csv = dir.path() / "run" / "telemetry.csv";
  ASSERT_TRUE(fs::exists(csv));
  EXPECT_FALSE(fs::exists(tmp));
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "partial"));
  const std::string text = readFile(csv);
  ASSERT_FALSE(text.empty());
  EXPECT_EQ(text.back(), '\n') << "the last row is complete";
  std::string header;
  const auto rows = readTelemetry(csv, &header);  // fails on any line without 15 fields
  EXPECT_EQ(header, kHeader);
  ASSERT_GT(rows.size(), 2u);
  EXPECT_EQ(rows.size() % 2, 0u) << "leader and follower rows of every step";
  const long long lastStep = rows.back().step;
  EXPECT_LT(lastStep, 21600000);
  EXPECT_EQ(rows.size(), static_cast<std::size_t>(lastStep + 1) * 2);

  const Json s = Json::parse(readFile(dir.path() / "run" / "summary.json"));
  EXPECT_EQ(s["interrupted"], true);
  EXPECT_EQ(s["steps"].get<long long>(), lastStep);

  // events.csv, staged as the telemetry: whole, with every event up to the last step. The
  // disturbance at t = j s is reported in the state of step 60 j, before step 60 j + 1 moves it.
  EXPECT_FALSE(fs::exists(dir.path() / "run" / "events.csv.tmp"));
  const std::vector<EventRow> events = readEvents(dir.path() / "run" / "events.csv");
  long long expected = 0;
  for (int j = 1; j <= kDisturbances; ++j) expected += 60LL * j + 1 <= lastStep;
  ASSERT_GT(expected, 0) << "the run stopped before the first disturbance: step " << lastStep;
  ASSERT_EQ(static_cast<long long>(events.size()), expected) << "step " << lastStep;
  EXPECT_EQ(s["events"]["disturbed"].get<long long>(), expected);
  for (std::size_t k = 0; k < events.size(); ++k) {
    const EventRow& e = events[k];
    const long long j = static_cast<long long>(k) + 1;
    EXPECT_EQ(e.kind, "disturbed");
    EXPECT_EQ(e.vehicle, "f0");
    EXPECT_EQ(e.step, 60 * j);
    EXPECT_EQ(e.b, j % 2 ? 0.01 : -0.01);
  }
}

TEST(Demo, SigintStopsWithCompleteFilesAndExit130) { interruptLongRun(SIGINT, 130); }
TEST(Demo, SigtermStopsWithCompleteFilesAndExit143) { interruptLongRun(SIGTERM, 143); }

}  // namespace
