// What dynamic bodies see of the vehicles' motion, in a real btDiscreteDynamicsWorld stepped
// with jittery frame times (several substeps per stepSimulation call): each body's velocity in
// every substep against finite differences of its own poses, a crate riding on a turning truck's
// roof, and a crate pushed from rest.
#include "bullet_world.h"
#include <formations/bullet/dynamics_world.h>
#include <formations/bullet/formation_action.h>

#include <btBulletDynamicsCommon.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>
#include <string>
#include <vector>

namespace formations::bullet {
namespace {

using control::ScriptController;
using control::ScriptSegment;

constexpr double kFixed = 1.0 / 120.0;
constexpr int kMaxSubSteps = 8;
// Frame times drawn for each stepSimulation call: 4, 2, 1 or 0 substeps (with the remainder
// carried over, so 1/90 s gives 0 or 1 or 2).
constexpr double kFrameTimes[] = {1.0 / 30.0, 1.0 / 60.0, 1.0 / 90.0, 1.0 / 144.0};
constexpr double kG = 9.81;
constexpr double kCrateHalf = 0.3;  // a 0.6 m crate
constexpr double kCrateMass = 5.0;

// A box truck: 6 m × 2.5 m × 2 m, fast enough for 8 m/s with the team's acquire headroom.
VehicleType truckType() { return {"truck", {1.0, 12.0, 0.2}, 6.0, 2.5, 2.0, 0.5 * std::hypot(6.0, 2.5), ""}; }

// A scripted truck leader and trucks in `slots`, all starting in their slots.
TeamSpec truckSpec(std::vector<Slot> slots, std::vector<ScriptSegment> script) {
  TeamSpec s;
  s.vehicleTypes = {truckType()};
  s.leaderType = "truck";
  s.controller = std::make_shared<ScriptController>(std::move(script));
  s.formations = {{"f", std::move(slots)}};
  for (std::size_t i = 0; i < s.formations.front().slots.size(); ++i) s.followers.push_back({"truck", std::nullopt});
  s.schedule = {{0.0, "f"}};
  s.threads = 1;
  return s;
}

double yawOf(const btTransform& t) { return std::atan2(t.getBasis()[1][0], t.getBasis()[0][0]); }

// A rounding unit of a body coordinate of magnitude `x` in the adapter's precision.
double ulp(double x) {
  return static_cast<double>(std::numeric_limits<btScalar>::epsilon()) * std::max(1.0, std::abs(x));
}

class TrueVelocityTest : public ::testing::Test {
 public:
  // `dynamicsWorld`: the world is a formations::bullet::DynamicsWorld (no saveKinematicState
  // estimate for the vehicles) instead of a btDiscreteDynamicsWorld.
  explicit TrueVelocityTest(bool dynamicsWorld = false)
      : own_(dynamicsWorld ? std::make_unique<DynamicsWorld>(&bullet_.dispatcher, &bullet_.broadphase, &bullet_.solver,
                                                             &bullet_.config)
                           : nullptr),
        world_(own_ ? *own_ : bullet_.world) {}
  ~TrueVelocityTest() override {
    if (action_) world_.removeAction(action_.get());
    action_.reset();
    for (auto& b : bodies_) world_.removeRigidBody(b.get());
  }

  FormationAction& addTeam(TeamSpec spec, double bodyZ) {
    ActionOptions options;
    options.bodyZ = bodyZ;
    options.fixedTimeStep = kFixed;
    action_ = std::make_unique<FormationAction>(world_, std::make_unique<Team>(std::move(spec)), options);
    world_.addAction(action_.get());
    return *action_;
  }

  void addGround() {
    shapes_.push_back(std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0.0));
    bodies_.push_back(std::make_unique<btRigidBody>(btRigidBody::btRigidBodyConstructionInfo(0.0, nullptr, shapes_.back().get())));
    bodies_.back()->setFriction(1.0);
    world_.addRigidBody(bodies_.back().get());
  }

  // A 0.6 m, 5 kg crate with friction 1, centred at `at`, moving with `velocity`.
  btRigidBody* addCrate(const btVector3& at, const btVector3& velocity) {
    shapes_.push_back(std::make_unique<btBoxShape>(btVector3(kCrateHalf, kCrateHalf, kCrateHalf)));
    btVector3 inertia(0, 0, 0);
    shapes_.back()->calculateLocalInertia(kCrateMass, inertia);
    btRigidBody::btRigidBodyConstructionInfo info(kCrateMass, nullptr, shapes_.back().get(), inertia);
    info.m_startWorldTransform.setOrigin(at);
    info.m_friction = 1.0;
    bodies_.push_back(std::make_unique<btRigidBody>(info));
    btRigidBody* crate = bodies_.back().get();
    crate->setLinearVelocity(velocity);
    crate->setActivationState(DISABLE_DEACTIVATION);
    world_.addRigidBody(crate);
    return crate;
  }

  // One jittery frame; returns the substeps Bullet ran.
  int frame() { return world_.stepSimulation(kFrameTimes[pick_(rng_)], kMaxSubSteps, kFixed); }

  formations::testing::BulletWorld bullet_;
  std::unique_ptr<DynamicsWorld> own_;  // shares bullet_'s parts; bullet_.world then stays empty
  btDiscreteDynamicsWorld& world_;
  std::vector<std::unique_ptr<btCollisionShape>> shapes_;
  std::vector<std::unique_ptr<btRigidBody>> bodies_;
  std::unique_ptr<FormationAction> action_;
  std::mt19937 rng_{16};
  std::uniform_int_distribution<int> pick_{0, 3};
};

// --- velocities against finite differences of the poses

// What the user's own pre-tick callback sees of every vehicle body, substep by substep: it
// runs after the action's, right before Bullet's collision detection and solver.
struct Probe {
  struct Sample {
    int substepInCall = 0;           // 0: the first substep of its stepSimulation call
    std::vector<btTransform> poses;  // per body, as the solver sees it
    std::vector<btVector3> v, w;     // per body
  };
  std::vector<const btRigidBody*> bodies;
  std::vector<Sample> samples;
  int substepInCall = 0;
  int calls = 0;  // of the callback

  static void preTick(btDynamicsWorld* world, btScalar) {
    auto* p = static_cast<Probe*>(world->getWorldUserInfo());
    ++p->calls;
    Sample s;
    s.substepInCall = p->substepInCall++;
    for (const btRigidBody* b : p->bodies) {
      s.poses.push_back(b->getWorldTransform());
      s.v.push_back(b->getLinearVelocity());
      s.w.push_back(b->getAngularVelocity());
    }
    p->samples.push_back(std::move(s));
  }
  void capture(std::vector<btTransform>& out) const {
    out.clear();
    for (const btRigidBody* b : bodies) out.push_back(b->getWorldTransform());
  }
};

struct FiniteDifferenceErrors {
  double firstLinear = 0.0, firstAngular = 0.0;  // first substeps of the calls, m/s and rad/s
  double laterLinear = 0.0, laterAngular = 0.0;  // the others
  double linearTol = 0.0;                        // the largest tolerance used, m/s
  int firsts = 0, laters = 0;
};

// Each sample's velocities against (next pose − pose)/dt of the same body, where the next pose
// is the one the following substep starts from (or `last` after the final one).
FiniteDifferenceErrors compare(const Probe& probe, const std::vector<btTransform>& last, std::size_t from) {
  FiniteDifferenceErrors e;
  for (std::size_t k = from; k < probe.samples.size(); ++k) {
    const Probe::Sample& s = probe.samples[k];
    const std::vector<btTransform>& next = k + 1 < probe.samples.size() ? probe.samples[k + 1].poses : last;
    for (std::size_t b = 0; b < s.poses.size(); ++b) {
      const btVector3 p0 = s.poses[b].getOrigin(), p1 = next[b].getOrigin();
      const double vx = (static_cast<double>(p1.x()) - p0.x()) / kFixed;
      const double vy = (static_cast<double>(p1.y()) - p0.y()) / kFixed;
      const double wz = geometry::wrapAngle(yawOf(next[b]) - yawOf(s.poses[b])) / kFixed;
      const double lin = std::hypot(s.v[b].x() - vx, s.v[b].y() - vy) + std::abs(static_cast<double>(s.v[b].z()));
      const double ang = std::abs(s.w[b].z() - wz) + std::hypot(static_cast<double>(s.w[b].x()), static_cast<double>(s.w[b].y()));
      // The finite difference of rounded positions is off by up to two rounding units per dt.
      const double tol = 1e-9 + 4.0 * ulp(std::max(std::abs(p0.x()), std::abs(p0.y()))) / kFixed;
      EXPECT_LT(lin, tol) << "sample " << k << " body " << b << " substep " << s.substepInCall;
      EXPECT_LT(ang, 1e-9 + 4.0 * ulp(3.2) / kFixed) << "sample " << k << " body " << b;
      e.linearTol = std::max(e.linearTol, tol);
      if (s.substepInCall == 0) {
        e.firstLinear = std::max(e.firstLinear, lin);
        e.firstAngular = std::max(e.firstAngular, ang);
        ++e.firsts;
      } else {
        e.laterLinear = std::max(e.laterLinear, lin);
        e.laterAngular = std::max(e.laterAngular, ang);
        ++e.laters;
      }
    }
  }
  return e;
}

// A leader that speeds up, turns both ways and slows down, with two followers: the controls
// change within and between the calls.
TeamSpec varyingSpec() {
  return truckSpec({{-12.0, 5.0}, {-12.0, -5.0}},
                   {{1.0, 4.0, 0.0}, {2.0, 6.0, 0.04}, {2.0, 5.0, -0.05}, {1.0, 3.0, 0.0}, {2.0, 6.0, 0.08}});
}

void everySubstepSeesItsVelocity(TrueVelocityTest& t) {
  btDiscreteDynamicsWorld& world_ = t.world_;
  auto addTeam = [&](TeamSpec spec, double z) -> FormationAction& { return t.addTeam(std::move(spec), z); };
  auto frame = [&] { return t.frame(); };
  auto RecordProperty = [](const char* key, const std::string& value) { ::testing::Test::RecordProperty(key, value); };
  // The probe is installed before the action: the action keeps it and calls it after its own.
  Probe probe;
  world_.setInternalTickCallback(&Probe::preTick, &probe, true);
  FormationAction& action = addTeam(varyingSpec(), 1.0);
  probe.bodies = {action.leaderBody(), action.followerBody(0), action.followerBody(1)};
  while (action.team().time() < 8.0) {
    probe.substepInCall = 0;
    frame();
  }
  std::vector<btTransform> last;
  probe.capture(last);
  ASSERT_EQ(probe.calls, action.team().stepCount()) << "the user's pre-tick callback runs once per substep";
  EXPECT_EQ(world_.getWorldUserInfo(), &probe) << "the world's user info is the user's";
  const FiniteDifferenceErrors e = compare(probe, last, 0);
  EXPECT_GT(e.firsts, 300);
  EXPECT_GT(e.laters, 300);
  std::printf("[ fd ] velocity − finite difference: first substeps %.3g m/s %.3g rad/s (%d), others %.3g m/s %.3g rad/s (%d); tol %.3g m/s\n",
              e.firstLinear, e.firstAngular, e.firsts, e.laterLinear, e.laterAngular, e.laters, e.linearTol);
  RecordProperty("fd_first_linear", std::to_string(e.firstLinear));
  RecordProperty("fd_later_linear", std::to_string(e.laterLinear));
  // After stepSimulation returns, a body carries the vehicle's instantaneous velocity.
  const control::Controls c = action.team().leaderControls();
  const double th = action.team().leaderPose().theta;
  EXPECT_NEAR(action.leaderBody()->getLinearVelocity().x(), c.u * std::cos(th), 1e-5);
  EXPECT_NEAR(action.leaderBody()->getAngularVelocity().z(), c.u * c.K, 1e-5);
}

TEST_F(TrueVelocityTest, EverySubstepSeesTheVelocityOfTheMotionOverThatSubstep) { everySubstepSeesItsVelocity(*this); }

TEST_F(TrueVelocityTest, APreTickCallbackSetAfterTheActionIsKeptFromTheNextSubstepOn) {
  FormationAction& action = addTeam(varyingSpec(), 1.0);
  for (int n = 0; n < 20; ++n) frame();
  Probe probe;
  probe.bodies = {action.leaderBody(), action.followerBody(0), action.followerBody(1)};
  world_.setInternalTickCallback(&Probe::preTick, &probe, true);
  // 1/30 s: four substeps. The first runs the user's callback alone and sees what Bullet's
  // saveKinematicState left (the vehicles at rest); the action takes the callback over in its
  // updateAction and calls it from the second substep on.
  ASSERT_EQ(world_.stepSimulation(1.0 / 30.0 + 1e-9, kMaxSubSteps, kFixed), 4);
  ASSERT_EQ(probe.calls, 4);
  EXPECT_LT(probe.samples[0].v[0].length(), 1e-12);
  const std::size_t handedOver = probe.samples.size() - 3;
  while (action.team().time() < 6.0) {
    probe.substepInCall = 0;
    frame();
  }
  std::vector<btTransform> last;
  probe.capture(last);
  ASSERT_EQ(static_cast<int>(probe.samples.size()), probe.calls);
  const FiniteDifferenceErrors e = compare(probe, last, handedOver);
  EXPECT_GT(e.firsts, 200);
  // Clearing it clears it: the action calls nothing more.
  world_.setInternalTickCallback(nullptr, nullptr, true);
  const int calls = probe.calls;
  for (int n = 0; n < 20; ++n) frame();
  EXPECT_EQ(probe.calls, calls);
}

TEST_F(TrueVelocityTest, DestroyingTheActionGivesThePreTickSlotBack) {
  Probe probe;
  world_.setInternalTickCallback(&Probe::preTick, &probe, true);
  addTeam(varyingSpec(), 1.0);
  world_.removeAction(action_.get());
  action_.reset();
  probe.bodies.clear();
  ASSERT_EQ(world_.stepSimulation(1.0 / 30.0 + 1e-9, kMaxSubSteps, kFixed), 4);
  EXPECT_EQ(probe.calls, 4);
  world_.setInternalTickCallback(nullptr, nullptr, true);
}

TEST_F(TrueVelocityTest, TwoActionsInOneWorldShareTheHookAndARemovedOneIsNotStepped) {
  Probe probe;
  world_.setInternalTickCallback(&Probe::preTick, &probe, true);
  FormationAction& first = addTeam(varyingSpec(), 1.0);
  ActionOptions options;
  options.bodyZ = 1.0;
  options.fixedTimeStep = kFixed;
  // A second team 100 m to the side: no contacts with the first.
  TeamSpec spec = varyingSpec();
  spec.leaderPose = {0.0, 100.0, 0.0};
  auto second = std::make_unique<FormationAction>(world_, std::make_unique<Team>(std::move(spec)), options);
  world_.addAction(second.get());
  probe.bodies = {first.leaderBody(), first.followerBody(0), second->leaderBody(), second->followerBody(1)};
  while (first.team().time() < 3.0) {
    probe.substepInCall = 0;
    frame();
  }
  EXPECT_EQ(second->team().stepCount(), first.team().stepCount());
  EXPECT_EQ(probe.calls, first.team().stepCount()) << "the user's callback runs once per substep, not once per action";
  // The first action leaves the world but lives on: it is not stepped any more.
  world_.removeAction(&first);
  const std::int64_t firstSteps = first.team().stepCount();
  while (second->team().time() < 5.0) {
    probe.substepInCall = 0;
    frame();
  }
  EXPECT_EQ(first.team().stepCount(), firstSteps);
  EXPECT_EQ(probe.calls, second->team().stepCount());
  // Destroyed, it leaves the hook to the second, whose velocities stay exact.
  world_.addAction(&first);
  world_.removeAction(&first);
  action_.reset();
  probe.bodies = {second->leaderBody(), second->followerBody(0), second->followerBody(1)};
  probe.samples.clear();
  while (second->team().time() < 8.0) {
    probe.substepInCall = 0;
    frame();
  }
  std::vector<btTransform> last;
  probe.capture(last);
  const FiniteDifferenceErrors e = compare(probe, last, 0);
  EXPECT_GT(e.firsts, 100);
  // The last action gone, the user's callback is the world's again.
  world_.removeAction(second.get());
  second.reset();
  probe.bodies.clear();
  const int calls = probe.calls;
  ASSERT_EQ(world_.stepSimulation(1.0 / 30.0 + 1e-9, kMaxSubSteps, kFixed), 4);
  EXPECT_EQ(probe.calls, calls + 4);
  world_.setInternalTickCallback(nullptr, nullptr, true);
}

// --- physics: what a crate does

struct RoofRide {
  double maxDrift = 0.0;    // horizontal distance of the crate from its spot on the roof, m
  double maxLag = 0.0;      // largest |crate velocity − truck velocity at the crate|, m/s
  double fellAt = -1.0;     // team time when the crate left the roof (−1: it never did), s
  double maxLateral = 0.0;  // the truck's largest u²·|K|, m/s²
};

// A truck (body centre 1 m up, roof at 2 m) at 8 m/s: 15 s straight, 30 s on a gentle curve
// (u²K = 1.28 m/s², a quarter of what friction 0.5 holds), then straight again; a crate on the
// middle of its roof, started with the truck's velocity.
RoofRide rideOnTheRoof(TrueVelocityTest& test) {
  FormationAction& action =
      test.addTeam(truckSpec({{-20.0, 0.0}}, {{15.0, 8.0, 0.0}, {30.0, 8.0, 0.02}, {15.0, 8.0, 0.0}}), 1.0);
  btRigidBody* crate = test.addCrate(btVector3(0.0, 0.0, 2.0 + kCrateHalf), btVector3(8.0, 0.0, 0.0));
  const Team& team = action.team();
  const btRigidBody* truck = action.leaderBody();
  RoofRide r;
  while (team.time() < 60.0) {
    test.frame();
    const btTransform& tr = truck->getWorldTransform();
    const btVector3 at = crate->getWorldTransform().getOrigin();
    const btVector3 rel = tr.invXform(at);  // in the truck's frame
    const double drift = std::hypot(static_cast<double>(rel.x()), static_cast<double>(rel.y()));
    r.maxDrift = std::max(r.maxDrift, drift);
    const double th = team.leaderPose().theta, u = team.leaderControls().u, K = team.leaderControls().K;
    r.maxLateral = std::max(r.maxLateral, u * u * std::abs(K));
    // The truck's velocity at the crate: v + ω × r.
    const btVector3 vTruck = btVector3(u * std::cos(th), u * std::sin(th), 0.0) + btVector3(0, 0, u * K).cross(at - tr.getOrigin());
    const btVector3 dv = crate->getLinearVelocity() - vTruck;
    r.maxLag = std::max(r.maxLag, std::hypot(static_cast<double>(dv.x()), static_cast<double>(dv.y())));
    if (rel.z() < 1.0 + kCrateHalf - 0.05 || drift > 2.0) {
      r.fellAt = team.time();
      break;
    }
  }
  return r;
}

void crateStaysOnTheRoof(TrueVelocityTest& t, bool record) {
  t.world_.setGravity(btVector3(0, 0, -kG));
  t.addGround();
  const RoofRide r = rideOnTheRoof(t);
  std::printf("[ roof ] crate drift max %.4g m, lag max %.4g m/s, fell at %.2f s, lateral %.3g m/s²\n", r.maxDrift,
              r.maxLag, r.fellAt, r.maxLateral);
  if (record) {
    ::testing::Test::RecordProperty("roof_drift_m", std::to_string(r.maxDrift));
    ::testing::Test::RecordProperty("roof_lag_mps", std::to_string(r.maxLag));
  }
  ASSERT_LT(r.maxLateral, 0.3 * 0.5 * kG) << "the test drives well within friction";
  EXPECT_LT(r.fellAt, 0.0) << "the crate fell off";
  EXPECT_LT(r.maxDrift, 0.3);
  EXPECT_LT(r.maxLag, 0.2);
}

TEST_F(TrueVelocityTest, ACrateOnARoofStaysThroughStraightsAndTurnsWithJitteryFrames) { crateStaysOnTheRoof(*this, true); }

void pushedCrateTakesTheSpeed(TrueVelocityTest& t) {
  btDiscreteDynamicsWorld& world_ = t.world_;
  auto addTeam = [&](TeamSpec spec, double z) -> FormationAction& { return t.addTeam(std::move(spec), z); };
  auto addGround = [&] { t.addGround(); };
  auto addCrate = [&](const btVector3& at, const btVector3& v) { return t.addCrate(at, v); };
  auto frame = [&] { return t.frame(); };
  auto RecordProperty = [](const char* key, const std::string& value) { ::testing::Test::RecordProperty(key, value); };
  world_.setGravity(btVector3(0, 0, -kG));
  addGround();
  constexpr double kU = 5.0;
  // The truck's nose starts at x = 3; the crate rests on the ground 10 m ahead of it.
  FormationAction& action = addTeam(truckSpec({{-20.0, 0.0}}, {{30.0, kU, 0.0}}), 1.0);
  btRigidBody* crate = addCrate(btVector3(13.0 + kCrateHalf, 0.0, kCrateHalf), btVector3(0, 0, 0));
  const Team& team = action.team();
  double contactAt = -1.0, maxSpeedError = 0.0, maxGap = 0.0, maxPenetration = 0.0;
  while (team.time() < 6.0) {
    frame();
    const double nose = action.leaderBody()->getWorldTransform().getOrigin().x() + 3.0;
    const double back = crate->getWorldTransform().getOrigin().x() - kCrateHalf;
    if (contactAt < 0.0 && back - nose < 0.01) contactAt = team.time();
    if (contactAt >= 0.0 && team.time() > contactAt + 0.5) {
      maxSpeedError = std::max(maxSpeedError, std::abs(crate->getLinearVelocity().x() - kU));
      maxGap = std::max(maxGap, back - nose);
      maxPenetration = std::max(maxPenetration, nose - back);
    }
  }
  std::printf("[ push ] contact at %.3f s; after 0.5 s: speed error max %.4g m/s, gap max %.4g m, penetration max %.4g m\n",
              contactAt, maxSpeedError, maxGap, maxPenetration);
  RecordProperty("push_speed_error_mps", std::to_string(maxSpeedError));
  ASSERT_GT(contactAt, 1.5);  // 10 m at 5 m/s: about 2 s
  EXPECT_LT(maxSpeedError, 0.05 * kU);
  EXPECT_LT(maxGap, 0.05) << "the crate stays against the truck";
  EXPECT_LT(maxPenetration, 0.05);
}

TEST_F(TrueVelocityTest, ACratePushedFromRestTakesTheTrucksSpeed) { pushedCrateTakesTheSpeed(*this); }

// The same in a DynamicsWorld, which leaves the vehicles out of saveKinematicState: the action's
// velocities are all the solver needs.
class DynamicsWorldTest : public TrueVelocityTest {
 public:
  DynamicsWorldTest() : TrueVelocityTest(true) {}
};

TEST_F(DynamicsWorldTest, EverySubstepSeesTheVelocityOfTheMotionOverThatSubstep) { everySubstepSeesItsVelocity(*this); }
TEST_F(DynamicsWorldTest, ACrateOnARoofStaysThroughStraightsAndTurnsWithJitteryFrames) { crateStaysOnTheRoof(*this, false); }
TEST_F(DynamicsWorldTest, ACratePushedFromRestTakesTheTrucksSpeed) { pushedCrateTakesTheSpeed(*this); }

TEST_F(DynamicsWorldTest, OtherKinematicBodiesStillGetBulletsVelocityEstimate) {
  FormationAction& action = addTeam(truckSpec({{-12.0, 0.0}}, {{5.0, 5.0, 0.0}}), 1.0);
  EXPECT_TRUE(action.leaderBody()->getCollisionFlags() & kActionBodyFlag);
  EXPECT_TRUE(action.followerBody(0)->getCollisionFlags() & kActionBodyFlag);
  // A user's kinematic box moved by hand between calls, 0.5 m along x per 1/60 s call (one
  // substep of 1/120 s twice): Bullet's estimate, (world − interpolation)/dt, is 30 m/s.
  shapes_.push_back(std::make_unique<btBoxShape>(btVector3(0.5, 0.5, 0.5)));
  bodies_.push_back(std::make_unique<btRigidBody>(btRigidBody::btRigidBodyConstructionInfo(0.0, nullptr, shapes_.back().get())));
  btRigidBody& box = *bodies_.back();
  box.setCollisionFlags(box.getCollisionFlags() | btCollisionObject::CF_KINEMATIC_OBJECT);
  box.setActivationState(DISABLE_DEACTIVATION);
  box.getWorldTransform().setOrigin(btVector3(0.0, 50.0, 0.5));
  box.setInterpolationWorldTransform(box.getWorldTransform());
  world_.addRigidBody(&box);
  for (int k = 1; k <= 5; ++k) {
    box.getWorldTransform().setOrigin(btVector3(0.5 * k, 50.0, 0.5));
    world_.stepSimulation(1.0 / 60.0, kMaxSubSteps, kFixed);
    EXPECT_NEAR(box.getLinearVelocity().x(), 30.0, 1e-4) << "call " << k;
  }
  EXPECT_NEAR(action.leaderBody()->getLinearVelocity().x(), 5.0, 1e-4);
}

}  // namespace
}  // namespace formations::bullet
