#pragma once
/// @file
/// The interface through which a team checks candidate motions for conflicts before it commits
/// to them.
#include <formations/control/hermite.h>
#include <formations/control/limits.h>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <utility>

namespace formations {

class Team;

/// The default inflation fraction of a plan checker: every box grows by this fraction of the
/// smallest half-width of the team's vehicles (bullet::BulletPlanChecker; scenario
/// "collision_inflation").
constexpr double kDefaultInflationFraction = 0.25;
/// The largest inflation fraction: a box grows by at most the smallest half-width.
constexpr double kMaxInflationFraction = 1.0;

/// Checks candidate acquisition curves against the rest of the team before a follower commits
/// to one (the Bullet adapter implements it with Bullet's collision world).
class PlanChecker {
 public:
  virtual ~PlanChecker() = default;
  /// The first vehicle (−1 = leader, 0.. followers) that `follower` would overlap if it drove
  /// `plan` while every other vehicle moves as Team::predictPose says, with the leader distance
  /// at which the overlap happens; std::nullopt if none.
  virtual std::optional<std::pair<int, double>> firstConflict(const Team& team, std::size_t follower,
                                                              const control::AcquisitionPlan& plan) = 0;
  /// As firstConflict, for `follower` driving constant controls `c` by time (the leader keeping
  /// its current speed) while the leader covers the next `horizon` metres.
  virtual std::optional<std::pair<int, double>> firstConflictMotion(const Team& team, std::size_t follower,
                                                                    const control::Controls& c, double horizon) = 0;
  /// As firstConflictMotion, for the leader driving constant controls `c` over the next
  /// `horizon` metres, against the followers as Team::predictPose says (their slots ahead of the
  /// recorded path on the leader's curvature c.K). The default finds no conflict.
  virtual std::optional<std::pair<int, double>> firstConflictLeader(const Team& team, const control::Controls& c,
                                                                    double horizon) {
    (void)team, (void)c, (void)horizon;
    return std::nullopt;
  }
  /// The first vehicle that `follower`, moving as Team::predictPose says (a switching follower
  /// along its profile), would overlap while the leader covers [now, end], with the leader
  /// distance of the overlap; std::nullopt if none. Acquiring followers are not checked against:
  /// each checks its own motion against this one's before it commits to it. The default finds
  /// no conflict.
  virtual std::optional<std::pair<int, double>> firstConflictPredicted(const Team& team, std::size_t follower, double end) {
    (void)team, (void)follower, (void)end;
    return std::nullopt;
  }
  /// A deterministic measure of the checking work done so far (BulletPlanChecker: pose
  /// evaluations plus weighted contact queries; same scene, same count), reported per step by
  /// Team::stepCheckWork(); 0 when a checker does not measure it.
  virtual std::int64_t work() const noexcept { return 0; }
};

}  // namespace formations
