// FormationAction's documented behaviour without asserts (a Release build): misuse is reported
// through onMisuse and misuseCount() and leaves the world alone. Built with NDEBUG together with
// the adapter's own source (tests/plugin/CMakeLists.txt), so that it runs in every build,
// including the RelWithDebInfo builds of CI whose asserts stop these misuses instead
// (test_formation_action.cpp has those death tests).
#ifndef NDEBUG
#error "test_formation_action_release.cpp must be compiled with NDEBUG, with plugin/src/formation_action.cpp"
#endif
#include <formations/bullet/formation_action.h>

#include <btBulletDynamicsCommon.h>
#include <gtest/gtest.h>

#include <memory>
#include <utility>
#include <vector>

namespace formations::bullet {
namespace {

constexpr double kDt = 1.0 / 60.0;

TeamSpec oneCar() {
  VehicleType car;
  car.name = "car";
  car.limits = {1.0, 3.0, 0.2};
  car.length = 4.0;
  car.width = 2.0;
  TeamSpec s;
  s.vehicleTypes = {car};
  s.leaderType = "car";
  s.controller = std::make_shared<control::ScriptController>(std::vector<control::ScriptSegment>{{5.0, 2.0, 0.0}});
  s.formations = {{"f", {{-6.0, 0.0}}}};
  s.followers = {{"car", std::nullopt}};
  s.schedule = {{0.0, "f"}};
  return s;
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

using Reports = std::vector<std::pair<Misuse, VehicleId>>;

ActionOptions recording(Reports& reports) {
  ActionOptions options;
  options.onMisuse = [&reports](Misuse kind, VehicleId id) { reports.emplace_back(kind, id); };
  return options;
}

TEST(FormationActionRelease, SteppingAfterTheWorldIsGoneIsReported) {
  Reports reports;
  DisposableWorld w;
  auto& world = w.world;
  btDiscreteDynamicsWorld* dangling = world.get();
  auto action = std::make_unique<FormationAction>(*world, std::make_unique<Team>(oneCar()), recording(reports));
  world.reset();
  action->updateAction(dangling, kDt);
  action->detectContactsNow();
  EXPECT_EQ(action->team().stepCount(), 0) << "nothing stepped";
  EXPECT_TRUE(action->contacts().empty());
  EXPECT_EQ(action->misuseCount(Misuse::kWorldGone), 2);
  action.reset();  // the destructor reports it once more and leaves the dead world alone
  EXPECT_EQ(reports, (Reports{{Misuse::kWorldGone, -1}, {Misuse::kWorldGone, -1}, {Misuse::kWorldGone, -1}}));
}

TEST(FormationActionRelease, SteppingInAnotherWorldIsReportedAndIgnored) {
  Reports reports;
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher(&config);
  btDbvtBroadphase broadphase, broadphase2;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
  btDiscreteDynamicsWorld other(&dispatcher, &broadphase2, &solver, &config);
  FormationAction action(world, std::make_unique<Team>(oneCar()), recording(reports));
  const btVector3 before = action.followerBody(0)->getWorldTransform().getOrigin();
  other.addAction(&action);
  for (int k = 0; k < 3; ++k) other.stepSimulation(kDt, 1, kDt);
  other.removeAction(&action);
  EXPECT_EQ(action.team().stepCount(), 0) << "the team did not step";
  EXPECT_EQ(action.followerBody(0)->getWorldTransform().getOrigin(), before) << "the bodies were not moved";
  EXPECT_EQ(action.misuseCount(Misuse::kWrongWorld), 3);
  EXPECT_EQ(action.misuseCount(Misuse::kWorldGone), 0);
  EXPECT_EQ(reports, (Reports{{Misuse::kWrongWorld, -1}, {Misuse::kWrongWorld, -1}, {Misuse::kWrongWorld, -1}}));
  // In its own world it steps as usual.
  world.addAction(&action);
  world.stepSimulation(kDt, 1, kDt);
  world.removeAction(&action);
  EXPECT_EQ(action.team().stepCount(), 1);
  EXPECT_EQ(reports.size(), 3u);
}

TEST(FormationActionRelease, DestroyingTheWorldFirstIsReportedOnce) {
  Reports reports;
  DisposableWorld w;
  auto action = std::make_unique<FormationAction>(*w.world, std::make_unique<Team>(oneCar()), recording(reports));
  w.world->addAction(action.get());
  w.world->stepSimulation(kDt, 1, kDt);
  w.world.reset();
  action.reset();
  EXPECT_EQ(reports, (Reports{{Misuse::kWorldGone, -1}}));
}

}  // namespace
}  // namespace formations::bullet
