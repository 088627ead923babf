// Consumer of the installed Formations package: a real btDiscreteDynamicsWorld with a dynamic
// ball dropped onto a static ground, a team built in code, FormationAction added with
// addAction, 300 fixed steps (and, when the package has it, a call into Formations::render).
// Built once per adapter (FORMATIONS_CONSUMER_DOUBLE: 1 for Formations::bullet_double with
// bullet-float64, 0 for Formations::bullet with find_package(Bullet)). Exits 1 if any follower
// ends a step farther than 1e-6 m from its slot, if the ball does not come to rest on the
// ground, if the scenario or render library misbehaves, or if anything throws; prints one line
// of results.
#include <formations/bullet/formation_action.h>
#include <formations/scenario/scenario.h>
#include <formations/team.h>

#ifdef FORMATIONS_CONSUMER_RENDER
#include <formations/render/camera.h>
#include <formations/render/renderer.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#endif

#include <btBulletDynamicsCommon.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <exception>
#include <memory>
#include <vector>

#if FORMATIONS_CONSUMER_DOUBLE
static_assert(sizeof(btScalar) == sizeof(double), "Formations::bullet_double must bring double-precision Bullet");
#else
static_assert(sizeof(btScalar) == sizeof(float), "Formations::bullet must leave Debian's default single-precision Bullet");
#endif

namespace {

constexpr double kTolerance = 1e-6;  // m
constexpr int kSteps = 300;
constexpr double kDt = 1.0 / 60.0;   // s

formations::TeamSpec makeSpec() {
  formations::TeamSpec spec;
  formations::VehicleType aircraft;
  aircraft.name = "aircraft";
  aircraft.limits = {30.0, 120.0, 0.01};  // u_min, u_max (m/s), K_max (1/m)
  aircraft.length = aircraft.width = 17.0;
  aircraft.height = 5.0;
  aircraft.radius = 8.5;
  spec.vehicleTypes = {aircraft};
  spec.leaderType = "aircraft";
  // Straight, left turn, right turn: [duration s, u m/s, K 1/m].
  spec.controller = std::make_shared<formations::control::ScriptController>(
      std::vector<formations::control::ScriptSegment>{{1.0, 60.0, 0.0}, {2.0, 60.0, 0.002}, {2.0, 70.0, -0.002}});
  spec.formations = {{"vee", {{-60, 60}, {-60, -60}, {-120, 120}}}};  // slots (p, q), m
  spec.followers = {{"aircraft", std::nullopt}, {"aircraft", std::nullopt}, {"aircraft", std::nullopt}};
  spec.schedule = {{0.0, "vee"}};
  return spec;
}

// The scenario library links and reports errors across the library boundary.
bool scenarioWorks() {
  const char* good = R"({"name": "consumer", "dt": 0.02, "duration": 1,
    "vehicle_types": {"car": {"u_min": 1, "u_max": 5, "K_max": 0.2, "length": 4, "width": 2, "height": 1.5, "radius": 2.2}},
    "leader": {"type": "car", "pose": [0, 0, 0], "controller": {"kind": "script", "segments": [[1, 3, 0.05]]}},
    "formations": {"line": [[-6, 0]]}, "followers": [{"type": "car"}], "schedule": [{"at": 0, "formation": "line"}]})";
  const formations::scenario::Scenario sc = formations::scenario::parseScenario(good, "consumer.json");
  if (sc.steps() != 50 || sc.team.followers.size() != 1) return false;
  try {
    formations::scenario::parseScenario("{\"name\": ", "truncated.json");
  } catch (const formations::scenario::ScenarioError& e) {
    return e.file() == "truncated.json";
  }
  return false;
}

}  // namespace

int main() try {
  if (!scenarioWorks()) {
    std::fprintf(stderr, "formations_consumer: the scenario library did not behave\n");
    return 1;
  }
#ifdef FORMATIONS_CONSUMER_RENDER
  if (formations::render::parseCameraSpec("overview").mode != formations::render::CameraMode::kOverview) {
    std::fprintf(stderr, "formations_consumer: the render library did not behave\n");
    return 1;
  }
#ifdef FORMATIONS_EXPECT_MESHES_UNDER
  {
    // A moved install: the meshes are found beside the library, not at the configured prefix
    // (nor in the source tree, nor through the environment, which is cleared here).
    unsetenv("FORMATIONS_ASSETS_DIR");
    namespace fs = std::filesystem;
    const std::string dir = formations::render::defaultMeshDir();
    const std::string prefix = fs::canonical(FORMATIONS_EXPECT_MESHES_UNDER).string() + "/";
    if (dir.rfind(prefix, 0) != 0 || !fs::exists(fs::path(dir) / "aircraft.obj") || !fs::exists(fs::path(dir) / "car.obj")) {
      std::fprintf(stderr, "formations_consumer: meshes folder '%s' is not the moved install's (under %s)\n", dir.c_str(),
                   prefix.c_str());
      return 1;
    }
    std::printf("formations_consumer: meshes found in the moved install: %s\n", dir.c_str());
  }
#endif
#endif

  btDefaultCollisionConfiguration configuration;
  btCollisionDispatcher dispatcher(&configuration);
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &configuration);
  world.setGravity(btVector3(0, 0, -9.81));
  // A dynamic ball of radius 1 m dropped from 3 m onto the ground z = 0, 500 m beside the
  // formation's path: Bullet's own dynamics run beside the kinematic vehicles.
  btStaticPlaneShape groundShape(btVector3(0, 0, 1), 0);
  btRigidBody ground(btRigidBody::btRigidBodyConstructionInfo(0, nullptr, &groundShape));
  world.addRigidBody(&ground);
  btSphereShape ballShape(1.0);
  btVector3 inertia(0, 0, 0);
  ballShape.calculateLocalInertia(1.0, inertia);
  btTransform drop;
  drop.setIdentity();
  drop.setOrigin(btVector3(0, 500, 3));
  btDefaultMotionState ballMotion(drop);
  btRigidBody ball(btRigidBody::btRigidBodyConstructionInfo(1.0, &ballMotion, &ballShape, inertia));
  world.addRigidBody(&ball);

  double worst = 0.0;
  std::size_t followers = 0;
  {
    formations::bullet::FormationAction action(world, std::make_unique<formations::Team>(makeSpec()));
    world.addAction(&action);
    const formations::Team& team = action.team();
    followers = team.followers().size();
    for (int k = 0; k < kSteps; ++k) {
      world.stepSimulation(kDt, 1, kDt);
      for (std::size_t i = 0; i < followers; ++i) worst = std::max(worst, team.slotError(i).first);
      if (!std::isfinite(worst)) break;
    }
    world.removeAction(&action);
    if (team.stepCount() != kSteps) {
      std::fprintf(stderr, "formations_consumer: %lld team steps, expected %d\n",
                   static_cast<long long>(team.stepCount()), kSteps);
      return 1;
    }
    std::printf("formations_consumer: %zu followers, %d steps, leader at %.3f m, worst slot error %.3g m\n",
                followers, kSteps, team.leaderDistance(), worst);
  }
  const double ballZ = ball.getWorldTransform().getOrigin().z();
  world.removeRigidBody(&ball);
  world.removeRigidBody(&ground);
  std::printf("formations_consumer: %s-precision Bullet, ball at rest at z = %.3f m\n",
              sizeof(btScalar) == sizeof(double) ? "double" : "single", ballZ);
  if (!(std::abs(ballZ - 1.0) < 0.05)) {
    std::fprintf(stderr, "formations_consumer: the ball is at z = %.3f m, not resting on the ground (1 m)\n", ballZ);
    return 1;
  }
  if (!(worst <= kTolerance)) {
    std::fprintf(stderr, "formations_consumer: slot error %.3g m exceeds %.0e m\n", worst, kTolerance);
    return 1;
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "formations_consumer: %s\n", e.what());
  return 1;
}
