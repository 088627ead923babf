#include <formations/bullet/dynamics_world.h>

#include <BulletDynamics/Dynamics/btRigidBody.h>

namespace formations::bullet {
inline namespace FORMATIONS_BULLET_PRECISION_NAMESPACE {

void DynamicsWorld::saveKinematicState(btScalar timeStep) {
  // The loop of btDiscreteDynamicsWorld::saveKinematicState, with the vehicles left out.
  for (int i = 0; i < m_collisionObjects.size(); ++i) {
    btCollisionObject* object = m_collisionObjects[i];
    if (object->getCollisionFlags() & kActionBodyFlag) continue;
    btRigidBody* body = btRigidBody::upcast(object);
    if (body && body->getActivationState() != ISLAND_SLEEPING && body->isKinematicObject()) body->saveKinematicState(timeStep);
  }
}

}  // namespace FORMATIONS_BULLET_PRECISION_NAMESPACE
}  // namespace formations::bullet
