#pragma once
/// @file
/// Scenario files: the JSON user interface, validated and turned into a TeamSpec.
///
/// Format (plain JSON; SI units: m, s, rad, 1/m; every key not listed is an error, and so is a
/// key given twice; "?" marks optional keys):
///
///     name             string
///     dt               number > 0, fixed step, s (Bullet's fixedTimeStep); duration/dt <= max_steps
///     max_steps?       whole number in [1, 1e12], default 1e9: the most steps the run may take
///     duration         number > 0, simulated time, s; the run takes round(duration/dt) >= 1 steps
///     seed?            integer >= 0
///     pieces_per_step? integer in [1, 1024], sub-pieces per step where controls vary (switching)
///     plan_budget?     integer in [1, 1e6], most acquisition curve searches started per step (default 6)
///     collision_checking? bool (default true), check acquisition curves with Bullet before committing
///     collision_inflation? number in (0, 1], the checker's boxes grow by this fraction of the smallest
///                      half-width of the team's vehicles, or less where vehicles start packed (default 0.25)
///     history_margin?  number > 0, leader history kept beyond the farthest follower, m
///     threads?         integer in [0, 256], threads that advance the followers (0, the default: one
///                      per hardware core); results are bit-identical for every value
///     parallel_min_followers? integer in [1, 1e9], fewest followers for which a step uses those
///                      threads (default 512; smaller teams run on the calling thread)
///     vehicle_types    {"NAME": {u_min > 0, u_max > u_min, K_max > 0, length, width, radius > 0,
///                                height? > 0, mesh? (string, relative to the assets folder, no "..")}}
///     leader           {type: NAME, pose: [x, y, heading], virtual?: bool (no body),
///                       controller: {kind: "script", segments: [[duration > 0, u > 0, K], ...]}
///                                or {kind: "waypoints", targets: [[x, y], ...], loop?: bool,
///                                    gains?: [kp, ki, kd] (>= 0), arrive_radius?, slow_radius? (>= 0)}}
///     formations       {"NAME": [[p <= 0, q], ...]}, slot i belongs to follower i; no two slots (nor a
///                      slot and a leader with a body, at [0, 0]) whose vehicles' footprints overlap
///     allow_overlapping_slots? bool, a testing aid for contact handling: accept such slots
///     followers        [{type: NAME, pose?: [x, y, heading]}, ...]; no pose: starts in its slot
///     schedule         [{at: 0, formation: NAME},                         the initial formation
///                       {at: d0, formation: NAME, over: Δd > 0, p_profile?: "linear" | "cubic"}, ...]
///                      at, over: leader arc length, m; a switch starts after the previous one ends;
///                      p_profile defaults to "cubic" (speed continuous at both ends)
///
/// Team's constructor checks the rest (references between sections, schedule order, a team whose
/// admissible leader set is empty); its ConfigError comes out as a ScenarioError with the same path.
#include <formations/plan_checker.h>
#include <formations/team.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace formations::scenario {

/// A bad scenario: names the file, the JSON path (e.g. `formations.vee[3][1]`) and what would
/// be valid. what() is the one-line message the demo prints before exiting with code 2.
class ScenarioError : public std::runtime_error {
 public:
  /// An error in `file` at `jsonPath`; what() is "file: jsonPath: message".
  ScenarioError(std::string file, std::string jsonPath, const std::string& message)
      : std::runtime_error(file + ": " + jsonPath + ": " + message),
        file_(std::move(file)), jsonPath_(std::move(jsonPath)) {}
  /// The scenario file as given (or a name for text parsed from memory).
  const std::string& file() const noexcept { return file_; }
  /// The offending field, e.g. `formations.vee[3][1]` (empty: the whole document).
  const std::string& jsonPath() const noexcept { return jsonPath_; }

 private:
  std::string file_;
  std::string jsonPath_;
};

/// A pose offset applied to a follower from outside at a given time ("disturbances").
struct Disturbance {
  double t = 0.0;           ///< simulated time, s ("t")
  std::size_t follower = 0; ///< follower index ("follower")
  /// dx, world frame, m; dy (m) and dtheta (rad) follow.
  double dx = 0.0, dy = 0.0, dtheta = 0.0;  ///< world-frame offset, m, m, rad ("offset": [dx, dy, dθ])
  /** @var dy
      World-frame offset along y, m. */
};

/// A loaded scenario. Units are SI: metres, seconds, radians, 1/m.
struct Scenario {
  std::string name;            ///< "name"
  double dt = 1.0 / 60.0;      ///< fixed step, s ("dt")
  double duration = 10.0;      ///< simulated time, s ("duration")
  std::uint64_t seed = 1;      ///< "seed" (optional)
  bool virtualLeader = false;  ///< "leader.virtual" (optional): the leader has no body
  TeamSpec team;               ///< everything else, ready for Team's constructor
  std::vector<Disturbance> disturbances;  ///< "disturbances" (optional), sorted by t
  bool collisionChecking = true;          ///< "collision_checking" (optional): check acquisition curves with Bullet
  /// "collision_inflation" (optional): the plan checker's inflation fraction, in (0, kMaxInflationFraction].
  double collisionInflation = kDefaultInflationFraction;
  std::filesystem::path file;  ///< where it was loaded from (or the name given to parseScenario)
  /// Makes a new leader controller in its initial state. Controllers keep state (script cursor,
  /// PID integral), so `team.controller` serves one Team; use freshTeamSpec() for any further one.
  std::function<std::shared_ptr<control::LeaderController>()> makeController;

  /// A copy of `team` with a controller of its own (from makeController), for one more Team.
  TeamSpec freshTeamSpec() const;
  /// Number of fixed steps the run takes: round(duration / dt), >= 1.
  std::int64_t steps() const noexcept;
};

/// Reads and validates a scenario file; throws ScenarioError (also for I/O errors) naming the file
/// and JSON path. The Team built from the result is constructed once as a check, so a returned
/// scenario always builds.
Scenario loadScenario(const std::filesystem::path& file);
/// As loadScenario, from text; `fileName` is used in messages.
Scenario parseScenario(const std::string& text, const std::string& fileName);

}  // namespace formations::scenario
