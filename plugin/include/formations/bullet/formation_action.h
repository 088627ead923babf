#pragma once
/// @file
/// The Bullet adapter: a btActionInterface that drives a Team's vehicles as kinematic bodies.
#include <formations/bullet/precision.h>
#include <formations/team.h>

#include <BulletDynamics/Dynamics/btActionInterface.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <vector>

class btBroadphaseProxy;
class btCollisionShape;
class btDiscreteDynamicsWorld;
class btDynamicsWorld;
class btIDebugDraw;
class btRigidBody;

namespace formations::bullet {
inline namespace FORMATIONS_BULLET_PRECISION_NAMESPACE {
namespace detail {
struct SpatialState;
}  // namespace detail

/// Collision group of formation vehicles. Kinematic bodies added with Bullet's defaults are
/// put in StaticFilter with a mask that drops kinematic–kinematic pairs; vehicles use this
/// group and kVehicleMask so that vehicle–vehicle contacts reach the narrowphase.
constexpr int kVehicleGroup = 1 << 6;
/// Collision mask of formation vehicles: other vehicles and ordinary dynamic bodies (not the
/// static world, whose contacts would only cost time).
constexpr int kVehicleMask = kVehicleGroup | 1 /*btBroadphaseProxy::DefaultFilter*/;

/// Positions kept per follower for debugDraw's trail (a ring: older ones are overwritten).
constexpr std::size_t kTrailCapacity = 256;
/// Leader distance between two trail samples, m (so a trail spans about 128 m of leader path).
constexpr double kTrailSpacing = 0.5;
/// Half the arm length of the crosses debugDraw puts at the slots, m.
constexpr double kSlotCrossHalfSize = 0.5;
/// debugDraw's colour of the leader's retained path, RGB in [0, 1].
constexpr std::array<double, 3> kPathColor{1.0, 1.0, 1.0};
/// debugDraw's colour of the slot crosses, RGB in [0, 1].
constexpr std::array<double, 3> kSlotColor{1.0, 0.85, 0.0};
/// debugDraw's colour of the follower trails, RGB in [0, 1].
constexpr std::array<double, 3> kTrailColor{0.0, 0.8, 1.0};

/// Index of a vehicle in a team: −1 is the leader, 0.. the followers.
using VehicleId = int;

/// Two vehicles whose bodies overlap.
struct VehicleContact {
  VehicleId a = 0;       ///< the smaller id
  VehicleId b = 0;       ///< the larger id
  /// Deepest penetration among the pair's Bullet contact points, m (> 0). Bullet keeps box–box
  /// points from earlier substeps (refreshed along their old normal), so in rotating contacts
  /// this estimate can differ from the exact depth; whether a pair overlaps is exact.
  double depth = 0.0;
};

/// A vehicle that FormationAction::rayTest hit.
struct VehicleRayHit {
  VehicleId vehicle = 0;  ///< the vehicle hit: −1 the leader, 0.. the followers
  /// Where the segment enters the vehicle's box, as a fraction of from → to in [0, 1].
  double fraction = 0.0;
};

/// A misuse of a FormationAction that it detected (see FormationAction, "Misuse").
enum class Misuse : std::uint8_t {
  kBodyRemoved,  ///< a vehicle's body was removed from the world by someone else
  kWrongWorld,   ///< updateAction was called with a world other than the one given at construction
  kWorldGone,    ///< the world was destroyed while some of the action's bodies were still in it
  kCount,        ///< number of kinds (not a kind)
};
/// Name of a misuse kind (snake_case: `body_removed`, `wrong_world`, `world_gone`).
const char* toString(Misuse kind) noexcept;
/// Receives each detected misuse: its kind and the vehicle concerned (kBodyRemoved) or −1.
using MisuseHandler = std::function<void(Misuse kind, VehicleId vehicle)>;

/// Which of a team's vehicles are bodies in the Bullet world (see FormationAction, "Residency").
enum class Residency : std::uint8_t {
  kAll,   ///< every vehicle is a body in the world
  kNear,  ///< only vehicles near another vehicle or near a non-static body are
};

/// How the action builds its bodies.
struct ActionOptions {
  bool virtualLeader = false;  ///< the leader has no body (a virtual reference agent)
  double bodyZ = 0.0;          ///< height of the bodies' centres above the plane z = 0, m
  int group = kVehicleGroup;   ///< collision group of the vehicle bodies
  int mask = kVehicleMask;     ///< collision mask of the vehicle bodies
  /// The fixed substep the world is stepped with, s (0: none given). Single-precision Bullet
  /// hands updateAction its substep rounded to float; when that dt is this value rounded to
  /// btScalar, the team is stepped by this value itself (see FormationAction, "Precision").
  double fixedTimeStep = 0.0;
  /// Which vehicles are bodies in the world (kNear: for big teams, see FormationAction, "Residency").
  Residency residency = Residency::kAll;
  /// Called once for each misuse detected (the library prints nothing; misuseCount() counts them too).
  MisuseHandler onMisuse;
};

/// Drives a Team inside a user's btDiscreteDynamicsWorld. Add it with world.addAction(&action);
/// then in each fixed substep the team is stepped by that dt before Bullet's solver runs (see
/// Velocities), and updateAction writes each vehicle's pose into its kinematic body (world and
/// interpolation transforms, linear and angular velocity). The vehicles move in the world's x–y
/// plane, z up.
///
/// The action owns its bodies and shapes; it adds them to `world` on construction and removes
/// them on destruction, so it must be destroyed before the world (asserted in debug builds).
/// Destruction also removes the action from the world's actions if it is still there.
///
/// Misuse, and what the action does about it (never undefined behaviour where it can tell):
/// - Destroying the action (removing the team) while its bodies are in the world and the action
///   is still added: allowed. The destructor removes the action and its bodies from the world;
///   the world steps on without them. Pointers from leaderBody()/followerBody() dangle after it.
/// - A vehicle body removed from the world by the user (world.removeRigidBody(followerBody(i))):
///   reported once as Misuse::kBodyRemoved (onMisuse) at the next updateAction. The team keeps
///   stepping and the body keeps being moved, so adding it back (with the action's group and
///   mask) resumes its contacts; bodiesInWorld() counts the bodies still in. Destroying the
///   action later is fine. The bodies belong to the action: deleting one is a double free.
/// - The world destroyed before the action: the destructor asserts in debug builds; without
///   asserts it reports Misuse::kWorldGone and leaves the world alone. Stepping after the world
///   is gone (updateAction or detectContactsNow called by hand) asserts or reports the same and
///   does nothing. It is detected through the bodies Bullet detached while destroying the world,
///   so it cannot be detected when the user had removed every body (or the team has none, or
///   with Residency::kNear no vehicle was resident).
/// - updateAction called with another world: asserted in debug builds, otherwise reported as
///   Misuse::kWrongWorld and ignored.
///
/// Precision: the team (Formations::core) computes in double in both adapter builds. With the
/// single-precision adapter (Formations::bullet) a body's transform and velocities are the
/// core's rounded to float: about 4 mm of position 100 km from the origin, 1 µm within 10 m.
/// Bullet's float substep would step the team by dt rounded to float (1/60 s becomes
/// 0.0166666675 s), so the team is stepped by ActionOptions::fixedTimeStep when dt is that value
/// rounded to float, else by 1/n s when dt is 1/n rounded to float (n = 1, 2, ...), else by
/// dt; the team's poses are then the same bits as with the double-precision adapter. Contacts
/// are Bullet's, on the rounded poses: 100 km out, pairs closer than a few millimetres may be
/// told apart differently than in double. BulletPlanChecker decides in a frame centred on the
/// candidate, so its answers do not depend on the precision.
///
/// Each body's user index is its VehicleId + 2 (the leader's is 1, follower i's is i + 2), so
/// that other code can tell vehicles apart; vehicleOf() also checks that a body is its own.
///
/// Velocities: in every substep, the first of each stepSimulation call included, Bullet's
/// collision detection and constraint solver see each body at its pose at the start of the
/// substep, moving with the velocity of its exact motion over that substep: linear
/// (Δx/dt, Δy/dt, 0) m/s and angular (0, 0, Δθ/dt) rad/s, world frame, from the team's poses in
/// double. A dynamic body resting on a vehicle or pushed by one ends the substep where the vehicle
/// takes it. To know that motion before the solver runs, the action steps the team in the
/// world's pre-tick callback (which Bullet calls after saveKinematicState has reset kinematic
/// velocities to (world − interpolation transform)/dt) and moves the bodies in updateAction, at
/// the end of the substep. (Writing the interpolation transform one substep back instead would
/// be exact only for calls that run one substep: saveKinematicState divides by the time of the
/// whole call.) After stepSimulation returns, and in the post-tick callback, each body
/// carries the vehicle's instantaneous velocity, (u·cos θ, u·sin θ, 0) m/s and (0, 0, u·K) rad/s.
/// The vehicle bodies carry the collision flag kActionBodyFlag: a world built as
/// formations::bullet::DynamicsWorld skips saveKinematicState's estimate for them, which the
/// pre-tick overwrites unread (a quarter of a 100-vehicle world's step, see docs/performance.md).
///
/// The pre-tick callback slot (btDynamicsWorld::setInternalTickCallback(cb, info, true)) is the
/// action's while it exists; one callback serves every action in the world:
/// - a pre-tick callback the world had when the action was built is kept and called right after
///   the actions' work, every substep; the world's user info (shared with the post-tick
///   callback) stays the user's. Destroying the world's last action puts that callback back;
/// - one set (or cleared) later is taken over at the next updateAction: the substep that runs
///   before it sees the vehicles at rest, as above. Set your pre-tick callback before building
///   the action to avoid that substep;
/// - between the pre-tick and updateAction (in a chained pre-tick callback, contact callbacks or
///   the solver) team() is already at the end of the substep while the bodies are at its start;
/// - do not set a vehicle's velocities or transforms yourself between stepSimulation calls: the
///   next substep's velocities are computed from the team, not from the bodies.
/// If the pre-tick did not run for a substep (updateAction called by hand), updateAction steps
/// the team itself.
///
/// Broadphase boxes: with Bullet's btDbvtBroadphase, each vehicle's leaf in the tree is a box
/// that covers its next few substeps of motion (up to half its length ahead along its heading,
/// from its own speed), rewritten only when the vehicle's tight box leaves it. Bullet's own
/// updateAabbs then finds the tight box inside the leaf and leaves the tree alone, instead of
/// refitting every vehicle's leaf every substep. Leaves stretch only ahead, so neighbours more
/// than half a length apart gain no broadphase pair. No global setting (such as gDbvtMargin)
/// is changed, and other broadphases are left to Bullet. The constructor adds first every 64th
/// body, spread over the team (bit-reversed order), then the others in vehicle order: btDbvt
/// inserts each leaf beside the nearest and never rebalances, so a team added row by row would
/// grow a tree as deep as a row (hours to add a million vehicles). The world's object array
/// therefore does not list the bodies in vehicle order.
///
/// Residency (ActionOptions::residency): with Residency::kAll every vehicle is a body in the
/// world. With Residency::kNear only resident vehicles are: those whose box is within a margin of
/// another vehicle's box or of a non-static body's broadphase box (a body of another action, a
/// dynamic or a kinematic body whose collision filter meets the vehicles'). The margin covers one
/// substep of motion of both, at the vehicles' speed limits and the body's speed, plus 0.25 m; a
/// resident vehicle leaves only when it is 1 m farther than that (hysteresis). The action decides
/// after writing the poses of each substep, on the poses the next collision detection sees, and
/// again in the pre-tick for the non-static bodies (so that a body the user adds or moves between
/// calls is covered). The other vehicles are kept in the action's own uniform grid, and their
/// bodies are not in the world (followerBody() still returns them). Vehicle–vehicle contacts and
/// contacts with non-static bodies are then found as in kAll (tested against kAll step by step);
/// what a user gives up:
/// - Bullet's queries (rayTest, convexSweepTest, contactTest, aabbTest) and the world's object
///   list see resident vehicles only. Use vehiclesInAabb() and rayTest() of the action, which
///   cover every vehicle, and Bullet's queries for the rest of the world;
/// - static bodies do not make vehicles resident: contacts with the static world (which
///   kVehicleMask leaves out) are found only for resident vehicles;
/// - two actions in kNear see each other's resident vehicles only, so contacts between two
///   teams' non-resident vehicles are not found: drive teams that meet with one action in kNear
///   or use kAll;
/// - a body moved between calls by more than the margin after the pre-tick, and bodies'
///   contacts with vehicles that Bullet would report farther apart than the margin, are missed.
/// bodiesInWorld() counts the resident vehicles; isResident() tells one.
class FormationAction : public btActionInterface {
 public:
  /// Builds one kinematic box body per vehicle (the vehicle type's length × width × height)
  /// and adds them (with Residency::kNear, the resident ones) to `world`. Throws ConfigError
  /// (path `options.bodyZ`, `options.fixedTimeStep` or `options.residency`) for a non-finite
  /// bodyZ, a fixedTimeStep that is not a finite value >= 0 or a residency that is no Residency.
  FormationAction(btDiscreteDynamicsWorld& world, std::unique_ptr<Team> team, ActionOptions options = {});
  ~FormationAction() override;
  FormationAction(const FormationAction&) = delete;
  FormationAction& operator=(const FormationAction&) = delete;

  /// Called by Bullet every fixed substep: moves the bodies to the team's poses (stepping the
  /// team by dt (s) first, unless this substep's pre-tick did) and records the vehicle–vehicle
  /// contacts of this substep's collision detection.
  void updateAction(btCollisionWorld* world, btScalar dt) override;
  /// Draws the leader's retained path (kPathColor), a cross at each follower's current slot
  /// (kSlotColor) and each follower's recent path (kTrailColor, at most kTrailCapacity samples),
  /// all in the plane z = bodyZ, world frame.
  void debugDraw(btIDebugDraw* drawer) override;

  /// The team being driven.
  Team& team() noexcept { return *team_; }
  /// The team being driven, read-only.
  const Team& team() const noexcept { return *team_; }
  /// The leader's body, or nullptr for a virtual leader.
  btRigidBody* leaderBody() const noexcept;
  /// Follower i's body.
  btRigidBody* followerBody(std::size_t i) const noexcept;
  /// The vehicle a body belongs to, or std::nullopt if it is not one of this action's.
  std::optional<VehicleId> vehicleOf(const btCollisionObject* body) const noexcept;

  /// Vehicle–vehicle contacts found in the collision detection of the last substep (that is,
  /// between the poses written one substep earlier), sorted by (a, b).
  const std::vector<VehicleContact>& contacts() const noexcept { return contacts_; }
  /// Re-runs the world's collision detection now and refreshes contacts() for the current poses.
  void detectContactsNow();
  /// Bodies of this action that are in the world now (leader and followers; removed ones and,
  /// with Residency::kNear, non-resident ones not).
  std::size_t bodiesInWorld() const noexcept;
  /// Whether a vehicle's body is one the action keeps in the world (always, with Residency::kAll).
  bool isResident(VehicleId vehicle) const noexcept;
  /// Every vehicle, resident or not, whose box's axis-aligned bounding box overlaps
  /// [aabbMin, aabbMax] (world frame, m), by increasing id, into `out` (cleared first). Cost:
  /// the vehicles near the box, plus rebuilding the action's grid (about 30 ns per vehicle)
  /// when the team has moved since it was last built (each substep with Residency::kNear).
  void vehiclesInAabb(const btVector3& aabbMin, const btVector3& aabbMax, std::vector<VehicleId>& out) const;
  /// The first vehicle box, resident or not, that the segment from → to (world frame, m) enters,
  /// or std::nullopt. A segment that starts inside a box hits it at fraction 0. Cost as for
  /// vehiclesInAabb over the segment's bounding box.
  std::optional<VehicleRayHit> rayTest(const btVector3& from, const btVector3& to) const;
  /// How often each misuse kind was detected since construction.
  std::int64_t misuseCount(Misuse kind) const noexcept { return misuses_[static_cast<std::size_t>(kind)]; }

  /// Substeps with at least one vehicle–vehicle contact since construction.
  std::int64_t contactSteps() const noexcept { return contactSteps_; }
  /// Sum over substeps of the number of contacting vehicle pairs since construction.
  std::int64_t contactPairsTotal() const noexcept { return contactPairsTotal_; }

 private:
  void writeBodies() noexcept;
  void writeBody(std::size_t k) noexcept;
  const geometry::Pose2& poseOf(std::size_t k) const noexcept;
  void buildGrid(double margin) const noexcept;
  void freshGrid() const noexcept;
  void fattenLeaf(std::size_t k, const geometry::Pose2& p, double c, double s, double u, double K) noexcept;
  void updateResidency(double h, bool bodiesOnly) noexcept;
  void setResident(std::size_t k, bool in) noexcept;
  template <class F>
  void forEachBody(F&& f) const;
  template <class F>
  void forEachBodyPose(F&& f) const;  // f(k, pose of body k), over the bodies in the world
  double teamStep(btScalar dt) const noexcept;
  void collectContacts() noexcept;
  bool worldGone() const noexcept;
  void checkBodies();
  void report(Misuse kind, VehicleId vehicle);
  static void preTickCallback(btDynamicsWorld* world, btScalar timeStep);
  void preTick(const btDynamicsWorld* world, btScalar dt) noexcept;
  void installPreTick();
  void keepPreTick() noexcept;
  void releasePreTick(bool worldAlive) noexcept;

  btDiscreteDynamicsWorld& world_;
  std::unique_ptr<Team> team_;
  ActionOptions options_;
  std::vector<std::unique_ptr<btCollisionShape>> shapes_;  // one per vehicle type
  std::vector<std::unique_ptr<btRigidBody>> bodies_;        // leader (if any) first, then followers
  std::vector<std::vector<Eigen::Vector2d>> trails_;        // recent follower positions for debugDraw
  std::size_t trailHead_ = 0;   // ring slot the next sample goes to (common to all followers)
  std::size_t trailSize_ = 0;   // samples held per follower, <= kTrailCapacity
  double trailLastD_ = 0.0;     // leader distance of the newest sample, m
  std::vector<VehicleContact> contacts_;
  std::int64_t contactSteps_ = 0;
  std::int64_t contactPairsTotal_ = 0;
  std::vector<char> inWorld_;  // per body: in the world at the last check
  std::vector<geometry::Pose2> before_;  // per body: its pose when the pre-tick stepped the team
  bool preStepped_ = false;    // the pre-tick stepped the team for the current substep
  std::unique_ptr<detail::SpatialState> spatial_;  // residency, the grid and broadphase leaves
  std::array<std::int64_t, static_cast<std::size_t>(Misuse::kCount)> misuses_{};
};

}  // namespace FORMATIONS_BULLET_PRECISION_NAMESPACE
}  // namespace formations::bullet
