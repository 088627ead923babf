#pragma once
/// @file
/// formation_demo's telemetry at scale: the flags --telemetry-every N (rows of every Nth step;
/// step 0 and the last step always) and --telemetry-vehicles LIST (which vehicles get rows), and
/// the writer that honours them: scenario::TelemetryWriter with that vehicle selection and step
/// filter, so a selection's lines are byte-identical to the full file's.
#include <formations/scenario/telemetry.h>
#include <formations/team.h>

#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace formations::demo {

/// Largest accepted --telemetry-every.
inline constexpr std::int64_t kMaxTelemetryEvery = 1000000000000LL;

/// Which vehicles get telemetry rows: the library's selection.
using VehicleSelection = scenario::TelemetryVehicles;

/// What the telemetry flags asked for.
struct TelemetrySettings {
  std::int64_t every = 1;      ///< --telemetry-every N: rows of steps k with k mod N = 0, plus the last
  VehicleSelection vehicles;   ///< --telemetry-vehicles LIST
  std::string error;           ///< the first bad value met while parsing, "" if none
};

/// One telemetry flag of formation_demo's command line.
struct TelemetryFlag {
  const char* name;   ///< "--telemetry-every"
  const char* value;  ///< name of the value in the help text
  const char* help;   ///< help text
  /// Records the value, or a message naming the flag and the valid values in settings.error.
  void (*apply)(TelemetrySettings& settings, const std::string& value);
};

/// The telemetry flags, in help order.
const std::vector<TelemetryFlag>& telemetryFlags();

/// The first bad value given to a telemetry flag, as a message naming the flag and what would
/// be valid; std::nullopt when there is none.
std::optional<std::string> validate(const TelemetrySettings& settings);

/// Checks the selection against a team of `followers` followers: a message naming
/// --telemetry-vehicles and the valid ids when it lists a follower the team does not have.
std::optional<std::string> checkSelection(const VehicleSelection& selection, std::size_t followers);

/// What the demo prints about the formation time: "in formation at t = 6.25 s", or, when some
/// followers are not static at the end, "not in formation at the end of the run: f2, f4 not
/// static" (at most 10 ids, then the count).
std::string formationReport(const scenario::FormationTime& formation);

/// The demo's telemetry: a scenario::TelemetryWriter with the flags' selection and step filter.
class Telemetry {
 public:
  /// Opens `path` for a run of `lastStep` steps (finish() writes the last step whatever
  /// --telemetry-every says); throws std::runtime_error naming the path.
  Telemetry(const std::filesystem::path& path, const TelemetrySettings& settings, std::int64_t lastStep);
  /// Appends the team's rows if its current step is one that gets them.
  void write(const Team& team) { writer_.write(team); }
  /// Appends the team's current rows unless that step was written already (a run's last
  /// step, or an interrupted run's), then closes.
  void finish(const Team& team) { writer_.finish(team); }
  /// Rows written so far.
  std::int64_t rows() const noexcept { return writer_.rows(); }

 private:
  scenario::TelemetryWriter writer_;
};

}  // namespace formations::demo
