#include <formations/bullet/formation_action.h>
#include <formations/bullet/insertion_order.h>

#include <formations/bullet/dynamics_world.h>

#include "spatial_state.h"

#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>
#include <BulletCollision/BroadphaseCollision/btDispatcher.h>
#include <BulletCollision/CollisionDispatch/btCollisionWorld.h>
#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/NarrowPhaseCollision/btPersistentManifold.h>
#include <BulletDynamics/Dynamics/btDiscreteDynamicsWorld.h>
#include <BulletDynamics/Dynamics/btRigidBody.h>
#include <LinearMath/btIDebugDraw.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <mutex>

namespace formations::bullet {
inline namespace FORMATIONS_BULLET_PRECISION_NAMESPACE {
namespace {

// User indices start here so that Bullet's default (−1) and 0 never name a vehicle.
constexpr int kUserIndexOffset = 2;
// Longest line debugDraw uses for an arc of the leader's path, m.
constexpr double kDrawChord = 0.5;
constexpr int kMaxLinesPerSegment = 256;
constexpr double kPi = 3.14159265358979323846;

// The body transform of a pose: heading about +z, from its cosine c and sine s (the rotation
// matrix itself, rather than through a half-angle quaternion: one sincos per body and step).
btTransform transformOf(const geometry::Pose2& pose, double c, double s, double z) noexcept {
  return btTransform(btMatrix3x3(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0), btVector3(pose.x, pose.y, z));
}

btVector3 colorOf(const std::array<double, 3>& c) noexcept { return btVector3(c[0], c[1], c[2]); }

// How Bullet leaves a body it detaches: btCollisionWorld::removeCollisionObject destroys the
// broadphase proxy and sets the world array index to −1; ~btCollisionWorld destroys the proxies
// of the objects still in it but leaves their index. So a body without a proxy whose index is
// still set was in a world that has been destroyed.
bool inAWorld(const btCollisionObject& body) noexcept { return body.getBroadphaseHandle() != nullptr; }
bool leftByADestroyedWorld(const btCollisionObject& body) noexcept {
  return body.getBroadphaseHandle() == nullptr && body.getWorldArrayIndex() >= 0;
}

// Bullet keeps a world's pre-tick callback and its actions protected; these read them (a pointer
// to a protected member, formed in a derived class, may be applied to any object of the base).
struct WorldInternals : btDiscreteDynamicsWorld {
  static btInternalTickCallback preTickOf(const btDynamicsWorld& world) noexcept {
    return world.*(&WorldInternals::m_internalPreTickCallback);
  }
  static const btAlignedObjectArray<btActionInterface*>& actionsOf(const btDiscreteDynamicsWorld& world) noexcept {
    return world.*(&WorldInternals::m_actions);
  }
};

// The pre-tick hook of a world with actions in it: the callback it replaced, called after the
// actions' own work, and how many actions share the hook.
struct PreTickHook {
  const btDynamicsWorld* world = nullptr;
  btInternalTickCallback chained = nullptr;
  int actions = 0;
};
// One list for every world, searched linearly (few worlds), guarded for worlds stepped on
// different threads.
std::mutex& hooksMutex() {
  static std::mutex m;
  return m;
}
std::vector<PreTickHook>& hooks() {
  static std::vector<PreTickHook> h;
  return h;
}
PreTickHook* hookOf(const btDynamicsWorld* world) noexcept {
  for (PreTickHook& h : hooks())
    if (h.world == world) return &h;
  return nullptr;
}

}  // namespace

const char* toString(Misuse kind) noexcept {
  switch (kind) {
    case Misuse::kBodyRemoved: return "body_removed";
    case Misuse::kWrongWorld: return "wrong_world";
    case Misuse::kWorldGone: return "world_gone";
    case Misuse::kCount: break;
  }
  return "unknown";
}

FormationAction::FormationAction(btDiscreteDynamicsWorld& world, std::unique_ptr<Team> team, ActionOptions options)
    : world_(world), team_(std::move(team)), options_(options) {
  assert(team_ && "FormationAction needs a team");
  if (!std::isfinite(options_.bodyZ))
    throw ConfigError("options.bodyZ", "must be a finite height of the body centres above z = 0, m");
  if (!(std::isfinite(options_.fixedTimeStep) && options_.fixedTimeStep >= 0.0))
    throw ConfigError("options.fixedTimeStep", "must be a finite substep >= 0 s (0: none given)");

  if (options_.residency != Residency::kAll && options_.residency != Residency::kNear)
    throw ConfigError("options.residency", "must be Residency::kAll or Residency::kNear");

  spatial_ = std::make_unique<detail::SpatialState>();
  detail::SpatialState& sp = *spatial_;
  const std::vector<VehicleType>& types = team_->vehicleTypes();
  shapes_.reserve(types.size());
  for (const VehicleType& t : types) {
    const btVector3 half(0.5 * t.length, 0.5 * t.width, 0.5 * t.height);
    shapes_.push_back(std::make_unique<btBoxShape>(half));
    sp.half.push_back({0.5 * t.length, 0.5 * t.width, 0.5 * t.height});
    // A corner moves at most at u·(1 + |K|·r), r the half-diagonal in the plane.
    const double r = 0.5 * std::hypot(t.length, t.width);
    sp.maxSpeed = std::max(sp.maxSpeed, t.limits.u_max * (1.0 + t.limits.K_max * r));
    sp.maxExtent = std::max(sp.maxExtent, 2.0 * r);
  }
  sp.dbvt = dynamic_cast<btDbvtBroadphase*>(world_.getBroadphase()) != nullptr;

  const std::size_t n = team_->followers().size();
  const std::size_t offset = options_.virtualLeader ? 0 : 1;
  bodies_.reserve(n + offset);
  auto makeBody = [&](int type, VehicleId id) {
    btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, shapes_[static_cast<std::size_t>(type)].get(),
                                                  btVector3(0.0, 0.0, 0.0));
    auto body = std::make_unique<btRigidBody>(info);
    // kActionBodyFlag: the action sets the velocities, so a DynamicsWorld skips their estimate.
    body->setCollisionFlags(body->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT | kActionBodyFlag);
    body->setActivationState(DISABLE_DEACTIVATION);
    body->setUserIndex(id + kUserIndexOffset);
    bodies_.push_back(std::move(body));
    sp.type.push_back(static_cast<std::uint16_t>(type));
  };
  if (!options_.virtualLeader) makeBody(team_->leaderType(), -1);
  for (std::size_t i = 0; i < n; ++i) makeBody(team_->followers()[i].type, static_cast<VehicleId>(i));

  trails_.assign(n, std::vector<Eigen::Vector2d>(kTrailCapacity, Eigen::Vector2d::Zero()));
  for (std::size_t i = 0; i < n; ++i) trails_[i][0] = team_->followers()[i].pose.position();
  trailHead_ = kTrailCapacity > 1 ? 1 : 0;
  trailSize_ = 1;
  trailLastD_ = team_->leaderDistance();

  // Every pair of vehicles can touch at once only in pathological scenes; this covers the
  // usual ones, and a larger scene grows the buffer once and then allocates no more.
  const std::size_t m = bodies_.size();
  contacts_.reserve(m < 2 ? 1 : std::min(m * (m - 1) / 2, 8 * m));

  before_.resize(bodies_.size());
  const std::size_t bodies = bodies_.size();
  sp.leafMin.assign(bodies, btVector3(0.0, 0.0, 0.0));
  sp.leafMax.assign(bodies, btVector3(-1.0, -1.0, -1.0));  // empty: no leaf box given yet
  sp.slot.assign(bodies, 0);
  inWorld_.assign(bodies, 0);
  if (options_.residency == Residency::kAll) {
    sp.resident.assign(bodies, 1);
    writeBodies();
    for (const std::size_t k : insertionOrder(bodies)) world_.addRigidBody(bodies_[k].get(), options_.group, options_.mask);
    inWorld_.assign(bodies, 1);
  } else {
    sp.resident.assign(bodies, 0);
    const double h = options_.fixedTimeStep > 0.0 ? options_.fixedTimeStep : 1.0 / 60.0;
    updateResidency(h, false);
  }
  installPreTick();
}

FormationAction::~FormationAction() {
  // A world destroyed first has dropped the bodies' proxies, and world_ dangles: check before
  // touching it.
  if (worldGone()) {
    assert(!"destroy a FormationAction before its btDiscreteDynamicsWorld");
    releasePreTick(false);
    try {
      report(Misuse::kWorldGone, -1);
    } catch (...) {
      // A destructor cannot pass it on.
    }
    return;
  }
  releasePreTick(true);
  world_.removeAction(this);  // harmless when the user already removed it
  for (auto& body : bodies_)
    if (inAWorld(*body)) world_.removeRigidBody(body.get());
  bodies_.clear();
}

template <class F>
void FormationAction::forEachBody(F&& f) const {
  if (options_.residency == Residency::kAll) {
    for (std::size_t k = 0; k < bodies_.size(); ++k) f(k);
  } else {
    for (const std::uint32_t k : spatial_->residents) f(static_cast<std::size_t>(k));
  }
}

template <class F>
void FormationAction::forEachBodyPose(F&& f) const {
  if (options_.residency == Residency::kAll) {
    // Straight over the team's poses: poseOf's leader test per body shows at small teams.
    std::size_t k = 0;
    if (!options_.virtualLeader) f(k++, team_->leaderPose());
    for (const FollowerState& follower : team_->followers()) f(k++, follower.pose);
  } else {
    for (const std::uint32_t k : spatial_->residents) f(static_cast<std::size_t>(k), poseOf(k));
  }
}

bool FormationAction::worldGone() const noexcept {
  // Bodies the action keeps out of the world (Residency::kNear) were never detached by it.
  bool gone = false;
  forEachBody([&](std::size_t k) { gone = gone || leftByADestroyedWorld(*bodies_[k]); });
  return gone;
}

std::size_t FormationAction::bodiesInWorld() const noexcept {
  return static_cast<std::size_t>(
      std::count_if(bodies_.begin(), bodies_.end(), [](const auto& b) { return inAWorld(*b); }));
}

void FormationAction::report(Misuse kind, VehicleId vehicle) {
  // The library prints nothing: misuses are counted (misuseCount) and passed to onMisuse.
  ++misuses_[static_cast<std::size_t>(kind)];
  if (options_.onMisuse) options_.onMisuse(kind, vehicle);
}

void FormationAction::checkBodies() {
  const VehicleId first = options_.virtualLeader ? 0 : -1;
  forEachBody([&](std::size_t k) {
    const bool now = inAWorld(*bodies_[k]);
    if (inWorld_[k] && !now) report(Misuse::kBodyRemoved, first + static_cast<VehicleId>(k));
    inWorld_[k] = now ? 1 : 0;
  });
}

btRigidBody* FormationAction::leaderBody() const noexcept {
  return options_.virtualLeader ? nullptr : bodies_.front().get();
}

btRigidBody* FormationAction::followerBody(std::size_t i) const noexcept {
  const std::size_t k = i + (options_.virtualLeader ? 0 : 1);
  assert(k < bodies_.size());
  return bodies_[k].get();
}

std::optional<VehicleId> FormationAction::vehicleOf(const btCollisionObject* body) const noexcept {
  if (!body) return std::nullopt;
  const VehicleId id = body->getUserIndex() - kUserIndexOffset;
  const std::ptrdiff_t k = static_cast<std::ptrdiff_t>(id) + (options_.virtualLeader ? 0 : 1);
  // The index only narrows the search: another action's bodies carry the same indices.
  if (k < 0 || k >= static_cast<std::ptrdiff_t>(bodies_.size()) || bodies_[static_cast<std::size_t>(k)].get() != body)
    return std::nullopt;
  return id;
}

void FormationAction::updateAction(btCollisionWorld* world, btScalar dt) {
  if (world != &world_) {
    assert(!"FormationAction::updateAction called with another world than the one it was built for");
    report(Misuse::kWrongWorld, -1);
    return;
  }
  if (worldGone()) {
    assert(!"FormationAction stepped after its btDiscreteDynamicsWorld was destroyed");
    report(Misuse::kWorldGone, -1);
    return;
  }
  checkBodies();
  const double h = teamStep(dt);
  if (h > 0.0) spatial_->dt = h;
  // Stepped already in this substep's pre-tick, unless that did not run (updateAction called by
  // hand, or the user replaced the pre-tick callback since the last substep).
  if (preStepped_) {
    preStepped_ = false;
  } else {
    team_->step(h);
    ++spatial_->teamSteps;
  }
  writeBodies();
  // The poses just written, and the non-static bodies where the solver left them, are what the
  // next collision detection sees: decide residency on them.
  if (options_.residency == Residency::kNear) updateResidency(h, false);
  keepPreTick();

  // Trails sample by leader distance, so their length on screen does not depend on dt.
  const double d = team_->leaderDistance();
  if (d - trailLastD_ >= kTrailSpacing) {
    const std::vector<FollowerState>& followers = team_->followers();
    for (std::size_t i = 0; i < followers.size(); ++i) trails_[i][trailHead_] = followers[i].pose.position();
    trailHead_ = (trailHead_ + 1) % kTrailCapacity;
    trailSize_ = std::min(trailSize_ + 1, kTrailCapacity);
    trailLastD_ = d;
  }

  collectContacts();
  if (!contacts_.empty()) ++contactSteps_;
  contactPairsTotal_ += static_cast<std::int64_t>(contacts_.size());
}

double FormationAction::teamStep(btScalar dt) const noexcept {
  // Double-precision Bullet hands over the caller's dt itself.
  if (sizeof(btScalar) == sizeof(double)) return static_cast<double>(dt);
  // Single precision: the double whose rounding to float dt is, if it is a known one.
  if (options_.fixedTimeStep > 0.0 && static_cast<btScalar>(options_.fixedTimeStep) == dt) return options_.fixedTimeStep;
  const double d = static_cast<double>(dt);
  if (d > 0.0 && d <= 1.0) {
    const double n = std::round(1.0 / d);
    if (static_cast<btScalar>(1.0 / n) == dt) return 1.0 / n;
  }
  return d;
}

const geometry::Pose2& FormationAction::poseOf(std::size_t k) const noexcept {
  if (!options_.virtualLeader) {
    if (k == 0) return team_->leaderPose();
    --k;
  }
  return team_->followers()[k].pose;
}

void FormationAction::writeBody(std::size_t k) noexcept {
  btRigidBody& body = *bodies_[k];
  const geometry::Pose2* pose = nullptr;
  const control::Controls* c = nullptr;
  double cosine = 0.0, sine = 0.0;
  if (!options_.virtualLeader && k == 0) {
    pose = &team_->leaderPose();
    c = &team_->leaderControls();
    cosine = std::cos(pose->theta);
    sine = std::sin(pose->theta);
  } else {
    const FollowerState& f = team_->followers()[k - (options_.virtualLeader ? 0 : 1)];
    pose = &f.pose;
    c = &f.controls;
    // The step's own cos/sin of the heading where it has them (the same bits as computing them).
    const bool cached = f.headingOf == f.pose.theta;
    cosine = cached ? f.cosTheta : std::cos(f.pose.theta);
    sine = cached ? f.sinTheta : std::sin(f.pose.theta);
  }
  const btTransform tr = transformOf(*pose, cosine, sine, options_.bodyZ);
  body.setWorldTransform(tr);
  // Equal transforms: nothing for Bullet to interpolate or sweep between substeps.
  body.setInterpolationWorldTransform(tr);
  const btVector3 v(c->u * cosine, c->u * sine, 0.0);
  const btVector3 w(0.0, 0.0, c->u * c->K);  // yaw rate of the simple car (Eq. 1)
  body.setLinearVelocity(v);
  body.setAngularVelocity(w);
  body.setInterpolationLinearVelocity(v);
  body.setInterpolationAngularVelocity(w);
  if (spatial_->dbvt) fattenLeaf(k, *pose, cosine, sine, c->u, c->K);
}

void FormationAction::writeBodies() noexcept {
  forEachBody([this](std::size_t k) { writeBody(k); });
}

void FormationAction::installPreTick() {
  std::lock_guard<std::mutex> lock(hooksMutex());
  PreTickHook* hook = hookOf(&world_);
  if (!hook) {
    hooks().push_back({&world_, nullptr, 0});
    hook = &hooks().back();
  }
  ++hook->actions;
  const btInternalTickCallback current = WorldInternals::preTickOf(world_);
  if (current != &FormationAction::preTickCallback) {
    hook->chained = current;
    // The user info is shared with the post-tick callback: it stays the user's.
    world_.setInternalTickCallback(&FormationAction::preTickCallback, world_.getWorldUserInfo(), true);
  }
}

void FormationAction::keepPreTick() noexcept {
  const btInternalTickCallback current = WorldInternals::preTickOf(world_);
  if (current == &FormationAction::preTickCallback) return;
  // The user set (or cleared) the pre-tick callback: call theirs after ours from now on.
  std::lock_guard<std::mutex> lock(hooksMutex());
  if (PreTickHook* hook = hookOf(&world_)) hook->chained = current;
  world_.setInternalTickCallback(&FormationAction::preTickCallback, world_.getWorldUserInfo(), true);
}

void FormationAction::releasePreTick(bool worldAlive) noexcept {
  std::lock_guard<std::mutex> lock(hooksMutex());
  PreTickHook* hook = hookOf(&world_);
  if (!hook || --hook->actions > 0) return;
  if (worldAlive && WorldInternals::preTickOf(world_) == &FormationAction::preTickCallback)
    world_.setInternalTickCallback(hook->chained, world_.getWorldUserInfo(), true);
  hooks().erase(hooks().begin() + (hook - hooks().data()));
}

void FormationAction::preTickCallback(btDynamicsWorld* world, btScalar timeStep) {
  btInternalTickCallback chained = nullptr;
  {
    std::lock_guard<std::mutex> lock(hooksMutex());
    if (const PreTickHook* hook = hookOf(world)) chained = hook->chained;
  }
  // Installed only on the btDiscreteDynamicsWorld an action was built for. Its action list, not
  // a list of our own, so that an action the user removed from the world is not stepped.
  const btAlignedObjectArray<btActionInterface*>& actions =
      WorldInternals::actionsOf(*static_cast<btDiscreteDynamicsWorld*>(world));
  for (int i = 0; i < actions.size(); ++i)
    if (auto* action = dynamic_cast<FormationAction*>(actions[i])) action->preTick(world, timeStep);
  if (chained) chained(world, timeStep);
}

void FormationAction::preTick(const btDynamicsWorld* world, btScalar dt) noexcept {
  if (world != &world_ || preStepped_) return;
  const double h = teamStep(dt);
  // Bodies the user added or moved since the last substep make the vehicles near them resident
  // before this substep's collision detection.
  if (options_.residency == Residency::kNear) updateResidency(h, true);
  forEachBodyPose([this](std::size_t k, const geometry::Pose2& p) { before_[k] = p; });
  team_->step(h);
  ++spatial_->teamSteps;
  preStepped_ = true;
  if (!(h > 0.0)) return;
  // The bodies stay where they are until updateAction; the solver of this substep sees them there,
  // moving by exactly the displacement the team just made over h (the chord of its arcs, not the
  // tangent, so that what rides on a vehicle ends the substep where the vehicle does).
  // The interpolation velocities are left as saveKinematicState set them: Bullet reads them
  // only for bodies that are not kinematic, and updateAction writes them again.
  const double inv = 1.0 / h;
  auto set = [inv](btRigidBody& body, const geometry::Pose2& from, const geometry::Pose2& to) {
    // A heading change within a substep is far below π; this only undoes a wrap of the headings.
    double turn = to.theta - from.theta;
    if (turn > kPi) turn -= 2.0 * kPi;
    else if (turn < -kPi) turn += 2.0 * kPi;
    body.setLinearVelocity(btVector3((to.x - from.x) * inv, (to.y - from.y) * inv, 0.0));
    body.setAngularVelocity(btVector3(0.0, 0.0, turn * inv));
  };
  forEachBodyPose([&](std::size_t k, const geometry::Pose2& p) { set(*bodies_[k], before_[k], p); });
}

void FormationAction::collectContacts() noexcept {
  contacts_.clear();
  btDispatcher* dispatcher = world_.getDispatcher();
  const int manifolds = dispatcher->getNumManifolds();
  for (int m = 0; m < manifolds; ++m) {
    const btPersistentManifold* manifold = dispatcher->getManifoldByIndexInternal(m);
    const int points = manifold->getNumContacts();
    if (points == 0) continue;
    const std::optional<VehicleId> a = vehicleOf(manifold->getBody0());
    if (!a) continue;
    const std::optional<VehicleId> b = vehicleOf(manifold->getBody1());
    if (!b) continue;
    // Points within the contact-breaking threshold but apart are kept by Bullet; only
    // penetrating ones mean the bodies overlap.
    double depth = 0.0;
    for (int j = 0; j < points; ++j) depth = std::max(depth, -static_cast<double>(manifold->getContactPoint(j).getDistance()));
    if (!(depth > 0.0)) continue;
    contacts_.push_back({std::min(*a, *b), std::max(*a, *b), depth});
  }
  std::sort(contacts_.begin(), contacts_.end(), [](const VehicleContact& x, const VehicleContact& y) noexcept {
    return x.a != y.a ? x.a < y.a : x.b < y.b;
  });
  // Compound shapes could give a pair several manifolds: keep one entry with the deepest point.
  auto out = contacts_.begin();
  for (auto it = contacts_.begin(); it != contacts_.end(); ++it) {
    if (out != contacts_.begin() && (out - 1)->a == it->a && (out - 1)->b == it->b) {
      (out - 1)->depth = std::max((out - 1)->depth, it->depth);
    } else {
      *out++ = *it;
    }
  }
  contacts_.erase(out, contacts_.end());
}

void FormationAction::detectContactsNow() {
  if (worldGone()) {
    assert(!"FormationAction::detectContactsNow called after its btDiscreteDynamicsWorld was destroyed");
    report(Misuse::kWorldGone, -1);
    contacts_.clear();
    return;
  }
  checkBodies();
  if (options_.residency == Residency::kNear) {
    const double h = options_.fixedTimeStep > 0.0 ? options_.fixedTimeStep : 1.0 / 60.0;
    updateResidency(h, false);
  }
  world_.performDiscreteCollisionDetection();
  collectContacts();
}

void FormationAction::debugDraw(btIDebugDraw* drawer) {
  if (!drawer) return;
  const double z = options_.bodyZ;
  auto point = [z](const Eigen::Vector2d& p) { return btVector3(p.x(), p.y(), z); };

  const geometry::LeaderPath& path = team_->path();
  const btVector3 pathColor = colorOf(kPathColor);
  for (geometry::LeaderPath::Index j = path.firstIndex(); j < path.endIndex(); ++j) {
    const geometry::PathSegment seg = path.segment(j);
    if (!(seg.length > 0.0)) continue;
    const int lines = std::clamp(static_cast<int>(std::ceil(seg.length / kDrawChord)), 1, kMaxLinesPerSegment);
    btVector3 from = point(seg.start.position());
    for (int k = 1; k <= lines; ++k) {
      const btVector3 to = point(seg.poseAt(seg.s0 + seg.length * k / lines).position());
      drawer->drawLine(from, to, pathColor);
      from = to;
    }
  }

  const double d = team_->leaderDistance();
  const btVector3 slotColor = colorOf(kSlotColor);
  const btVector3 dx(kSlotCrossHalfSize, 0.0, 0.0), dy(0.0, kSlotCrossHalfSize, 0.0);
  for (const FollowerState& f : team_->followers()) {
    const btVector3 c = point(path.pointAt(d + f.reference.p, f.reference.q));
    drawer->drawLine(c - dx, c + dx, slotColor);
    drawer->drawLine(c - dy, c + dy, slotColor);
  }

  const btVector3 trailColor = colorOf(kTrailColor);
  const std::size_t oldest = (trailHead_ + kTrailCapacity - trailSize_) % kTrailCapacity;
  for (std::size_t i = 0; i < trails_.size(); ++i) {
    const std::vector<Eigen::Vector2d>& trail = trails_[i];
    btVector3 from = point(trail[oldest]);
    for (std::size_t k = 1; k < trailSize_; ++k) {
      const btVector3 to = point(trail[(oldest + k) % kTrailCapacity]);
      drawer->drawLine(from, to, trailColor);
      from = to;
    }
    // Close the gap between the newest sample and where the follower is now.
    drawer->drawLine(from, point(team_->followers()[i].pose.position()), trailColor);
  }
}

}  // namespace FORMATIONS_BULLET_PRECISION_NAMESPACE
}  // namespace formations::bullet
