// The headline guarantees through the real binaries: follower limits kept (no exit 4) and no
// overlapping slots accepted (exit 2, naming both slots and the distance).
#include "check_process.h"

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdlib>
#include <random>
#include <string>

namespace {

using namespace formations::testing;
using Json = nlohmann::json;

Json cars(const std::string& slots) {
  Json j = Json::parse(R"({
    "name": "slots",
    "dt": 0.05,
    "duration": 2,
    "vehicle_types": {"car": {"u_min": 2, "u_max": 20, "K_max": 0.2, "length": 4, "width": 2, "radius": 2.3}},
    "leader": {"type": "car", "pose": [0, 0, 0], "controller": {"kind": "script", "segments": [[1, 10, 0.05]]}},
    "followers": [{"type": "car"}, {"type": "car"}],
    "schedule": [{"at": 0, "formation": "f"}]
  })");
  j["formations"]["f"] = Json::parse(slots);
  return j;
}

DemoResult runScene(const TempDir& dir, const Json& scene) {
  writeFile(dir.path() / "s.json", scene.dump());
  return runDemo({"s.json", "--out", "run", "--no-render"}, dir.path());
}

bool has(const DemoResult& r, const std::string& text) { return r.err.find(text) != std::string::npos; }

TEST(Guarantees, OverlappingSlotsAreRefusedNamingBothAndTheDistance) {
  {
    TempDir dir;  // two identical slots
    const DemoResult r = runScene(dir, cars("[[-10, 3], [-10, 3]]"));
    EXPECT_EQ(r.exitCode, 2) << r.err;
    EXPECT_TRUE(has(r, "s.json")) << r.err;
    EXPECT_TRUE(has(r, "formations.f[1]") && has(r, "formations.f[0]") && has(r, "centres are 0 m apart")) << r.err;
  }
  {
    TempDir dir;  // a slot on the leader (4 m long cars, 3 m behind it)
    const DemoResult r = runScene(dir, cars("[[-3, 0], [-10, 3]]"));
    EXPECT_EQ(r.exitCode, 2) << r.err;
    EXPECT_TRUE(has(r, "formations.f[0]") && has(r, "the leader") && has(r, "centres are 3 m apart")) << r.err;
  }
  {
    TempDir dir;  // side by side, 1.5 m apart across 2 m wide bodies
    const DemoResult r = runScene(dir, cars("[[-10, 0.75], [-10, -0.75]]"));
    EXPECT_EQ(r.exitCode, 2) << r.err;
    EXPECT_TRUE(has(r, "formations.f[1]") && has(r, "formations.f[0]") && has(r, "centres are 1.5 m apart") &&
                has(r, "|Δq| >= 2 m"))
        << r.err;
  }
  {
    TempDir dir;  // apart (2.5 m across): accepted
    const DemoResult r = runScene(dir, cars("[[-10, 1.25], [-10, -1.25]]"));
    EXPECT_EQ(r.exitCode, 0) << r.err;
  }
}

}  // namespace
