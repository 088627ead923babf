#pragma once
/// @file
/// One run of a sweep scene in the Bullet world formation_demo builds (RunWorld), and what the
/// sweep measures of it: formation time, contacts, the smallest distance between two vehicle
/// bodies and the most expensive step.
#include <formations/scenario/scenario.h>
#include <formations/team.h>

#include <cstdint>
#include <optional>

namespace formations::demo {

/// What one run of a scene measured.
struct SweepOutcome {
  /// summary.json's formation_time (scenario::FormationTime): the end of the last step in which
  /// some follower was not static, s; std::nullopt when one is not static at the end.
  std::optional<double> formationTime;
  std::int64_t contactSteps = 0;   ///< steps whose collision pass found two vehicle bodies overlapping (the final poses' pass included)
  std::int64_t contactPairs = 0;   ///< distinct pairs of vehicles that overlapped at some step
  /// Smallest distance between two vehicle bodies (footprint rectangles, the leader's included
  /// when it has a body) over every state of the run, m; 0 when two overlapped; infinity with
  /// fewer than two bodies.
  double minClearance = 0.0;
  int worstStepQueries = 0;        ///< most plan checker queries in one step (Team::stepChecks)
  double worstStepCpuMs = 0.0;     ///< most CPU time of one world step (team, planning and Bullet; every thread), ms
  double inflation = 0.0;          ///< the plan checker's inflation δ of every box, m (0: no checking)
  bool interrupted = false;        ///< a signal ended the run early: the rest is of the steps run
};

/// Distance between the footprints (length × width rectangles centred on the poses) of two
/// vehicles, m; 0 when they overlap or touch.
double footprintDistance(const geometry::Pose2& a, double lengthA, double widthA, const geometry::Pose2& b, double lengthB,
                         double widthB) noexcept;

/// Smallest footprintDistance between two vehicles of the team now (the leader's body included
/// unless `virtualLeader`), m; infinity for fewer than two bodies.
double smallestClearance(const Team& team, bool virtualLeader);

/// Runs `sc` for its steps (or until SIGINT/SIGTERM, see receivedSignal) and measures it.
/// Misuse reports go to stderr as "PROGRAM: misuse: ...".
SweepOutcome runSweepScene(const scenario::Scenario& sc, const char* program);

}  // namespace formations::demo
