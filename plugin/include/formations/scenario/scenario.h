#pragma once
/// @file Scenario files: the JSON user interface, validated and turned into a TeamSpec.
#include <formations/team.h>

#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

namespace formations::scenario {

/// A bad scenario: names the file, the JSON path (e.g. `formations.vee[3][1]`) and what would
/// be valid. what() is the one-line message the demo prints before exiting with code 2.
class ScenarioError : public std::runtime_error {
 public:
  ScenarioError(std::string file, std::string jsonPath, const std::string& message)
      : std::runtime_error(file + ": " + jsonPath + ": " + message),
        file_(std::move(file)), jsonPath_(std::move(jsonPath)) {}
  const std::string& file() const noexcept { return file_; }
  const std::string& jsonPath() const noexcept { return jsonPath_; }

 private:
  std::string file_;
  std::string jsonPath_;
};

/// A loaded scenario. Units are SI: metres, seconds, radians, 1/m.
struct Scenario {
  std::string name;            ///< "name"
  double dt = 1.0 / 60.0;      ///< fixed step, s ("dt")
  double duration = 10.0;      ///< simulated time, s ("duration")
  std::uint64_t seed = 1;      ///< "seed" (optional)
  bool virtualLeader = false;  ///< "leader.virtual" (optional): the leader has no body
  TeamSpec team;               ///< everything else, ready for Team's constructor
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
