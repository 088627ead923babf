// FormationAction's spatial side: broadphase leaves that cover a few substeps of motion, the
// grid over every vehicle, residency (Residency::kNear) and the queries over every vehicle.
#include <formations/bullet/formation_action.h>

#include "spatial_state.h"

#include <BulletCollision/BroadphaseCollision/btBroadphaseInterface.h>
#include <BulletCollision/CollisionDispatch/btCollisionWorld.h>
#include <BulletCollision/NarrowPhaseCollision/btPersistentManifold.h>
#include <BulletDynamics/Dynamics/btDiscreteDynamicsWorld.h>
#include <BulletDynamics/Dynamics/btRigidBody.h>

#include <algorithm>
#include <cmath>
#include <limits>

namespace formations::bullet {
inline namespace FORMATIONS_BULLET_PRECISION_NAMESPACE {
namespace {

bool inAWorld(const btCollisionObject& body) noexcept { return body.getBroadphaseHandle() != nullptr; }
// Room a broadphase leaf keeps on every side beyond the predicted motion, m.
constexpr double kLeafSlack = 0.05;

}  // namespace

void FormationAction::fattenLeaf(std::size_t k, const geometry::Pose2& p, double c, double s, double u,
                                 double K) noexcept {
  btBroadphaseProxy* proxy = bodies_[k]->getBroadphaseHandle();
  if (!proxy) return;
  detail::SpatialState& sp = *spatial_;
  const std::array<double, 3>& half = sp.half[sp.type[k]];
  // Bullet's box of the body is its shape's box widened by the contact breaking threshold; this
  // one is a little wider still, for the rounding of both (float far from the origin).
  const double z = options_.bodyZ;
  const double pad = static_cast<double>(gContactBreakingThreshold) + 1e-3;
  const double ac = std::abs(c), as = std::abs(s);
  const double ex = ac * half[0] + as * half[1] + pad + 1e-6 * std::abs(p.x);
  const double ey = as * half[0] + ac * half[1] + pad + 1e-6 * std::abs(p.y);
  const double ez = half[2] + pad + 1e-6 * std::abs(z);
  btVector3& lo = sp.leafMin[k];
  btVector3& hi = sp.leafMax[k];
  if (lo.x() <= p.x - ex && lo.y() <= p.y - ey && lo.z() <= z - ez && p.x + ex <= hi.x() && p.y + ey <= hi.y() &&
      z + ez <= hi.z())
    return;
  // The box now and kLeafSteps substeps ahead along the heading at the vehicle's speed (at most
  // half its length ahead), widened by how far its curvature bends it off that line.
  const double lead = std::min(half[0], detail::kLeafSteps * std::abs(u) * sp.dt);
  const double dx = (u < 0.0 ? -lead : lead) * c, dy = (u < 0.0 ? -lead : lead) * s;
  const double bend = 0.5 * std::abs(K) * lead * lead + kLeafSlack;
  lo = btVector3(std::min(p.x, p.x + dx) - ex - bend, std::min(p.y, p.y + dy) - ey - bend, z - ez - kLeafSlack);
  hi = btVector3(std::max(p.x, p.x + dx) + ex + bend, std::max(p.y, p.y + dy) + ey + bend, z + ez + kLeafSlack);
  world_.getBroadphase()->setAabb(proxy, lo, hi, world_.getDispatcher());
}

void FormationAction::buildGrid(double margin) const noexcept {
  detail::SpatialState& sp = *spatial_;
  sp.boxes.resize(bodies_.size());
  const std::size_t offset = options_.virtualLeader ? 0 : 1;
  auto box = [&](std::size_t k, const geometry::Pose2& p, double c, double s) {
    const std::array<double, 3>& half = sp.half[sp.type[k]];
    const double ac = std::abs(c), as = std::abs(s);
    const double ex = ac * half[0] + as * half[1], ey = as * half[0] + ac * half[1];
    sp.boxes[k] = {p.x - ex, p.y - ey, p.x + ex, p.y + ey};
  };
  if (offset) {
    const geometry::Pose2& p = team_->leaderPose();
    box(0, p, std::cos(p.theta), std::sin(p.theta));
  }
  const std::vector<FollowerState>& followers = team_->followers();
  for (std::size_t i = 0; i < followers.size(); ++i) {
    const FollowerState& f = followers[i];
    const bool cached = f.headingOf == f.pose.theta;
    box(i + offset, f.pose, cached ? f.cosTheta : std::cos(f.pose.theta), cached ? f.sinTheta : std::sin(f.pose.theta));
  }
  sp.grid.build(sp.boxes, sp.maxExtent + margin);
  sp.gridStamp = sp.teamSteps;
}

void FormationAction::freshGrid() const noexcept {
  if (spatial_->gridStamp != spatial_->teamSteps) buildGrid(detail::kResidencyMargin);
}

void FormationAction::setResident(std::size_t k, bool in) noexcept {
  detail::SpatialState& sp = *spatial_;
  btRigidBody* body = bodies_[k].get();
  if (in) {
    sp.resident[k] = 1;
    sp.slot[k] = static_cast<std::uint32_t>(sp.residents.size());
    sp.residents.push_back(static_cast<std::uint32_t>(k));
    writeBody(k);  // where it is before it enters the broadphase
    world_.addRigidBody(body, options_.group, options_.mask);
    inWorld_[k] = 1;
    sp.leafMax[k] = btVector3(-1.0, -1.0, -1.0);
    writeBody(k);  // now with its broadphase leaf
  } else {
    sp.resident[k] = 0;
    const std::uint32_t last = sp.residents.back();
    sp.residents[sp.slot[k]] = last;
    sp.slot[last] = sp.slot[k];
    sp.residents.pop_back();
    if (inAWorld(*body)) world_.removeRigidBody(body);
    inWorld_[k] = 0;
  }
}

void FormationAction::updateResidency(double h, bool bodiesOnly) noexcept {
  detail::SpatialState& sp = *spatial_;
  if (h > 0.0) sp.dt = h;
  const double step = sp.dt;
  // Both vehicles of a pair move: two substeps of motion at the speed limits, plus the margin.
  const double in = 2.0 * sp.maxSpeed * step + detail::kResidencyMargin;
  const double out = in + detail::kResidencyHysteresis;
  const std::size_t n = bodies_.size();
  if (!bodiesOnly || sp.gridStamp != sp.teamSteps) buildGrid(out);
  sp.enter.assign(n, 0);
  sp.keep.assign(n, 0);
  const std::vector<detail::Box2>& boxes = sp.boxes;
  if (!bodiesOnly) {
    // Cells are the largest box plus `out` wide: every pair closer than `out` is in neighbouring cells.
    sp.grid.forEachNeighbourPair([&](std::uint32_t i, std::uint32_t j) {
      const double g = detail::gapOf(boxes[i], boxes[j]);
      if (g < out) {
        sp.keep[i] = sp.keep[j] = 1;
        if (g < in) sp.enter[i] = sp.enter[j] = 1;
      }
    });
  }
  // Non-static bodies that can touch vehicles (the collision filters of both agree), at their
  // broadphase boxes; the vehicles' heights bound the test along z.
  double zLo = std::numeric_limits<double>::infinity(), zHi = -zLo;
  for (const std::array<double, 3>& half : sp.half) {
    zLo = std::min(zLo, options_.bodyZ - half[2]);
    zHi = std::max(zHi, options_.bodyZ + half[2]);
  }
  const btCollisionObjectArray& objects = world_.getCollisionObjectArray();
  for (int o = 0; o < objects.size(); ++o) {
    const btCollisionObject* obj = objects[o];
    if (obj->isStaticObject() || vehicleOf(obj)) continue;
    const btBroadphaseProxy* proxy = obj->getBroadphaseHandle();
    if (!proxy || !(proxy->m_collisionFilterGroup & options_.mask) || !(proxy->m_collisionFilterMask & options_.group))
      continue;
    const btVector3& lo = proxy->m_aabbMin;
    const btVector3& hi = proxy->m_aabbMax;
    double speed = 0.0;
    if (const btRigidBody* body = btRigidBody::upcast(obj))
      speed = static_cast<double>(body->getLinearVelocity().length() +
                                  body->getAngularVelocity().length() * 0.5 * (hi - lo).length());
    const double bodyIn = (sp.maxSpeed + speed) * step + detail::kResidencyMargin;
    const double bodyOut = bodyIn + detail::kResidencyHysteresis;
    const double gz = std::max(static_cast<double>(lo.z()) - zHi, zLo - static_cast<double>(hi.z()));
    if (gz >= bodyOut) continue;
    const detail::Box2 b{static_cast<double>(lo.x()), static_cast<double>(lo.y()), static_cast<double>(hi.x()),
                         static_cast<double>(hi.y())};
    sp.grid.forEachCandidate(b.minX - bodyOut, b.minY - bodyOut, b.maxX + bodyOut, b.maxY + bodyOut,
                             [&](std::uint32_t j) {
                               const double g = std::max(detail::gapOf(b, boxes[j]), gz);
                               if (g < bodyOut) sp.keep[j] = 1;
                               if (g < bodyIn) sp.enter[j] = 1;
                             });
  }
  for (std::size_t k = 0; k < n; ++k) {
    const bool was = sp.resident[k] != 0;
    const bool now = sp.enter[k] || (was && (bodiesOnly || sp.keep[k]));
    if (now != was) setResident(k, now);
  }
}

bool FormationAction::isResident(VehicleId vehicle) const noexcept {
  const std::ptrdiff_t k = static_cast<std::ptrdiff_t>(vehicle) + (options_.virtualLeader ? 0 : 1);
  if (k < 0 || k >= static_cast<std::ptrdiff_t>(bodies_.size())) return false;
  return spatial_->resident[static_cast<std::size_t>(k)] != 0;
}

void FormationAction::vehiclesInAabb(const btVector3& aabbMin, const btVector3& aabbMax,
                                     std::vector<VehicleId>& out) const {
  out.clear();
  freshGrid();
  const detail::SpatialState& sp = *spatial_;
  const double x0 = aabbMin.x(), y0 = aabbMin.y(), x1 = aabbMax.x(), y1 = aabbMax.y();
  const VehicleId first = options_.virtualLeader ? 0 : -1;
  sp.grid.forEachCandidate(x0, y0, x1, y1, [&](std::uint32_t j) {
    const detail::Box2& b = sp.boxes[j];
    const double hz = sp.half[sp.type[j]][2];
    if (b.maxX < x0 || b.minX > x1 || b.maxY < y0 || b.minY > y1) return;
    if (options_.bodyZ + hz < aabbMin.z() || options_.bodyZ - hz > aabbMax.z()) return;
    out.push_back(first + static_cast<VehicleId>(j));
  });
  std::sort(out.begin(), out.end());
  out.erase(std::unique(out.begin(), out.end()), out.end());
}

std::optional<VehicleRayHit> FormationAction::rayTest(const btVector3& from, const btVector3& to) const {
  freshGrid();
  const detail::SpatialState& sp = *spatial_;
  const double fx = from.x(), fy = from.y(), fz = from.z();
  const double dx = to.x() - fx, dy = to.y() - fy, dz = to.z() - fz;
  const VehicleId first = options_.virtualLeader ? 0 : -1;
  std::optional<VehicleRayHit> best;
  sp.grid.forEachCandidate(std::min(fx, fx + dx), std::min(fy, fy + dy), std::max(fx, fx + dx), std::max(fy, fy + dy),
                           [&](std::uint32_t j) {
    const geometry::Pose2& p = poseOf(j);
    const std::array<double, 3>& half = sp.half[sp.type[j]];
    // The segment in the vehicle's frame (x ahead, y left, z up from the body centre), clipped
    // against the box slab by slab.
    const double c = std::cos(p.theta), s = std::sin(p.theta);
    const double ox = fx - p.x, oy = fy - p.y;
    const double origin[3] = {c * ox + s * oy, -s * ox + c * oy, fz - options_.bodyZ};
    const double dir[3] = {c * dx + s * dy, -s * dx + c * dy, dz};
    const double ext[3] = {half[0], half[1], half[2]};
    double t0 = 0.0, t1 = 1.0;
    for (int a = 0; a < 3; ++a) {
      if (dir[a] == 0.0) {
        if (std::abs(origin[a]) > ext[a]) return;
        continue;
      }
      double ta = (-ext[a] - origin[a]) / dir[a], tb = (ext[a] - origin[a]) / dir[a];
      if (ta > tb) std::swap(ta, tb);
      t0 = std::max(t0, ta);
      t1 = std::min(t1, tb);
      if (t0 > t1) return;
    }
    const VehicleId id = first + static_cast<VehicleId>(j);
    if (!best || t0 < best->fraction || (t0 == best->fraction && id < best->vehicle)) best = VehicleRayHit{id, t0};
  });
  return best;
}

}  // namespace FORMATIONS_BULLET_PRECISION_NAMESPACE
}  // namespace formations::bullet
