#pragma once
/// @file
/// A leader and its followers: the pure core of the formation method (no Bullet).
#include <formations/control/admissible.h>
#include <formations/control/clearance.h>
#include <formations/control/hermite.h>
#include <formations/control/leader_controller.h>
#include <formations/control/limits.h>
#include <formations/events.h>
#include <formations/geometry/leader_path.h>

#include <algorithm>
#include <array>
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
  /// Threads that advance the followers in parallel each step (0: one per hardware core, 1: none
  /// besides the caller); the result is bit-identical for every value.
  int threads = 0;
  /// Fewest followers for which a step uses those threads; smaller teams run on the calling thread.
  std::size_t parallelMinFollowers = 512;
};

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

/// A follower's mode.
enum class FollowerMode : std::uint8_t { kStatic, kSwitching, kAcquiring };
/// Name of a mode as written in telemetry (`static`, `switching`, `acquiring`).
const char* toString(FollowerMode mode) noexcept;

class Team;

namespace detail {

/// A small persistent pool of worker threads that runs the chunks of one job at a time (Team's
/// parallel follower updates). Copying makes a new pool with as many threads; the destructor
/// joins them.
class WorkerPool {
 public:
  /// A job: called once for every chunk index in [0, chunks), on any of the threads.
  using Job = void (*)(void* context, std::size_t chunk) noexcept;
  /// A pool of `threads` threads in all, the caller of run() included (threads - 1 workers).
  explicit WorkerPool(int threads = 1);
  /// A new pool with as many threads as `other`.
  WorkerPool(const WorkerPool& other);
  /// Replaces this pool by one with as many threads as `other`.
  WorkerPool& operator=(const WorkerPool& other);
  /// Takes over the threads of `other` (which is left with none besides the caller).
  WorkerPool(WorkerPool&& other) noexcept;
  /// Takes over the threads of `other`.
  WorkerPool& operator=(WorkerPool&& other) noexcept;
  /// Stops and joins the workers.
  ~WorkerPool();
  /// Threads that run(), the caller included, spreads chunks over (>= 1).
  int threads() const noexcept { return threads_; }
  /// Runs job(context, c) for every chunk c in [0, chunks) and returns when all have finished;
  /// the caller takes chunks too. Allocates nothing.
  void run(Job job, void* context, std::size_t chunks) noexcept;

 private:
  struct State;
  void start(int threads);
  void stop() noexcept;
  std::unique_ptr<State> state_;
  int threads_ = 1;
};

}  // namespace detail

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
  /// A deterministic measure of the checking work done so far (BulletPlanChecker: pose
  /// evaluations plus weighted contact queries; same scene, same count), reported per step by
  /// Team::stepCheckWork(); 0 when a checker does not measure it.
  virtual std::int64_t work() const noexcept { return 0; }
};

/// A follower's state after a step.
struct FollowerState {
  geometry::Pose2 pose;       ///< world frame
  control::Controls controls; ///< controls at the end of the last step
  /// Static formation (Eq. 4), switching (Eqs. 5–11) or acquiring (Eqs. 12–14) during the last step.
  FollowerMode mode = FollowerMode::kStatic;
  Slot reference;             ///< reference (p, q) at the current leader distance, m
  int type = 0;               ///< index into the team's vehicle types
  int slot = 0;               ///< index of the slot it holds in every formation (its own index unless slots were assigned)
  /// cos and sin of pose.theta, valid only while headingOf == pose.theta (bit for bit): where a
  /// step already has them (followers sharing a row), so that writing body transforms needs no
  /// sincos of its own. NaN (never valid) elsewhere.
  double headingOf = std::numeric_limits<double>::quiet_NaN();
  double cosTheta = 1.0;      ///< cos(headingOf)
  double sinTheta = 0.0;      ///< sin(headingOf)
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

/// A leader and its followers, stepped at a fixed dt. Pure math: no Bullet.
class Team {
 public:
  /// Validates `spec` and builds the team; throws ConfigError naming the bad field.
  explicit Team(TeamSpec spec);

  /// Advances the leader by one step of dt seconds with exact arcs, then every follower
  /// piecewise exactly (Eq. 9; Eqs. 5–8 while switching). Never throws, never produces NaN:
  /// trouble becomes an Event and a safe command.
  void step(double dt) noexcept;

  /// Requests a switch to formation `name` starting at leader distance d0 over Δd (m).
  /// Throws ConfigError for an unknown formation or a bad distance.
  void requestSwitch(const ScheduleEntry& entry);

  /// Moves follower i by (dx, dy) m and dθ rad in the world frame, as a disturbance from outside.
  /// A static follower then re-acquires its slot if it is off by more than the tolerances.
  void disturb(std::size_t i, double dx, double dy, double dtheta) noexcept;
  /// Sets the checker used before committing acquisition curves (nullptr: no checking). Not owned.
  void setPlanChecker(PlanChecker* checker) noexcept { checker_ = checker; }
  /// Where vehicle v (−1 = leader) will be when the leader reaches distance d (m, >= now),
  /// assuming the leader keeps its current controls: static followers hold their slots, switching
  /// ones follow their profile, acquiring ones their committed curve, others keep their controls.
  geometry::Pose2 predictPose(int v, double d) const noexcept;
  /// A stamp of what predictPose(v, ·) depends on: it changes whenever that prediction may have
  /// changed (a step, a committed curve, a new waiting motion, a disturbance), so that a checker
  /// may keep predicted poses while it is unchanged. Never 0.
  std::uint64_t predictionStamp(int v) const noexcept {
    return v < 0 ? generation_ : std::max(generation_, internal_[static_cast<std::size_t>(v)].stamp);
  }
  /// Pose of the point at leader arc length s (m) and offset q (m), heading along the path:
  /// on the recorded path where s <= leaderDistance(), on the arc of the leader's current
  /// controls beyond it.
  geometry::Pose2 slotPose(double s, double q) const noexcept;
  /// The committed acquisition of follower i, or nullptr when it is not on one.
  const control::AcquisitionPlan* acquisition(std::size_t i) const noexcept;
  /// Distance (m) and heading difference (rad) of follower i from its reference now.
  std::pair<double, double> slotError(std::size_t i) const noexcept;

  /// Number of steps taken.
  std::int64_t stepCount() const noexcept { return step_; }
  /// Simulated time, s.
  double time() const noexcept { return t_; }
  /// The leader's arc length, m (TeamSpec::leaderDistance at t = 0).
  double leaderDistance() const noexcept { return path_.endS(); }
  /// The leader's pose, world frame.
  const geometry::Pose2& leaderPose() const noexcept { return path_.endPose(); }
  /// Controls the leader applied over the last step.
  const control::Controls& leaderControls() const noexcept { return leaderControls_; }
  /// The leader's past path.
  const geometry::LeaderPath& path() const noexcept { return path_; }
  /// The followers' states, in spec order.
  const std::vector<FollowerState>& followers() const noexcept { return followers_; }
  /// Vehicle types, indexed by FollowerState::type.
  const std::vector<VehicleType>& vehicleTypes() const noexcept { return spec_.vehicleTypes; }
  /// Index of the leader's vehicle type.
  int leaderType() const noexcept { return leaderType_; }
  /// The formations, by index.
  const std::vector<Formation>& formations() const noexcept { return spec_.formations; }
  /// Index of the formation the team is in (the one it is leaving while a switch runs).
  int currentFormation() const noexcept { return formation_; }
  /// Index of the formation a running switch goes to, or −1 when no switch runs.
  int switchTarget() const noexcept { return switchRunning_ ? switchTarget_ : -1; }
  /// Leader distance (m) at which the running switch ends, or −∞ when none runs.
  double switchEndDistance() const noexcept {
    return switchRunning_ ? switchEnd_ : -std::numeric_limits<double>::infinity();
  }
  /// The admissible leader set of the team.
  const control::AdmissibleLeaderSet& admissible() const noexcept { return admissible_; }
  /// The clearance bound of the formations (computed at construction) and its binding pair.
  const TeamClearance& clearance() const noexcept { return clearance_; }
  /// Whether the leader's curvature is locked for a switch.
  bool curvatureLocked() const noexcept { return lock_.active; }

  /// Events since the last clearEvents(); bounded (see droppedEvents()).
  const std::vector<Event>& events() const noexcept { return events_; }
  /// Forgets the stored events (the per-kind totals stay).
  void clearEvents() noexcept {
    events_.clear();
    dropped_ = 0;
  }
  /// Events that did not fit in the bounded store since the last clearEvents().
  std::int64_t droppedEvents() const noexcept { return dropped_; }
  /// Total events of each kind since construction.
  std::int64_t eventTotal(EventKind kind) const noexcept { return totals_[static_cast<int>(kind)]; }
  /// Steps in which the leader's request was clamped into the admissible set.
  std::int64_t clampedSteps() const noexcept { return clampedSteps_; }
  /// Steps in which a curvature lock overrode the leader's requested curvature.
  std::int64_t lockHeldSteps() const noexcept { return lockHeldSteps_; }
  /// Threads a step spreads the followers over (the caller included; see TeamSpec::threads).
  int threads() const noexcept { return pool_.threads(); }
  /// Sets the threads a step spreads the followers over (0: one per hardware core; teams smaller
  /// than TeamSpec::parallelMinFollowers use one); results do not change. Throws ConfigError
  /// outside [0, 256].
  void setThreads(int threads);
  /// Rows (distinct slot p) whose static followers shared the pieces of the leader's path in
  /// the last step, walked once per row instead of once per follower; 0 when they did not
  /// (fewer than two followers per row on average, or fewer than 4 followers).
  std::size_t staticRows() const noexcept { return rowsActive_ ? rows_.size() : 0; }
  /// Plan-checker queries made during the last step (curves, staging slots and fallback motions
  /// alike).
  int stepChecks() const noexcept { return stepChecks_; }
  /// The checker's work (PlanChecker::work()) during the last step.
  std::int64_t stepCheckWork() const noexcept { return stepWork_; }
  /// Follower control pieces that left their limits (must stay 0).
  std::int64_t limitViolations() const noexcept { return totals_[static_cast<int>(EventKind::kLimitViolation)]; }

 private:
  struct Switch {
    bool active = false;
    double d0 = 0.0, d1 = 0.0;
    Slot from, to;
    PProfile profile = PProfile::kCubic;
  };
  struct Internal {
    // What a static step reads comes first (40 bytes): cursor, slot, acquiring, exact, sw.active.
    geometry::LeaderPath::Index cursor = 0;
    Slot slot;       // static slot (the start slot while switching; the target while acquiring)
    bool acquiring = false;         // on a Hermite curve, approaching, or waiting for one
    bool exact = true;              // static in its slot since the start, never disturbed: it cannot be off its slot
    Switch sw;       // switch plan, when switching
    double qMin = 1.0, qMax = 1.0;  // range of Q (Eq. 6) over the switch
    bool planned = false;           // `plan` is committed
    bool episodeReported = false;   // no-projection / infeasible already reported
    bool conflictReported = false;  // an unresolved conflict already reported
    int retryIn = 0;                // steps until the next planning attempt after a failure
    bool holdFallback = false;      // drive `fallback` (a checked constant motion) until the retry
    bool blocking = false;          // waiting with a projection: later followers wait for it
    int waited = 0;                 // steps spent waiting for a curve
    bool speedMismatch = false;     // its curve does not admit this step's leader speed
    double neighbour = -1.0;        // distance from its slot to the nearest other slot (m; < 0: not yet known)
    bool staged = false;            // holding `stage` (a staging slot) in static mode until a curve to its slot is free
    Slot stage;                     // the staging slot of a two-segment approach
    double safeUntil = 0.0;         // leader distance (m) up to which its checked fallback motion is free
    control::Controls fallback;
    control::Controls fallbackLeader;  // the leader's controls `fallback` was checked with (they map its time to d)
    control::AcquisitionPlan plan;
    std::uint64_t stamp = 0;        // predictionStamp: set by touch() when its own prediction changes
    int swapMark = 0;               // `waited` at its last slot swap (swapSlots)
  };
  struct Lock {
    bool active = false;
    double start = 0.0, end = 0.0;
    double K = 0.0;
  };
  struct PendingSwitch {
    ScheduleEntry entry;
    int formation = 0;
    bool locked = false;
  };

  void report(EventKind kind, int follower, double a = 0.0, double b = 0.0) noexcept;
  /// Marks follower i's prediction as changed (predictionStamp).
  void touch(std::size_t i) noexcept { internal_[i].stamp = ++stampClock_; }
  /// Marks follower i's prediction as changed when the scope ends, after whatever changed it.
  struct TouchOnExit {
    Team& team;
    std::size_t i;
    ~TouchOnExit() { team.touch(i); }
  };
  /// Marks every prediction as changed (predictionStamp).
  void newGeneration() noexcept { generation_ = ++stampClock_; }
  /// Followers of a range of the advance, counted as it goes.
  struct AdvanceCounts {
    std::size_t nonStatic = 0;  ///< left acquiring or switching
    std::size_t watched = 0;    ///< acquiring or not exact (the reacquire check must look at them)
    std::size_t rowMisses = 0;  ///< static followers whose slot p had no row in rows_
  };
  /// Events of one chunk of followers advanced in parallel, merged in follower order after the join.
  struct ChunkEvents {
    std::vector<Event> events;                                           ///< the first kEventCapacity
    std::array<std::int64_t, static_cast<int>(EventKind::kCount)> overflow{};  ///< the rest, by kind
    AdvanceCounts counts;                                                ///< what advanceRange() counted
  };
  /// Arguments of the step's follower advance, for the chunks run by the pool.
  struct AdvanceJob {
    double dBegin = 0.0, L = 0.0, uL = 0.0, dt = 0.0;
  };
  /// Smallest and largest static offset q of the followers of one vehicle type, m.
  struct TypeOffsets {
    double qMin = 0.0, qMax = 0.0;
    bool any = false;
  };
  /// Static followers of one vehicle type at one p (a row): their q range, m, and a cursor into
  /// the leader's path at the row's projection point.
  struct RowOffsets {
    double p = 0.0;
    int type = 0;
    double qMin = 0.0, qMax = 0.0;
    geometry::LeaderPath::Index cursor = 0;
  };
  /// One piece of a static follower's step (Eq. 9): the part of one leader segment under its
  /// projection window. It depends only on the slot's p (not q), so the followers of a row share it.
  struct StaticPiece {
    double K = 0.0;          ///< leader curvature, 1/m
    double len = 0.0;        ///< leader arc length of the piece, m (0: the piece only turns by `kink`)
    double sincHalf = 1.0;   ///< sinc(K·len/2)
    double c = 1.0;          ///< cosine of the chord direction of a follower with heading `theta`
    double s = 0.0;          ///< sine of that direction
    double theta = 0.0;      ///< path heading at the piece's start, rad, as the path rounds it
    double dTheta = 0.0;     ///< path heading at the piece's end minus `theta`, rad (rounded values)
    double kink = 0.0;       ///< turn about (px, py) after the piece (a segment end's heading rounding), rad
    double px = 0.0;         ///< pivot of `kink`, world frame, m
    double py = 0.0;         ///< pivot of `kink`, world frame, m
  };
  /// The pieces this step of the static followers at one p (a row), in rowPieces_.
  struct StaticRow {
    double p = 0.0;                            ///< the row's slot p, m
    std::size_t first = 0;                     ///< index of its first piece in rowPieces_
    std::size_t count = 0;                     ///< number of pieces
    geometry::LeaderPath::Index cursor = 0;    ///< path segment at the window's end
    double thetaEnd = 0.0;                     ///< path heading at the window's end, rad (NaN: no pieces)
    double cosEnd = 1.0;                       ///< cos(thetaEnd)
    double sinEnd = 0.0;                       ///< sin(thetaEnd)
  };
  /// A vehicle type's limits, and VehicleLimits::admits(·, kLimitSlack) as four precomputed bounds.
  struct LimitBounds {
    control::VehicleLimits exact;
    double uLo = 0.0, uHi = 0.0, kLo = 0.0, kHi = 0.0;
  };
  static LimitBounds limitBounds(const control::VehicleLimits& lim) noexcept;
  /// The single gate of follower motion: every piece of every mode moves follower i through it.
  /// Controls `c` inside `lim` up to rounding (kLimitSlack) move `pose` by the producer's own
  /// motion `exact(pose)` (an exact arc of c over `time` seconds, or Eq. 9's closed form);
  /// others are clamped into the limits and drive that arc instead (kFollowerClamped). Either
  /// way `controls` becomes c clamped into the limits exactly.
  template <class Exact>
  void drive(std::size_t i, geometry::Pose2& pose, control::Controls& controls, const control::Controls& c,
             double time, const LimitBounds& lim, Exact&& exact) noexcept;
  /// drive() for an exact arc of c over `time` seconds (every mode but a static piece).
  void driveArc(std::size_t i, const control::Controls& c, double time, const LimitBounds& lim) noexcept;
  template <class Fn>
  geometry::LeaderPath::Index walkStatic(double sa, double sb, geometry::LeaderPath::Index hint,
                                         Fn&& emit) const noexcept;
  void applyStaticPiece(std::size_t i, geometry::Pose2& pose, control::Controls& controls, double q, double uL,
                        const StaticPiece& piece, const LimitBounds& lim) noexcept;
  void prepareRows(double dBegin, double dEnd) noexcept;
  AdvanceCounts advanceRange(std::size_t begin, std::size_t end) noexcept;
  static void advanceChunk(void* team, std::size_t chunk) noexcept;
  void advanceAll(double dBegin, double L, double uL, double dt) noexcept;
  bool clampStaticFast(control::SpeedInterval& iv, double d, double dMax, double K) noexcept;
  control::Controls clampLeader(control::Controls request, double dt) noexcept;
  bool advanceFollower(std::size_t i, double dBegin, double L, double uL, double dt) noexcept;
  void updateSchedule(double dt) noexcept;
  void beginSwitch(PendingSwitch& pending) noexcept;
  void advanceStaticRange(std::size_t i, const Slot& slot, double da, double db, double uL) noexcept;
  void restrictStatic(control::SpeedInterval& iv, std::size_t i, const Slot& slot, double da, double db,
                      double Knew, double dNew) const noexcept;
  std::pair<double, double> curvatureRange(geometry::LeaderPath::Index first, double sb, double Knew,
                                           double dNew) const noexcept;
  void delayPending(std::size_t k, double newAt) noexcept;
  void updateAcquisitions() noexcept;
  enum class PlanResult : std::uint8_t { kPlanned, kNoProjection, kInfeasible, kConflict };
  PlanResult tryPlan(std::size_t i, bool replan) noexcept;
  control::Controls waitingControls(std::size_t i) noexcept;
  /// Distance from follower i's slot to the nearest other follower's slot (m), cached in `neighbour`.
  double slotSpacing(std::size_t i) noexcept;
  void chooseFallback(std::size_t i) noexcept;
  void recheckFallback(std::size_t i) noexcept;
  control::Controls divertLeader(control::Controls req) noexcept;
  double fallbackHorizon() const noexcept;
  void swapSlots(std::size_t i) noexcept;
  bool tradeStages(std::size_t i) noexcept;
  std::optional<std::pair<int, double>> checkPlan(std::size_t i, const control::AcquisitionPlan& plan) noexcept;
  std::optional<std::pair<int, double>> checkMotion(std::size_t i, const control::Controls& c, double horizon) noexcept;
  void advanceAcquiring(std::size_t i, double dBegin, double L, double uL, double dt) noexcept;
  template <class Fn>
  void advancePieces(std::size_t i, double a, double b, double uL, Fn&& unitControls) noexcept;
  double minSlotP(int formation) const noexcept;
  bool curvatureConstant(double sa, double sb, double K) const noexcept;

  TeamSpec spec_;
  int leaderType_ = 0;
  control::AdmissibleLeaderSet admissible_;
  TeamClearance clearance_;
  geometry::LeaderPath path_;
  control::Controls leaderControls_;
  std::vector<FollowerState> followers_;
  std::vector<Internal> internal_;
  std::vector<std::size_t> acquiringOrder_;  // scratch: acquiring followers in planning order
  int formation_ = 0;
  std::vector<PendingSwitch> pending_;  // sorted by start
  std::size_t nextPending_ = 0;
  PlanChecker* checker_ = nullptr;
  int stepChecks_ = 0;          // checker queries so far in this step
  std::int64_t stepWork_ = 0;   // checker work so far in this step
  Lock lock_;
  bool lockHeldReported_ = false;
  bool switchRunning_ = false;
  int switchTarget_ = 0;
  double switchEnd_ = 0.0;
  bool clamping_ = false;
  std::int64_t clampedSteps_ = 0;
  std::int64_t lockHeldSteps_ = 0;
  std::int64_t step_ = 0;
  double t_ = 0.0;
  double minP_ = 0.0;
  double lastDt_ = 1.0 / 60.0;
  double leaderCheckedK_ = std::numeric_limits<double>::quiet_NaN();  ///< curvature the leader's motion was last checked with (divertLeader)
  double leaderCheckedUntil_ = 0.0;         ///< leader distance (m) until which that check stands
  bool leaderConflictReported_ = false;     ///< an unresolved leader conflict was reported (once per episode)
  double tBase_ = 0.0;           // time is tBase_ + (step_ − stepBase_)·lastDt_ while dt stays the same
  std::int64_t stepBase_ = 0;
  std::vector<Event> events_;
  std::int64_t dropped_ = 0;
  std::array<std::int64_t, static_cast<int>(EventKind::kCount)> totals_{};
  detail::WorkerPool pool_;                 ///< threads of the parallel follower advance
  std::vector<ChunkEvents> chunkEvents_;    ///< one per chunk of the parallel advance
  AdvanceJob job_;                          ///< arguments of the running parallel advance
  std::size_t nonStatic_ = 0;               ///< followers acquiring or switching after the last advance
  double runStart_ = -std::numeric_limits<double>::infinity();  ///< leader arc length (m) since which every appended segment has curvature runK_
  double runK_ = 0.0;                       ///< curvature of the newest segments, 1/m
  bool offsetsValid_ = false;               ///< typeOffsets_ describe the current static slots
  std::vector<TypeOffsets> typeOffsets_;    ///< per vehicle type, over the static followers
  std::vector<RowOffsets> rowOffsets_;      ///< per (p, vehicle type), over the static followers, by p
  double staticPMin_ = 0.0;                 ///< smallest p of the static followers, m
  bool rowsValid_ = false;                  ///< rows_ and rowOf_ hold the p of every follower's slot
  bool rowsActive_ = false;                 ///< rows_ hold this step's pieces (rows are shared enough to pay)
  std::vector<StaticRow> rows_;             ///< one per distinct slot p, by p
  std::vector<std::uint32_t> rowOf_;        ///< per follower, its row in rows_ (when its slot was indexed)
  std::vector<StaticPiece> rowPieces_;      ///< this step's pieces of every row
  std::vector<LimitBounds> typeBounds_;     ///< limitBounds() per vehicle type
  bool allExact_ = false;                   ///< after the last advance every follower was exact, none acquiring
  std::uint64_t stampClock_ = 1;            ///< last stamp handed out (predictionStamp)
  std::uint64_t generation_ = 1;            ///< stamp of the last change to every prediction
};

}  // namespace formations
