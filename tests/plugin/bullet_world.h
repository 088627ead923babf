#pragma once
// A real Bullet dynamics world for the adapter tests: the default collision configuration, a
// dbvt broadphase and the sequential-impulse solver, as a user's world would have them.
#include <btBulletDynamicsCommon.h>

namespace formations::testing {

struct BulletWorld {
  btDefaultCollisionConfiguration config;
  btCollisionDispatcher dispatcher{&config};
  btDbvtBroadphase broadphase;
  btSequentialImpulseConstraintSolver solver;
  btDiscreteDynamicsWorld world{&dispatcher, &broadphase, &solver, &config};
};

}  // namespace formations::testing
