#pragma once
/// @file
/// What a Team is built from (the C++ API equivalent of a scenario file) and the error that
/// names a bad field of it.
#include <formations/control/leader_controller.h>
#include <formations/control/limits.h>
#include <formations/geometry/pose.h>

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace formations {

/// A kind of vehicle: its limits (Eq. 2) and its body.
struct VehicleType {
  std::string name;              ///< unique, used by followers and the leader
  control::VehicleLimits limits; ///< Eq. 2
  double length = 4.0;           ///< body extent along the heading, m
  double width = 2.0;            ///< body extent across the heading, m
  double height = 1.5;           ///< body extent upwards, m
  double radius = 2.0;           ///< radius of a circle that holds the body footprint, m
  std::string mesh;              ///< mesh file for rendering, relative to the assets folder
};

/// A follower's place in a formation, in curvilinear coordinates.
struct Slot {
  double p = 0.0;  ///< along the leader's past path, m (<= 0: behind the leader)
  double q = 0.0;  ///< along the left normal, m
};

/// A named formation: slot i belongs to follower i.
struct Formation {
  /// Unique name, used by the schedule (ScheduleEntry::formation).
  std::string name;
  /// One slot per follower, curvilinear coordinates (p, q) along the leader's path in m (Eq. 3).
  std::vector<Slot> slots;
};

/// How p(d) moves during a switch.
enum class PProfile : std::uint8_t {
  kLinear,  ///< Eq. 11, corrected in docs/paper-notes.md: p0 + (p1 − p0)·τ (speed jumps at both ends)
  kCubic,   ///< the smoothstep of Eq. 10, like q (speed continuous at both ends)
};

/// One entry of the formation schedule.
struct ScheduleEntry {
  double at = 0.0;        ///< leader arc length where the switch starts, m
  std::string formation;  ///< target formation
  double over = 0.0;      ///< leader distance the switch takes, m (0: instant, only for the first entry; else >= 1e-6)
  /// How p moves during the switch (q always follows the cubic of Eq. 10).
  PProfile profile = PProfile::kCubic;
};

/// A follower to create.
struct FollowerSpec {
  std::string type;                       ///< a VehicleType name
  std::optional<geometry::Pose2> pose;    ///< start pose (world); none: in its slot
};

/// Everything a Team is built from: the C++ API equivalent of a scenario file.
struct TeamSpec {
  /// The kinds of vehicle (limits of Eq. 2, body sizes in m), each with a unique name.
  std::vector<VehicleType> vehicleTypes;
  std::string leaderType;                                ///< a VehicleType name
  geometry::Pose2 leaderPose;                            ///< world frame
  /// The leader's arc length at t = 0, m (|value| <= 1e9): where Team::leaderDistance() starts
  /// counting; the schedule's distances (ScheduleEntry::at, after the first entry) are on the
  /// same scale. The motion does not depend on it.
  double leaderDistance = 0.0;
  std::shared_ptr<control::LeaderController> controller; ///< must be set
  /// The formations the schedule may name, each with one slot per follower (m, curvilinear).
  std::vector<Formation> formations;
  /// The followers, in slot order (follower i holds slot i unless assignSlots swaps them).
  std::vector<FollowerSpec> followers;
  std::vector<ScheduleEntry> schedule;  ///< first entry (at = 0) picks the initial formation
  /// Whether the leader has a body (false: a virtual reference agent); slots must keep their
  /// footprints clear of a leader's with one, at (0, 0) and in turns (Team::clearance()).
  bool leaderBody = true;
  /// A testing aid for contact handling: accept slots whose footprints overlap (on a straight
  /// path), which the team otherwise refuses, and leave those pairs out of the clearance bound.
  bool allowOverlappingSlots = false;
  double historyMargin = 50.0;          ///< leader history kept beyond the farthest follower, m
  int piecesPerStep = 4;                ///< fewest sub-pieces per step for varying controls (switching, acquiring)
  double maxPieceLength = 0.025;        ///< longest sub-piece, m of leader distance (the error is second order in it)
  bool assignSlots = true;              ///< followers that start away from their slots swap slots (same type only) for the least total distance
  double acquireSpeedHeadroom = 0.2;    ///< while a follower waits for a curve the leader keeps below (1 − this)·its u_max, so it can catch up
  double reacquireDistance = 1.0;       ///< a static follower farther than this from its slot re-acquires it, m (<= 0: never)
  double reacquireHeading = 0.1;        ///< ... or whose heading differs by more than this, rad (<= 0: never)
  /// Most first-plan attempts (acquisition curve searches) per step, in [1, kMaxPlanBudget]; the
  /// followers past it wait a step while their checked motion stays safe, so that a large team
  /// never makes one step slow.
  int planBudget = 6;
  /// Threads that advance the followers in parallel each step (0: one per hardware core, 1: none
  /// besides the caller); the result is bit-identical for every value.
  int threads = 0;
  /// Fewest followers for which a step uses those threads; smaller teams run on the calling thread.
  std::size_t parallelMinFollowers = 512;
};

/// The largest TeamSpec::planBudget.
constexpr int kMaxPlanBudget = 1000000;

/// Bad configuration: names the field (JSON-style path, e.g. `formations.vee[3][1]`) and what
/// would be valid. Thrown only while a team is built, never from step().
class ConfigError : public std::runtime_error {
 public:
  /// An error at JSON-style field `path`; what() is "path: message".
  ConfigError(std::string path, const std::string& message)
      : std::runtime_error(path + ": " + message), path_(std::move(path)) {}
  /// The offending field.
  const std::string& path() const noexcept { return path_; }

 private:
  std::string path_;
};

/// The clearance bound of a team's formations and the pair of vehicles that binds it.
struct TeamClearance {
  /// Largest |K| (1/m) of a leader path of constant curvature at which no two footprints of a
  /// formation (the leader's at slot (0, 0) included) come within control::kClearanceGap of
  /// each other; infinity when none do up to the
  /// limit-based bound. The leader's admissible curvature (and so the curvature a switch locks)
  /// is the smaller of the two.
  double K = std::numeric_limits<double>::infinity();
  double limitK = 0.0;     ///< the bound from the vehicles' limits alone, 1/m
  int formation = -1;      ///< formation of the binding pair (−1: none binds)
  int a = -1;              ///< one slot of the binding pair (−1: the leader), the smaller index
  int b = -1;              ///< the other slot of the binding pair
  double contactK = 0.0;   ///< the signed curvature just above K at which their footprints meet, 1/m
};

}  // namespace formations
