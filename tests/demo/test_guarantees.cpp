// The headline guarantees through the real binaries: follower limits kept (no exit 4), no
// overlapping slots accepted (exit 2, naming both slots and the distance), and a property test
// over random valid scenarios.
//
// The property test writes scenes from a generator (random vehicle types and limits, leaders
// with scripts or waypoints, formations on a grid of cells at least one body apart, followers
// in their slots or anywhere around, schedules of switches, collision checking on or off) and
// runs formation_check on each. It asserts: exit 0, never 1 or 4 (limits, checked by
// formation_check from the reported controls of every step), never 2 (the generator makes
// valid scenes) and never a crash; and no contacts (formation_check --no-contacts, exit 3)
// where collision checking is on and every body starts apart (a follower away from its slot
// with two turning radii of room to every other body), switches whose (p, q) profiles bring two
// followers within a body of each other included: switches are checked too.
//   FORMATIONS_RANDOM_SCENES=N   scenes to run (default 150: the CI case, about 30 s)
//   FORMATIONS_RANDOM_SEED=S     first seed (default 1); scene k uses seed S + k
//   FORMATIONS_CHECK=PATH        another formation_check binary (default: the build's)
// The long check is the same case with 5000 scenes: ctest -L random_sweep (left out of
// scripts/test), or FORMATIONS_RANDOM_SCENES=N with any N.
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

// --- the generator

struct Body {
  double x, y, th, length, width;
  double turn = 0.0;  // turning radius 1/K_max, m (0: it holds its slot from the start)
};

bool bodiesOverlap(const Body& a, const Body& b) {
  // Separating axes of two boxes (with a 1 cm margin: "apart" means clearly apart).
  const double ax[4][2] = {{std::cos(a.th), std::sin(a.th)}, {-std::sin(a.th), std::cos(a.th)},
                           {std::cos(b.th), std::sin(b.th)}, {-std::sin(b.th), std::cos(b.th)}};
  auto radius = [](const Body& o, const double* n) {
    return 0.5 * o.length * std::abs(std::cos(o.th) * n[0] + std::sin(o.th) * n[1]) +
           0.5 * o.width * std::abs(-std::sin(o.th) * n[0] + std::cos(o.th) * n[1]);
  };
  for (const auto& n : ax)
    if (std::abs((b.x - a.x) * n[0] + (b.y - a.y) * n[1]) > radius(a, n) + radius(b, n) + 0.01) return false;
  return true;
}

struct Generated {
  Json scene;
  bool apart = true;     // every body starts clear of every other
  bool checking = true;  // collision checking on
  bool switchesClear = true;  // no two followers' switch profiles come within a body of each other (counted)
};

Generated randomScene(std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  auto uni = [&](double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng); };
  auto pick = [&](int n) { return static_cast<int>(rng() % static_cast<std::uint64_t>(n)); };
  Generated g;
  Json& j = g.scene;
  j["name"] = "random " + std::to_string(seed);
  const double dts[] = {0.05, 0.1, 1.0 / 30.0, 1.0 / 60.0};
  j["dt"] = dts[pick(4)];
  j["duration"] = std::round(uni(10.0, 40.0));
  // Types whose speed ranges share a common speed v0 (else no leader speed suits all).
  const int types = 1 + pick(3);
  const double v0 = uni(2.0, 30.0);
  std::vector<double> len(types), wid(types), kmax(types), umax(types);
  double maxLen = 0.0, maxWid = 0.0;
  for (int k = 0; k < types; ++k) {
    len[k] = uni(0.5, 8.0);
    wid[k] = uni(0.5, 4.0);
    kmax[k] = std::exp(uni(std::log(0.005), std::log(3.0)));
    umax[k] = v0 * uni(1.1, 5.0);
    maxLen = std::max(maxLen, len[k]);
    maxWid = std::max(maxWid, wid[k]);
    j["vehicle_types"]["t" + std::to_string(k)] = {{"u_min", v0 * uni(0.2, 0.9)}, {"u_max", umax[k]}, {"K_max", kmax[k]},
                                                   {"length", len[k]}, {"width", wid[k]},
                                                   {"radius", 0.5 * std::hypot(len[k], wid[k])}};
  }
  const int lt = pick(types);
  const double lx = uni(-100, 100), ly = uni(-100, 100), lth = uni(-3.1, 3.1);
  j["leader"] = {{"type", "t" + std::to_string(lt)}, {"pose", {lx, ly, lth}}};
  if (pick(2) == 0) {
    Json segs = Json::array();
    for (int k = 0, n = 1 + pick(4); k < n; ++k)
      segs.push_back({uni(1.0, 10.0), uni(0.0, 2.0 * umax[lt]), uni(-2.0, 2.0) * kmax[lt]});
    j["leader"]["controller"] = {{"kind", "script"}, {"segments", segs}};
  } else {
    Json targets = Json::array();
    for (int k = 0, n = 1 + pick(3); k < n; ++k) targets.push_back({lx + uni(-2000, 2000), ly + uni(-2000, 2000)});
    j["leader"]["controller"] = {{"kind", "waypoints"}, {"targets", targets}};
  }
  // Formations: distinct cells of a grid whose pitch exceeds every body (no footprints overlap).
  const int n = 1 + pick(8);
  const double sp = maxLen + uni(0.5, 20.0), sq = maxWid + uni(0.5, 10.0);
  const int forms = 1 + pick(3);
  std::vector<std::vector<std::pair<double, double>>> slots(forms);
  for (int f = 0; f < forms; ++f) {
    std::vector<std::pair<int, int>> cells;
    for (int r = 1; r <= 4; ++r)
      for (int c = -3; c <= 3; ++c) cells.push_back({r, c});
    std::shuffle(cells.begin(), cells.end(), rng);
    Json fs = Json::array();
    for (int i = 0; i < n; ++i) {
      slots[f].push_back({-cells[i].first * sp, cells[i].second * sq});
      fs.push_back({slots[f].back().first, slots[f].back().second});
    }
    j["formations"]["f" + std::to_string(f)] = fs;
  }
  // Followers: in their slot, or anywhere around the formation.
  std::vector<Body> bodies{{lx, ly, lth, len[lt], wid[lt]}};
  const double c = std::cos(lth), s = std::sin(lth);
  Json followers = Json::array();
  for (int i = 0; i < n; ++i) {
    const int t = pick(types);
    Json f = {{"type", "t" + std::to_string(t)}};
    if (pick(2) == 0) {
      const double a = uni(-6.0 * sp, 2.0 * sp), b = uni(-5.0 * sq, 5.0 * sq);
      const double th = pick(3) == 0 ? uni(-3.1, 3.1) : lth + uni(-1.0, 1.0);
      f["pose"] = {lx + c * a - s * b, ly + s * a + c * b, th};
      bodies.push_back({lx + c * a - s * b, ly + s * a + c * b, th, len[t], wid[t], 1.0 / kmax[t]});
    } else {
      const auto [p, q] = slots[0][i];
      bodies.push_back({lx + c * p - s * q, ly + s * p + c * q, lth, len[t], wid[t]});
    }
    followers.push_back(f);
  }
  j["followers"] = followers;
  // Apart: no two bodies overlap, and a follower that starts away from its slot has room to
  // turn away from every other body (two turning radii of each, beyond their footprints).
  for (std::size_t a = 0; a < bodies.size(); ++a)
    for (std::size_t b = a + 1; b < bodies.size(); ++b) {
      g.apart = g.apart && !bodiesOverlap(bodies[a], bodies[b]);
      const Body &x = bodies[a], &y = bodies[b];
      if (x.turn > 0.0 || y.turn > 0.0) {
        const double room = 0.5 * (std::hypot(x.length, x.width) + std::hypot(y.length, y.width)) + 2.0 * (x.turn + y.turn);
        g.apart = g.apart && std::hypot(x.x - y.x, x.y - y.y) >= room;
      }
    }
  // Schedule: the first formation, then up to two switches.
  Json schedule = Json::array({{{"at", 0}, {"formation", "f0"}}});
  double at = 0.0;
  int from = 0;
  for (int k = 0, m = pick(3); k < m && forms > 1; ++k) {
    at += uni(5.0, 60.0);
    const double over = uni(5.0, 60.0);
    const int to = (from + 1 + pick(forms - 1)) % forms;
    const bool linear = pick(2) == 0;
    Json e = {{"at", at}, {"formation", "f" + std::to_string(to)}, {"over", over}};
    if (linear) e["p_profile"] = "linear";
    schedule.push_back(e);
    at += over;
    // A switch moves every follower along its own (p, q) profile (Eqs. 10, 11); the scenes
    // where two profiles meet are counted (with checking on the team resolves them), with
    // the bodies at the path heading and turned from it by atan2(q', 1 + p') (derivatives by
    // leader distance, straight leader, at the requested Δd, which the team may only lengthen).
    for (int step = 0; step <= 200 && g.switchesClear; ++step) {
      const double tau = step / 200.0, sq = tau * tau * (3.0 - 2.0 * tau), sp = linear ? tau : sq;
      const double dsq = 6.0 * tau * (1.0 - tau), dsp = linear ? 1.0 : dsq;
      std::vector<Body> at, turned;
      for (int i = 0; i < n; ++i) {
        const double dp = slots[to][i].first - slots[from][i].first, dq = slots[to][i].second - slots[from][i].second;
        at.push_back({slots[from][i].first + sp * dp, slots[from][i].second + sq * dq, 0.0, maxLen, maxWid});
        turned.push_back(at.back());
        turned.back().th = std::atan2(dq * dsq / over, 1.0 + dp * dsp / over);
      }
      for (int a = 0; a < n && g.switchesClear; ++a)
        for (int b = a + 1; b < n; ++b)
          g.switchesClear = g.switchesClear && !bodiesOverlap(at[a], at[b]) && !bodiesOverlap(turned[a], turned[b]);
    }
    from = to;
  }
  j["schedule"] = schedule;
  g.checking = pick(10) < 7;
  j["collision_checking"] = g.checking;
  return g;
}

std::uint64_t envNumber(const char* name, std::uint64_t fallback) {
  const char* v = std::getenv(name);
  return v && *v ? std::strtoull(v, nullptr, 10) : fallback;
}

TEST(Guarantees, RandomValidScenes) {
  const std::uint64_t count = envNumber("FORMATIONS_RANDOM_SCENES", 150), first = envNumber("FORMATIONS_RANDOM_SEED", 1);
  std::uint64_t passed = 0, apartChecked = 0, crossing = 0, looseContacts = 0;
  for (std::uint64_t k = 0; k < count; ++k) {
    const std::uint64_t seed = first + k;
    const Generated g = randomScene(seed);
    TempDir dir;
    writeFile(dir.path() / "scene.json", g.scene.dump(1));
    std::vector<std::string> args{"scene.json", "--threads", "1"};
    const bool strict = g.apart && g.checking;
    if (strict) args.push_back("--no-contacts");
    apartChecked += strict;
    crossing += strict && !g.switchesClear;
    const char* exe = std::getenv("FORMATIONS_CHECK");
    const ProgramResult r = runProgram(exe && *exe ? exe : FORMATIONS_CHECK_EXE, args, dir.path());
    const bool ok = r.exitCode == 0 || (!strict && r.exitCode == 3);
    looseContacts += !strict && r.exitCode == 3;
    if (!ok) {
      ADD_FAILURE() << "seed " << seed << ": exit " << r.exitCode << (strict ? " (apart, checking on)" : "") << "\n"
                    << r.out << r.err << "\nscene: " << g.scene.dump();
      if (::testing::Test::HasFailure() && k > 20 && passed < k / 2) break;  // something is broken everywhere
      continue;
    }
    ++passed;
  }
  std::printf("random valid scenes: %llu of %llu passed (%llu held to no contacts, %llu of them with switch profiles "
              "that meet; %llu of the others had contacts)\n",
              static_cast<unsigned long long>(passed), static_cast<unsigned long long>(count),
              static_cast<unsigned long long>(apartChecked), static_cast<unsigned long long>(crossing),
              static_cast<unsigned long long>(looseContacts));
  EXPECT_EQ(passed, count);
}

}  // namespace

namespace {

// Exact overlap of two l × w rectangles (centre poses from telemetry) by separating axes.
bool rectanglesOverlap(const Row& a, const Row& b, double l, double w) {
  const double dx = b.x - a.x, dy = b.y - a.y;
  const double axes[4][2] = {{std::cos(a.theta), std::sin(a.theta)}, {-std::sin(a.theta), std::cos(a.theta)},
                             {std::cos(b.theta), std::sin(b.theta)}, {-std::sin(b.theta), std::cos(b.theta)}};
  auto extent = [&](const Row& r, const double* ax) {
    return 0.5 * l * std::abs(std::cos(r.theta) * ax[0] + std::sin(r.theta) * ax[1]) +
           0.5 * w * std::abs(-std::sin(r.theta) * ax[0] + std::cos(r.theta) * ax[1]);
  };
  for (const auto& ax : axes)
    if (std::abs(dx * ax[0] + dy * ax[1]) > extent(a, ax) + extent(b, ax)) return false;
  return true;
}

}  // namespace

TEST(Guarantees, AFollowerGivesWayToOneWithNoFreeMotion) {
  // tests/demo/scenes/packed20_yield.json (the sweep's car packed straight 20, seed 10): at
  // t = 25.25 s follower 2, without a curve in the 2.2 m gap between two columns of cars, has no
  // motion free for the next 30 steps, and followers that it would meet give way. From the
  // outputs alone: events.csv names them (`yielded`, a = the follower given way to), and no two
  // 4.5 × 1.8 m cars overlap in any telemetry row, by an exact rectangle test of our own.
  TempDir dir;
  const fs::path scene = fs::path(FORMATIONS_SOURCE_DIR) / "tests" / "demo" / "scenes" / "packed20_yield.json";
  const ProgramResult r = runProgram(FORMATIONS_CHECK_EXE, {scene.string(), "--out", "run"}, dir.path());
  ASSERT_EQ(r.exitCode, 0) << r.err;
  int yields = 0;
  for (const EventRow& e : readEvents(dir.path() / "run" / "events.csv")) {
    if (e.kind != "yielded") continue;
    ++yields;
    EXPECT_NE("f" + std::to_string(static_cast<int>(e.a)), e.vehicle) << "a follower yielded to itself at step " << e.step;
  }
  EXPECT_GE(yields, 1) << "the scene no longer needs a follower to give way: it proves nothing";
  std::map<long long, std::vector<Row>> byStep;
  for (Row& row : readTelemetry(dir.path() / "run" / "telemetry.csv")) byStep[row.step].push_back(std::move(row));
  ASSERT_EQ(byStep.size(), 7201u);
  int overlaps = 0;
  for (const auto& [step, rows] : byStep)
    for (std::size_t a = 0; a < rows.size(); ++a)
      for (std::size_t b = a + 1; b < rows.size(); ++b)
        if (rectanglesOverlap(rows[a], rows[b], 4.5, 1.8) && ++overlaps <= 5)
          ADD_FAILURE() << rows[a].id << " and " << rows[b].id << " overlap at step " << step;
  EXPECT_EQ(overlaps, 0);
  std::printf("packed20_yield: %d followers gave way, no overlap in %zu steps\n", yields, byStep.size());
}
