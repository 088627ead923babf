// Scenario loading and validation (one test per class of bad input), the shipped assets, and
// telemetry round-trips.
#include <formations/scenario/events_csv.h>
#include <formations/scenario/scenario.h>
#include <formations/scenario/telemetry.h>

#include <gtest/gtest.h>

#include "csv_fields.h"
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <sstream>
#include <string>
#include <vector>

#include <unistd.h>

#include "reference_geometry.h"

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
  EXPECT_EQ(sc.team.planBudget, 6);          // the defaults
  EXPECT_EQ(sc.collisionInflation, 0.25);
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
  j["plan_budget"] = 3;
  j["collision_inflation"] = 0.225;
  j["history_margin"] = 80.5;
  j["leader"]["virtual"] = true;
  j["vehicle_types"]["aircraft"]["height"] = 4;
  j["vehicle_types"]["aircraft"]["mesh"] = "aircraft.obj";
  j["schedule"][1]["p_profile"] = "linear";
  const auto sc = parseScenario(j.dump(), kFile);
  EXPECT_EQ(sc.seed, 42u);
  EXPECT_EQ(sc.team.piecesPerStep, 8);
  EXPECT_EQ(sc.team.planBudget, 3);
  EXPECT_EQ(sc.collisionInflation, 0.225);
  EXPECT_EQ(sc.team.historyMargin, 80.5);
  EXPECT_TRUE(sc.virtualLeader);
  EXPECT_EQ(sc.team.vehicleTypes[0].height, 4.0);
  EXPECT_EQ(sc.team.vehicleTypes[0].mesh, "aircraft.obj");
  EXPECT_EQ(sc.team.schedule[1].profile, formations::PProfile::kLinear);
}

// The leader poses of `steps` steps of a team built from `spec`, with its controller replaced by
// `controller` when one is given.
std::vector<formations::geometry::Pose2> leaderRun(formations::TeamSpec spec, double dt, int steps,
                                                   std::shared_ptr<formations::control::LeaderController> controller = nullptr) {
  if (controller) spec.controller = std::move(controller);
  formations::Team team(std::move(spec));
  std::vector<formations::geometry::Pose2> poses;
  for (int k = 0; k < steps; ++k) {
    team.step(dt);
    poses.push_back(team.leaderPose());
  }
  return poses;
}

bool sameRun(const std::vector<formations::geometry::Pose2>& a, const std::vector<formations::geometry::Pose2>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t k = 0; k < a.size(); ++k)
    if (a[k].x != b[k].x || a[k].y != b[k].y || a[k].theta != b[k].theta) return false;
  return true;
}

Json waypointScenario() {
  Json j = validScenario();
  j["leader"]["controller"] = Json::parse(R"({"kind": "waypoints", "targets": [[1000, 0], [1000, 1000]],
      "loop": true, "gains": [0.02, 0.001, 0.002], "arrive_radius": 300, "slow_radius": 900})");
  j["duration"] = 60;
  return j;
}

TEST(ScenarioParse, WaypointControllerWithGains) {
  // The parsed controller drives the leader exactly as one built here with the file's targets,
  // gains, radii and loop flag; and a controller that differs in any one of them drives it
  // differently within the run (so the comparison sees each field).
  const auto sc = parseScenario(waypointScenario().dump(), kFile);
  ASSERT_TRUE(sc.team.controller);
  using formations::control::WaypointController;
  using formations::control::WaypointParams;
  const std::vector<Eigen::Vector2d> targets{{1000, 0}, {1000, 1000}};
  WaypointParams expected;
  expected.kp = 0.02;
  expected.ki = 0.001;
  expected.kd = 0.002;
  expected.arriveRadius = 300;
  expected.slowRadius = 900;
  expected.loop = true;
  const int steps = 3600;  // 60 s: both targets reached, and looped back to the first
  const auto parsed = leaderRun(sc.freshTeamSpec(), sc.dt, steps);
  EXPECT_TRUE(sameRun(parsed, leaderRun(sc.freshTeamSpec(), sc.dt, steps, std::make_shared<WaypointController>(targets, expected))));
  struct Change {
    const char* field;
    void (*apply)(WaypointParams&);
  };
  const Change changes[] = {{"kp", [](WaypointParams& p) { p.kp *= 1.1; }},
                            {"ki", [](WaypointParams& p) { p.ki *= 1.1; }},
                            {"kd", [](WaypointParams& p) { p.kd *= 1.1; }},
                            {"arrive_radius", [](WaypointParams& p) { p.arriveRadius = 250; }},
                            {"slow_radius", [](WaypointParams& p) { p.slowRadius = 1000; }},
                            {"loop", [](WaypointParams& p) { p.loop = false; }}};
  for (const Change& c : changes) {
    WaypointParams other = expected;
    c.apply(other);
    EXPECT_FALSE(sameRun(parsed, leaderRun(sc.freshTeamSpec(), sc.dt, steps, std::make_shared<WaypointController>(targets, other))))
        << c.field << " makes no difference within the run";
  }
  std::vector<Eigen::Vector2d> otherTargets = targets;
  otherTargets[1].y() = 1100;
  EXPECT_FALSE(sameRun(parsed, leaderRun(sc.freshTeamSpec(), sc.dt, steps, std::make_shared<WaypointController>(otherTargets, expected))));
}

TEST(ScenarioParse, FreshTeamSpecHasItsOwnController) {
  // The waypoint controller keeps state (current target, PID integral and previous error), so
  // a controller shared by two teams shows: the second team, run after the first, starts from
  // the first's state. Fresh specs must not share it.
  const auto sc = parseScenario(waypointScenario().dump(), kFile);
  const formations::TeamSpec a = sc.freshTeamSpec(), b = sc.freshTeamSpec();
  EXPECT_NE(a.controller, b.controller);
  EXPECT_NE(a.controller, sc.team.controller);
  const auto first = leaderRun(a, sc.dt, 600), second = leaderRun(b, sc.dt, 600);
  EXPECT_TRUE(sameRun(first, second)) << "two teams from one scenario ran differently";
  // The same check with one controller shared does fail: it can tell.
  const auto again = leaderRun(a, sc.dt, 600);  // a's controller, already run by `first`
  EXPECT_FALSE(sameRun(first, again)) << "a shared stateful controller went unnoticed";
}

TEST(ScenarioParse, AcquisitionFieldsAreReadAndUsed) {
  Json j = validScenario();
  j["collision_checking"] = false;
  j["assign_slots"] = false;
  j["reacquire"] = Json::parse(R"({"distance": 2.5, "heading": 0.2})");
  j["disturbances"] = Json::parse(R"([{"t": 1, "follower": 2, "offset": [2, -1, 0.1]},
                                      {"t": 3.5, "follower": 0, "offset": [0, 0.5, -0.05]}])");
  const auto sc = parseScenario(j.dump(), kFile);
  EXPECT_FALSE(sc.collisionChecking);
  EXPECT_FALSE(sc.team.assignSlots);
  EXPECT_EQ(sc.team.reacquireDistance, 2.5);
  EXPECT_EQ(sc.team.reacquireHeading, 0.2);
  ASSERT_EQ(sc.disturbances.size(), 2u);
  EXPECT_EQ(sc.disturbances[0].t, 1.0);
  EXPECT_EQ(sc.disturbances[0].follower, 2u);
  EXPECT_EQ(sc.disturbances[0].dx, 2.0);
  EXPECT_EQ(sc.disturbances[0].dy, -1.0);
  EXPECT_EQ(sc.disturbances[0].dtheta, 0.1);
  EXPECT_EQ(sc.disturbances[1].t, 3.5);
  EXPECT_EQ(sc.disturbances[1].follower, 0u);
  EXPECT_EQ(sc.disturbances[1].dtheta, -0.05);
  // The defaults.
  const auto plain = parseScenario(validScenario().dump(), kFile);
  EXPECT_TRUE(plain.collisionChecking);
  EXPECT_TRUE(plain.team.assignSlots);
  EXPECT_EQ(plain.team.reacquireDistance, 1.0);
  EXPECT_EQ(plain.team.reacquireHeading, 0.1);
  EXPECT_TRUE(plain.disturbances.empty());

  // reacquire: 2 m off is within 2.5 m (no re-acquisition), beyond the default 1 m.
  for (const bool wide : {true, false}) {
    formations::Team team(wide ? sc.freshTeamSpec() : plain.freshTeamSpec());
    team.step(sc.dt);
    team.disturb(1, 2.0, 0.0, 0.0);
    for (int k = 0; k < 5; ++k) team.step(sc.dt);
    EXPECT_EQ(team.eventTotal(formations::EventKind::kReacquire), wide ? 0 : 1) << (wide ? "2.5 m" : "default");
  }
  // assign_slots: two followers starting each near the other's slot keep their own with false.
  Json swapped = j;
  swapped.erase("disturbances");
  swapped["followers"][0]["pose"] = Json::array({-60, -60, 0});  // slot 1 of the vee
  swapped["followers"][1]["pose"] = Json::array({-60, 60, 0});   // slot 0
  for (const bool assign : {false, true}) {
    swapped["assign_slots"] = assign;
    const formations::Team team(parseScenario(swapped.dump(), kFile).freshTeamSpec());
    EXPECT_EQ(team.followers()[0].slot, assign ? 1 : 0);
    EXPECT_EQ(team.followers()[1].slot, assign ? 0 : 1);
  }
}

TEST(ScenarioErrors, BadAcquisitionFields) {
  Json j = validScenario();
  j["collision_checking"] = "yes";
  expectError(j, "collision_checking", "true or false");
  j = validScenario();
  j["assign_slots"] = 1;
  expectError(j, "assign_slots", "true or false");
  j = validScenario();
  j["reacquire"] = Json::parse(R"({"distanc": 2})");
  expectError(j, "reacquire.distanc", "unknown key");
  j = validScenario();
  j["disturbances"] = Json::parse(R"([{"t": 2, "follower": 0, "offset": [1, 0, 0]}, {"t": 1, "follower": 0, "offset": [1, 0, 0]}])");
  expectError(j, "disturbances[1].t", "time order");
  j = validScenario();
  j["disturbances"] = Json::parse(R"([{"t": 1, "follower": 4, "offset": [1, 0, 0]}])");
  expectError(j, "disturbances[0].follower", "[0, 4)");
  j = validScenario();
  j["disturbances"] = Json::parse(R"([{"t": 9, "follower": 0, "offset": [1, 0, 0]}])");
  expectError(j, "disturbances[0].t", "duration");
  j = validScenario();
  j["disturbances"] = Json::parse(R"([{"t": 1, "follower": 0, "offset": [1, 0]}])");
  expectError(j, "disturbances[0].offset", "3 numbers");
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
  j["plan_budget"] = 0;
  expectError(j, "plan_budget", "must be an integer in [1, 1000000] (first-plan attempts per step), got 0");
  j = validScenario();
  j["plan_budget"] = 2.5;
  expectError(j, "plan_budget", "integer");
  for (const double bad : {0.0, -0.1, 1.5}) {
    j = validScenario();
    j["collision_inflation"] = bad;
    expectError(j, "collision_inflation", "must be a number in (0, 1]");
  }
  j = validScenario();
  j["collision_inflation"] = "big";
  expectError(j, "collision_inflation", "number");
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
    const auto f = formations::testing::csvFields(line);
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

TEST(Telemetry, AWriterNeverClosedLeavesTheEarlierFileAlone) {
  // A run that fails unwinds past its writer: the half-written rows must not replace the
  // complete file an earlier run left under the final name.
  const fs::path dir = tempDir("telemetry_abandoned");
  const fs::path csv = dir / "telemetry.csv";
  const std::string earlier = "step,t\n0,0\n1,0.5\n";
  { std::ofstream(csv, std::ios::binary) << earlier; }
  formations::Team team(parseScenario(validScenario().dump(), "abandoned.json").freshTeamSpec());
  {
    formations::scenario::TelemetryWriter writer(csv);
    writer.write(team);
  }
  std::ifstream in(csv, std::ios::binary);
  const std::string now((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_EQ(now, earlier);
  EXPECT_FALSE(fs::exists(dir / "telemetry.csv.tmp"));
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

// A follower's ground-truth error computed here: its reference (p, q) on the leader's path
// rebuilt from the leader's applied controls (tests/reference_geometry.h), not the library's path.
struct IndependentTruth {
  formations::testing::RefPath path;
  double d;
  explicit IndependentTruth(const formations::Team& team)
      : path({team.leaderPose().x, team.leaderPose().y, team.leaderPose().theta}, team.leaderDistance()),
        d(team.leaderDistance()) {}
  void afterStep(const formations::Team& team, double dt) {
    path.append(team.leaderControls().K, team.leaderControls().u * dt);
    d += team.leaderControls().u * dt;
  }
  double errPos(const formations::Team& team, std::size_t i) const {
    const auto& f = team.followers()[i];
    double x = 0, y = 0;
    path.pointAt(d + f.reference.p, f.reference.q, x, y);
    return std::hypot(f.pose.x - x, f.pose.y - y);
  }
  double errTheta(const formations::Team& team, std::size_t i) const {
    const auto& f = team.followers()[i];
    return formations::testing::wrap(f.pose.theta - path.poseAt(d + f.reference.p).th);
  }
};

TEST(Telemetry, GroundTruthAgreesWithAnIndependentOne) {
  const auto sc = parseScenario(validScenario().dump(), kFile);
  formations::Team team(sc.freshTeamSpec());
  IndependentTruth truth(team);
  // At t = 0 every follower sits in its slot on the straight prehistory: zero, exactly.
  for (std::size_t i = 0; i < team.followers().size(); ++i) {
    EXPECT_EQ(truth.errPos(team, i), 0.0);
    EXPECT_EQ(formations::scenario::groundTruth(team, i).errPos, 0.0);
    EXPECT_EQ(formations::scenario::groundTruth(team, i).errTheta, 0.0);
  }
  // Through the switch at 400 m (the leader turning under it): the library's value is the
  // independent one, and the static error stays small.
  double maxBefore = 0.0, maxSwitching = 0.0, maxAfter = 0.0;
  bool switched = false;
  for (int k = 0; k < 840; ++k) {
    team.step(sc.dt);
    truth.afterStep(team, sc.dt);
    for (std::size_t i = 0; i < team.followers().size(); ++i) {
      const auto g = formations::scenario::groundTruth(team, i);
      const double mine = truth.errPos(team, i);
      ASSERT_NEAR(g.errPos, mine, 1e-9) << "step " << k + 1 << " follower " << i;
      ASSERT_NEAR(g.errTheta, truth.errTheta(team, i), 1e-10) << "step " << k + 1 << " follower " << i;
      const bool switching = team.followers()[i].mode == formations::FollowerMode::kSwitching;
      switched = switched || switching;
      double& worst = switching ? maxSwitching : switched ? maxAfter : maxBefore;
      worst = std::max(worst, mine);
    }
  }
  EXPECT_LT(maxBefore, 1e-9);
  EXPECT_GT(maxSwitching, 0.0);
  EXPECT_LT(maxSwitching, 1e-3);
  EXPECT_LT(maxAfter, 1e-5) << "static again, keeping what the switch's pieces left";
}

TEST(Summary, WritesEveryFieldAtomically) {
  Json js = validScenario();
  js["duration"] = 14;  // 840 m: the switch at 400 m over 300 m completes
  const auto sc = parseScenario(js.dump(), kFile);
  formations::Team team(sc.freshTeamSpec());
  formations::scenario::SummaryBuilder summary;
  IndependentTruth truth(team);
  summary.observe(team);
  std::vector<double> maxErr(team.followers().size(), 0.0);
  for (std::int64_t k = 0; k < sc.steps(); ++k) {
    team.step(sc.dt);
    truth.afterStep(team, sc.dt);
    summary.observe(team);
    for (std::size_t i = 0; i < team.followers().size(); ++i) maxErr[i] = std::max(maxErr[i], truth.errPos(team, i));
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
    EXPECT_NEAR(f["final_err_pos"].get<double>(), truth.errPos(team, i), 1e-9);
    EXPECT_NEAR(f["max_err_pos"].get<double>(), maxErr[i], 1e-9);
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

// The lines of a file.
std::vector<std::string> fileLines(const fs::path& file) {
  std::ifstream in(file);
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

TEST(EventWriter, RowsAreTheStoredEventsAndWhatTheStoreDroppedIsCountedAndReported) {
  const auto sc = parseScenario(validScenario().dump(), kFile);
  formations::Team team(sc.freshTeamSpec());
  const fs::path dir = tempDir("events_csv");
  formations::scenario::EventWriter events(dir / "events.csv");
  // 5000 refused steps: one invalid_step event each, more than the team's store holds.
  constexpr std::int64_t kReported = 5000;
  for (std::int64_t k = 0; k < kReported; ++k) team.step(-0.5);
  const auto kept = static_cast<std::int64_t>(team.events().size());
  ASSERT_LT(kept, kReported) << "the store is bounded";
  events.write(team);
  team.clearEvents();
  EXPECT_EQ(events.rows(), kept);
  EXPECT_EQ(events.dropped(), kReported - kept);
  EXPECT_FALSE(fs::exists(dir / "events.csv")) << "only a closed writer has a file";
  events.close();
  EXPECT_FALSE(fs::exists(dir / "events.csv.tmp"));
  const std::vector<std::string> lines = fileLines(dir / "events.csv");
  ASSERT_EQ(static_cast<std::int64_t>(lines.size()), 1 + kept);
  EXPECT_EQ(lines[0], "step,t,d,kind,vehicle,a,b");
  for (std::size_t k = 1; k < lines.size(); ++k) ASSERT_EQ(lines[k], "0,0,0,invalid_step,leader,-0.5,0") << k;

  // summary.json says how many events.csv lacks, and only a run that lacks some has the key.
  formations::scenario::SummaryBuilder summary;
  summary.observe(team);
  summary.write(dir / "whole.json", team, sc.name, 0, 0, 0.0, false);
  summary.setEventsDropped(events.dropped());
  summary.write(dir / "summary.json", team, sc.name, 0, 0, 0.0, false);
  std::ifstream whole(dir / "whole.json"), in(dir / "summary.json");
  const Json w = Json::parse(whole), j = Json::parse(in);
  EXPECT_FALSE(w.contains("events_dropped"));
  EXPECT_EQ(j["events_dropped"], kReported - kept);
  EXPECT_EQ(j["events"]["invalid_step"], kReported) << "the totals count every event";
  fs::remove_all(dir);
}

TEST(EventWriter, AnEventOfAStepNotWrittenIsRefusedAndAnUnclosedWriterLeavesNoFile) {
  const auto sc = parseScenario(validScenario().dump(), kFile);
  formations::Team team(sc.freshTeamSpec());
  const fs::path dir = tempDir("events_csv_refused");
  {
    formations::scenario::EventWriter events(dir / "events.csv");
    events.write(team);
    team.step(sc.dt);
    events.write(team);
    team.disturb(0, 0.1, 0.2, 0.0);  // an event of step 1, between steps
    team.step(sc.dt);
    events.write(team);  // step 2: the disturbance has step 1's d
    team.clearEvents();
    team.step(sc.dt);
    team.disturb(1, 0.1, 0.2, 0.0);  // step 3, not written
    team.step(sc.dt);
    team.step(sc.dt);
    EXPECT_THROW(events.write(team), std::logic_error) << "step 3 was never written, so its d is unknown";
    EXPECT_EQ(events.rows(), 1);
  }
  EXPECT_FALSE(fs::exists(dir / "events.csv"));
  EXPECT_FALSE(fs::exists(dir / "events.csv.tmp"));
  fs::remove_all(dir);
}

}  // namespace
