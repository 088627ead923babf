#pragma once
/// @file
/// A leader and its followers: the pure core of the formation method (no Bullet). Team is the
/// facade; its stages live in the core's sources, one a file, around the plain data of
/// formations/detail/team_state.h.
#include <formations/control/admissible.h>
#include <formations/control/clearance.h>
#include <formations/control/hermite.h>
#include <formations/control/leader_controller.h>
#include <formations/control/limits.h>
#include <formations/detail/team_state.h>
#include <formations/events.h>
#include <formations/follower_state.h>
#include <formations/geometry/leader_path.h>
#include <formations/plan_checker.h>
#include <formations/team_spec.h>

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
  void setPlanChecker(PlanChecker* checker) noexcept { acquisition_.checker = checker; }
  /// Where vehicle v (−1 = leader) will be when the leader reaches distance d (m, >= now),
  /// assuming the leader keeps its current controls: static followers hold their slots, switching
  /// ones follow their profile (heading along their own motion, θ_path + atan2(q', (1 + p')·N)),
  /// acquiring ones their committed curve, others keep their controls.
  geometry::Pose2 predictPose(int v, double d) const noexcept;
  /// Where predictPose(v, ·) becomes a slot's pose: the leader distance from which it holds a
  /// slot (a static follower's or a staging slot now, an acquiring one's at the end of its curve;
  /// the leader, on its own arc, from now) and that slot's p (the leader: 0). From +∞ where the
  /// prediction holds no slot (a waiting, fallback or switching follower). Two vehicles holding
  /// slots whose points lie ahead of the recorded path move as one rigid body from then on.
  std::pair<double, double> slotHeldFrom(int v) const noexcept;
  /// While follower i switches, the largest speed of its motion per unit leader speed over the
  /// switch (the maximum of Q, Eq. 6, over the profile, a bound on |dX/dd|); 0 otherwise.
  double switchRate(std::size_t i) const noexcept {
    return hot_[i].phase == detail::Phase::kSwitching ? cold_[i].qMax : 0.0;
  }
  /// A stamp of what predictPose(v, ·) depends on: it changes whenever that prediction may have
  /// changed (a step, a committed curve, a new waiting motion, a disturbance), so that a checker
  /// may keep predicted poses while it is unchanged. Never 0.
  std::uint64_t predictionStamp(int v) const noexcept {
    return v < 0 ? stamps_.generation : std::max(stamps_.generation, cold_[static_cast<std::size_t>(v)].stamp);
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
  std::int64_t stepCount() const noexcept { return clock_.step; }
  /// Simulated time, s.
  double time() const noexcept { return clock_.t; }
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
  int leaderType() const noexcept { return bounds_.leaderType; }
  /// The formations, by index.
  const std::vector<Formation>& formations() const noexcept { return spec_.formations; }
  /// Index of the formation the team is in (the one it is leaving while a switch runs).
  int currentFormation() const noexcept { return schedule_.formation; }
  /// Index of the formation a running switch goes to, or −1 when no switch runs.
  int switchTarget() const noexcept { return schedule_.running ? schedule_.target : -1; }
  /// Leader distance (m) at which the running switch ends, or −∞ when none runs.
  double switchEndDistance() const noexcept {
    return schedule_.running ? schedule_.end : -std::numeric_limits<double>::infinity();
  }
  /// The admissible leader set of the team.
  const control::AdmissibleLeaderSet& admissible() const noexcept { return bounds_.admissible; }
  /// The clearance bound of the formations (computed at construction) and its binding pair.
  const TeamClearance& clearance() const noexcept { return bounds_.clearance; }
  /// Whether the leader's curvature is locked for a switch.
  bool curvatureLocked() const noexcept { return schedule_.lock.active; }

  /// Events since the last clearEvents(); bounded (see droppedEvents()).
  const std::vector<Event>& events() const noexcept { return log_.events; }
  /// Forgets the stored events (the per-kind totals stay).
  void clearEvents() noexcept {
    log_.events.clear();
    log_.dropped = 0;
  }
  /// Events that did not fit in the bounded store since the last clearEvents().
  std::int64_t droppedEvents() const noexcept { return log_.dropped; }
  /// Total events of each kind since construction.
  std::int64_t eventTotal(EventKind kind) const noexcept { return log_.totals[static_cast<int>(kind)]; }
  /// Steps in which the leader's request was clamped into the admissible set.
  std::int64_t clampedSteps() const noexcept { return governor_.clampedSteps; }
  /// Steps in which a curvature lock overrode the leader's requested curvature.
  std::int64_t lockHeldSteps() const noexcept { return schedule_.lockHeldSteps; }
  /// Threads a step spreads the followers over (the caller included; see TeamSpec::threads).
  int threads() const noexcept { return advance_.pool.threads(); }
  /// Sets the threads a step spreads the followers over (0: one per hardware core; teams smaller
  /// than TeamSpec::parallelMinFollowers use one); results do not change. Throws ConfigError
  /// outside [0, 256].
  void setThreads(int threads);
  /// Rows (distinct slot p) whose static followers shared the pieces of the leader's path in
  /// the last step, walked once per row instead of once per follower; 0 when they did not
  /// (fewer than two followers per row on average, or fewer than 4 followers).
  std::size_t staticRows() const noexcept { return rows_.active ? rows_.rows.size() : 0; }
  /// Plan-checker queries made during the last step (curves, staging slots and fallback motions
  /// alike).
  int stepChecks() const noexcept { return acquisition_.stepChecks; }
  /// The checker's work (PlanChecker::work()) during the last step.
  std::int64_t stepCheckWork() const noexcept { return acquisition_.stepWork; }
  /// Follower control pieces that left their limits (must stay 0).
  std::int64_t limitViolations() const noexcept { return log_.totals[static_cast<int>(EventKind::kLimitViolation)]; }

 private:
  /// Records an event in the team's store.
  void report(EventKind kind, int follower, double a = 0.0, double b = 0.0) noexcept;
  /// Records an event of the follower advance in `sink`, the store of the chunk of followers it
  /// came from (merged in follower order after the join), or in the team's store (nullptr).
  void report(detail::ChunkEvents* sink, EventKind kind, int follower, double a = 0.0, double b = 0.0) noexcept;
  /// Marks follower i's prediction as changed (predictionStamp).
  void touch(std::size_t i) noexcept { cold_[i].stamp = ++stamps_.clock; }
  /// Marks follower i's prediction as changed when the scope ends, after whatever changed it.
  struct TouchOnExit {
    Team& team;
    std::size_t i;
    ~TouchOnExit() { team.touch(i); }
  };
  /// The one place a follower's phase changes: sets follower i's phase, its FollowerState::mode
  /// to match and, with `stamp`, marks its prediction as changed (touch()). The follower advance
  /// passes false: it runs on the worker pool, and the step's closing newGeneration() changes
  /// every prediction anyway.
  void setPhase(std::size_t i, detail::Phase phase, bool stamp = true) noexcept;
  /// Drops follower i's committed curve, if it is on one (kOnCurve -> kWaiting).
  void dropCurve(std::size_t i) noexcept {
    if (hot_[i].phase == detail::Phase::kOnCurve) setPhase(i, detail::Phase::kWaiting);
  }
  /// Marks every prediction as changed (predictionStamp).
  void newGeneration() noexcept { stamps_.generation = ++stamps_.clock; }
  static detail::LimitBounds limitBounds(const control::VehicleLimits& lim) noexcept;
  /// The single gate of follower motion: every piece of every mode moves follower i through it.
  /// Controls `c` inside `lim` up to rounding (kLimitSlack) move `pose` by the producer's own
  /// motion `exact(pose)` (an exact arc of c over `time` seconds, or Eq. 9's closed form);
  /// others are clamped into the limits and drive that arc instead (kFollowerClamped). Either
  /// way `controls` becomes c clamped into the limits exactly.
  template <class Exact>
  void drive(detail::ChunkEvents* sink, std::size_t i, geometry::Pose2& pose, control::Controls& controls, const control::Controls& c,
             double time, const detail::LimitBounds& lim, Exact&& exact) noexcept;
  /// drive() for an exact arc of c over `time` seconds (every mode but a static piece).
  void driveArc(detail::ChunkEvents* sink, std::size_t i, const control::Controls& c, double time, const detail::LimitBounds& lim) noexcept;
  template <class Fn>
  geometry::LeaderPath::Index walkStatic(double sa, double sb, geometry::LeaderPath::Index hint,
                                         Fn&& emit) const noexcept;
  void applyStaticPiece(detail::ChunkEvents* sink, std::size_t i, geometry::Pose2& pose, control::Controls& controls, double q, double uL,
                        const detail::StaticPiece& piece, const detail::LimitBounds& lim) noexcept;
  void prepareRows(double dBegin, double dEnd) noexcept;
  /// Advances followers [begin, end) (their events go to `sink`, see report()).
  detail::AdvanceCounts advanceRange(std::size_t begin, std::size_t end, detail::ChunkEvents* sink) noexcept;
  static void advanceChunk(void* team, std::size_t chunk) noexcept;
  void advanceAll(double dBegin, double L, double uL, double dt) noexcept;
  bool clampStaticFast(control::SpeedInterval& iv, double d, double dMax, double K) noexcept;
  control::Controls clampLeader(control::Controls request, double dt) noexcept;
  bool advanceFollower(detail::ChunkEvents* sink, std::size_t i, double dBegin, double L, double uL, double dt) noexcept;
  void updateSchedule(double dt) noexcept;
  void beginSwitch(detail::PendingSwitch& pending) noexcept;
  /// Checks every switching follower's profile against the other vehicles (not the acquiring
  /// ones, which check their own motion) and reroutes the followers it cannot free; see
  /// switch_schedule.cpp. `feasible(length)` stores the followers' speed ranges for a length.
  template <class Feasible>
  double checkSwitch(double d0, double length, const Formation& to, PProfile profile, Feasible&& feasible) noexcept;
  void advanceStaticRange(detail::ChunkEvents* sink, std::size_t i, const Slot& slot, double da, double db, double uL) noexcept;
  void restrictStatic(control::SpeedInterval& iv, std::size_t i, const Slot& slot, double da, double db,
                      double Knew, double dNew) const noexcept;
  std::pair<double, double> curvatureRange(geometry::LeaderPath::Index first, double sb, double Knew,
                                           double dNew) const noexcept;
  void delayPending(std::size_t k, double newAt) noexcept;
  void updateAcquisitions() noexcept;
  void shortenDetours(int budget) noexcept;  // replaces detours by much shorter free curves, within budget curve searches
  enum class PlanResult : std::uint8_t { kPlanned, kNoProjection, kInfeasible, kConflict };
  /// What a search for follower i's curve found: the curve (kPlanned), the first conflict met
  /// on the way, and which variant or staging slot was free.
  struct PlanOutcome {
    PlanResult result = PlanResult::kConflict;
    std::optional<control::AcquisitionPlan> plan;         ///< the free curve, when kPlanned
    std::optional<std::pair<int, double>> firstConflict;  ///< (vehicle, leader distance m), of the first candidate in conflict
    int variant = 0;   ///< index of the reshaped/lengthened curve that was free (or tried last)
    int staging = -1;  ///< index of the staging slot the curve leads to (−1: into its slot)
  };
  /// Searches a curve for follower i (a replan for one on a curve): changes no follower's state.
  PlanOutcome planCurve(std::size_t i, bool replan) noexcept;
  /// Applies what planCurve() found to follower i: reports, and commits the curve if there is one.
  PlanResult applyPlan(std::size_t i, const PlanOutcome& outcome, bool replan) noexcept;
  /// Searches a curve for follower i and applies the outcome.
  PlanResult tryPlan(std::size_t i, bool replan) noexcept { return applyPlan(i, planCurve(i, replan), replan); }
  control::Controls waitingControls(std::size_t i) noexcept;
  /// Distance from follower i's slot to the nearest other follower's slot (m), cached in `neighbour`.
  double slotSpacing(std::size_t i) noexcept;
  void chooseFallback(std::size_t i) noexcept;
  void recheckFallback(std::size_t i) noexcept;
  /// Asks the follower that follower i's motion c meets first (`met`) to give way; true if it did.
  bool yieldTo(std::size_t i, const control::Controls& c, std::pair<int, double> met) noexcept;
  control::Controls divertLeader(control::Controls req) noexcept;
  double fallbackHorizon() const noexcept;
  void swapSlots(std::size_t i) noexcept;
  /// Trades targets between follower i and another follower without a curve when both come
  /// nearer their slots; true if it did.
  bool tradeTargets(std::size_t i) noexcept;
  bool tradeStages(std::size_t i) noexcept;
  std::optional<std::pair<int, double>> checkPlan(std::size_t i, const control::AcquisitionPlan& plan) noexcept;
  std::optional<std::pair<int, double>> checkMotion(std::size_t i, const control::Controls& c, double horizon) noexcept;
  std::optional<std::pair<int, double>> checkPredicted(std::size_t i, double end) noexcept;
  void advanceAcquiring(detail::ChunkEvents* sink, std::size_t i, double dBegin, double L, double uL, double dt) noexcept;
  template <class Fn>
  void advancePieces(detail::ChunkEvents* sink, std::size_t i, double a, double b, double uL, Fn&& unitControls) noexcept;
  double minSlotP(int formation) const noexcept;
  bool curvatureConstant(double sa, double sb, double K) const noexcept;

  TeamSpec spec_;
  detail::FormationBounds bounds_;     ///< the leader's type, the admissible set, the clearance bound
  geometry::LeaderPath path_;          ///< the leader's past path
  control::Controls leaderControls_;   ///< the leader's controls over the last step
  std::vector<FollowerState> followers_;
  std::vector<detail::FollowerHot> hot_;    ///< per follower, beside followers_: what a static step reads
  std::vector<detail::FollowerCold> cold_;  ///< per follower, beside followers_: its switch and acquisition
  detail::Clock clock_;
  detail::EventLog log_;
  detail::SwitchSchedule schedule_;
  detail::LeaderGovernor governor_;
  detail::StaticRows rows_;
  detail::Acquisitions acquisition_;
  detail::FollowerAdvance advance_;
  detail::PredictionStamps stamps_;
};

}  // namespace formations
