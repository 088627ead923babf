// events.csv through the real binaries: every event of an acquisition scene with collision
// checking, checked against summary.json's totals, the telemetry's rows and modes, the scenario's
// disturbance and the lines the demo prints; the same bytes from both tools, twice, at any
// thread count and whatever the telemetry flags select.
#include "check_process.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <cstdio>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

namespace {

using namespace formations::testing;
using Json = nlohmann::json;

// A leader and five cars acquiring a vee from scattered starts, collision checking on (the
// default), one follower knocked out of its slot at t = 120 s and acquiring it again: 180 s,
// 10 800 steps, about 60 events of nine kinds, more than the demo prints.
fs::path acquisitionScene() { return fs::path(FORMATIONS_SOURCE_DIR) / "assets" / "scenarios" / "paper_fig1_acquire.json"; }

// Per step: the t and d fields of the leader's telemetry row, as written.
std::map<long long, std::pair<std::string, std::string>> leaderTimeAndDistance(const fs::path& telemetry) {
  std::map<long long, std::pair<std::string, std::string>> by;
  std::istringstream in(readFile(telemetry));
  std::string line;
  std::getline(in, line);
  while (std::getline(in, line)) {
    const std::vector<std::string> f = csvFields(line);
    if (f.size() == 15 && f[2] == "leader") by[std::stoll(f[0])] = {f[1], f[10]};
  }
  return by;
}

// The steps at which a follower's telemetry mode changes from `from` to `to`, as (step, id).
std::set<std::pair<long long, std::string>> modeChanges(const std::vector<Row>& rows, const std::string& from, const std::string& to) {
  std::set<std::pair<long long, std::string>> out;
  for (const auto& [id, own] : followerRows(rows))
    for (std::size_t k = 1; k < own.size(); ++k)
      if (own[k - 1].mode == from && own[k].mode == to) out.insert({own[k].step, id});
  return out;
}

std::set<std::pair<long long, std::string>> eventsOfKind(const std::vector<EventRow>& events, const std::string& kind) {
  std::set<std::pair<long long, std::string>> out;
  for (const EventRow& e : events)
    if (e.kind == kind) out.insert({e.step, e.vehicle});
  return out;
}

TEST(EventsCsv, EveryEventOfAnAcquisitionSceneAgreesWithSummaryAndTelemetry) {
  TempDir dir;
  const Json scene = Json::parse(readFile(acquisitionScene()));
  const DemoResult r = runDemo({acquisitionScene().string(), "--out", "run", "--no-render"}, dir.path());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  const fs::path out = dir.path() / "run";
  EXPECT_FALSE(fs::exists(out / "events.csv.tmp"));
  EXPECT_NE(r.out.find("run/events.csv ("), std::string::npos) << r.out;
  const std::vector<EventRow> events = readEvents(out / "events.csv");
  const Json summary = Json::parse(readFile(out / "summary.json"));
  EXPECT_FALSE(summary.contains("events_dropped")) << "the team's store kept every event";

  // Every kind summary.json counts, with its count; no kind it does not know.
  std::map<std::string, long long> counted;
  for (const EventRow& e : events) ++counted[e.kind];
  for (const auto& [kind, n] : summary["events"].items()) {
    EXPECT_EQ(counted.count(kind) ? counted[kind] : 0, n.get<long long>()) << kind;
    counted.erase(kind);
  }
  EXPECT_TRUE(counted.empty()) << counted.begin()->first << " is no kind summary.json knows";
  ASSERT_GT(events.size(), 40u) << "more than the demo prints";
  EXPECT_GE(summary["events"]["acquire_conflict"].get<int>(), 1) << "collision checking is on and found conflicts";

  // Rows in step order, each at a step of the run with the leader's t and d of that step, text for text.
  const auto leader = leaderTimeAndDistance(out / "telemetry.csv");
  const std::size_t followers = scene["followers"].size();
  long long previous = 0;
  for (const EventRow& e : events) {
    EXPECT_GE(e.step, previous) << e.kind << " at step " << e.step;
    previous = e.step;
    ASSERT_TRUE(leader.count(e.step)) << "no telemetry at step " << e.step;
    EXPECT_EQ(e.tText, leader.at(e.step).first) << e.kind << " at step " << e.step;
    EXPECT_EQ(e.dText, leader.at(e.step).second) << e.kind << " at step " << e.step;
    const bool follower = e.vehicle.size() > 1 && e.vehicle[0] == 'f' && std::stoul(e.vehicle.substr(1)) < followers;
    EXPECT_TRUE(e.vehicle == "leader" || follower) << e.vehicle;
  }

  // The scenario's one disturbance: f2 moved by (25, -15) at t = 120 s, reported in the state
  // before the step that first passes it.
  const auto disturbed = std::find_if(events.begin(), events.end(), [](const EventRow& e) { return e.kind == "disturbed"; });
  ASSERT_NE(disturbed, events.end());
  const Json& d = scene["disturbances"][0];
  EXPECT_EQ(disturbed->vehicle, "f" + std::to_string(d["follower"].get<int>()));
  EXPECT_EQ(disturbed->a, d["offset"][0].get<double>());
  EXPECT_EQ(disturbed->b, d["offset"][1].get<double>());
  EXPECT_NEAR(disturbed->t, d["t"].get<double>(), 1e-9);

  // The telemetry's modes: a follower becomes static exactly where it completes an acquisition,
  // and leaves static where it re-acquires.
  const std::vector<Row> rows = readTelemetry(out / "telemetry.csv");
  EXPECT_EQ(eventsOfKind(events, "acquire_completed"), modeChanges(rows, "acquiring", "static"));
  EXPECT_EQ(eventsOfKind(events, "reacquire"), modeChanges(rows, "static", "acquiring"));
  EXPECT_EQ(eventsOfKind(events, "acquire_completed").size(), followers + 1);

  // The first 40, in the same order and with the same values, are the lines the demo printed.
  std::string printed;
  for (std::size_t k = 0; k < 40; ++k) {
    const EventRow& e = events[k];
    char line[256];
    std::snprintf(line, sizeof line, "formation_demo: event step %lld t %.6g s: %s%s (%.9g, %.9g)\n", e.step, e.t, e.kind.c_str(),
                  e.vehicle == "leader" ? "" : (" " + e.vehicle).c_str(), e.a, e.b);
    printed += line;
  }
  std::string shown;
  std::istringstream err(r.err);
  for (std::string line; std::getline(err, line);)
    if (line.rfind("formation_demo: event step ", 0) == 0) shown += line + "\n";
  EXPECT_EQ(shown, printed);
  EXPECT_NE(r.err.find("... " + std::to_string(events.size() - 40) + " more events not shown (in events.csv)"), std::string::npos)
      << r.err;
}

TEST(EventsCsv, TheSameBytesTwiceFromBothToolsForAnyThreadCountAndTelemetryFlags) {
  TempDir dir;
  Json scene = Json::parse(readFile(acquisitionScene()));
  scene["parallel_min_followers"] = 1;  // threads advance even these five followers
  writeFile(dir.path() / "scene.json", scene.dump());
  struct Run {
    std::string exe;
    std::vector<std::string> args;
  };
  const std::vector<Run> runs = {
      {FORMATIONS_DEMO_EXE, {"scene.json", "--out", "a", "--no-render", "--threads", "1"}},
      {FORMATIONS_DEMO_EXE, {"scene.json", "--out", "b", "--no-render", "--threads", "1"}},
      {FORMATIONS_DEMO_EXE, {"scene.json", "--out", "c", "--no-render", "--threads", "2"}},
      {FORMATIONS_CHECK_EXE, {"scene.json", "--out", "d", "--threads", "2"}},
      // The telemetry flags thin telemetry.csv only.
      {FORMATIONS_DEMO_EXE, {"scene.json", "--out", "e", "--no-render", "--telemetry-every", "7", "--telemetry-vehicles", "f0"}},
  };
  for (const Run& run : runs) {
    const ProgramResult r = runProgram(run.exe, run.args, dir.path());
    ASSERT_EQ(r.exitCode, 0) << run.args[2] << ": " << r.err;
  }
  const std::string a = readFile(dir.path() / "a" / "events.csv");
  EXPECT_GT(a.size(), 4000u);
  for (const char* other : {"b", "c", "d", "e"}) EXPECT_TRUE(a == readFile(dir.path() / other / "events.csv")) << other;
  EXPECT_TRUE(readFile(dir.path() / "a" / "telemetry.csv") == readFile(dir.path() / "d" / "telemetry.csv"));
}

}  // namespace
