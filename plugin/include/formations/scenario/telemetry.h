#pragma once
/// @file
/// Telemetry CSV and the run summary, written atomically (temp name, then rename).
#include <formations/scenario/staged_file.h>
#include <formations/team.h>

#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace formations::scenario {

/// The exact telemetry header.
inline constexpr const char* kTelemetryHeader = "step,t,id,role,mode,x,y,theta,u,K,d,p,q,err_pos,err_theta";

/// Ground truth of a follower (paper IV.A): where its reference (p, q) puts it on the recorded
/// leader path, γ(d+p) + q·n(d+p), and the path heading θ_L(d+p) there. Computed from the path
/// alone, independently of the control law.
struct GroundTruth {
  double errPos = 0.0;    ///< distance to the ground-truth position, m
  double errTheta = 0.0;  ///< heading − θ_L(d+p), wrapped to (−π, π], rad
};
/// Ground-truth errors of follower i of `team` now.
GroundTruth groundTruth(const Team& team, std::size_t i) noexcept;

/// Which vehicles get telemetry rows (ids as in the CSV: `leader`, `f0`, `f1`, ...).
struct TelemetryVehicles {
  bool all = true;                    ///< every vehicle (the default)
  bool leader = false;                ///< the leader (when not all)
  std::vector<std::size_t> followers; ///< follower indices, ascending, unique (when not all); indices the team lacks are skipped
};

/// Writes `DIR/telemetry.csv`, one row per vehicle per step; doubles round-trip (shortest
/// representation that reads back bit-exactly). Rows go to `telemetry.csv.tmp`, renamed on close().
/// Optionally only some vehicles (always the leader first, then followers by index) and only
/// every Nth step (step 0 included; finish() adds the last one); the rows written are the
/// same bytes as the full file's rows for those vehicles and steps.
class TelemetryWriter {
 public:
  /// Opens `path`.tmp for writing; throws std::runtime_error naming the path if it cannot, and
  /// std::invalid_argument for every < 1.
  explicit TelemetryWriter(std::filesystem::path path, TelemetryVehicles vehicles = {}, std::int64_t every = 1);
  /// Without close() or finish() first (a failed run), `path`.tmp is removed and `path` left as
  /// it was: only a closed writer replaces the file.

  /// Appends the rows of the selected vehicles in the team's current state (the leader, then
  /// followers by index) if its step is a multiple of `every`.
  void write(const Team& team);
  /// Appends the team's current rows unless that step was the last one written (so a run's
  /// last step, or an interrupted run's, is always in the file), then closes.
  void finish(const Team& team);
  /// Flushes, closes and renames to the final name (on a write error: removes `path`.tmp and
  /// throws). Safe to call twice.
  void close();
  /// Rows written so far (not counting the header).
  std::int64_t rows() const noexcept { return rows_; }
  /// The final file name.
  const std::filesystem::path& path() const noexcept { return file_.path(); }

 private:
  void writeRows(const Team& team);

  TelemetryVehicles vehicles_;
  std::int64_t every_ = 1;         // checked before file_ opens
  std::int64_t lastWritten_ = -1;  // step of the newest rows, −1 before any
  detail::StagedFile file_;
  std::int64_t rows_ = 0;
};

/// Formation time (summary.json's `formation_time` and each follower's `acquired_at`): the end
/// of the last step in which a follower's mode was not static, that is the t of the last
/// observed state (telemetry row) whose mode is not `static`; every later state has it static
/// in its slot. A follower never seen out of static mode has the time of the first observed
/// state (0 for a run from the start); one not static in the last observed state has none.
class FormationTime {
 public:
  /// Records the followers' modes in the team's current state (call it once per step, step 0 included).
  void observe(const Team& team);
  /// Follower i's time (s), or std::nullopt if it is not static in the last observed state.
  std::optional<double> acquiredAt(std::size_t i) const noexcept;
  /// The latest acquiredAt over all followers (s; the first observed time without followers),
  /// or std::nullopt if some follower is not static in the last observed state.
  std::optional<double> formationTime() const noexcept;
  /// Followers observed so far.
  std::size_t followers() const noexcept { return lastNotStatic_.size(); }

 private:
  std::vector<double> lastNotStatic_;  // t of the last state not static, s (the first observed t if none)
  std::vector<char> notStaticNow_;     // not static in the last observed state
  double start_ = 0.0;                 // t of the first observed state, s
  bool started_ = false;
};

/// Running statistics for summary.json.
class SummaryBuilder {
 public:
  /// Records the errors of the team's current state.
  void observe(const Team& team);
  /// Largest err_pos (m) observed over all followers in `mode`.
  double maxErrPos(FollowerMode mode) const noexcept;
  /// Largest |err_theta| (rad) observed over all followers (while switching or acquiring a
  /// follower's heading differs from the path's by design).
  double maxErrTheta() const noexcept;
  /// Largest |err_theta| (rad) observed over all followers in static mode.
  double maxErrThetaStatic() const noexcept;
  /// The formation time of the states observed so far (FormationTime): summary.json's
  /// `formation_time` and the followers' `acquired_at`.
  const FormationTime& formationTime() const noexcept { return formation_; }
  /// Events the team reported but could not keep for events.csv (EventWriter::dropped); when
  /// above 0, write() adds `events_dropped` so that the file's rows are not taken for all.
  void setEventsDropped(std::int64_t n) noexcept { eventsDropped_ = n; }
  /// Writes `path` atomically: per follower max and final err_pos, err_theta (rad, the final one
  /// signed), max err_pos by mode and `acquired_at` (s or null); `formation_time` (s or null);
  /// event totals by toString(EventKind) (and `events_dropped` when set above 0); vehicle contact steps
  /// and pairs; leader clamp and lock-held steps; limit violations; steps; simulated and wall
  /// time (s); whether the run was interrupted. Throws std::runtime_error naming the file.
  void write(const std::filesystem::path& path, const Team& team, const std::string& scenarioName,
             std::int64_t contactSteps, std::int64_t contactPairs, double wallSeconds,
             bool interrupted) const;

 private:
  struct PerFollower {
    double maxErrPos = 0.0, maxErrTheta = 0.0, finalErrPos = 0.0, finalErrTheta = 0.0;
    double maxErrPosStatic = 0.0, maxErrPosSwitching = 0.0, maxErrPosAcquiring = 0.0;
    double maxErrThetaStatic = 0.0;
  };
  std::vector<PerFollower> followers_;
  FormationTime formation_;
  std::int64_t observed_ = 0;
  std::int64_t eventsDropped_ = 0;
};

}  // namespace formations::scenario
