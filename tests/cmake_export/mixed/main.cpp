// Uses the adapter as any program does; it must never get as far as running.
#include <formations/formations.h>

#include <btBulletDynamicsCommon.h>

#include <memory>

int main() {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher(&config);
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world(&dispatcher, &broadphase, &solver, &config);
  formations::TeamSpec spec;
  formations::bullet::FormationAction action(world, std::make_unique<formations::Team>(spec));
  world.addAction(&action);
  world.stepSimulation(1.0 / 60.0, 1, 1.0 / 60.0);
  world.removeAction(&action);
  return 0;
}
