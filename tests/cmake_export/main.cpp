// Consumer of the installed Formations package: a real btDiscreteDynamicsWorld, a team built in
// code, FormationAction added with addAction, 300 fixed steps (and, when the package has it, a
// call into Formations::render). Exits 1 if any follower ends a step farther than 1e-6 m from
// its slot, if the scenario or render library misbehaves, or if anything throws; prints one
// line of results.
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

static_assert(sizeof(btScalar) == sizeof(double), "Formations::bullet must bring double-precision Bullet");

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
  if (!(worst <= kTolerance)) {
    std::fprintf(stderr, "formations_consumer: slot error %.3g m exceeds %.0e m\n", worst, kTolerance);
    return 1;
  }
  return 0;
} catch (const std::exception& e) {
  std::fprintf(stderr, "formations_consumer: %s\n", e.what());
  return 1;
}
