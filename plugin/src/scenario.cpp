// Scenario files: JSON text -> validated Scenario (a TeamSpec plus run settings).
//
// Every check names the file, the JSON path of the offending value (`formations.vee[3][1]`,
// `leader.controller.segments[2][0]`, `schedule[1].at`) and what would be valid. Checks that
// need the whole team (admissible set, schedule order, references between sections) are left
// to Team's constructor, whose ConfigError paths use the same JSON form; they are rethrown as
// ScenarioError so that callers see one exception type.
#include <formations/scenario/scenario.h>

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <limits>
#include <set>
#include <sstream>
#include <system_error>
#include <utility>
#include <vector>

namespace formations::scenario {
namespace {

// Ordered, so that vehicle types and formations keep the order of the file.
using Json = nlohmann::ordered_json;

constexpr double kMaxSteps = 1e9;  // duration/dt beyond this is a typo, not a run
constexpr std::size_t kMaxDepth = 64;    // arrays and objects inside each other; a scenario needs 4
constexpr std::size_t kMaxNameBytes = 256;  // "name" is a title, printed and written per run
constexpr double kMaxCoordinate = 1e9;   // m, as for poses (Team's limit)
constexpr double kMaxStepsOverride = 1e12;  // the most "max_steps" may allow
constexpr const char* kRootPath = "(root)";

std::string join(const std::string& path, const std::string& key) { return path.empty() ? key : path + "." + key; }
std::string index(const std::string& path, std::size_t i) { return path + "[" + std::to_string(i) + "]"; }
std::string shown(const std::string& path) { return path.empty() ? kRootPath : path; }

// Control characters (from keys or string values in the file) escaped, so that every error is
// one line.
std::string oneLine(const std::string& s) {
  std::string out;
  for (const char c : s) {
    const auto u = static_cast<unsigned char>(c);
    if (u >= 0x20 && u != 0x7f) {
      out += c;
    } else if (c == '\n') {
      out += "\\n";
    } else if (c == '\t') {
      out += "\\t";
    } else {
      char buf[8];
      std::snprintf(buf, sizeof buf, "\\x%02x", u);
      out += buf;
    }
  }
  return out;
}

[[noreturn]] void raise(const std::string& file, const std::string& path, const std::string& message) {
  throw ScenarioError(oneLine(file), oneLine(path), oneLine(message));
}

std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// What a value is, for "got ..." in messages.
std::string describe(const Json& j) {
  if (j.is_string()) {
    std::string s = j.get<std::string>();
    if (s.size() > 40) s = s.substr(0, 37) + "...";
    return "string \"" + s + "\"";
  }
  if (j.is_number()) return "number " + num(j.get<double>());
  if (j.is_boolean()) return j.get<bool>() ? "true" : "false";
  return j.type_name();
}

// What a value is where a whole number is wanted: says why 2.0 or 1e3 is not one, and when a
// number is beyond every integer (the parser then keeps it as a double).
std::string describeInteger(const Json& j) {
  if (!j.is_number_float()) return describe(j);
  const double v = j.get<double>();
  if (std::isfinite(v) && v == std::floor(v)) {
    if (std::abs(v) >= 18446744073709551616.0) {
      char digits[48];
      std::snprintf(digits, sizeof digits, std::abs(v) < 1e30 ? "%.0f" : "%.17g", v);
      return std::string("number ") + digits + ", beyond the largest integer 18446744073709551615";
    }
    return "number " + num(v) + " written with a decimal point or an exponent (write it as " + num(v) + ")";
  }
  return describe(j);
}

// Levenshtein distance, for "did you mean" on unknown keys.
std::size_t editDistance(const std::string& a, const std::string& b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diag = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diag + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diag = up;
    }
  }
  return row[b.size()];
}

// Converts the parser's byte count (characters read, the last being the offending one) to a
// 1-based line and column.
std::pair<std::size_t, std::size_t> lineColumn(const std::string& text, std::size_t byte) {
  const std::size_t at = std::min(byte > 0 ? byte - 1 : 0, text.size());
  std::size_t line = 1, lineStart = 0;
  for (std::size_t k = 0; k < at; ++k)
    if (text[k] == '\n') {
      ++line;
      lineStart = k + 1;
    }
  return {line, at - lineStart + 1};
}

// nlohmann's what() without its "[json.exception.parse_error.101] parse error at ...: " prefix.
std::string parserDetail(const char* what) {
  std::string s = what;
  const std::size_t p = s.find("parse error");
  if (p != std::string::npos) {
    const std::size_t colon = s.find(": ", p);
    if (colon != std::string::npos) return s.substr(colon + 2);
  }
  const std::size_t bracket = s.find("] ");
  return bracket != std::string::npos ? s.substr(bracket + 2) : s;
}

// Tracks the JSON path while nlohmann parses, to reject duplicate keys (nlohmann silently keeps
// the last one) and to say where a syntax or number-range error happened.
class PathTracker {
 public:
  explicit PathTracker(std::string file) : file_(std::move(file)) {}

  bool operator()(int /*depth*/, Json::parse_event_t event, Json& parsed) {
    using E = Json::parse_event_t;
    switch (event) {
      case E::object_start:
      case E::array_start: {
        // Before anything deeper is built: a deep document costs the parser memory and the
        // copies stack, and no scenario needs more than a few levels.
        if (frames_.size() >= kMaxDepth)
          raise(file_, shown(childPath()),
                "arrays and objects nested more than " + std::to_string(kMaxDepth) +
                    " levels deep (a scenario needs at most 4; is a bracket unclosed?)");
        std::string path = childPath();
        if (!frames_.empty()) frames_.back().pendingKey = false;
        frames_.push_back({event == E::object_start, std::move(path), {}, {}, 0, false});
        break;
      }
      case E::key: {
        Frame& f = frames_.back();
        f.key = parsed.get<std::string>();
        f.pendingKey = true;
        if (!f.keys.insert(f.key).second)
          raise(file_, shown(join(f.path, f.key.empty() ? "\"\"" : f.key)),
                "duplicate key (each key may appear once per object)");
        break;
      }
      case E::object_end:
      case E::array_end:
        frames_.pop_back();
        elementDone();
        break;
      case E::value:
        elementDone();
        break;
    }
    return true;
  }

  // The value being parsed when the parser stopped, as a JSON path: the member after the last
  // key, the next array element, or the innermost open container.
  std::string where() const {
    if (frames_.empty()) return kRootPath;
    const Frame& f = frames_.back();
    if (f.object) return shown(f.pendingKey ? join(f.path, f.key) : f.path);
    return index(f.path, f.count);
  }

 private:
  struct Frame {
    bool object = false;
    std::string path, key;
    std::set<std::string> keys;
    std::size_t count = 0;    // elements completed, for arrays
    bool pendingKey = false;  // a key was read and its value not yet
  };
  std::string childPath() const {
    if (frames_.empty()) return "";
    const Frame& f = frames_.back();
    return f.object ? join(f.path, f.key) : index(f.path, f.count);
  }
  void elementDone() {
    if (frames_.empty()) return;
    Frame& f = frames_.back();
    if (f.object)
      f.pendingKey = false;
    else
      ++f.count;
  }

  std::string file_;
  std::vector<Frame> frames_;
};

// Reads the parsed document into a Scenario; every accessor checks type and range.
class Reader {
 public:
  explicit Reader(std::string file) : file_(std::move(file)) {}

  [[noreturn]] void fail(const std::string& path, const std::string& message) const {
    raise(file_, shown(path), message);
  }

  // Checks that `j` is an object whose keys are all in required ∪ optional and that every
  // required key is present. Unknown keys are reported first: a misspelt key is both.
  void keys(const Json& j, const std::string& path, std::initializer_list<const char*> required,
            std::initializer_list<const char*> optional = {}) const {
    if (!j.is_object()) fail(path, "must be an object, got " + describe(j));
    std::vector<std::string> valid;
    for (const char* k : required) valid.emplace_back(k);
    for (const char* k : optional) valid.emplace_back(k);
    for (auto it = j.begin(); it != j.end(); ++it) {
      if (std::find(valid.begin(), valid.end(), it.key()) != valid.end()) continue;
      std::string best;
      std::size_t bestDistance = 3;  // suggest only close matches
      std::string list;
      for (const std::string& v : valid) {
        list += (list.empty() ? "" : ", ") + v;
        const std::size_t dd = editDistance(it.key(), v);
        if (dd < bestDistance) {
          bestDistance = dd;
          best = v;
        }
      }
      fail(join(path, it.key()),
           "unknown key" + (best.empty() ? std::string() : " (did you mean '" + best + "'?)") + "; valid keys here: " + list);
    }
    for (const char* k : required)
      if (!j.contains(k)) fail(join(path, k), std::string("missing required key '") + k + "'");
  }

  double number(const Json& j, const std::string& path, const std::string& what) const {
    if (!j.is_number()) fail(path, "must be a number (" + what + "), got " + describe(j));
    const double v = j.get<double>();
    if (!std::isfinite(v)) fail(path, "must be a finite number (" + what + ")");
    return v;
  }
  double positive(const Json& j, const std::string& path, const std::string& what) const {
    const double v = number(j, path, what);
    if (!(v > 0.0)) fail(path, "must be > 0 (" + what + "), got " + num(v));
    return v;
  }
  double nonNegative(const Json& j, const std::string& path, const std::string& what) const {
    const double v = number(j, path, what);
    if (!(v >= 0.0)) fail(path, "must be >= 0 (" + what + "), got " + num(v));
    return v;
  }
  std::string string(const Json& j, const std::string& path, const std::string& what) const {
    if (!j.is_string()) fail(path, "must be a string (" + what + "), got " + describe(j));
    std::string s = j.get<std::string>();
    if (s.empty()) fail(path, "must be a non-empty string (" + what + ")");
    return s;
  }
  bool boolean(const Json& j, const std::string& path, const std::string& what) const {
    if (!j.is_boolean()) fail(path, "must be true or false (" + what + "), got " + describe(j));
    return j.get<bool>();
  }
  const Json& array(const Json& j, const std::string& path, const std::string& what, bool nonEmpty) const {
    if (!j.is_array()) fail(path, "must be an array (" + what + "), got " + describe(j));
    if (nonEmpty && j.empty()) fail(path, "must not be empty (" + what + ")");
    return j;
  }
  // A fixed-size array of numbers such as [x, y, heading].
  std::vector<double> tuple(const Json& j, const std::string& path, std::size_t n, const std::string& what,
                            std::initializer_list<const char*> names) const {
    if (!j.is_array() || j.size() != n) fail(path, "must be an array of " + std::to_string(n) + " numbers " + what + ", got " +
                                                       (j.is_array() ? "an array of " + std::to_string(j.size()) : describe(j)));
    std::vector<double> out;
    auto name = names.begin();
    for (std::size_t k = 0; k < n; ++k, ++name) out.push_back(number(j[k], index(path, k), *name));
    return out;
  }

  Scenario read(const Json& root);

 private:
  VehicleType vehicleType(const std::string& name, const Json& j, const std::string& path) const;
  std::function<std::shared_ptr<control::LeaderController>()> controller(const Json& j, const std::string& path) const;
  Formation formation(const std::string& name, const Json& j, const std::string& path) const;
  ScheduleEntry scheduleEntry(const Json& j, const std::string& path, bool first) const;

  std::string file_;
};

VehicleType Reader::vehicleType(const std::string& name, const Json& j, const std::string& path) const {
  keys(j, path, {"u_min", "u_max", "K_max", "length", "width", "radius"}, {"height", "mesh"});
  VehicleType t;
  t.name = name;
  t.limits.u_min = positive(j["u_min"], join(path, "u_min"), "minimum speed, m/s");
  t.limits.u_max = positive(j["u_max"], join(path, "u_max"), "maximum speed, m/s");
  if (!(t.limits.u_max > t.limits.u_min))
    fail(join(path, "u_max"), "must be > u_min = " + num(t.limits.u_min) + " (maximum speed, m/s), got " + num(t.limits.u_max));
  t.limits.K_max = positive(j["K_max"], join(path, "K_max"), "maximum curvature, 1/m");
  t.length = positive(j["length"], join(path, "length"), "body length, m");
  t.width = positive(j["width"], join(path, "width"), "body width, m");
  t.radius = positive(j["radius"], join(path, "radius"), "footprint radius, m");
  if (j.contains("height")) t.height = positive(j["height"], join(path, "height"), "body height, m");
  if (j.contains("mesh")) {
    const std::string mp = join(path, "mesh");
    t.mesh = string(j["mesh"], mp, "mesh file relative to the assets folder");
    // A file inside the assets folder: relative, no ".." step out of it, not empty.
    const std::filesystem::path p(t.mesh);
    bool escapes = t.mesh.empty() || p.is_absolute() || p.has_root_name();
    for (const auto& part : p) escapes = escapes || part == "..";
    if (escapes)
      fail(mp, "must be a file name relative to the assets folder, without '..' or a leading '/', got " + describe(j["mesh"]));
  }
  return t;
}

std::function<std::shared_ptr<control::LeaderController>()> Reader::controller(const Json& j, const std::string& path) const {
  if (!j.is_object()) fail(path, "must be an object with a \"kind\" (\"script\" or \"waypoints\"), got " + describe(j));
  if (!j.contains("kind")) fail(join(path, "kind"), "missing required key 'kind' (\"script\" or \"waypoints\")");
  const std::string kind = string(j["kind"], join(path, "kind"), "\"script\" or \"waypoints\"");

  if (kind == "script") {
    keys(j, path, {"kind", "segments"});
    const std::string sp = join(path, "segments");
    const Json& segs = array(j["segments"], sp, "[[duration, u, K], ...]", true);
    std::vector<control::ScriptSegment> segments;
    for (std::size_t k = 0; k < segs.size(); ++k) {
      const std::string ep = index(sp, k);
      const auto v = tuple(segs[k], ep, 3, "[duration, u, K]", {"duration, s", "speed, m/s", "curvature, 1/m"});
      if (!(v[0] > 0.0)) fail(index(ep, 0), "must be > 0 (segment duration, s), got " + num(v[0]));
      if (!(v[1] > 0.0)) fail(index(ep, 1), "must be > 0 (speed, m/s; the team clamps it into its admissible speeds), got " + num(v[1]));
      segments.push_back({v[0], v[1], v[2]});
    }
    return [segments] { return std::make_shared<control::ScriptController>(segments); };
  }
  if (kind == "waypoints") {
    keys(j, path, {"kind", "targets"}, {"loop", "gains", "arrive_radius", "slow_radius"});
    const std::string tp = join(path, "targets");
    const Json& ts = array(j["targets"], tp, "[[x, y], ...] in m, world frame", true);
    std::vector<Eigen::Vector2d> targets;
    for (std::size_t k = 0; k < ts.size(); ++k) {
      const auto v = tuple(ts[k], index(tp, k), 2, "[x, y]", {"x, m", "y, m"});
      targets.emplace_back(v[0], v[1]);
    }
    control::WaypointParams params;
    if (j.contains("loop")) params.loop = boolean(j["loop"], join(path, "loop"), "cycle through the targets");
    if (j.contains("gains")) {
      const std::string gp = join(path, "gains");
      const auto g = tuple(j["gains"], gp, 3, "[kp, ki, kd]", {"kp, 1/(m·rad)", "ki, 1/(m·rad·s)", "kd, s/(m·rad)"});
      for (std::size_t k = 0; k < 3; ++k)
        if (!(g[k] >= 0.0)) fail(index(gp, k), "must be >= 0 (PID gain), got " + num(g[k]));
      params.kp = g[0];
      params.ki = g[1];
      params.kd = g[2];
    }
    if (j.contains("arrive_radius"))
      params.arriveRadius = nonNegative(j["arrive_radius"], join(path, "arrive_radius"), "m; 0: two turning radii");
    if (j.contains("slow_radius"))
      params.slowRadius = nonNegative(j["slow_radius"], join(path, "slow_radius"), "m; 0: six turning radii");
    for (const char* key : {"arrive_radius", "slow_radius"})
      if (j.contains(key) && j[key].get<double>() > kMaxCoordinate)
        fail(join(path, key), "must be at most 1e9 m (as far as a pose may lie), got " + num(j[key].get<double>()));
    return [targets, params] { return std::make_shared<control::WaypointController>(targets, params); };
  }
  fail(join(path, "kind"), "unknown controller kind \"" + kind + "\"; valid kinds: \"script\", \"waypoints\"");
}

Formation Reader::formation(const std::string& name, const Json& j, const std::string& path) const {
  const Json& slots = array(j, path, "one [p, q] slot per follower, m", true);
  Formation f;
  f.name = name;
  for (std::size_t i = 0; i < slots.size(); ++i) {
    const std::string sp = index(path, i);
    const auto v = tuple(slots[i], sp, 2, "[p, q]", {"p, m along the leader's path", "q, m along its left normal"});
    if (v[0] > 0.0) fail(index(sp, 0), "p must be <= 0 (behind the leader, m), got " + num(v[0]));
    f.slots.push_back({v[0], v[1]});
  }
  return f;
}

ScheduleEntry Reader::scheduleEntry(const Json& j, const std::string& path, bool first) const {
  if (first)
    keys(j, path, {"at", "formation"}, {"over", "p_profile"});
  else
    keys(j, path, {"at", "formation", "over"}, {"p_profile"});
  ScheduleEntry e;
  e.at = nonNegative(j["at"], join(path, "at"), "leader arc length where the switch starts, m");
  e.formation = string(j["formation"], join(path, "formation"), "a name from \"formations\"");
  if (j.contains("over")) e.over = nonNegative(j["over"], join(path, "over"), "leader distance the switch takes, m");
  if (j.contains("p_profile")) {
    const std::string pp = join(path, "p_profile");
    const std::string v = string(j["p_profile"], pp, "\"linear\" or \"cubic\"");
    if (v == "linear")
      e.profile = PProfile::kLinear;
    else if (v == "cubic")
      e.profile = PProfile::kCubic;
    else
      fail(pp, "unknown p profile \"" + v + "\"; valid: \"linear\" (Eq. 11), \"cubic\" (smoothstep, the default)");
  }
  return e;
}

Scenario Reader::read(const Json& root) {
  keys(root, "", {"name", "dt", "duration", "vehicle_types", "leader", "formations", "followers", "schedule"},
       {"seed", "pieces_per_step", "history_margin", "disturbances", "collision_checking", "reacquire",
        "assign_slots", "max_steps", "threads", "parallel_min_followers", "allow_overlapping_slots"});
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
  if (root.contains("pieces_per_step")) {
    const Json& s = root["pieces_per_step"];
    if (!s.is_number_integer() || s.get<std::int64_t>() < 1 || s.get<std::int64_t>() > 1024)
      fail("pieces_per_step", "must be an integer in [1, 1024] (sub-pieces per step while switching), got " + describeInteger(s));
    team.piecesPerStep = static_cast<int>(s.get<std::int64_t>());
  }
  if (root.contains("threads")) {
    const Json& s = root["threads"];
    if (!s.is_number_integer() || s.get<std::int64_t>() < 0 || s.get<std::int64_t>() > 256)
      fail("threads", "must be an integer in [0, 256] (threads that advance the followers; 0: one per hardware core), got " + describeInteger(s));
    team.threads = static_cast<int>(s.get<std::int64_t>());
  }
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
  for (std::size_t k = 0; k < team.formations.size(); ++k) {
    const Formation& f = team.formations[k];
    if (f.slots.size() < team.followers.size())
      fail(join("formations", f.name), "has " + std::to_string(f.slots.size()) + " slots but there are " +
                                           std::to_string(team.followers.size()) + " followers (slot i belongs to follower i)");
  }

  // schedule
  const Json& schedule = array(root["schedule"], "schedule", "[{\"at\": 0, \"formation\": name}, ...]", true);
  for (std::size_t k = 0; k < schedule.size(); ++k) team.schedule.push_back(scheduleEntry(schedule[k], index("schedule", k), k == 0));

  // acquisition: collision checking, error correction, disturbances
  if (root.contains("collision_checking"))
    sc.collisionChecking = boolean(root["collision_checking"], "collision_checking", "check acquisition curves for collisions");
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
  // Text the JSON parser would call "invalid literal" or "unexpected end of input".
  const auto* bytes = reinterpret_cast<const unsigned char*>(text.data());
  if (text.size() >= 2 && ((bytes[0] == 0xff && bytes[1] == 0xfe) || (bytes[0] == 0xfe && bytes[1] == 0xff) ||
                           (bytes[0] != 0 && bytes[1] == 0) || (bytes[0] == 0 && bytes[1] != 0)))
    raise(fileName, "(file)", "is UTF-16 (or UTF-32) encoded; a scenario is UTF-8 JSON text: save it as UTF-8");
  if (const std::size_t nul = text.find('\0'); nul != std::string::npos) {
    const auto [line, column] = lineColumn(text, nul + 1);
    raise(fileName, "(file)", "has a NUL byte at line " + std::to_string(line) + ", column " + std::to_string(column) +
                                  " (byte " + std::to_string(nul) + "); a scenario is UTF-8 JSON text");
  }
  PathTracker tracker(fileName);
  Json root;
  try {
    root = Json::parse(text, std::ref(tracker), /*allow_exceptions=*/true, /*ignore_comments=*/false);
  } catch (const Json::parse_error& e) {
    const auto [line, column] = lineColumn(text, e.byte);
    raise(fileName, tracker.where(),
                        "JSON syntax error at line " + std::to_string(line) + ", column " + std::to_string(column) + ": " +
                            parserDetail(e.what()));
  } catch (const Json::exception& e) {
    // e.g. out_of_range 406, a number too large for a double ("1e400")
    raise(fileName, tracker.where(), std::string("invalid JSON: ") + parserDetail(e.what()));
  }

  Reader reader(fileName);
  Scenario sc = reader.read(root);
  try {
    // Semantic checks that need the whole team; built once with a controller of its own so
    // that the returned spec stays untouched.
    const Team check(sc.freshTeamSpec());
    (void)check;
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
