#pragma once
/// @file
/// events.csv: every event a team reports, one row each in the order reported, written
/// atomically (temp name, then rename) as telemetry.csv is.
#include <formations/scenario/staged_file.h>
#include <formations/team.h>

#include <cstdint>
#include <filesystem>
#include <string>

namespace formations::scenario {

/// The exact events.csv header: step and t (s) of the event (events.h), the leader distance d
/// (m) at the end of that step (telemetry.csv's d of the same step), the kind (toString), the
/// vehicle (`f<i>`, or `leader` for the leader and for the team as a whole) and the event's two
/// values a and b, whose meaning depends on the kind (EventKind).
inline constexpr const char* kEventsHeader = "step,t,d,kind,vehicle,a,b";

/// Writes `DIR/events.csv` from a team's bounded event store (Team::events()), drained after
/// every step: numbers are written as in telemetry.csv (the shortest text that reads back
/// bit-exactly). Rows go to `events.csv.tmp`, renamed on close().
class EventWriter {
 public:
  /// Opens `path`.tmp for writing and writes the header; throws std::runtime_error naming the
  /// path if it cannot.
  explicit EventWriter(std::filesystem::path path);
  /// Without close() first (a failed run), `path`.tmp is removed and `path` left as it was.

  /// Appends a row for each event in `team`'s store and adds the events the store had no room
  /// for to dropped(). Call it for the state after construction and after every step, and
  /// clear the store (Team::clearEvents) after each call: a stored event is of the current step
  /// or of the state written before (a disturbance between steps), whose d this writer keeps.
  /// Throws std::logic_error for an event of another step (write() was not called every step).
  void write(const Team& team);
  /// Flushes, closes and renames to the final name (on a write error: removes `path`.tmp and
  /// throws). Safe to call twice.
  void close();
  /// Rows written so far (not counting the header).
  std::int64_t rows() const noexcept { return rows_; }
  /// Events the team reported but could not store (Team::droppedEvents), summed over write():
  /// events.csv lacks them. The per-kind totals (Team::eventTotal) count them.
  std::int64_t dropped() const noexcept { return dropped_; }
  /// The final file name.
  const std::filesystem::path& path() const noexcept { return file_.path(); }

 private:
  detail::StagedFile file_;
  std::int64_t rows_ = 0, dropped_ = 0;
  // The two latest states written: the current one and the one before (−1: none).
  std::int64_t step_ = -1, previousStep_ = -1;
  double d_ = 0.0, previousD_ = 0.0;
};

}  // namespace formations::scenario
