#include "scenario_sections.h"

#include <filesystem>
#include <vector>

namespace formations::scenario::detail {

VehicleType SectionReader::vehicleType(const std::string& name, const Json& j, const std::string& path) const {
  keys(j, path, {"u_min", "u_max", "K_max", "length", "width", "radius"}, {"height", "mesh"});
  VehicleType t;
  t.name = name;
  t.limits.u_min = positive(j["u_min"], join(path, "u_min"), "minimum speed, m/s");
  t.limits.u_max = positive(j["u_max"], join(path, "u_max"), "maximum speed, m/s");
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

ControllerFactory SectionReader::controller(const Json& j, const std::string& path) const {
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

Formation SectionReader::formation(const std::string& name, const Json& j, const std::string& path) const {
  const Json& slots = array(j, path, "one [p, q] slot per follower, m", true);
  Formation f;
  f.name = name;
  for (std::size_t i = 0; i < slots.size(); ++i) {
    const std::string sp = index(path, i);
    const auto v = tuple(slots[i], sp, 2, "[p, q]", {"p, m along the leader's path", "q, m along its left normal"});
    f.slots.push_back({v[0], v[1]});
  }
  return f;
}

ScheduleEntry SectionReader::scheduleEntry(const Json& j, const std::string& path, bool first) const {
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

}  // namespace formations::scenario::detail
