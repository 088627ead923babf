// Residency::kNear against Residency::kAll: the same scenes built twice in real Bullet worlds
// and stepped with the same jittery frame times; after every substep the sets of contacting
// pairs (vehicle–vehicle and vehicle–crate) must be equal. The scenes make vehicles collide
// (an acquiring team without collision checking), drop crates among moving vehicles, add a
// crate onto a vehicle between calls and remove crates while they touch one, so that vehicles
// enter and leave residency in the middle of contacts. The action's queries over every vehicle
// are checked against Bullet's own ray tests and box bounds in the kAll world.
#include "bullet_world.h"
#include <formations/bullet/formation_action.h>

#include <btBulletDynamicsCommon.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>
#include <random>
#include <set>
#include <tuple>
#include <vector>

namespace formations::bullet {
namespace {

using control::ScriptController;
using control::ScriptSegment;

constexpr double kFixed = 1.0 / 60.0;
constexpr int kMaxSubSteps = 4;
constexpr double kFrameTimes[] = {1.0 / 30.0, 1.0 / 60.0, 1.0 / 90.0, 1.0 / 45.0};
constexpr double kCrateHalf = 0.3;
constexpr int kCrateLabel = 1000000;  // crate c is labelled kCrateLabel + c, vehicle v is v

VehicleType carType() { return {"car", {1.0, 10.0, 0.25}, 4.0, 2.0, 1.5, 0.5 * std::hypot(4.0, 2.0), ""}; }

// A pair of labels with contact points in Bullet's manifold and, for two vehicles, whether one
// of them penetrates. (Whether a crate resting on a car penetrates it by a hair or stays a hair
// apart depends on the solver's rounding, which the order of Bullet's pairs changes.)
using Pair = std::tuple<int, int, bool>;

// One scene: a world, one action with the given residency, crates, a ground plane, and the
// pairs of each substep recorded by the post-tick callback.
struct Scene {
  formations::testing::BulletWorld bullet;
  btDiscreteDynamicsWorld& world = bullet.world;
  std::unique_ptr<FormationAction> action;
  std::vector<std::unique_ptr<btCollisionShape>> shapes;
  std::unique_ptr<btRigidBody> ground;
  std::vector<std::unique_ptr<btRigidBody>> crates;  // null once removed
  std::vector<std::set<Pair>> substeps;
  std::vector<std::vector<char>> residentAt;  // per substep, per vehicle (leader first)
  std::size_t minResident = 1u << 30, maxResident = 0;
  int entries = 0, exits = 0;
  std::vector<char> wasResident;

  Scene(TeamSpec spec, Residency residency, double bodyZ) {
    world.setGravity(btVector3(0, 0, -9.81));
    shapes.push_back(std::make_unique<btStaticPlaneShape>(btVector3(0, 0, 1), 0.0));
    ground = std::make_unique<btRigidBody>(btRigidBody::btRigidBodyConstructionInfo(0.0, nullptr, shapes.back().get()));
    ground->setFriction(1.0);
    world.addRigidBody(ground.get());
    ActionOptions o;
    o.bodyZ = bodyZ;
    o.fixedTimeStep = kFixed;
    o.residency = residency;
    action = std::make_unique<FormationAction>(world, std::make_unique<Team>(std::move(spec)), o);
    world.addAction(action.get());
    world.setInternalTickCallback(&Scene::postTick, this, false);
    wasResident.assign(action->team().followers().size() + 1, 1);
  }
  ~Scene() {
    world.removeAction(action.get());
    action.reset();
    for (auto& c : crates)
      if (c) world.removeRigidBody(c.get());
    world.removeRigidBody(ground.get());
  }

  void addCrate(const btVector3& at, const btVector3& velocity) {
    shapes.push_back(std::make_unique<btBoxShape>(btVector3(kCrateHalf, kCrateHalf, kCrateHalf)));
    btVector3 inertia(0, 0, 0);
    shapes.back()->calculateLocalInertia(5.0, inertia);
    btRigidBody::btRigidBodyConstructionInfo info(5.0, nullptr, shapes.back().get(), inertia);
    info.m_startWorldTransform.setOrigin(at);
    info.m_friction = 1.0;
    crates.push_back(std::make_unique<btRigidBody>(info));
    crates.back()->setLinearVelocity(velocity);
    crates.back()->setActivationState(DISABLE_DEACTIVATION);
    world.addRigidBody(crates.back().get());
  }
  void removeCrate(std::size_t c) {
    world.removeRigidBody(crates[c].get());
    crates[c].reset();
  }

  int labelOf(const btCollisionObject* o) const {
    if (const std::optional<VehicleId> v = action->vehicleOf(o)) return *v;
    for (std::size_t c = 0; c < crates.size(); ++c)
      if (crates[c].get() == o) return kCrateLabel + static_cast<int>(c);
    return -1000;  // the ground
  }

  static void postTick(btDynamicsWorld* w, btScalar) {
    auto* s = static_cast<Scene*>(w->getWorldUserInfo());
    std::set<Pair> pairs;
    btDispatcher* d = w->getDispatcher();
    for (int m = 0; m < d->getNumManifolds(); ++m) {
      const btPersistentManifold* manifold = d->getManifoldByIndexInternal(m);
      if (manifold->getNumContacts() == 0) continue;
      const int a = s->labelOf(manifold->getBody0()), b = s->labelOf(manifold->getBody1());
      if (a == -1000 || b == -1000) continue;
      bool penetrating = false;
      for (int j = 0; j < manifold->getNumContacts(); ++j) penetrating = penetrating || manifold->getContactPoint(j).getDistance() < 0;
      if (std::max(a, b) >= kCrateLabel) penetrating = false;
      pairs.insert({std::min(a, b), std::max(a, b), penetrating});
    }
    s->substeps.push_back(std::move(pairs));
    std::vector<char> r;
    for (VehicleId v = -1; v < static_cast<VehicleId>(s->wasResident.size()) - 1; ++v) r.push_back(s->action->isResident(v));
    s->residentAt.push_back(r);
    const std::size_t in = s->action->bodiesInWorld();
    s->minResident = std::min(s->minResident, in);
    s->maxResident = std::max(s->maxResident, in);
    for (VehicleId v = -1; v < static_cast<VehicleId>(s->wasResident.size()) - 1; ++v) {
      const char now = s->action->isResident(v) ? 1 : 0;
      char& was = s->wasResident[static_cast<std::size_t>(v + 1)];
      if (now && !was) ++s->entries;
      if (!now && was) ++s->exits;
      was = now;
    }
  }
};

// Both scenes stepped alike; the pair sets of every substep compared. Returns the counts of
// penetrating vehicle–vehicle pairs and touching vehicle–crate pairs, summed over the substeps.
struct Counts {
  long vehicleVehicle = 0, vehicleCrate = 0, substeps = 0, solverRounding = 0;
};
Counts compareSubsteps(const Scene& all, const Scene& near) {
  Counts c;
  EXPECT_EQ(all.substeps.size(), near.substeps.size());
  const std::size_t n = std::min(all.substeps.size(), near.substeps.size());
  int reported = 0;
  for (std::size_t k = 0; k < n; ++k) {
    // A vehicle–crate pair that only one world has, with the vehicle in both worlds: the crate's
    // manifold kept or dropped a point by a rounding of the solver (see Pair). Counted, not failed;
    // crate–crate pairs are not the action's.
    std::set<Pair> a, b;
    for (const std::set<Pair>* from : {&all.substeps[k], &near.substeps[k]}) {
      std::set<Pair>& to = from == &all.substeps[k] ? a : b;
      for (const Pair& p : *from) {
        if (std::get<0>(p) >= kCrateLabel) continue;
        const std::set<Pair>& other = from == &all.substeps[k] ? near.substeps[k] : all.substeps[k];
        if (std::get<1>(p) >= kCrateLabel && !other.count(p) && near.residentAt[k][std::get<0>(p) + 1]) {
          ++c.solverRounding;
          continue;
        }
        to.insert(p);
      }
    }
    if (a != b && reported++ < 5) {
      ADD_FAILURE() << "substep " << k << ": " << a.size() << " pairs with kAll, " << b.size() << " with kNear";
      auto show = [&](const char* where, const std::set<Pair>& in, const std::set<Pair>& notIn) {
        for (const Pair& p : in)
          if (!notIn.count(p))
            ADD_FAILURE() << "  only " << where << ": " << std::get<0>(p) << "-" << std::get<1>(p)
                          << (std::get<2>(p) ? " penetrating" : "") << ", resident in kNear: "
                          << int(near.residentAt[k][std::get<0>(p) + 1]);
      };
      show("kAll", a, b);
      show("kNear", b, a);
    }
    for (const Pair& p : all.substeps[k]) {
      if (std::get<1>(p) >= kCrateLabel && std::get<0>(p) < kCrateLabel) ++c.vehicleCrate;
      if (std::get<1>(p) < kCrateLabel && std::get<2>(p)) ++c.vehicleVehicle;
    }
  }
  c.substeps = static_cast<long>(n);
  return c;
}

// A leader driving straight and then in a gentle S, and `followers` cars in a grid (columns
// `columnSpacing` m apart, rows 8 m apart), starting at `starts` (none: in their slots).
TeamSpec carSpec(int followers, double columnSpacing, const std::vector<geometry::Pose2>& starts) {
  TeamSpec s;
  s.vehicleTypes = {carType()};
  s.leaderType = "car";
  s.controller = std::make_shared<ScriptController>(
      std::vector<ScriptSegment>{{4.0, 6.0, 0.0}, {6.0, 6.0, 0.03}, {6.0, 6.0, -0.03}, {40.0, 6.0, 0.0}});
  Formation f{"grid", {}};
  const int cols = 5;
  for (int k = 0; k < followers; ++k)
    f.slots.push_back({-8.0 * (k / cols + 1), (k % cols - 0.5 * (cols - 1)) * columnSpacing});
  s.formations = {f};
  for (int k = 0; k < followers; ++k) {
    FollowerSpec fs{"car", std::nullopt};
    if (k < static_cast<int>(starts.size())) fs.pose = starts[static_cast<std::size_t>(k)];
    s.followers.push_back(fs);
  }
  s.schedule = {{0.0, "grid"}};
  s.threads = 1;
  return s;
}

// 30 poses drawn with `rng` over 80 m × 60 m behind the leader, with random headings.
std::vector<geometry::Pose2> scatteredStarts(std::mt19937& rng) {
  std::uniform_real_distribution<double> x(-90.0, -10.0), y(-30.0, 30.0), th(-3.14, 3.14);
  std::vector<geometry::Pose2> starts;
  for (int k = 0; k < 30; ++k) starts.push_back({x(rng), y(rng), th(rng)});
  return starts;
}

template <class Script>
void run(Scene& all, Scene& near, double seconds, Script&& script) {
  std::mt19937 rng(7);
  std::uniform_int_distribution<int> pick(0, 3);
  double t = 0.0;
  int frame = 0;
  while (t < seconds) {
    const double dt = kFrameTimes[pick(rng)];
    script(all, frame);
    script(near, frame);
    all.world.stepSimulation(dt, kMaxSubSteps, kFixed);
    near.world.stepSimulation(dt, kMaxSubSteps, kFixed);
    t += dt;
    ++frame;
  }
}

TEST(Residency, AnAcquiringTeamWithoutCollisionChecksCollidesAsInTheAllInWorldMode) {
  // 30 cars scattered over 80 m × 60 m with random headings acquire a 6 × 5 grid 10 m apart:
  // nothing checks their curves, so they run into each other, while the far ones are alone.
  std::mt19937 rng(3);
  const std::vector<geometry::Pose2> starts = scatteredStarts(rng);
  Scene all(carSpec(30, 10.0, starts), Residency::kAll, 0.75);
  Scene near(carSpec(30, 10.0, starts), Residency::kNear, 0.75);
  run(all, near, 30.0, [](Scene&, int) {});
  const Counts c = compareSubsteps(all, near);
  EXPECT_GT(c.vehicleVehicle, 20) << "the scene must make vehicles collide";
  EXPECT_EQ(c.solverRounding, 0);
  EXPECT_LT(near.minResident, 31u) << "some vehicles must be out of the world";
  EXPECT_GT(near.entries, 5);
  EXPECT_GT(near.exits, 5);
  EXPECT_EQ(all.minResident, 31u);
}

TEST(Residency, CratesDroppedAmongMovingVehiclesTouchTheSameVehicles) {
  // 20 cars in their slots, 5 m apart; crates fall on them and between them onto the ground,
  // where the cars behind push them. Between calls a crate is put right onto a car's roof (the
  // car must be resident before the next collision detection) and crates touching cars are
  // removed (their cars leave residency in the middle of the contact).
  Scene all(carSpec(20, 5.0, {}), Residency::kAll, 0.75);
  Scene near(carSpec(20, 5.0, {}), Residency::kNear, 0.75);
  std::mt19937 rngAll(11), rngNear(11);
  std::size_t removeNext = 0;  // crate to remove at this frame, chosen in the kAll world (+1; 0: none)
  auto script = [&](Scene& s, int frame) {
    std::mt19937& rng = &s == &all ? rngAll : rngNear;
    std::uniform_real_distribution<double> dx(5.0, 20.0), dy(-12.0, 12.0);
    const geometry::Pose2& leader = s.action->team().leaderPose();
    const double c = std::cos(leader.theta), sn = std::sin(leader.theta);
    if (&s == &near) {
      // The solver's rounding depends on the order Bullet keeps its pairs in, which residency
      // changes; so that it cannot add up over many frames, the crates of the kNear world start
      // each frame as the kAll world's.
      for (std::size_t k = 0; k < near.crates.size(); ++k) {
        if (!all.crates[k] || !near.crates[k]) continue;
        btRigidBody& a = *all.crates[k];
        btRigidBody& b = *near.crates[k];
        b.setWorldTransform(a.getWorldTransform());
        b.setInterpolationWorldTransform(a.getInterpolationWorldTransform());
        b.setLinearVelocity(a.getLinearVelocity());
        b.setAngularVelocity(a.getAngularVelocity());
        b.setInterpolationLinearVelocity(a.getInterpolationLinearVelocity());
        b.setInterpolationAngularVelocity(a.getInterpolationAngularVelocity());
      }
    }
    if (frame % 20 == 5) {
      // Ahead of the leader, in the path of the formation.
      const double ax = dx(rng), ay = dy(rng);
      s.addCrate(btVector3(leader.x + c * ax - sn * ay, leader.y + sn * ax + c * ay, 3.0), btVector3(0, 0, 0));
    }
    if (frame % 60 == 30) {
      // Onto a car's roof, touching it at once.
      const FollowerState& f = s.action->team().followers()[static_cast<std::size_t>(frame / 60) % 20];
      s.addCrate(btVector3(f.pose.x, f.pose.y, 1.5 + kCrateHalf - 0.01),
                 btVector3(f.controls.u * std::cos(f.pose.theta), f.controls.u * std::sin(f.pose.theta), 0));
    }
    if (frame % 90 == 80) {
      if (&s == &all) {
        // The oldest crate still there that touches a car.
        removeNext = 0;
        const std::set<Pair> none;
        const std::set<Pair>& last = s.substeps.empty() ? none : s.substeps.back();
        for (std::size_t k = 0; k < s.crates.size() && !removeNext; ++k)
          for (const Pair& p : last)
            if (s.crates[k] && std::get<1>(p) == kCrateLabel + static_cast<int>(k) && std::get<0>(p) < kCrateLabel)
              removeNext = k + 1;
      }
      if (removeNext) s.removeCrate(removeNext - 1);
    }
  };
  run(all, near, 30.0, script);
  const Counts c = compareSubsteps(all, near);
  EXPECT_GT(c.vehicleCrate, 200) << "crates must touch vehicles";
  EXPECT_LE(c.solverRounding, c.vehicleCrate / 100);
  EXPECT_LT(near.minResident, 21u);
  EXPECT_GT(near.entries, 5);
  EXPECT_GT(near.exits, 5);
}

TEST(Residency, QueriesCoverEveryVehicleAsBulletSeesThemInTheAllInWorldMode) {
  std::mt19937 rng(5);
  const std::vector<geometry::Pose2> starts = scatteredStarts(rng);
  Scene all(carSpec(30, 10.0, starts), Residency::kAll, 0.75);
  Scene near(carSpec(30, 10.0, starts), Residency::kNear, 0.75);
  // Rays start above the cars (Bullet reports no hit for a ray that starts inside a box).
  std::uniform_real_distribution<double> qx(-120.0, 60.0), qy(-50.0, 50.0), qz(-1.0, 3.0), top(2.0, 3.0), size(0.5, 30.0);
  std::vector<VehicleId> got, want;
  int rays = 0, hits = 0, boxes = 0, found = 0, grazes = 0;
  run(all, near, 12.0, [&](Scene& s, int frame) {
    if (&s != &near || frame % 10 != 0) return;
    EXPECT_LT(near.action->bodiesInWorld(), 31u);
    for (int q = 0; q < 20; ++q) {
      // A ray: the closest vehicle Bullet's rayTest finds among all bodies of the kAll world.
      const btVector3 from(qx(rng), qy(rng), top(rng)), to(qx(rng), qy(rng), qz(rng));
      btCollisionWorld::ClosestRayResultCallback cb(from, to);
      cb.m_collisionFilterMask = kVehicleGroup;  // vehicles only, not the ground
      all.world.rayTest(from, to, cb);
      const std::optional<VehicleRayHit> hit = near.action->rayTest(from, to);
      // The vehicle Bullet hit (kNone: none).
      constexpr VehicleId kNone = -100;
      const VehicleId theirs = cb.hasHit() ? all.action->vehicleOf(cb.m_collisionObject).value_or(kNone) : kNone;
      ++rays;
      if (theirs != kNone) ++hits;
      auto bodyOf = [&](VehicleId v) {
        return v < 0 ? all.action->leaderBody() : all.action->followerBody(static_cast<std::size_t>(v));
      };
      // Whether a point is in a vehicle's box, as Bullet's own shape and transform say.
      auto inBox = [&](VehicleId v, const btVector3& point, double tolerance) {
        const btRigidBody* body = bodyOf(v);
        const btVector3 half = static_cast<const btBoxShape*>(body->getCollisionShape())->getHalfExtentsWithMargin();
        const btVector3 local = body->getWorldTransform().invXform(point);
        for (int a = 0; a < 3; ++a)
          if (std::abs(static_cast<double>(local[a])) > static_cast<double>(half[a]) + tolerance) return false;
        return true;
      };
      if (hit) {
        EXPECT_TRUE(inBox(hit->vehicle, from.lerp(to, static_cast<btScalar>(hit->fraction)), 1e-3)) << "ray " << rays;
        // Nothing before the hit is in any box (sampled every 5 cm).
        const double length = static_cast<double>((to - from).length());
        for (double f = 0.0; f < hit->fraction - 0.001; f += 0.05 / length)
          for (VehicleId v = -1; v < 30; ++v)
            ASSERT_FALSE(inBox(v, from.lerp(to, static_cast<btScalar>(f)), -1e-3)) << "ray " << rays << " vehicle " << v;
      }
      if (theirs != kNone && (!hit || hit->fraction > cb.m_closestHitFraction + 1e-4)) {
        // Bullet's ray test against a box also reports rays that pass within its collision
        // margin (0.04 m) of an edge (at an approximate point): only such grazes may be missing.
        const double length = static_cast<double>((to - from).length());
        bool grazing = false;
        for (double f = 0.0; f <= 1.0 && !grazing; f += 0.005 / length)
          grazing = inBox(theirs, from.lerp(to, static_cast<btScalar>(f)), 0.05);
        EXPECT_TRUE(grazing) << "ray " << rays;
        ++grazes;
      } else if (theirs != kNone) {
        // The same entry point, or another box entered at the same point (overlapping cars).
        EXPECT_NEAR(hit->fraction, cb.m_closestHitFraction, 1e-4) << "ray " << rays;
        if (hit->vehicle != theirs) {
          EXPECT_TRUE(inBox(theirs, from.lerp(to, static_cast<btScalar>(hit->fraction)), 1e-3));
        }
      } else if (hit) {
        ++grazes;  // a hit Bullet's margin test left out: checked to be in the box above
      }
      // A box: every vehicle whose body's bounding box (Bullet's, of the kAll world) meets it.
      const double cx = qx(rng), cy = qy(rng), hx = size(rng), hy = size(rng);
      const btVector3 lo(cx - hx, cy - hy, 0.0), hi(cx + hx, cy + hy, 0.5);
      want.clear();
      for (VehicleId v = -1; v < 30; ++v) {
        const btRigidBody* b = v < 0 ? all.action->leaderBody() : all.action->followerBody(static_cast<std::size_t>(v));
        btVector3 bmin, bmax;
        b->getCollisionShape()->getAabb(b->getWorldTransform(), bmin, bmax);
        if (bmin.x() <= hi.x() && bmax.x() >= lo.x() && bmin.y() <= hi.y() && bmax.y() >= lo.y() && bmin.z() <= hi.z() &&
            bmax.z() >= lo.z())
          want.push_back(v);
      }
      near.action->vehiclesInAabb(lo, hi, got);
      EXPECT_EQ(got, want) << "box " << boxes;
      ++boxes;
      found += static_cast<int>(want.size());
    }
  });
  EXPECT_GT(hits, 10);
  EXPECT_LE(grazes, rays / 50);
  EXPECT_GT(found, 50);
}

}  // namespace
}  // namespace formations::bullet

namespace formations::bullet {
namespace {

TEST(Residency, AValueThatIsNoResidencyIsAConfigErrorNamingTheField) {
  formations::testing::BulletWorld bullet;
  ActionOptions o;
  o.residency = static_cast<Residency>(7);
  try {
    FormationAction action(bullet.world, std::make_unique<Team>(carSpec(2, 10.0, {})), o);
    ADD_FAILURE() << "no error";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.path(), "options.residency");
  }
  EXPECT_EQ(bullet.world.getNumCollisionObjects(), 0);
}

}  // namespace
}  // namespace formations::bullet
