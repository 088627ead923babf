// FormationAction in a real btDiscreteDynamicsWorld: bodies against the team and closed-form
// arcs, contacts against an exact separating-axis test, coexistence with dynamic bodies,
// virtual leaders, removal and debug drawing.
#include "bullet_world.h"
#include <formations/bullet/formation_action.h>
#include <formations/bullet/insertion_order.h>

#include <btBulletDynamicsCommon.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <new>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <set>
#include <utility>

#include "motion_check.h"
#include "reference_geometry.h"

// Counts C++ allocations while a test asks for it (Bullet's own objects use btAlignedAlloc,
// which goes to malloc and is not counted: this watches the adapter and the core).
namespace {
std::atomic<bool> gCountAllocations{false};
std::atomic<long> gAllocations{0};
}  // namespace

void* operator new(std::size_t size) {
  if (gCountAllocations.load(std::memory_order_relaxed)) gAllocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
// GCC sees the replaced operator new's malloc only as "new" and warns on the free below.
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmismatched-new-delete"
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
#pragma GCC diagnostic pop

namespace formations::bullet {
namespace {

// Tolerance for a body's value against the core's: `tol` in double precision; in single
// precision a body's pose is the core's pose rounded to float, and Bullet's accessors compute
// in float, so a few float ulps of the value (at least of 1).
double bodyTol(double expected, double tol) {
  const double ulps = 4.0 * static_cast<double>(std::numeric_limits<btScalar>::epsilon());
  return std::max(tol, ulps * std::max(1.0, std::abs(expected)));
}

using control::ScriptController;
using control::ScriptSegment;

constexpr double kDt = 1.0 / 60.0;
constexpr double kPi = 3.14159265358979323846;

// A car whose limits admit the curvatures the scripts below ask for.
VehicleType carType(const std::string& name = "car", double length = 4.0, double width = 2.0, double height = 1.5) {
  VehicleType t;
  t.name = name;
  t.limits = {1.0, 3.0, 0.2};
  t.length = length;
  t.width = width;
  t.height = height;
  t.radius = 0.5 * std::hypot(length, width);
  return t;
}

// One formation, every follower (and the leader) a "car", the leader scripted.
TeamSpec makeSpec(std::vector<Slot> slots, std::vector<ScriptSegment> script, geometry::Pose2 leaderPose = {}) {
  TeamSpec s;
  s.vehicleTypes = {carType()};
  s.leaderType = "car";
  s.leaderPose = leaderPose;
  s.controller = std::make_shared<ScriptController>(std::move(script));
  s.formations = {{"f", std::move(slots)}};
  for (std::size_t i = 0; i < s.formations.front().slots.size(); ++i) s.followers.push_back({"car", std::nullopt});
  s.schedule = {{0.0, "f"}};
  s.allowOverlappingSlots = true;  // the contact tests place bodies on top of each other on purpose
  return s;
}

// A number for RecordProperty (whose numeric overload takes int).
std::string format(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

double yawOf(const btTransform& t) { return std::atan2(t.getBasis()[1][0], t.getBasis()[0][0]); }

// --- Exact overlap of two oriented rectangles (the vehicles' footprints), by separating axes.
struct Footprint {
  Eigen::Vector2d c;
  double theta = 0.0;
  double halfLength = 0.0, halfWidth = 0.0;
};

// Penetration depth (> 0, the minimum translation distance) of two rectangles, or minus the
// largest gap along a separating axis (< 0) when they are apart. For convex polygons the face
// normals of both are the only candidate axes.
double satDepth(const Footprint& a, const Footprint& b) {
  const Eigen::Vector2d axes[4] = {{std::cos(a.theta), std::sin(a.theta)}, {-std::sin(a.theta), std::cos(a.theta)},
                                   {std::cos(b.theta), std::sin(b.theta)}, {-std::sin(b.theta), std::cos(b.theta)}};
  auto radius = [](const Footprint& f, const Eigen::Vector2d& n) {
    const Eigen::Vector2d u(std::cos(f.theta), std::sin(f.theta)), v(-std::sin(f.theta), std::cos(f.theta));
    return f.halfLength * std::abs(u.dot(n)) + f.halfWidth * std::abs(v.dot(n));
  };
  double depth = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& n : axes)
    depth = std::min(depth, radius(a, n) + radius(b, n) - std::abs((a.c - b.c).dot(n)));
  return depth;
}

// Every vehicle's footprint, keyed by VehicleId.
std::map<VehicleId, Footprint> footprints(const Team& team, bool withLeader) {
  std::map<VehicleId, Footprint> out;
  auto make = [&](const geometry::Pose2& p, int type) {
    const VehicleType& t = team.vehicleTypes()[static_cast<std::size_t>(type)];
    return Footprint{p.position(), p.theta, 0.5 * t.length, 0.5 * t.width};
  };
  if (withLeader) out[-1] = make(team.leaderPose(), team.leaderType());
  for (std::size_t i = 0; i < team.followers().size(); ++i)
    out[static_cast<VehicleId>(i)] = make(team.followers()[i].pose, team.followers()[i].type);
  return out;
}

// Pairs and SAT depths of every two footprints.
std::map<std::pair<VehicleId, VehicleId>, double> pairDepths(const std::map<VehicleId, Footprint>& f) {
  std::map<std::pair<VehicleId, VehicleId>, double> out;
  for (auto i = f.begin(); i != f.end(); ++i)
    for (auto j = std::next(i); j != f.end(); ++j) out[{i->first, j->first}] = satDepth(i->second, j->second);
  return out;
}

// Tally of how Bullet's contacts compare with the exact footprints.
struct Agreement {
  int overlapsAgreed = 0;    // both say "overlap"
  int separationsAgreed = 0; // both say "apart"
  int ambiguous = 0;         // |exact depth| below the clarity threshold: not judged
  int depthExact = 0;        // overlaps whose reported depth is the exact one (to 1e-6 m)
  double maxDepthError = 0.0, maxRelativeDepthError = 0.0;
};

// Compares `contacts` with the exact depths; `height` bounds the 3D depth (same-height boxes
// at the same z overlap by their full height).
void compare(const std::vector<VehicleContact>& contacts, const std::map<std::pair<VehicleId, VehicleId>, double>& exact,
             double height, Agreement& tally, const std::string& where) {
  constexpr double kClear = 1e-4;  // m; closer calls than this are not judged
  std::map<std::pair<VehicleId, VehicleId>, double> reported;
  for (std::size_t k = 0; k < contacts.size(); ++k) {
    const VehicleContact& c = contacts[k];
    ASSERT_LT(c.a, c.b) << where;
    ASSERT_GT(c.depth, 0.0) << where;
    if (k > 0) {
      ASSERT_TRUE(std::make_pair(contacts[k - 1].a, contacts[k - 1].b) < std::make_pair(c.a, c.b)) << where;
    }
    reported[{c.a, c.b}] = c.depth;
  }
  for (const auto& [pair, depth] : exact) {
    const auto it = reported.find(pair);
    if (std::abs(depth) < kClear) {
      ++tally.ambiguous;
      continue;
    }
    if (depth > 0.0) {
      ASSERT_NE(it, reported.end()) << where << ": exact overlap " << depth << " m of (" << pair.first << ", "
                                    << pair.second << ") not reported";
      ++tally.overlapsAgreed;
      // Bullet's depth is the deepest point of a persistent manifold: points found in earlier
      // substeps stay (refreshed along their old normal), so it is exact only most of the time.
      const double want = std::min(depth, height), error = std::abs(it->second - want);
      if (error < 1e-6) ++tally.depthExact;
      tally.maxDepthError = std::max(tally.maxDepthError, error);
      tally.maxRelativeDepthError = std::max(tally.maxRelativeDepthError, error / want);
    } else {
      ASSERT_EQ(it, reported.end()) << where << ": (" << pair.first << ", " << pair.second << ") reported with depth "
                                    << it->second << " m but they are " << -depth << " m apart";
      ++tally.separationsAgreed;
    }
  }
}

// Records every line drawn.
class RecordingDrawer final : public btIDebugDraw {
 public:
  struct Line {
    btVector3 from, to, color;
  };
  void drawLine(const btVector3& from, const btVector3& to, const btVector3& color) override {
    lines.push_back({from, to, color});
  }
  void drawContactPoint(const btVector3&, const btVector3&, btScalar, int, const btVector3&) override {}
  void reportErrorWarning(const char*) override {}
  void draw3dText(const btVector3&, const char*) override {}
  void setDebugMode(int mode) override { mode_ = mode; }
  int getDebugMode() const override { return mode_; }

  std::vector<Line> lines;

 private:
  int mode_ = DBG_NoDebug;
};

bool sameColor(const btVector3& c, const std::array<double, 3>& want) {
  // The colour as the action hands it over: each component rounded to btScalar.
  return c.x() == static_cast<btScalar>(want[0]) && c.y() == static_cast<btScalar>(want[1]) &&
         c.z() == static_cast<btScalar>(want[2]);
}

// The fixture owns a Bullet world and fails a test whose teams report a defect event.
class FormationActionTest : public ::testing::Test {
 protected:
  void TearDown() override {
    for (auto& action : actions_) {
      expectNoDefects(action->team());
      world_.removeAction(action.get());
    }
    actions_.clear();
  }

  // Builds an action for `spec`, adds it to the world and keeps it until the test ends.
  FormationAction& addFormation(TeamSpec spec, ActionOptions options = {}) {
    actions_.push_back(std::make_unique<FormationAction>(world_, std::make_unique<Team>(std::move(spec)), options));
    world_.addAction(actions_.back().get());
    return *actions_.back();
  }

  // One stepSimulation call per fixed step, so each call runs exactly one substep.
  void step(int n = 1) {
    for (int k = 0; k < n; ++k) world_.stepSimulation(kDt, 1, kDt);
  }

  static void expectNoDefects(const Team& team) {
    for (const EventKind kind : {EventKind::kLimitViolation, EventKind::kSpeedRatioNonPositive, EventKind::kLeaderCommandInvalid})
      EXPECT_EQ(team.eventTotal(kind), 0) << "unexpected " << toString(kind) << " events";
    for (const Event& e : team.events())
      if (e.kind == EventKind::kLimitViolation || e.kind == EventKind::kSpeedRatioNonPositive ||
          e.kind == EventKind::kLeaderCommandInvalid)
        ADD_FAILURE() << toString(e.kind) << " at step " << e.step << ", follower " << e.follower << ", values "
                      << e.value[0] << ", " << e.value[1];
  }

  // Adds a static ground plane z = 0 (ownership kept by the fixture).
  btRigidBody* addGround() {
    shapes_.push_back(std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0.0));
    bodies_.push_back(std::make_unique<btRigidBody>(btRigidBody::btRigidBodyConstructionInfo(0.0, nullptr, shapes_.back().get())));
    world_.addRigidBody(bodies_.back().get());
    return bodies_.back().get();
  }

  // Adds a dynamic sphere (ownership kept by the fixture).
  btRigidBody* addSphere(const btVector3& at, double radius, double mass = 1.0) {
    shapes_.push_back(std::make_unique<btSphereShape>(radius));
    btVector3 inertia(0, 0, 0);
    shapes_.back()->calculateLocalInertia(mass, inertia);
    btRigidBody::btRigidBodyConstructionInfo info(mass, nullptr, shapes_.back().get(), inertia);
    info.m_startWorldTransform.setOrigin(at);
    bodies_.push_back(std::make_unique<btRigidBody>(info));
    world_.addRigidBody(bodies_.back().get());
    return bodies_.back().get();
  }

  formations::testing::BulletWorld bullet_;
  btDiscreteDynamicsWorld& world_ = bullet_.world;
  std::vector<std::unique_ptr<btCollisionShape>> shapes_;
  std::vector<std::unique_ptr<btRigidBody>> bodies_;  // removed in the destructor below
  std::vector<std::unique_ptr<FormationAction>> actions_;

 public:
  ~FormationActionTest() override {
    actions_.clear();
    for (auto& b : bodies_) world_.removeRigidBody(b.get());
  }
};

// Body pose and velocities against the team's state.
void expectBodyMatches(const btRigidBody& body, const geometry::Pose2& pose, const control::Controls& c, double z,
                       const std::string& where) {
  const btTransform& w = body.getWorldTransform();
  const btTransform& ip = body.getInterpolationWorldTransform();
  for (const btTransform* t : {&w, &ip}) {
    ASSERT_NEAR(t->getOrigin().x(), pose.x, bodyTol(pose.x, 1e-12)) << where;
    ASSERT_NEAR(t->getOrigin().y(), pose.y, bodyTol(pose.y, 1e-12)) << where;
    ASSERT_NEAR(t->getOrigin().z(), z, bodyTol(z, 1e-12)) << where;
    ASSERT_NEAR(geometry::wrapAngle(yawOf(*t) - pose.theta), 0.0, bodyTol(0.0, 1e-12)) << where;
    // No roll or pitch: the body's z axis stays vertical.
    ASSERT_NEAR(t->getBasis()[2][2], 1.0, bodyTol(1.0, 1e-15)) << where;
  }
  ASSERT_NEAR(body.getLinearVelocity().x(), c.u * std::cos(pose.theta), bodyTol(c.u * std::cos(pose.theta), 1e-12)) << where;
  ASSERT_NEAR(body.getLinearVelocity().y(), c.u * std::sin(pose.theta), bodyTol(c.u * std::sin(pose.theta), 1e-12)) << where;
  ASSERT_EQ(body.getLinearVelocity().z(), 0.0) << where;
  ASSERT_EQ(body.getAngularVelocity().x(), 0.0) << where;
  ASSERT_EQ(body.getAngularVelocity().y(), 0.0) << where;
  ASSERT_NEAR(body.getAngularVelocity().z(), c.u * c.K, bodyTol(c.u * c.K, 1e-12)) << where;
}

// ---------------------------------------------------------------------------------------------

TEST_F(FormationActionTest, BodiesAreKinematicBoxesPerVehicleType) {
  TeamSpec spec = makeSpec({{-8.0, 4.0}, {-8.0, -4.0}, {-14.0, 0.0}}, {{1.0, 2.0, 0.0}});
  spec.vehicleTypes.push_back(carType("van", 6.0, 2.5, 2.5));
  spec.followers[2].type = "van";
  ActionOptions options;
  options.bodyZ = 0.75;
  const int before = world_.getNumCollisionObjects();
  FormationAction& action = addFormation(std::move(spec), options);
  ASSERT_EQ(world_.getNumCollisionObjects(), before + 4);

  std::vector<btRigidBody*> bodies{action.leaderBody(), action.followerBody(0), action.followerBody(1), action.followerBody(2)};
  for (std::size_t k = 0; k < bodies.size(); ++k) {
    const btRigidBody* b = bodies[k];
    ASSERT_NE(b, nullptr);
    EXPECT_TRUE(b->isKinematicObject());
    EXPECT_EQ(b->getActivationState(), DISABLE_DEACTIVATION);
    EXPECT_EQ(b->getInvMass(), 0.0);
    EXPECT_EQ(b->getBroadphaseHandle()->m_collisionFilterGroup, kVehicleGroup);
    EXPECT_EQ(b->getBroadphaseHandle()->m_collisionFilterMask, kVehicleMask);
    EXPECT_EQ(action.vehicleOf(b), std::optional<VehicleId>(static_cast<VehicleId>(k) - 1));
    EXPECT_EQ(b->getUserIndex(), static_cast<int>(k) + 1);
  }
  // One shape per type: the cars share theirs, the van has its own with its own extents.
  EXPECT_EQ(bodies[0]->getCollisionShape(), bodies[1]->getCollisionShape());
  EXPECT_EQ(bodies[1]->getCollisionShape(), bodies[2]->getCollisionShape());
  EXPECT_NE(bodies[2]->getCollisionShape(), bodies[3]->getCollisionShape());
  const auto* car = static_cast<const btBoxShape*>(bodies[0]->getCollisionShape());
  const auto* van = static_cast<const btBoxShape*>(bodies[3]->getCollisionShape());
  EXPECT_NEAR((car->getHalfExtentsWithMargin() - btVector3(2.0, 1.0, 0.75)).length(), 0.0, 1e-15);
  EXPECT_NEAR((van->getHalfExtentsWithMargin() - btVector3(3.0, 1.25, 1.25)).length(), 0.0, 1e-15);
  EXPECT_EQ(action.vehicleOf(nullptr), std::nullopt);

  // Initial transforms are the team's initial poses.
  const Team& team = action.team();
  expectBodyMatches(*action.leaderBody(), team.leaderPose(), team.leaderControls(), 0.75, "leader at start");
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(action.followerBody(i)->getWorldTransform().getOrigin().x(), team.followers()[i].pose.x, bodyTol(team.followers()[i].pose.x, 1e-12));
    EXPECT_NEAR(action.followerBody(i)->getWorldTransform().getOrigin().y(), team.followers()[i].pose.y, bodyTol(team.followers()[i].pose.y, 1e-12));
  }
}

// Height of a dbvt subtree: 1 for a leaf.
int treeHeight(const btDbvtNode* node) {
  if (!node) return 0;
  if (node->isleaf()) return 1;
  return 1 + std::max(treeHeight(node->childs[0]), treeHeight(node->childs[1]));
}

TEST_F(FormationActionTest, ManyBodiesLeaveTheBroadphaseTreeShallow) {
  // 2 rows of 4096 cars, 8 m × 5 m apart. Bullet's dbvt inserts each leaf beside the nearest
  // and never rebalances: added row by row and across each row, the bodies chain into a tree
  // about a row deep (each add walking the chain, so that adding is quadratic).
  std::vector<Slot> slots;
  for (int r = 0; r < 2; ++r)
    for (int c = 0; c < 4096; ++c) slots.push_back({-8.0 * (r + 1), 5.0 * (c - 2047.5)});
  FormationAction& action = addFormation(makeSpec(slots, {{1.0, 2.0, 0.0}}));
  ASSERT_EQ(action.bodiesInWorld(), 8193U);
  const btDbvt& tree = bullet_.broadphase.m_sets[0];
  ASSERT_EQ(tree.m_leaves, 8193);
  // In the team's order: 2057 deep. Bullet's own incremental rebalancing brings that down only
  // over the steps that follow (to about 270 after 10).
  const int height = treeHeight(tree.m_root);
  RecordProperty("tree_height", height);
  EXPECT_LE(height, 256) << "bodies added in an order that chains the dbvt";
}

TEST(InsertionOrder, IsAPermutationThatStartsWithASpreadSkeleton) {
  for (const std::size_t n : {0UL, 1UL, 63UL, 64UL, 65UL, 1000UL, 8193UL}) {
    const std::vector<std::size_t> order = insertionOrder(n);
    std::vector<std::size_t> sorted = order;
    std::sort(sorted.begin(), sorted.end());
    std::vector<std::size_t> all(n);
    for (std::size_t i = 0; i < n; ++i) all[i] = i;
    EXPECT_EQ(sorted, all) << "n = " << n;
  }
  // 8193 indices: runs start at 0, 64, ..., 8192 (129 runs, 8 bits). Bit-reversed, the first
  // five are runs 0, 128, 64, 32 and 96 (binary 0, 10000000, 01000000, 00100000, 01100000).
  const std::vector<std::size_t> order = insertionOrder(8193);
  EXPECT_EQ(std::vector<std::size_t>(order.begin(), order.begin() + 5),
            (std::vector<std::size_t>{0, 128 * 64, 64 * 64, 32 * 64, 96 * 64}));
  // After the 129 run starts, the rest in index order.
  EXPECT_EQ(order[129], 1U);
  EXPECT_EQ(order[130], 2U);
  EXPECT_EQ(order.back(), 8191U);
}

TEST_F(FormationActionTest, BadOptionsAreRejectedAtConstruction) {
  ActionOptions options;
  options.bodyZ = std::nan("");
  const int before = world_.getNumCollisionObjects();
  try {
    FormationAction action(world_, std::make_unique<Team>(makeSpec({{-8.0, 0.0}}, {{1.0, 2.0, 0.0}})), options);
    FAIL() << "a NaN bodyZ was accepted";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.path(), "options.bodyZ");
  }
  EXPECT_EQ(world_.getNumCollisionObjects(), before);
}

TEST_F(FormationActionTest, BodiesMoveAsTheCoreSays) {
  ActionOptions options;
  options.bodyZ = 0.75;
  FormationAction& action = addFormation(
      makeSpec({{-6.0, 4.0}, {-6.0, -4.0}, {-12.0, 0.0}},
               {{2.0, 2.0, 0.0}, {4.0, 2.0, 0.08}, {4.0, 1.8, -0.08}, {3.0, 2.2, 0.03}}, {5.0, -3.0, 0.4}),
      options);
  const Team& team = action.team();
  // The bodies' own transforms, read from Bullet, move as simple cars within the car's limits
  // (yaw unwrapped step by step).
  const std::vector<btRigidBody*> bodies{action.leaderBody(), action.followerBody(0), action.followerBody(1),
                                         action.followerBody(2)};
  const testing::MotionLimits car{1.0, 3.0, 0.2};
  testing::MotionChecker motion(std::vector<testing::MotionLimits>(4, car), kDt);
  std::vector<testing::MotionPose> poses(4);
  auto read = [&] {
    for (std::size_t k = 0; k < bodies.size(); ++k) {
      const btTransform& w = bodies[k]->getWorldTransform();
      poses[k] = {w.getOrigin().x(), w.getOrigin().y(), poses[k].theta + geometry::wrapAngle(yawOf(w) - poses[k].theta)};
    }
    return poses;
  };
  motion.observe(0, read());
  for (int n = 1; n <= 900; ++n) {
    step();
    ASSERT_EQ(team.stepCount(), n);
    const std::string where = "step " + std::to_string(n);
    expectBodyMatches(*action.leaderBody(), team.leaderPose(), team.leaderControls(), 0.75, where + " leader");
    for (std::size_t i = 0; i < team.followers().size(); ++i)
      expectBodyMatches(*action.followerBody(i), team.followers()[i].pose, team.followers()[i].controls, 0.75,
                        where + " follower " + std::to_string(i));
    motion.observe(n, read());
  }
  EXPECT_TRUE(motion.ok()) << motion.report();
  EXPECT_EQ(motion.resolved(), 900 * 4);
  // The followers did drive (and turn): not a trivially static check.
  EXPECT_GT(std::abs(team.followers()[0].controls.K), 0.0);
  EXPECT_GT(team.leaderDistance(), 900 * kDt * 1.7);
}

TEST_F(FormationActionTest, SubstepsStepTheTeamOncePerFixedStep) {
  constexpr double kFixed = 1.0 / 64.0;  // exact in binary, so 4·kFixed is exactly four substeps
  FormationAction& action = addFormation(makeSpec({{-6.0, 3.0}, {-6.0, -3.0}}, {{2.0, 2.0, 0.0}, {10.0, 2.0, 0.06}}));
  const Team& team = action.team();
  for (int call = 1; call <= 120; ++call) {
    ASSERT_EQ(world_.stepSimulation(4 * kFixed, 4, kFixed), 4);
    ASSERT_EQ(team.stepCount(), 4 * call);
    ASSERT_NEAR(team.time(), 4 * call * kFixed, 1e-12);
    expectBodyMatches(*action.leaderBody(), team.leaderPose(), team.leaderControls(), 0.0, "call " + std::to_string(call));
    for (std::size_t i = 0; i < 2; ++i)
      expectBodyMatches(*action.followerBody(i), team.followers()[i].pose, team.followers()[i].controls, 0.0,
                        "call " + std::to_string(call));
  }
}

TEST_F(FormationActionTest, LeaderBodyDrivesTheClosedFormArc) {
  // u = 2 m/s on K = 0.05 1/m from the origin: θ = K·u·t, x = sin θ / K, y = (1 − cos θ) / K.
  constexpr double kU = 2.0, kK = 0.05;
  FormationAction& action = addFormation(makeSpec({{-6.0, 3.0}, {-6.0, -3.0}}, {{100.0, kU, kK}}));
  step(1200);
  ASSERT_EQ(action.team().clampedSteps(), 0) << "the script must be admissible for this check";
  const double t = 1200 * kDt, th = kK * kU * t;
  const btTransform& w = action.leaderBody()->getWorldTransform();
  EXPECT_NEAR(w.getOrigin().x(), std::sin(th) / kK, bodyTol(std::sin(th) / kK, 1e-9));
  EXPECT_NEAR(w.getOrigin().y(), (1.0 - std::cos(th)) / kK, bodyTol((1.0 - std::cos(th)) / kK, 1e-9));
  EXPECT_NEAR(geometry::wrapAngle(yawOf(w) - th), 0.0, bodyTol(0.0, 1e-12));
  // A follower at q on the left of the leader drives the concentric circle of radius 1/K − q.
  const btVector3 centre(0.0, 1.0 / kK, 0.0);
  const btVector3 f0 = action.followerBody(0)->getWorldTransform().getOrigin();
  const btVector3 f1 = action.followerBody(1)->getWorldTransform().getOrigin();
  EXPECT_NEAR((f0 - centre).length(), 1.0 / kK - 3.0, 1e-9);
  EXPECT_NEAR((f1 - centre).length(), 1.0 / kK + 3.0, 1e-9);
  EXPECT_NEAR(action.followerBody(0)->getLinearVelocity().length(), kU * (1.0 - 3.0 * kK), bodyTol(kU * (1.0 - 3.0 * kK), 1e-12));
  EXPECT_NEAR(action.followerBody(1)->getAngularVelocity().z(), kU * kK, bodyTol(kU * kK, 1e-12));  // same yaw rate
}

// --- contacts

TEST_F(FormationActionTest, OverlappingSlotsReportExactlyThatPair) {
  // Followers 0 and 1 share p and sit 1.5 m apart across, 0.5 m less than their width.
  FormationAction& action =
      addFormation(makeSpec({{-10.0, 0.0}, {-10.0, 1.5}, {-10.0, -8.0}}, {{3.0, 2.0, 0.0}, {6.0, 2.0, 0.04}, {6.0, 2.0, -0.04}}));
  for (int n = 1; n <= 900; ++n) {
    step();
    ASSERT_EQ(action.contacts().size(), 1u) << "step " << n;
    const VehicleContact& c = action.contacts().front();
    EXPECT_EQ(c.a, 0);
    EXPECT_EQ(c.b, 1);
    // Same heading (same p), so the boxes overlap by exactly 0.5 m across.
    EXPECT_NEAR(c.depth, 0.5, bodyTol(0.5 * 20.0, 1e-9)) << "step " << n;
  }
  EXPECT_EQ(action.contactSteps(), 900);
  EXPECT_EQ(action.contactPairsTotal(), 900);
}

TEST_F(FormationActionTest, LeaderContactsUseIdMinusOne) {
  // A follower 3 m behind a 4 m long leader overlaps it by 1 m along the heading.
  FormationAction& action = addFormation(makeSpec({{-3.0, 0.0}, {-12.0, 0.0}}, {{10.0, 2.0, 0.0}}));
  step(10);
  ASSERT_EQ(action.contacts().size(), 1u);
  EXPECT_EQ(action.contacts().front().a, -1);
  EXPECT_EQ(action.contacts().front().b, 0);
  EXPECT_NEAR(action.contacts().front().depth, 1.0, 1e-9);
  EXPECT_EQ(action.contactSteps(), 10);
}

TEST_F(FormationActionTest, WideSpacingHasNoContactsWhileTurning) {
  std::vector<ScriptSegment> script{{2.0, 2.0, 0.0}};
  for (int k = 0; k < 10; ++k) script.push_back({3.0, 2.0, k % 2 ? -0.06 : 0.06});
  FormationAction& action = addFormation(makeSpec({{-8.0, 5.0}, {-8.0, -5.0}, {-16.0, 0.0}, {-24.0, 5.0}}, script));
  double closest = std::numeric_limits<double>::infinity();  // smallest exact gap seen, m
  for (int n = 0; n < 3600; ++n) {
    step();
    for (const auto& [pair, depth] : pairDepths(footprints(action.team(), true))) closest = std::min(closest, -depth);
  }
  EXPECT_GT(closest, 1.0);
  EXPECT_EQ(action.contactSteps(), 0);
  EXPECT_EQ(action.contactPairsTotal(), 0);
  EXPECT_TRUE(action.contacts().empty());
  action.detectContactsNow();
  EXPECT_TRUE(action.contacts().empty());
  RecordProperty("closest_gap_m", format(closest));
}

TEST_F(FormationActionTest, ContactsAgreeWithExactRectangleOverlap) {
  struct Config {
    const char* name;
    std::vector<Slot> slots;
    std::vector<ScriptSegment> script;
    bool overlaps = true;
  };
  std::vector<ScriptSegment> sharp{{1.0, 2.0, 0.0}, {3.0, 2.0, 0.18}, {1.0, 2.0, 0.0},  {3.0, 2.0, -0.18},
                                   {2.0, 2.0, 0.1}, {2.0, 2.0, -0.05}, {2.0, 2.0, 0.15}};
  std::vector<ScriptSegment> mild{{1.0, 2.0, 0.0}, {3.0, 2.0, 0.12}, {2.0, 2.0, 0.0}, {3.0, 2.0, -0.12}, {3.0, 2.0, 0.06}};
  const std::vector<Config> configs{
      // A column 4.1 m apart (0.1 m gap on a straight): its inner corners would overlap in the
      // sharp turns asked for, but the team's clearance bound holds the leader's curvature to
      // where they stay apart (Team::clearance()); Bullet must agree that they never touch.
      {"column", {{-4.1, 0.0}, {-8.2, 0.0}, {-12.3, 0.0}}, sharp, false},
      // Staggered, at different headings when the path bends.
      {"staggered", {{-4.5, 1.9}, {-5.5, -1.9}, {-8.0, 0.2}, {-9.0, 2.1}}, mild},
      // Crowded: overlaps the leader and each other on a straight, more or less in turns.
      {"crowded", {{-3.0, 0.0}, {-6.5, 1.2}, {-6.5, -1.2}, {-9.5, 0.0}}, mild},
  };
  for (const Config& config : configs) {
    SCOPED_TRACE(config.name);
    // One configuration at a time in the world, so the earlier ones do not keep driving.
    auto owned = std::make_unique<FormationAction>(world_, std::make_unique<Team>(makeSpec(config.slots, config.script)));
    FormationAction& action = *owned;
    world_.addAction(owned.get());
    Agreement lagged, now;
    auto previous = pairDepths(footprints(action.team(), true));
    for (int n = 1; n <= 900; ++n) {
      step();
      const std::string where = std::string(config.name) + " step " + std::to_string(n);
      // Within stepSimulation collision detection ran on the poses written one substep before.
      compare(action.contacts(), previous, 1.5, lagged, where + " (lagged)");
      previous = pairDepths(footprints(action.team(), true));
      action.detectContactsNow();
      compare(action.contacts(), previous, 1.5, now, where + " (now)");
      if (HasFatalFailure()) return;
    }
    if (config.overlaps) {
      EXPECT_GT(now.overlapsAgreed, 0);
    } else {
      EXPECT_EQ(now.overlapsAgreed, 0);
      EXPECT_LT(action.team().clearance().K, 0.18);
    }
    EXPECT_GT(now.separationsAgreed, 0);
    for (const Agreement* t : {&now, &lagged}) {
      EXPECT_GE(t->depthExact, 0.9 * t->overlapsAgreed);
      EXPECT_LT(t->maxRelativeDepthError, 0.5);
    }
    RecordProperty(std::string(config.name) + "_overlaps", now.overlapsAgreed);
    RecordProperty(std::string(config.name) + "_separations", now.separationsAgreed);
    RecordProperty(std::string(config.name) + "_ambiguous", now.ambiguous);
    RecordProperty(std::string(config.name) + "_depth_exact", now.depthExact);
    RecordProperty(std::string(config.name) + "_max_depth_error", format(now.maxDepthError));
    std::printf("[ %s ] pairs agree: %d overlaps, %d separations, %d too close to judge; depth exact in %d, "
                "max error %.3g m (%.0f%%); lagged check: %d/%d, depth exact in %d\n",
                config.name, now.overlapsAgreed, now.separationsAgreed, now.ambiguous, now.depthExact, now.maxDepthError,
                100.0 * now.maxRelativeDepthError, lagged.overlapsAgreed, lagged.separationsAgreed, lagged.depthExact);
    EXPECT_EQ(action.contactSteps() > 0, config.overlaps);
    expectNoDefects(action.team());
    world_.removeAction(owned.get());
  }
}

TEST_F(FormationActionTest, SteadyStateStepsAllocateNothing) {
  // Crowded, so that contacts are collected and sorted every substep.
  FormationAction& action = addFormation(
      makeSpec({{-3.0, 0.0}, {-6.5, 1.2}, {-6.5, -1.2}, {-9.5, 0.0}}, {{5.0, 2.0, 0.1}, {5.0, 2.0, -0.1}, {1000.0, 2.0, 0.05}}));
  gAllocations = 0;
  gCountAllocations = true;
  step(4000);  // past the leader history's steady size (50 m margin + 9.5 m at 2 m/s: ~1800 steps)
  gCountAllocations = false;
  EXPECT_GT(gAllocations.load(), 0) << "the counter must see the history growing while it warms up";
  gAllocations = 0;
  gCountAllocations = true;
  step(1200);
  gCountAllocations = false;
  EXPECT_EQ(gAllocations.load(), 0);
  EXPECT_GT(action.contactSteps(), 0);
}

// --- coexistence with ordinary dynamic bodies

TEST_F(FormationActionTest, DynamicBodiesStillFallAndRestWhileTheFormationRuns) {
  constexpr double kG = 9.81, kRadius = 0.5, kZ0 = 5.0;
  world_.setGravity(btVector3(0, 0, -kG));
  addGround();
  btRigidBody* sphere = addSphere(btVector3(-30.0, -40.0, kZ0), kRadius);
  ActionOptions options;
  options.bodyZ = 0.75;
  FormationAction& action =
      addFormation(makeSpec({{-6.0, 4.0}, {-6.0, -4.0}, {-12.0, 0.0}}, {{2.0, 2.0, 0.0}, {10.0, 2.0, 0.03}}), options);
  const Team& team = action.team();
  // The slots on the leader's path rebuilt here from its applied controls (reference_geometry.h),
  // which must pass through the leader's body.
  testing::RefPath path({team.leaderPose().x, team.leaderPose().y, team.leaderPose().theta}, team.leaderDistance());
  double d = team.leaderDistance();
  double maxError = 0.0, maxHeadingError = 0.0;
  for (int n = 1; n <= 900; ++n) {  // 15 s: the followers are well into the turn
    step();
    path.append(team.leaderControls().K, team.leaderControls().u * kDt);
    d += team.leaderControls().u * kDt;
    const btVector3 lo = action.leaderBody()->getWorldTransform().getOrigin();
    ASSERT_NEAR(path.poseAt(d).x, lo.x(), bodyTol(path.poseAt(d).x, 1e-9));
    ASSERT_NEAR(path.poseAt(d).y, lo.y(), bodyTol(path.poseAt(d).y, 1e-9));
    const double z = sphere->getWorldTransform().getOrigin().z();
    if (n <= 30) {
      // Free fall, integrated by Bullet's semi-implicit Euler: z_n = z0 − g·dt²·n(n+1)/2.
      ASSERT_NEAR(z, kZ0 - kG * kDt * kDt * n * (n + 1) / 2.0, bodyTol(kZ0, 1e-9)) << "step " << n;
    }
    for (std::size_t i = 0; i < team.followers().size(); ++i) {
      const FollowerState& f = team.followers()[i];
      const Slot slot = team.formations()[0].slots[i];  // slot i: the followers start in their slots
      double x = 0, y = 0;
      path.pointAt(d + slot.p, slot.q, x, y);
      const btVector3 o = action.followerBody(i)->getWorldTransform().getOrigin();
      maxError = std::max(maxError, std::hypot(o.x() - x, o.y() - y));
      maxHeadingError = std::max(maxHeadingError,
                                 std::abs(geometry::wrapAngle(yawOf(action.followerBody(i)->getWorldTransform()) - path.poseAt(d + slot.p).th)));
      ASSERT_NEAR(o.x(), f.pose.x, bodyTol(f.pose.x, 1e-12));
      ASSERT_NEAR(o.y(), f.pose.y, bodyTol(f.pose.y, 1e-12));
    }
  }
  const btVector3 rest = sphere->getWorldTransform().getOrigin();
  EXPECT_NEAR(rest.z(), kRadius, 1e-2);
  EXPECT_NEAR(rest.x(), -30.0, 1e-9);
  EXPECT_NEAR(rest.y(), -40.0, 1e-9);
  EXPECT_LT(sphere->getLinearVelocity().length(), 1e-2);
  EXPECT_LT(maxError, bodyTol(10.0, 1e-9));  // positions of tens of metres
  EXPECT_LT(maxHeadingError, bodyTol(1.0, 1e-9));
  EXPECT_EQ(action.contactSteps(), 0);
  std::printf("[ rest ] sphere z %.6f m (radius %.3f); formation error %.3g m, %.3g rad\n", rest.z(), kRadius, maxError,
              maxHeadingError);
  RecordProperty("sphere_rest_z", format(rest.z()));
  RecordProperty("formation_error_m", format(maxError));
}

TEST_F(FormationActionTest, VehiclesPushDynamicBodiesAndAreNotPushedBack) {
  world_.setGravity(btVector3(0, 0, -9.81));
  addGround();
  // A ball resting on the ground right in the leader's way, 20 m ahead.
  btRigidBody* ball = addSphere(btVector3(20.0, 0.0, 0.5), 0.5);
  ActionOptions options;
  options.bodyZ = 0.75;
  TeamSpec spec = makeSpec({{-6.0, 3.0}, {-6.0, -3.0}}, {{30.0, 2.0, 0.0}});
  Team reference(spec);  // the same team without Bullet
  FormationAction& action = addFormation(spec, options);
  for (int n = 0; n < 900; ++n) {
    step();
    reference.step(kDt);
  }
  // The ball was hit: the leader passed x = 20 at t ≈ 8.5 s and now is at x = 30.
  const btVector3 b = ball->getWorldTransform().getOrigin();
  EXPECT_GT((btVector3(b.x(), b.y(), 0.0) - btVector3(20.0, 0.0, 0.0)).length(), 1.0);
  // ... and the vehicles are exactly where the same team goes without Bullet.
  EXPECT_EQ(action.team().leaderPose().x, reference.leaderPose().x);
  EXPECT_EQ(action.team().leaderPose().y, reference.leaderPose().y);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(action.team().followers()[i].pose.x, reference.followers()[i].pose.x);
    EXPECT_EQ(action.team().followers()[i].pose.y, reference.followers()[i].pose.y);
  }
}

// --- virtual leader

TEST_F(FormationActionTest, VirtualLeaderHasNoBodyAndFollowersStillMove) {
  ActionOptions options;
  options.virtualLeader = true;
  const int before = world_.getNumCollisionObjects();
  // Follower 0 sits where the leader is (p = 0, q = 0): with a body the leader would overlap it.
  FormationAction& action = addFormation(
      makeSpec({{0.0, 0.0}, {-6.0, 3.0}, {-6.0, -3.0}}, {{2.0, 2.0, 0.0}, {8.0, 2.0, 0.05}}), options);
  EXPECT_EQ(action.leaderBody(), nullptr);
  ASSERT_EQ(world_.getNumCollisionObjects(), before + 3);
  const Team& team = action.team();
  std::vector<btVector3> start;
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(action.vehicleOf(action.followerBody(i)), std::optional<VehicleId>(static_cast<VehicleId>(i)));
    start.push_back(action.followerBody(i)->getWorldTransform().getOrigin());
  }
  for (int n = 1; n <= 600; ++n) {
    step();
    for (std::size_t i = 0; i < 3; ++i)
      expectBodyMatches(*action.followerBody(i), team.followers()[i].pose, team.followers()[i].controls, 0.0,
                        "step " + std::to_string(n));
  }
  // Follower 0 is the reference agent itself: it drove the leader's path.
  const btVector3 f0 = action.followerBody(0)->getWorldTransform().getOrigin();
  EXPECT_NEAR(f0.x(), team.leaderPose().x, bodyTol(team.leaderPose().x, 1e-9));
  EXPECT_NEAR(f0.y(), team.leaderPose().y, bodyTol(team.leaderPose().y, 1e-9));
  for (std::size_t i = 0; i < 3; ++i)
    EXPECT_GT((action.followerBody(i)->getWorldTransform().getOrigin() - start[i]).length(), 15.0);
  EXPECT_EQ(action.contactSteps(), 0);
}

// --- removal

TEST_F(FormationActionTest, DestroyingRemovesExactlyItsBodies) {
  world_.setGravity(btVector3(0, 0, -9.81));
  btRigidBody* ground = addGround();
  btRigidBody* ball = addSphere(btVector3(-50.0, -50.0, 3.0), 0.5);
  ASSERT_EQ(world_.getNumCollisionObjects(), 2);
  auto objects = [&] {
    std::set<const btCollisionObject*> out;
    for (int k = 0; k < world_.getNumCollisionObjects(); ++k) out.insert(world_.getCollisionObjectArray()[k]);
    return out;
  };

  auto a = std::make_unique<FormationAction>(
      world_, std::make_unique<Team>(makeSpec({{-6.0, 3.0}, {-6.0, -3.0}, {-12.0, 0.0}}, {{5.0, 2.0, 0.05}})));
  world_.addAction(a.get());
  ASSERT_EQ(world_.getNumCollisionObjects(), 6);
  auto b = std::make_unique<FormationAction>(
      world_, std::make_unique<Team>(makeSpec({{-6.0, 0.0}}, {{5.0, 2.0, -0.05}}, {0.0, 40.0, 0.0})));
  world_.addAction(b.get());
  ASSERT_EQ(world_.getNumCollisionObjects(), 8);
  // The user indices coincide across actions; vehicleOf still tells them apart.
  EXPECT_EQ(a->vehicleOf(b->leaderBody()), std::nullopt);
  EXPECT_EQ(b->vehicleOf(a->leaderBody()), std::nullopt);
  EXPECT_EQ(a->vehicleOf(ball), std::nullopt);
  step(60);

  const std::set<const btCollisionObject*> bBodies{b->leaderBody(), b->followerBody(0)};
  expectNoDefects(a->team());
  a.reset();  // also removes it from the world's actions
  std::set<const btCollisionObject*> expected{ground, ball};
  expected.insert(bBodies.begin(), bBodies.end());
  EXPECT_EQ(objects(), expected);
  const std::int64_t bSteps = b->team().stepCount();
  step(60);  // the world runs on without the destroyed action
  EXPECT_EQ(b->team().stepCount(), bSteps + 60);

  expectNoDefects(b->team());
  world_.removeAction(b.get());
  b.reset();
  EXPECT_EQ(objects(), (std::set<const btCollisionObject*>{ground, ball}));
  step(60);
  EXPECT_EQ(world_.getNumCollisionObjects(), 2);
}

// --- misuse (see FormationAction's documentation)

TEST_F(FormationActionTest, AFollowerBodyRemovedByTheUserIsReportedOnceAndTheTeamStepsOn) {
  std::vector<std::pair<Misuse, VehicleId>> reports;
  ActionOptions options;
  options.onMisuse = [&](Misuse kind, VehicleId id) { reports.emplace_back(kind, id); };
  // Followers 0 and 1 overlap by 0.5 m across (as in OverlappingSlotsReportExactlyThatPair).
  FormationAction& action = addFormation(makeSpec({{-10.0, 0.0}, {-10.0, 1.5}, {-10.0, -8.0}}, {{20.0, 2.0, 0.02}}), options);
  step(5);
  ASSERT_EQ(action.contacts().size(), 1u);
  const int objects = world_.getNumCollisionObjects();
  btRigidBody* body = action.followerBody(1);
  world_.removeRigidBody(body);
  ASSERT_EQ(world_.getNumCollisionObjects(), objects - 1);
  EXPECT_TRUE(reports.empty()) << "reported before the next step";

  step(30);
  ASSERT_EQ(reports.size(), 1u);
  EXPECT_EQ(reports[0].first, Misuse::kBodyRemoved);
  EXPECT_EQ(reports[0].second, 1);
  EXPECT_EQ(action.misuseCount(Misuse::kBodyRemoved), 1);
  EXPECT_EQ(action.bodiesInWorld(), 3u);  // leader, f0, f2
  EXPECT_TRUE(action.contacts().empty()) << "a body outside the world has no contacts";
  EXPECT_EQ(action.team().stepCount(), 35);
  // The body is still the action's and still follows its vehicle.
  EXPECT_EQ(action.vehicleOf(body), std::optional<VehicleId>(1));
  const FollowerState& f1 = action.team().followers()[1];
  EXPECT_NEAR(body->getWorldTransform().getOrigin().x(), f1.pose.x, bodyTol(f1.pose.x, 1e-12));
  EXPECT_NEAR(body->getWorldTransform().getOrigin().y(), f1.pose.y, bodyTol(f1.pose.y, 1e-12));

  // Added back with the action's filter: its contact is found again, and nothing is reported.
  world_.addRigidBody(body, kVehicleGroup, kVehicleMask);
  step(5);
  EXPECT_EQ(reports.size(), 1u);
  EXPECT_EQ(action.bodiesInWorld(), 4u);
  ASSERT_EQ(action.contacts().size(), 1u);
  EXPECT_EQ(action.contacts().front().a, 0);
  EXPECT_EQ(action.contacts().front().b, 1);

  // Removed again: reported again. The fixture then destroys the action with the body outside.
  world_.removeRigidBody(body);
  step();
  ASSERT_EQ(reports.size(), 2u);
  EXPECT_EQ(reports[1], std::make_pair(Misuse::kBodyRemoved, VehicleId{1}));
}

TEST_F(FormationActionTest, RemovedLeaderBodyIsCountedAndNothingPrintedWithoutAHandler) {
  FormationAction& action = addFormation(makeSpec({{-8.0, 0.0}}, {{5.0, 2.0, 0.0}}));
  step();
  world_.removeRigidBody(action.leaderBody());
  ::testing::internal::CaptureStderr();
  step(3);
  const std::string err = ::testing::internal::GetCapturedStderr();
  EXPECT_EQ(err, "");  // the library prints nothing; misuseCount and onMisuse report it
  EXPECT_EQ(action.misuseCount(Misuse::kBodyRemoved), 1);
  EXPECT_EQ(action.misuseCount(Misuse::kWorldGone), 0);
  EXPECT_EQ(action.misuseCount(Misuse::kWrongWorld), 0);
  EXPECT_EQ(action.bodiesInWorld(), 1u);
}

TEST_F(FormationActionTest, DestroyingAfterTheUserRemovedBodiesRemovesTheRestOnly) {
  btRigidBody* ground = addGround();
  auto action = std::make_unique<FormationAction>(
      world_, std::make_unique<Team>(makeSpec({{-6.0, 3.0}, {-6.0, -3.0}}, {{5.0, 2.0, 0.05}})));
  world_.addAction(action.get());
  step(10);
  world_.removeRigidBody(action->followerBody(0));
  world_.removeRigidBody(action->leaderBody());
  ASSERT_EQ(world_.getNumCollisionObjects(), 2);
  action.reset();  // the team goes while its other body is still in the world
  ASSERT_EQ(world_.getNumCollisionObjects(), 1);
  EXPECT_EQ(world_.getCollisionObjectArray()[0], ground);
  step(10);  // the action is gone from the world's actions too (ASan would see a stale one)
}

// A Bullet world that a misuse test destroys early (world.reset()), before the action in it;
// the parts it needs outlive it (members are destroyed in reverse order).
struct DisposableWorld {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  std::unique_ptr<btDiscreteDynamicsWorld> world =
      std::make_unique<btDiscreteDynamicsWorld>(&dispatcher, &broadphase, &solver, &config);
};

#ifndef NDEBUG
TEST(FormationActionDeathTest, SteppingAfterTheWorldIsGoneIsCaught) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(
      {
        DisposableWorld w;
        auto& world = w.world;
        btDiscreteDynamicsWorld* dangling = world.get();
        auto action = std::make_unique<FormationAction>(
            *world, std::make_unique<Team>(makeSpec({{-6.0, 0.0}}, {{5.0, 2.0, 0.0}})));
        world->addAction(action.get());
        world->stepSimulation(kDt, 1, kDt);
        world.reset();
        action->updateAction(dangling, kDt);
      },
      "stepped after its btDiscreteDynamicsWorld was destroyed");
  EXPECT_DEATH(
      {
        DisposableWorld w;
        auto& world = w.world;
        auto action = std::make_unique<FormationAction>(
            *world, std::make_unique<Team>(makeSpec({{-6.0, 0.0}}, {{5.0, 2.0, 0.0}})));
        world.reset();
        action->detectContactsNow();
      },
      "detectContactsNow called after its btDiscreteDynamicsWorld was destroyed");
}

TEST(FormationActionDeathTest, SteppingInAnotherWorldIsCaught) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(
      {
        btDefaultCollisionConfiguration config;
        btCollisionDispatcher dispatcher(&config);
        btDbvtBroadphase broadphase;
        btDbvtBroadphase broadphase2;
        btSequentialImpulseConstraintSolver solver;
        btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
        btDiscreteDynamicsWorld other(&dispatcher, &broadphase2, &solver, &config);
        FormationAction action(world, std::make_unique<Team>(makeSpec({{-6.0, 0.0}}, {{5.0, 2.0, 0.0}})));
        other.addAction(&action);
        other.stepSimulation(kDt, 1, kDt);
      },
      "called with another world");
}
#endif
// Without asserts the same misuses are reported: test_formation_action_release.cpp (built with
// NDEBUG in every configuration).

TEST(FormationActionMisuse, MisuseKindsHaveNames) {
  EXPECT_STREQ(toString(Misuse::kBodyRemoved), "body_removed");
  EXPECT_STREQ(toString(Misuse::kWrongWorld), "wrong_world");
  EXPECT_STREQ(toString(Misuse::kWorldGone), "world_gone");
}

#ifndef NDEBUG
TEST(FormationActionDeathTest, DestroyingTheWorldFirstIsCaught) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(
      {
        DisposableWorld w;
        auto& world = w.world;
        auto action = std::make_unique<FormationAction>(
            *world, std::make_unique<Team>(makeSpec({{-6.0, 0.0}}, {{5.0, 2.0, 0.0}})));
        world.reset();
        action.reset();
      },
      "before its btDiscreteDynamicsWorld");
}
#endif

// --- debug drawing

// The closed-form path of a leader from the origin along +x that drives straight for `s1` m and
// then on curvature K: the pose at arc length s (straight before 0, as the team assumes).
geometry::Pose2 scriptedPose(double s, double s1, double K) {
  if (s <= s1) return {s, 0.0, 0.0};
  const double th = K * (s - s1);
  return {s1 + std::sin(th) / K, (1.0 - std::cos(th)) / K, th};
}

// Distance of `p` to the curve at offset q (left) of that path.
double distanceToOffsetCurve(const Eigen::Vector2d& p, double s1, double K, double q) {
  const double straight = p.x() <= s1 ? std::abs(p.y() - q) : std::hypot(p.x() - s1, p.y() - q);
  const Eigen::Vector2d centre(s1, 1.0 / K);
  const double arc = std::abs((p - centre).norm() - (1.0 / K - q));
  return std::min(straight, arc);
}

TEST_F(FormationActionTest, DebugDrawShowsPathSlotsAndBoundedTrails) {
  constexpr double kU = 2.0, kK = 0.1, kStraight = 3.0;  // s, then the turn
  const double s1 = kU * kStraight;
  const std::vector<Slot> slots{{-6.0, 3.0}, {-6.0, -3.0}, {-12.0, 0.0}};
  ActionOptions options;
  options.bodyZ = 0.75;
  FormationAction& action = addFormation(makeSpec(slots, {{kStraight, kU, 0.0}, {100.0, kU, kK}}), options);
  step(600);  // 10 s: 6 m straight, then 14 m (1.4 rad) of the turn
  ASSERT_EQ(action.team().clampedSteps(), 0);

  RecordingDrawer drawer;
  action.debugDraw(&drawer);
  ASSERT_GT(drawer.lines.size(), 0u);
  int pathLines = 0, slotLines = 0, trailLines = 0;
  double pathError = 0.0, trailError = 0.0;
  std::vector<Eigen::Vector2d> crossCentres;
  for (const RecordingDrawer::Line& l : drawer.lines) {
    ASSERT_EQ(l.from.z(), 0.75);
    ASSERT_EQ(l.to.z(), 0.75);
    const Eigen::Vector2d a(l.from.x(), l.from.y()), b(l.to.x(), l.to.y());
    if (sameColor(l.color, kPathColor)) {
      ++pathLines;
      pathError = std::max({pathError, distanceToOffsetCurve(a, s1, kK, 0.0), distanceToOffsetCurve(b, s1, kK, 0.0)});
    } else if (sameColor(l.color, kSlotColor)) {
      ++slotLines;
      EXPECT_NEAR((a - b).norm(), 2.0 * kSlotCrossHalfSize, bodyTol(std::max(a.norm(), b.norm()), 1e-12));
      if (slotLines % 2 == 1) crossCentres.push_back(0.5 * (a + b));
    } else if (sameColor(l.color, kTrailColor)) {
      ++trailLines;
      for (const Eigen::Vector2d& p : {a, b}) {
        double d = std::numeric_limits<double>::infinity();
        for (const Slot& s : slots) d = std::min(d, distanceToOffsetCurve(p, s1, kK, s.q));
        trailError = std::max(trailError, d);
      }
    } else {
      ADD_FAILURE() << "line of an unknown colour";
    }
  }
  EXPECT_GT(pathLines, 100);
  EXPECT_LT(pathError, bodyTol(1.0 / kK, 1e-9));  // every path line lies on the leader's closed-form path
  EXPECT_EQ(slotLines, 2 * static_cast<int>(slots.size()));
  EXPECT_GT(trailLines, 10);
  EXPECT_LT(trailError, bodyTol(1.0 / kK, 1e-9));  // trails lie on the followers' closed-form offset curves

  // Crosses sit at the closed-form slot positions γ(d + p) + q·n(d + p).
  ASSERT_EQ(crossCentres.size(), slots.size());
  const double d = action.team().leaderDistance();
  EXPECT_NEAR(d, kU * 600 * kDt, 1e-9);
  for (std::size_t i = 0; i < slots.size(); ++i) {
    const geometry::Pose2 g = scriptedPose(d + slots[i].p, s1, kK);
    const Eigen::Vector2d want = g.position() + slots[i].q * g.normal();
    EXPECT_NEAR((crossCentres[i] - want).norm(), 0.0, bodyTol(want.norm(), 1e-9)) << "slot " << i;
  }

  // The path drawing ends at the leader.
  const geometry::Pose2 leader = scriptedPose(d, s1, kK);
  double nearest = std::numeric_limits<double>::infinity();
  for (const RecordingDrawer::Line& l : drawer.lines)
    if (sameColor(l.color, kPathColor)) nearest = std::min(nearest, std::hypot(l.to.x() - leader.x, l.to.y() - leader.y));
  EXPECT_LT(nearest, bodyTol(leader.position().norm(), 1e-9));

  // Through the world (as a viewer would call it) the action draws too.
  RecordingDrawer viaWorld;
  viaWorld.setDebugMode(btIDebugDraw::DBG_DrawWireframe);
  world_.setDebugDrawer(&viaWorld);
  world_.debugDrawWorld();
  world_.setDebugDrawer(nullptr);
  EXPECT_GE(std::count_if(viaWorld.lines.begin(), viaWorld.lines.end(),
                          [](const RecordingDrawer::Line& l) { return sameColor(l.color, kPathColor); }),
            pathLines);
}

TEST_F(FormationActionTest, DebugDrawTrailsStayBounded) {
  FormationAction& action = addFormation(makeSpec({{-6.0, 3.0}, {-6.0, -3.0}}, {{1000.0, 2.0, 0.05}}));
  std::size_t trailLines = 0;
  for (int round = 0; round < 4; ++round) {
    step(3000);  // 100 m of leader path per round, 200 trail samples
    RecordingDrawer drawer;
    action.debugDraw(&drawer);
    trailLines = static_cast<std::size_t>(std::count_if(drawer.lines.begin(), drawer.lines.end(),
                                                         [](const RecordingDrawer::Line& l) { return sameColor(l.color, kTrailColor); }));
    EXPECT_LE(trailLines, 2 * kTrailCapacity) << "round " << round;
  }
  EXPECT_EQ(trailLines, 2 * kTrailCapacity);  // full rings: 255 sample gaps + the link to the car
}

}  // namespace
}  // namespace formations::bullet
