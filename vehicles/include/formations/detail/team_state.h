#pragma once
/// @file
/// Team's private state as plain data, one struct a component (the algorithms that read them
/// live in the core's sources, one stage a file). Not API: these types may change at any time.
#include <formations/control/admissible.h>
#include <formations/control/hermite.h>
#include <formations/control/limits.h>
#include <formations/detail/follower_internal.h>
#include <formations/events.h>
#include <formations/geometry/leader_path.h>
#include <formations/team_spec.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

namespace formations {

class PlanChecker;

namespace detail {

/// A small persistent pool of worker threads that runs the chunks of one job at a time (Team's
/// parallel follower updates), opaque: its threads live in the core's sources. Copying makes a
/// new pool with as many threads; the destructor joins them.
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

/// The leader's curvature lock around a switch.
struct Lock {
  bool active = false;
  double start = 0.0, end = 0.0;
  double K = 0.0;
};
/// A scheduled switch that has not started.
struct PendingSwitch {
  ScheduleEntry entry;
  int formation = 0;
  bool locked = false;
};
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

/// Step count and simulated time: t = tBase + (step − stepBase)·lastDt while dt stays the same.
struct Clock {
  std::int64_t step = 0;
  double t = 0.0;            ///< s
  double tBase = 0.0;        ///< s
  std::int64_t stepBase = 0;
  double lastDt = 1.0 / 60.0;  ///< s
};

/// The bounded event store and its per-kind totals.
struct EventLog {
  std::vector<Event> events;
  std::int64_t dropped = 0;
  std::array<std::int64_t, static_cast<int>(EventKind::kCount)> totals{};
  std::vector<ChunkEvents> chunks;  ///< one per chunk of the parallel advance
};

/// The formation schedule: pending switches, the running one and the curvature lock.
struct SwitchSchedule {
  int formation = 0;                  ///< the formation the team is in (leaving, while a switch runs)
  std::vector<PendingSwitch> pending; ///< sorted by start
  std::size_t next = 0;               ///< first entry of `pending` not begun
  Lock lock;
  bool lockHeldReported = false;
  std::int64_t lockHeldSteps = 0;
  bool running = false;               ///< a switch runs
  int target = 0;                     ///< the formation it goes to
  double end = 0.0;                   ///< leader distance at which it ends, m
};

/// What the leader's clamp and divert remember between steps.
struct LeaderGovernor {
  bool clamping = false;
  std::int64_t clampedSteps = 0;
  double checkedK = std::numeric_limits<double>::quiet_NaN();  ///< curvature the leader's motion was last checked with (divertLeader)
  double checkedUntil = 0.0;            ///< leader distance (m) until which that check stands
  bool conflictReported = false;        ///< an unresolved leader conflict was reported (once per episode)
  double runStart = -std::numeric_limits<double>::infinity();  ///< leader arc length (m) since which every appended segment has curvature runK
  double runK = 0.0;                    ///< curvature of the newest segments, 1/m
  bool offsetsValid = false;            ///< typeOffsets describe the current static slots
  std::vector<TypeOffsets> typeOffsets; ///< per vehicle type, over the static followers
  std::vector<RowOffsets> rowOffsets;   ///< per (p, vehicle type), over the static followers, by p
  double staticPMin = 0.0;              ///< smallest p of the static followers, m
};

/// The rows of static followers (same slot p) and this step's pieces of each.
struct StaticRows {
  bool valid = false;                 ///< rows and rowOf hold the p of every follower's slot
  bool active = false;                ///< rows hold this step's pieces (rows are shared enough to pay)
  std::vector<StaticRow> rows;        ///< one per distinct slot p, by p
  std::vector<std::uint32_t> rowOf;   ///< per follower, its row in rows (when its slot was indexed)
  std::vector<StaticPiece> pieces;    ///< this step's pieces of every row
  std::vector<LimitBounds> typeBounds;  ///< Team::limitBounds() per vehicle type
};

/// Acquisition bookkeeping of a step.
struct Acquisitions {
  std::vector<std::size_t> order;  ///< scratch: acquiring followers in planning order
  PlanChecker* checker = nullptr;  ///< not owned
  int stepChecks = 0;              ///< checker queries so far in this step
  std::int64_t stepWork = 0;       ///< checker work so far in this step
  bool yielding = false;           ///< a follower is choosing a motion to yield (chooseFallback asks no further yields)
};

/// The followers' advance and what it leaves for the next step.
struct FollowerAdvance {
  WorkerPool pool;             ///< threads of the parallel follower advance
  AdvanceJob job;              ///< arguments of the running parallel advance
  std::size_t nonStatic = 0;   ///< followers acquiring or switching after the last advance
  bool allExact = false;       ///< after the last advance every follower was exact, none acquiring
};

/// Stamps of Team::predictionStamp.
struct PredictionStamps {
  std::uint64_t clock = 1;       ///< last stamp handed out
  std::uint64_t generation = 1;  ///< stamp of the last change to every prediction
};

/// What the formations allow the leader, found at construction.
struct FormationBounds {
  int leaderType = 0;
  control::AdmissibleLeaderSet admissible;
  TeamClearance clearance;
  double minP = 0.0;  ///< smallest slot p of every formation, m
};

}  // namespace detail

}  // namespace formations
