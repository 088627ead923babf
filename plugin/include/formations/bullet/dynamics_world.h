#pragma once
/// @file
/// A btDiscreteDynamicsWorld that skips Bullet's per-body velocity estimate for the vehicles of
/// FormationActions, which set their bodies' velocities themselves in every substep.
#include <formations/bullet/precision.h>

#include <BulletDynamics/Dynamics/btDiscreteDynamicsWorld.h>

namespace formations::bullet {
inline namespace FORMATIONS_BULLET_PRECISION_NAMESPACE {

/// Collision flag FormationAction sets on its vehicle bodies (a bit Bullet 3.24 does not use):
/// DynamicsWorld leaves these bodies out of saveKinematicState.
constexpr int kActionBodyFlag = 1 << 14;

/// A btDiscreteDynamicsWorld, built and used the same way, whose saveKinematicState (once per
/// stepSimulation call, before the first substep) leaves out the bodies flagged kActionBodyFlag.
/// For every other kinematic body it does what btDiscreteDynamicsWorld does: velocity from the
/// difference of the world and interpolation transforms. The vehicles' velocities are set by
/// their FormationAction before each substep's collision detection and solver (see
/// FormationAction, "Velocities"), so for them the estimate, about 100 ns per body, was
/// overwritten unread. A vehicle body whose action is no longer added to the world keeps the
/// velocities last set.
class DynamicsWorld : public btDiscreteDynamicsWorld {
 public:
  using btDiscreteDynamicsWorld::btDiscreteDynamicsWorld;

 protected:
  /// btDiscreteDynamicsWorld::saveKinematicState without the bodies flagged kActionBodyFlag.
  void saveKinematicState(btScalar timeStep) override;
};

}  // namespace FORMATIONS_BULLET_PRECISION_NAMESPACE
}  // namespace formations::bullet
