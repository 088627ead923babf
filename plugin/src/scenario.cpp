// Scenario files: JSON text -> validated Scenario (a TeamSpec plus run settings).
//
// Every check names the file, the JSON path of the offending value (`formations.vee[3][1]`,
// `leader.controller.segments[2][0]`, `schedule[1].at`) and what would be valid. The loader
// checks the JSON shape (keys, types, numbers that must be positive to mean anything); every
// check that Team's constructor makes (ranges such as threads and pieces_per_step, u_max > u_min,
// p <= 0, slot counts, the admissible set, schedule order, references between sections) is
// left to checkSpec (those checks without building a team), whose ConfigError paths use the
// same JSON form; they are rethrown as ScenarioError so that callers see one exception type. The text is parsed in json_document.cpp, values are read by json_fields.cpp
// and sections by scenario_sections.cpp.
#include <formations/plan_checker.h>
#include <formations/scenario/scenario.h>
#include <formations/spec_check.h>

#include "json_document.h"
#include "json_fields.h"
#include "scenario_sections.h"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <system_error>
#include <vector>

namespace formations::scenario {
namespace {

using namespace detail;

constexpr double kMaxSteps = 1e9;  // duration/dt beyond this is a typo, not a run
constexpr std::size_t kMaxNameBytes = 256;  // "name" is a title, printed and written per run
constexpr double kMaxStepsOverride = 1e12;  // the most "max_steps" may allow

// Reads the parsed document into a Scenario; every accessor checks type and range.
class Reader : public SectionReader {
 public:
  using SectionReader::SectionReader;

  Scenario read(const Json& root);
};

Scenario Reader::read(const Json& root) {
  keys(root, "", {"name", "dt", "duration", "vehicle_types", "leader", "formations", "followers", "schedule"},
       {"seed", "pieces_per_step", "history_margin", "disturbances", "collision_checking", "reacquire",
        "assign_slots", "max_steps", "threads", "parallel_min_followers", "allow_overlapping_slots", "plan_budget",
        "collision_inflation"});
  Scenario sc;
  sc.file = file_;
  sc.name = string(root["name"], "name", "scenario name");
  if (sc.name.size() > kMaxNameBytes)
    fail("name", "must be at most " + std::to_string(kMaxNameBytes) + " bytes (a title), got a string of " +
                     std::to_string(sc.name.size()) + " bytes");
  for (std::size_t k = 0; k < sc.name.size(); ++k) {
    const auto c = static_cast<unsigned char>(sc.name[k]);
    if (c < 0x20 || c == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02x", c);
      fail("name", std::string("must not contain control characters (they reach the terminal raw), got byte ") + hex +
                       " at offset " + std::to_string(k));
    }
  }
  sc.dt = positive(root["dt"], "dt", "fixed step, s");
  sc.duration = positive(root["duration"], "duration", "simulated time, s");
  const double steps = sc.duration / sc.dt;
  // The step limit catches a duration or dt off by orders of magnitude; "max_steps" moves it.
  double maxSteps = kMaxSteps;
  if (root.contains("max_steps")) {
    const Json& m = root["max_steps"];
    const double v = m.is_number() ? m.get<double>() : 0.0;
    if (!m.is_number() || !(v >= 1.0 && v <= kMaxStepsOverride) || v != std::floor(v))
      fail("max_steps", "must be a whole number of steps from 1 to 1e12 (the default limit is 1e9), got " + describe(m));
    maxSteps = v;
  }
  if (!(steps <= maxSteps))
    fail("duration", "needs " + num(steps) + " steps of dt = " + num(sc.dt) + " s; at most " +
                         (root.contains("max_steps") ? num(maxSteps) + " steps (\"max_steps\")"
                                                     : std::string("1e9 steps (\"max_steps\" up to 1e12 allows more)")) +
                         " are allowed");
  if (sc.duration < sc.dt * (1.0 - 1e-9))
    fail("duration", "must be at least one step long (dt = " + num(sc.dt) + " s), got " + num(sc.duration) +
                         " s; a step longer than the run is not a simulation of it");
  if (std::llround(steps) < 1) fail("duration", "must cover at least one step of dt = " + num(sc.dt) + " s, got " + num(sc.duration));
  if (root.contains("seed")) {
    const Json& s = root["seed"];
    if (!s.is_number_unsigned()) fail("seed", "must be an integer from 0 to 18446744073709551615, got " + describeInteger(s));
    sc.seed = s.get<std::uint64_t>();
  }
  TeamSpec& team = sc.team;
  // pieces_per_step, plan_budget and threads: an int here, its range in checkSpec.
  if (root.contains("pieces_per_step"))
    team.piecesPerStep = integer(root["pieces_per_step"], "pieces_per_step", "[1, 1024] (sub-pieces per step while switching)");
  if (root.contains("plan_budget"))
    team.planBudget = integer(root["plan_budget"], "plan_budget", "[1, " + std::to_string(kMaxPlanBudget) + "] (first-plan attempts per step)");
  if (root.contains("threads"))
    team.threads = integer(root["threads"], "threads", "[0, 256] (threads that advance the followers; 0: one per hardware core)");
  if (root.contains("parallel_min_followers")) {
    const Json& s = root["parallel_min_followers"];
    if (!s.is_number_unsigned() || s.get<std::uint64_t>() < 1 || s.get<std::uint64_t>() > 1000000000)
      fail("parallel_min_followers", "must be an integer in [1, 1e9] (fewest followers for which a step uses the threads), got " + describeInteger(s));
    team.parallelMinFollowers = static_cast<std::size_t>(s.get<std::uint64_t>());
  }
  if (root.contains("history_margin"))
    team.historyMargin = positive(root["history_margin"], "history_margin", "leader history kept beyond the farthest follower, m");

  // vehicle types
  const Json& types = root["vehicle_types"];
  if (!types.is_object() || types.empty())
    fail("vehicle_types", "must be a non-empty object {\"name\": {u_min, u_max, K_max, length, width, radius}}, got " + describe(types));
  for (auto it = types.begin(); it != types.end(); ++it) {
    if (it.key().empty()) fail("vehicle_types", "a vehicle type needs a non-empty name");
    team.vehicleTypes.push_back(vehicleType(it.key(), it.value(), join("vehicle_types", it.key())));
  }

  // leader
  const Json& leader = root["leader"];
  keys(leader, "leader", {"type", "pose", "controller"}, {"virtual"});
  team.leaderType = string(leader["type"], "leader.type", "a name from \"vehicle_types\"");
  const auto pose = tuple(leader["pose"], "leader.pose", 3, "[x, y, heading]", {"x, m", "y, m", "heading, rad"});
  team.leaderPose = {pose[0], pose[1], pose[2]};
  if (leader.contains("virtual")) sc.virtualLeader = boolean(leader["virtual"], "leader.virtual", "the leader has no body");
  team.leaderBody = !sc.virtualLeader;  // no footprint for slots to keep clear of
  sc.makeController = controller(leader["controller"], "leader.controller");
  team.controller = sc.makeController();

  // formations
  const Json& formations = root["formations"];
  if (!formations.is_object() || formations.empty())
    fail("formations", "must be a non-empty object {\"name\": [[p, q], ...]}, got " + describe(formations));
  for (auto it = formations.begin(); it != formations.end(); ++it) {
    if (it.key().empty()) fail("formations", "a formation needs a non-empty name");
    team.formations.push_back(formation(it.key(), it.value(), join("formations", it.key())));
  }

  // followers
  const Json& followers = array(root["followers"], "followers", "[{\"type\": ...}, ...]", false);
  for (std::size_t i = 0; i < followers.size(); ++i) {
    const std::string fp = index("followers", i);
    keys(followers[i], fp, {"type"}, {"pose"});
    FollowerSpec f;
    f.type = string(followers[i]["type"], join(fp, "type"), "a name from \"vehicle_types\"");
    if (followers[i].contains("pose")) {
      const auto v = tuple(followers[i]["pose"], join(fp, "pose"), 3, "[x, y, heading]", {"x, m", "y, m", "heading, rad"});
      f.pose = geometry::Pose2{v[0], v[1], v[2]};
    }
    team.followers.push_back(f);
  }

  // schedule
  const Json& schedule = array(root["schedule"], "schedule", "[{\"at\": 0, \"formation\": name}, ...]", true);
  for (std::size_t k = 0; k < schedule.size(); ++k) team.schedule.push_back(scheduleEntry(schedule[k], index("schedule", k), k == 0));

  // acquisition: collision checking, error correction, disturbances
  if (root.contains("collision_checking"))
    sc.collisionChecking = boolean(root["collision_checking"], "collision_checking", "check acquisition curves for collisions");
  if (root.contains("collision_inflation")) {
    const std::string what = "(0, " + num(kMaxInflationFraction) + "] (the checker's boxes grow by this fraction of the smallest half-width)";
    const Json& f = root["collision_inflation"];
    const double v = number(f, "collision_inflation", what);
    if (!(v > 0.0 && v <= kMaxInflationFraction)) fail("collision_inflation", "must be a number in " + what + ", got " + describe(f));
    sc.collisionInflation = v;
  }
  if (root.contains("allow_overlapping_slots"))
    team.allowOverlappingSlots = boolean(root["allow_overlapping_slots"], "allow_overlapping_slots",
                                         "a testing aid: accept slots whose footprints overlap");
  if (root.contains("assign_slots"))
    team.assignSlots = boolean(root["assign_slots"], "assign_slots", "followers starting away from their slots trade slots");
  if (root.contains("reacquire")) {
    const Json& r = root["reacquire"];
    keys(r, "reacquire", {}, {"distance", "heading"});
    if (r.contains("distance")) team.reacquireDistance = number(r["distance"], "reacquire.distance", "m (<= 0: never)");
    if (r.contains("heading")) team.reacquireHeading = number(r["heading"], "reacquire.heading", "rad (<= 0: never)");
  }
  if (root.contains("disturbances")) {
    const Json& ds = array(root["disturbances"], "disturbances", "[{\"t\": s, \"follower\": i, \"offset\": [dx, dy, dθ]}, ...]", true);
    for (std::size_t k = 0; k < ds.size(); ++k) {
      const std::string dp = index("disturbances", k);
      keys(ds[k], dp, {"t", "follower", "offset"}, {});
      Disturbance d;
      d.t = number(ds[k]["t"], join(dp, "t"), "simulated time, s");
      if (d.t < 0.0 || d.t > sc.duration) fail(join(dp, "t"), "must lie in [0, duration = " + num(sc.duration) + "] s, got " + num(d.t));
      if (k > 0 && d.t < sc.disturbances.back().t)
        fail(join(dp, "t"), "disturbances must be in time order; the previous one is at " + num(sc.disturbances.back().t) + " s");
      const Json& fi = ds[k]["follower"];
      if (!fi.is_number_unsigned() || fi.get<std::uint64_t>() >= team.followers.size())
        fail(join(dp, "follower"), "must be a follower index in [0, " + std::to_string(team.followers.size()) + "), got " + describe(fi));
      d.follower = fi.get<std::size_t>();
      const auto off = tuple(ds[k]["offset"], join(dp, "offset"), 3, "[dx, dy, dθ]", {"dx, m", "dy, m", "dθ, rad"});
      if (!(std::abs(off[0]) <= kMaxCoordinate && std::abs(off[1]) <= kMaxCoordinate && std::abs(off[2]) <= kMaxCoordinate))
        fail(join(dp, "offset"), "must have |dx|, |dy| <= 1e9 m and |dθ| <= 1e9 rad (as for poses), got [" + num(off[0]) + ", " +
                                     num(off[1]) + ", " + num(off[2]) + "]");
      d.dx = off[0];
      d.dy = off[1];
      d.dtheta = off[2];
      sc.disturbances.push_back(d);
    }
  }
  return sc;
}

}  // namespace

TeamSpec Scenario::freshTeamSpec() const {
  TeamSpec spec = team;
  if (makeController) spec.controller = makeController();
  return spec;
}

std::int64_t Scenario::steps() const noexcept { return std::llround(duration / dt); }

Scenario parseScenario(const std::string& text, const std::string& fileName) {
  const Json root = parseDocument(text, fileName);
  Reader reader(fileName);
  Scenario sc = reader.read(root);
  try {
    // Semantic checks that need the whole team, on a spec with a controller of its own so
    // that the returned spec stays untouched.
    checkSpec(sc.freshTeamSpec());
  } catch (const ConfigError& e) {
    std::string message = e.what();
    const std::string prefix = e.path() + ": ";
    if (message.compare(0, prefix.size(), prefix) == 0) message.erase(0, prefix.size());
    raise(fileName, shown(e.path()), message);
  }
  return sc;
}

Scenario loadScenario(const std::filesystem::path& file) {
  const std::string name = file.string();
  std::error_code ec;
  if (std::filesystem::is_directory(file, ec))
    raise(name, "(file)", "is a folder, not a scenario file (give the path of a .json file)");
  std::ifstream in(file, std::ios::binary);
  if (!in) raise(name, "(file)", std::string("cannot open for reading: ") + std::strerror(errno));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) raise(name, "(file)", "read error");
  return parseScenario(text.str(), name);
}

}  // namespace formations::scenario
