#include "scenes.h"

#include <formations/bullet/dynamics_world.h>
#include <formations/bullet/insertion_order.h>
#include <formations/control/leader_controller.h>

#include <BulletCollision/BroadphaseCollision/btAxisSweep3.h>
#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>
#include <BulletCollision/BroadphaseCollision/btSimpleBroadphase.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <map>

namespace formations::bench {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kBareSpeed = 11.0;  // m/s: the weaving leader's speed on a straight line

// Moves bodies at constant speed along their start heading and writes what
// FormationAction::writeBodies writes (both transforms, both pairs of velocities): the part of
// a world step that any kinematic mover pays, without any formation math. With `fatLeaves` it
// also keeps each body's dbvt leaf as FormationAction does (a box covering 8 substeps ahead, at
// most half the body's length, rewritten only when the body's own box leaves it).
class TrivialAction final : public btActionInterface {
 public:
  TrivialAction(btCollisionWorld& world, std::vector<btRigidBody*> bodies, std::vector<geometry::Pose2> start,
                bool moving, bool fatLeaves)
      : world_(world), bodies_(std::move(bodies)), start_(std::move(start)), moving_(moving), fatLeaves_(fatLeaves) {
    for (const geometry::Pose2& p : start_) {
      const double half = 0.5 * p.theta;
      rotations_.emplace_back(0.0, 0.0, std::sin(half), std::cos(half));
      velocities_.emplace_back(moving_ ? kBareSpeed * std::cos(p.theta) : 0.0,
                               moving_ ? kBareSpeed * std::sin(p.theta) : 0.0, 0.0);
      cosSin_.push_back({std::cos(p.theta), std::sin(p.theta)});
    }
    const VehicleType t = car();
    half_ = {0.5 * t.length, 0.5 * t.width, 0.5 * t.height};
    leafMin_.assign(bodies_.size(), btVector3(0.0, 0.0, 0.0));
    leafMax_.assign(bodies_.size(), btVector3(-1.0, -1.0, -1.0));
  }
  void updateAction(btCollisionWorld*, btScalar dt) override {
    t_ += dt;
    const btVector3 w(0.0, 0.0, 0.0);
    for (std::size_t i = 0; i < bodies_.size(); ++i) {
      btRigidBody& body = *bodies_[i];
      const btVector3& v = velocities_[i];
      const btTransform tr(rotations_[i], btVector3(start_[i].x + v.x() * t_, start_[i].y + v.y() * t_, 0.0));
      body.setWorldTransform(tr);
      body.setInterpolationWorldTransform(tr);
      body.setLinearVelocity(v);
      body.setAngularVelocity(w);
      body.setInterpolationLinearVelocity(v);
      body.setInterpolationAngularVelocity(w);
      if (fatLeaves_ && dt > 0) fatten(i, tr.getOrigin(), static_cast<double>(dt));
    }
  }
  void debugDraw(btIDebugDraw*) override {}

 private:
  // FormationAction::fattenLeaf for a car moving straight at kBareSpeed.
  void fatten(std::size_t i, const btVector3& o, double dt) {
    btBroadphaseProxy* proxy = bodies_[i]->getBroadphaseHandle();
    if (!proxy) return;
    const double hl = half_[0], hw = half_[1], hh = half_[2];
    const double c = cosSin_[i][0], s = cosSin_[i][1], x = o.x(), y = o.y();
    const double pad = static_cast<double>(gContactBreakingThreshold) + 1e-3;
    const double ac = std::abs(c), as = std::abs(s);
    const double ex = ac * hl + as * hw + pad + 1e-6 * std::abs(x), ey = as * hl + ac * hw + pad + 1e-6 * std::abs(y);
    const double ez = hh + pad;
    btVector3& lo = leafMin_[i];
    btVector3& hi = leafMax_[i];
    if (lo.x() <= x - ex && lo.y() <= y - ey && lo.z() <= -ez && x + ex <= hi.x() && y + ey <= hi.y() && ez <= hi.z()) return;
    const double lead = moving_ ? std::min(hl, 8.0 * kBareSpeed * dt) : 0.0;
    const double dx = lead * c, dy = lead * s, slack = 0.05;
    lo = btVector3(std::min(x, x + dx) - ex - slack, std::min(y, y + dy) - ey - slack, -ez - slack);
    hi = btVector3(std::max(x, x + dx) + ex + slack, std::max(y, y + dy) + ey + slack, ez + slack);
    world_.getBroadphase()->setAabb(proxy, lo, hi, world_.getDispatcher());
  }

  btCollisionWorld& world_;
  std::vector<btRigidBody*> bodies_;
  std::vector<geometry::Pose2> start_;
  std::vector<btQuaternion> rotations_;
  std::vector<btVector3> velocities_;
  std::vector<std::array<double, 2>> cosSin_;
  std::vector<btVector3> leafMin_, leafMax_;
  std::array<double, 3> half_{};  // the car's half extents, m
  bool moving_;
  bool fatLeaves_;
  double t_ = 0.0;
};

std::unique_ptr<btBroadphaseInterface> makeBroadphase(Broadphase kind, int n) {
  switch (kind) {
    case Broadphase::kDbvt: return std::make_unique<btDbvtBroadphase>();
    case Broadphase::kDbvtPredict:
    case Broadphase::kDbvtPredictDeferred: {
      // Fat leaves stretched ahead by half a box: a moving box leaves its leaf every few steps
      // instead of every step.
      auto b = std::make_unique<btDbvtBroadphase>();
      b->setVelocityPrediction(0.5);
      b->m_deferedcollide = kind == Broadphase::kDbvtPredictDeferred;
      return b;
    }
    case Broadphase::kAxisSweep32: {
      const btVector3 lo(-1e5, -1e5, -100.0), hi(1e5, 1e5, 100.0);
      return std::make_unique<bt32BitAxisSweep3>(lo, hi, static_cast<unsigned>(n + 16));
    }
    case Broadphase::kSimple: return std::make_unique<btSimpleBroadphase>(n + 16);
  }
  return nullptr;
}

std::unique_ptr<World> emptyWorld(Broadphase kind, int n, bool dynamicsWorld = false) {
  auto w = std::make_unique<World>();
  w->config = std::make_unique<btDefaultCollisionConfiguration>();
  w->dispatcher = std::make_unique<btCollisionDispatcher>(w->config.get());
  w->broadphase = makeBroadphase(kind, n);
  w->solver = std::make_unique<btSequentialImpulseConstraintSolver>();
  if (dynamicsWorld)
    w->world = std::make_unique<bullet::DynamicsWorld>(w->dispatcher.get(), w->broadphase.get(), w->solver.get(),
                                                       w->config.get());
  else
    w->world = std::make_unique<btDiscreteDynamicsWorld>(w->dispatcher.get(), w->broadphase.get(), w->solver.get(),
                                                         w->config.get());
  w->world->setGravity(btVector3(0.0, 0.0, -9.81));
  return w;
}

// Grid positions of a new team: the leader at `leader`, follower k at slot k on the straight
// line the leader drove before t = 0.
void appendTeamLayout(std::vector<geometry::Pose2>& out, const geometry::Pose2& leader, int followers) {
  out.push_back(leader);
  const Formation f = grid("grid", followers);
  const double c = std::cos(leader.theta), s = std::sin(leader.theta);
  for (const Slot& slot : f.slots)
    out.push_back({leader.x + c * slot.p - s * slot.q, leader.y + s * slot.p + c * slot.q, leader.theta});
}

// The vehicles of a team where they are now: the leader, then its followers.
void appendTeamPoses(std::vector<geometry::Pose2>& out, const Team& team) {
  out.push_back(team.leaderPose());
  for (const FollowerState& f : team.followers()) out.push_back(f.pose);
}

}  // namespace

World::~World() {
  for (auto& a : actions) world->removeAction(a.get());
  actions.clear();  // FormationAction removes its own bodies
  for (auto& b : bodies) world->removeRigidBody(b.get());
  bodies.clear();
  world.reset();
}

VehicleType car() {
  VehicleType t;
  t.name = "car";
  t.limits = {2.0, 20.0, 0.2};
  t.length = 4.0;
  t.width = 2.0;
  t.height = 1.5;
  t.radius = 2.3;
  return t;
}

Formation grid(const std::string& name, int n, Layout layout, bool mirror) {
  const bool tiled = layout != Layout::kGrid;
  const int distinct = tiled ? std::min(n, kTileSlots) : n;
  const int rows = tiled ? (distinct + 31) / 32
                         : std::min(kMaxRows, std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n))))));
  const int cols = tiled ? std::min(distinct, 32) : (n + rows - 1) / rows;
  Formation f{name, {}};
  f.slots.reserve(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) {
    const int r = (k % distinct) / cols, c = (k % distinct) % cols;
    const double q = (c - 0.5 * (cols - 1)) * kColumnSpacing;
    const double stagger = layout == Layout::kTiledStaggered ? 1e-6 * k : 0.0;
    f.slots.push_back({-kRowSpacing * (r + 1) - stagger, mirror ? -q : q});
  }
  return f;
}

std::shared_ptr<control::LeaderController> weavingLeader() {
  return std::make_shared<control::CallbackController>([](const control::LeaderState& s, double) {
    return control::Controls{0.5 * (s.speedMin + s.speedMax), 0.5 * s.curvatureBound * std::sin(2.0 * kPi * s.t / 20.0)};
  });
}

VehicleType fastCar() {
  VehicleType t = car();
  t.name = "fast_car";
  t.limits.u_min = 10.9;
  return t;
}

std::shared_ptr<control::LeaderController> straightLeader() {
  return std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{1.0, 11.0, 0.0}});
}

TeamSpec staticSpec(int n, Layout layout, const geometry::Pose2& leader) {
  TeamSpec s;
  s.vehicleTypes = {car()};
  s.leaderType = "car";
  s.leaderPose = leader;
  s.controller = weavingLeader();
  s.formations = {grid("grid", n, layout)};
  // Tiled layouts repeat kTileSlots slots, so beyond that many followers stack on the same
  // slots (the static kernel does not care; the slot check does).
  s.allowOverlappingSlots = layout != Layout::kGrid && n > kTileSlots;
  s.followers.assign(static_cast<std::size_t>(n), FollowerSpec{"car", std::nullopt});
  s.schedule = {{0.0, "grid", 0.0, PProfile::kCubic}};
  s.threads = 1;  // benchmarks that use more say so (Team::setThreads)
  return s;
}

void warmUp(Team& team) {
  // Trimming has begun once the oldest recorded segment is gone: from then on every follower
  // projects onto recorded path and the history keeps its length. Half a weave more on top.
  for (int k = 0; k < 1000000 && !(team.path().beginS() > 0.0); ++k) team.step(kDt);
  for (int k = 0; k < 600; ++k) team.step(kDt);
}

const Team& warmStaticTeam(int n, Layout layout) {
  static std::map<std::pair<int, Layout>, std::unique_ptr<Team>> cache;
  auto& slot = cache[{n, layout}];
  if (!slot) {
    slot = std::make_unique<Team>(staticSpec(n, layout));
    warmUp(*slot);
  }
  return *slot;
}

std::vector<geometry::Pose2> teamLeaders(int teams) {
  // Teams on a square grid of leaders 100 m apart along x and 60 m across, all heading +x: the
  // weaving leaders drive the same curve, so the teams move in parallel and never meet.
  const int side = std::max(1, static_cast<int>(std::ceil(std::sqrt(static_cast<double>(teams)))));
  std::vector<geometry::Pose2> leaders;
  for (int k = 0; k < teams; ++k) leaders.push_back({100.0 * (k % side), 60.0 * (k / side), 0.0});
  return leaders;
}

std::unique_ptr<World> bareWorld(int n, const BareOptions& options) {
  std::unique_ptr<World> w = emptyWorld(options.broadphase, n);
  w->world->setForceUpdateAllAabbs(options.forceUpdateAllAabbs);
  std::vector<geometry::Pose2> poses;
  switch (options.layout) {
    case BareLayout::kTeam: appendTeamPoses(poses, warmStaticTeam(n - 1, Layout::kGrid)); break;
    case BareLayout::kTeams:
      for (const Team& team : warmTeams(n)) appendTeamPoses(poses, team);
      break;
    case BareLayout::kStraightGrid:
      appendTeamLayout(poses, {}, n - 1);
      for (geometry::Pose2& p : poses) p.y *= options.columnSpacing / kColumnSpacing;
      break;
  }
  const VehicleType t = car();
  w->shape = std::make_unique<btBoxShape>(btVector3(0.5 * t.length, 0.5 * t.width, 0.5 * t.height));
  std::vector<btRigidBody*> raw;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    btRigidBody::btRigidBodyConstructionInfo info(0.0, nullptr, w->shape.get(), btVector3(0.0, 0.0, 0.0));
    auto body = std::make_unique<btRigidBody>(info);
    body->setCollisionFlags(body->getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
    body->setActivationState(DISABLE_DEACTIVATION);
    raw.push_back(body.get());
    w->bodies.push_back(std::move(body));
  }
  auto action = std::make_unique<TrivialAction>(*w->world, raw, poses, options.moving, options.fatLeaves);
  action->updateAction(w->world.get(), 0.0);  // bodies in place before they enter the broadphase
  for (const std::size_t k : bullet::insertionOrder(raw.size())) w->world->addRigidBody(raw[k], bullet::kVehicleGroup, options.mask);
  w->world->addAction(action.get());
  w->actions.push_back(std::move(action));
  w->vehicles = poses.size();
  return w;
}

std::unique_ptr<World> formationWorld(int n, Broadphase broadphase, int threads, const bullet::ActionOptions& options,
                                      bool dynamicsWorld) {
  std::unique_ptr<World> w = emptyWorld(broadphase, n, dynamicsWorld);
  auto team = std::make_unique<Team>(warmStaticTeam(n - 1, Layout::kGrid));
  team->setThreads(threads);
  auto action = std::make_unique<bullet::FormationAction>(*w->world, std::move(team), options);
  w->world->addAction(action.get());
  w->actions.push_back(std::move(action));
  w->vehicles = static_cast<std::size_t>(n);
  return w;
}

void addCrates(World& w, int n, int every) {
  const Team& team = warmStaticTeam(n - 1, Layout::kGrid);
  std::vector<geometry::Pose2> poses;
  appendTeamPoses(poses, team);
  std::vector<double> speeds{team.leaderControls().u};
  for (const FollowerState& f : team.followers()) speeds.push_back(f.controls.u);
  const double h = 0.5 * kCrateSize;
  w.crateShape = std::make_unique<btBoxShape>(btVector3(h, h, h));
  const double mass = 5.0;
  btVector3 inertia(0.0, 0.0, 0.0);
  w.crateShape->calculateLocalInertia(mass, inertia);
  const double roof = 0.5 * car().height;  // the vehicles' centres are at z = 0
  for (std::size_t i = 0; i < poses.size(); i += static_cast<std::size_t>(every)) {
    const geometry::Pose2& p = poses[i];
    btTransform tr(btQuaternion(btVector3(0.0, 0.0, 1.0), p.theta), btVector3(p.x, p.y, roof + h));
    btRigidBody::btRigidBodyConstructionInfo info(mass, nullptr, w.crateShape.get(), inertia);
    info.m_startWorldTransform = tr;
    info.m_friction = 1.0;
    auto body = std::make_unique<btRigidBody>(info);
    // Moving with its vehicle from the start, so that it does not slide off while catching up.
    body->setLinearVelocity(btVector3(speeds[i] * std::cos(p.theta), speeds[i] * std::sin(p.theta), 0.0));
    w.world->addRigidBody(body.get());
    w.bodies.push_back(std::move(body));
  }
}

const std::vector<Team>& warmTeams(int n) {
  static std::map<int, std::vector<Team>> cache;
  const int teams = n / (kTeamFollowers + 1);
  std::vector<Team>& warmed = cache[teams];
  if (warmed.empty()) {
    warmed.reserve(static_cast<std::size_t>(teams));
    for (const geometry::Pose2& leader : teamLeaders(teams)) {
      warmed.emplace_back(staticSpec(kTeamFollowers, Layout::kGrid, leader));
      warmUp(warmed.back());
    }
  }
  return warmed;
}

std::unique_ptr<World> formationTeamsWorld(int n) {
  std::unique_ptr<World> w = emptyWorld(Broadphase::kDbvt, n);
  for (const Team& team : warmTeams(n)) {
    auto action = std::make_unique<bullet::FormationAction>(*w->world, std::make_unique<Team>(team));
    w->world->addAction(action.get());
    w->actions.push_back(std::move(action));
  }
  w->vehicles = static_cast<std::size_t>(n / (kTeamFollowers + 1)) * (kTeamFollowers + 1);
  return w;
}

}  // namespace formations::bench
