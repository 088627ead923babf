#pragma once
/// @file
/// formation_demo's telemetry at scale: the flags --telemetry-every N (rows of every Nth step;
/// step 0 and the last step always) and --telemetry-vehicles LIST (which vehicles get rows), and
/// the writer that honours them. With the defaults (every step, all vehicles) every row comes
/// from scenario::TelemetryWriter, unchanged; a selection of vehicles is written by
/// SelectedTelemetryWriter, whose lines are byte-identical to TelemetryWriter's.
#include <formations/scenario/telemetry.h>
#include <formations/team.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace formations::demo {

/// Largest accepted --telemetry-every.
inline constexpr std::int64_t kMaxTelemetryEvery = 1000000000000LL;

/// Which vehicles get telemetry rows.
struct VehicleSelection {
  bool all = true;                    ///< every vehicle (the default)
  bool leader = false;                ///< the leader (when not all)
  std::vector<std::size_t> followers; ///< follower indices, ascending, unique (when not all)
};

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

/// Whether step k of a run of `last` steps gets rows: k = 0, k = last, or k a multiple of every.
inline bool telemetryStep(std::int64_t k, std::int64_t every, std::int64_t last) noexcept {
  return k == 0 || k == last || k % every == 0;
}

/// Writes `DIR/telemetry.csv` with the header and row format of scenario::TelemetryWriter, for
/// the selected vehicles only (the leader first, then followers by index, whatever the order of
/// the list). Rows go to `telemetry.csv.tmp`, renamed on close(), as TelemetryWriter does.
class SelectedTelemetryWriter {
 public:
  /// Opens `path`.tmp for writing; throws std::runtime_error naming the path if it cannot.
  SelectedTelemetryWriter(std::filesystem::path path, VehicleSelection selection);
  ~SelectedTelemetryWriter();  ///< closes (flush + rename) if still open
  SelectedTelemetryWriter(const SelectedTelemetryWriter&) = delete;
  SelectedTelemetryWriter& operator=(const SelectedTelemetryWriter&) = delete;

  /// Appends the rows of the selected vehicles in the team's current state.
  void write(const Team& team);
  /// Flushes, closes and renames to the final name. Safe to call twice.
  void close();
  /// Rows written so far (not counting the header).
  std::int64_t rows() const noexcept { return rows_; }

 private:
  void flush();

  std::filesystem::path path_, tmp_;
  VehicleSelection selection_;
  std::FILE* file_ = nullptr;
  std::string buffer_;
  std::int64_t rows_ = 0;
};

/// The demo's telemetry: picks the writer and the steps that get rows.
class Telemetry {
 public:
  /// Opens `path` for a run of `lastStep` steps; throws std::runtime_error naming the path.
  Telemetry(const std::filesystem::path& path, const TelemetrySettings& settings, std::int64_t lastStep);
  /// Appends the team's rows if its current step is one that gets them.
  void write(const Team& team);
  /// Appends the team's current rows unless that step was written already (an interrupted
  /// run's last step), then closes.
  void finish(const Team& team);
  /// Rows written so far.
  std::int64_t rows() const noexcept;

 private:
  void writeNow(const Team& team);

  TelemetrySettings settings_;
  std::int64_t lastStep_;
  std::int64_t lastWritten_ = -1;
  std::optional<scenario::TelemetryWriter> all_;
  std::optional<SelectedTelemetryWriter> selected_;
};

}  // namespace formations::demo
