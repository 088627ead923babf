#pragma once
/// @file Teams and Bullet worlds the benchmarks share: grid formations of cars, a weaving
/// leader, warmed-up teams (the leader history at its steady length) and worlds of kinematic
/// boxes moved either by a trivial action or by FormationAction.
#include <formations/bullet/formation_action.h>
#include <formations/team.h>

#include <btBulletDynamicsCommon.h>

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace formations::bench {

/// Allocations through operator new since the program started (bench_main.cpp counts them).
std::int64_t allocations() noexcept;

/// Fixed step of every benchmark, s (Bullet's default fixed substep).
inline constexpr double kDt = 1.0 / 60.0;
/// Slot spacing of the grids along p and q, m (4 m x 2 m cars: no two bodies' boxes meet).
inline constexpr double kRowSpacing = 8.0;
inline constexpr double kColumnSpacing = 5.0;
/// Most rows a grid gets: wider, not deeper, beyond it, so the leader history (and the warm-up
/// that fills it) stays about 300 m whatever the team size.
inline constexpr int kMaxRows = 32;
/// Distinct slots of a tiled formation (a 32 x 32 block).
inline constexpr int kTileSlots = 1024;
/// Followers per team in the several-teams worlds (plus the leader: 50 vehicles).
inline constexpr int kTeamFollowers = 49;

/// The car of every benchmark team: u in [2, 20] m/s, |K| <= 0.2 1/m, 4 m x 2 m x 1.5 m.
VehicleType car();
/// How the slots of a big formation are laid out.
enum class Layout {
  /// Every vehicle its own place: rows 8 m apart (at most kMaxRows), columns 5 m apart around
  /// q = 0. Wide for big n (100 000: |q| up to 7.8 km), so the admissible curvature is tiny.
  kGrid,
  /// Slot k is slot k mod 1024 of a 32 x 32 grid: |q| <= 78 m and p >= −256 m for any n, so the
  /// leader turns (and the followers' arcs cost) as in an ordinary formation. Followers share
  /// slots: only for the pure core, which does not look at overlaps.
  kTiled,
  /// kTiled with slot k moved back by k µm: no two followers share a p, so none shares its
  /// row's pieces (Team walks the leader's path once per follower, as for any lone p).
  kTiledStaggered,
};
/// n slots behind the leader; `mirror` flips q (a second formation to switch to).
Formation grid(const std::string& name, int n, Layout layout = Layout::kGrid, bool mirror = false);
/// A leader that weaves: u at the middle of the admissible straight speeds, K = half the
/// admissible bound times sin(2πt/20 s). Stateless, so teams copied from one another can share it.
std::shared_ptr<control::LeaderController> weavingLeader();
/// The leader type of acquisition benchmarks: a car that never drives slower than 10.9 m/s, so
/// that the team's initial leader speed (the slowest admissible one) already admits plans.
VehicleType fastCar();
/// A leader that drives straight at 11 m/s.
std::shared_ptr<control::LeaderController> straightLeader();

/// A team of n static followers in grid(n, layout), the leader at `leader`, weaving; one thread.
TeamSpec staticSpec(int n, Layout layout, const geometry::Pose2& leader = {});
/// A copy of `team` stepped until its leader history reaches its steady length (every follower
/// on recorded path, the oldest segments being trimmed), so that lookups cost what they cost in
/// a long run.
void warmUp(Team& team);
/// A warmed-up team of n static followers, built once per (n, layout) and process (copies are
/// cheap next to building and warming it).
const Team& warmStaticTeam(int n, Layout layout);

/// Bullet world parts, in the order they must be destroyed in reverse.
struct World {
  std::unique_ptr<btDefaultCollisionConfiguration> config;
  std::unique_ptr<btCollisionDispatcher> dispatcher;
  std::unique_ptr<btBroadphaseInterface> broadphase;
  std::unique_ptr<btSequentialImpulseConstraintSolver> solver;
  std::unique_ptr<btDiscreteDynamicsWorld> world;
  std::vector<std::unique_ptr<btActionInterface>> actions;  // removed and destroyed first
  std::unique_ptr<btCollisionShape> shape;                   // bare worlds: one box for all
  std::vector<std::unique_ptr<btRigidBody>> bodies;          // bare worlds, and crates
  std::unique_ptr<btCollisionShape> crateShape;              // addCrates: one box for all
  std::size_t vehicles = 0;

  World() = default;
  World(const World&) = delete;
  World& operator=(const World&) = delete;
  ~World();
  /// One stepSimulation call of one fixed substep.
  void step() { world->stepSimulation(kDt, 1, kDt); }
};

/// Which broadphase a world uses.
enum class Broadphase {
  kDbvt,               ///< btDbvtBroadphase with Bullet's defaults
  kDbvtPredict,        ///< ... with setVelocityPrediction(0.5): leaves stretched along the motion
  kDbvtPredictDeferred,///< ... and m_deferedcollide: one tree-vs-tree pass per step
  kAxisSweep32,        ///< bt32BitAxisSweep3 over ±100 km
  kSimple,             ///< btSimpleBroadphase (all pairs)
};

/// Where bare bodies start.
enum class BareLayout {
  kTeam,          ///< where formationWorld(n)'s vehicles are (its warmed team's poses)
  kTeams,         ///< where formationTeamsWorld(n)'s vehicles are
  kStraightGrid,  ///< a new team's grid(n − 1) behind a leader at the origin, all heading +x
};

/// How bare bodies are laid out and filtered.
struct BareOptions {
  Broadphase broadphase = Broadphase::kDbvt;
  BareLayout layout = BareLayout::kTeam;
  bool moving = true;            ///< the trivial action moves the bodies (else it only rewrites them)
  bool forceUpdateAllAabbs = true;
  /// The mover keeps each body's dbvt leaf ahead of it as FormationAction does (a box over the
  /// next 8 substeps of motion, rewritten only when the body's box leaves it).
  bool fatLeaves = false;
  double columnSpacing = kColumnSpacing;  ///< kStraightGrid's q spacing, m (2.1 m: neighbours' AABBs overlap, boxes do not)
  int mask = bullet::kVehicleMask;        ///< vehicle mask (without kVehicleGroup: no vehicle pairs)
};

/// n kinematic 4 m x 2 m boxes in group kVehicleGroup, moved at 11 m/s along their start heading
/// by a trivial action that writes what FormationAction writes (both transforms, both velocities).
std::unique_ptr<World> bareWorld(int n, const BareOptions& options = {});
/// One FormationAction driving a warmed-up team of n − 1 followers (n bodies with the leader),
/// whose steps use `threads` threads (Team::setThreads).
/// `options` are the action's (ActionOptions::residency among them). With `dynamicsWorld` the
/// world is a bullet::DynamicsWorld (no saveKinematicState estimate for the vehicles).
std::unique_ptr<World> formationWorld(int n, Broadphase broadphase = Broadphase::kDbvt, int threads = 1,
                                      const bullet::ActionOptions& options = {}, bool dynamicsWorld = false);
/// Edge of the crates addCrates drops, m (5 kg boxes, friction 1).
inline constexpr double kCrateSize = 0.6;
/// Puts a crate on the roof of every `every`-th vehicle of warmStaticTeam(n − 1) (where the
/// vehicles of bareWorld(n) and formationWorld(n) start), resting there: dynamic bodies the
/// vehicles carry, so that vehicle–body contacts are found every step.
void addCrates(World& w, int n, int every);
/// n / 50 FormationActions, each a warmed-up team of 49 followers, teams side by side.
std::unique_ptr<World> formationTeamsWorld(int n);

/// Leader poses of the teams of formationTeamsWorld(n) at their construction.
std::vector<geometry::Pose2> teamLeaders(int teams);
/// The warmed teams of formationTeamsWorld(n), built once per n and process.
const std::vector<Team>& warmTeams(int n);

}  // namespace formations::bench
