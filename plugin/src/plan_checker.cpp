#include <formations/bullet/plan_checker.h>

#include <formations/geometry/arc.h>

#include <btBulletCollisionCommon.h>

#include <algorithm>
#include <cmath>

namespace formations::bullet {
namespace {

struct AnyPenetration : btCollisionWorld::ContactResultCallback {
  const btCollisionObject* self = nullptr;
  int other = -2;  // user index of the first object hit
  btScalar addSingleResult(btManifoldPoint& cp, const btCollisionObjectWrapper* a, int, int,
                           const btCollisionObjectWrapper* b, int, int) override {
    if (cp.getDistance() < 0 && other == -2) {
      const btCollisionObject* o = a->getCollisionObject() == self ? b->getCollisionObject() : a->getCollisionObject();
      other = o->getUserIndex();
    }
    return 0;
  }
};

btTransform transformOf(const geometry::Pose2& p) {
  btTransform t;
  t.setIdentity();
  t.setOrigin(btVector3(p.x, p.y, 0));
  t.setRotation(btQuaternion(btVector3(0, 0, 1), p.theta));
  return t;
}

}  // namespace

BulletPlanChecker::BulletPlanChecker(const Team& team, double clearance, double inflationFraction)
    : config_(std::make_unique<btDefaultCollisionConfiguration>()),
      dispatcher_(std::make_unique<btCollisionDispatcher>(config_.get())),
      broadphase_(std::make_unique<btDbvtBroadphase>()),
      world_(std::make_unique<btCollisionWorld>(dispatcher_.get(), broadphase_.get(), config_.get())) {
  const auto& types = team.vehicleTypes();
  std::vector<int> typeOf{team.leaderType()};
  for (const auto& f : team.followers()) typeOf.push_back(f.type);
  double minHalf = std::numeric_limits<double>::infinity();
  for (int t : typeOf) {
    const VehicleType& vt = types[t];
    minHalf = std::min(minHalf, 0.5 * std::min(vt.length, vt.width));
    corner_ = std::max(corner_, 1.0 + vt.radius * vt.limits.K_max);
  }
  inflation_ = inflationFraction * minHalf;
  for (std::size_t k = 0; k < typeOf.size(); ++k) {
    const VehicleType& vt = types[typeOf[k]];
    const double grow = clearance + inflation_;
    auto shape = std::make_unique<btBoxShape>(btVector3(0.5 * vt.length + grow, 0.5 * vt.width + grow, 0.5 * vt.height));
    auto obj = std::make_unique<btCollisionObject>();
    obj->setCollisionShape(shape.get());
    obj->setUserIndex(static_cast<int>(k) - 1);  // −1 leader, i follower i
    world_->addCollisionObject(obj.get());
    shapes_.push_back(std::move(shape));
    objects_.push_back(std::move(obj));
  }
}

BulletPlanChecker::~BulletPlanChecker() {
  for (auto& o : objects_) world_->removeCollisionObject(o.get());
}

template <class PoseFn>
std::optional<std::pair<int, double>> BulletPlanChecker::check(const Team& team, std::size_t follower, double d0,
                                                               double end, bool extendWindow, double selfRate,
                                                               PoseFn&& candidate) {
  ++checks_;
  if (!enabled_) return std::nullopt;
  // g: the largest |dX/dd| of any vehicle over the window. For a curve the window also extends
  // while any other committed curve still runs (the candidate then sits in its slot, where
  // that curve may pass); a short constant motion is checked over its own horizon only.
  double g = std::max(1.0, selfRate);
  double qMax = 0.0;
  const double uL = std::max(team.leaderControls().u, 1e-9);
  for (std::size_t j = 0; j < team.followers().size(); ++j) {
    const FollowerState& f = team.followers()[j];
    qMax = std::max(qMax, std::abs(f.reference.q));
    if (j == follower) continue;
    if (const auto* other = team.acquisition(j)) {
      if (extendWindow) end = std::max(end, other->d0 + other->length);
      g = std::max(g, other->hMax);
    } else if (f.mode == FollowerMode::kAcquiring) {
      g = std::max(g, f.controls.u / uL);
    }
  }
  g = std::max(g, 1.0 + qMax * team.admissible().curvatureBound());
  const double step = 2.0 * inflation_ / (g * corner_);
  lastStep_ = step;

  const int self = static_cast<int>(follower);
  auto poseOf = [&](int v, double d) { return v == self ? candidate(d) : team.predictPose(v, d); };
  // Cull: swept boxes over the window from coarse samples, padded by g·kCoarse/2 plus the body.
  constexpr double kCoarse = 10.0;
  const int coarse = std::max(1, static_cast<int>(std::ceil((end - d0) / kCoarse)));
  auto sweptBox = [&](int v, Eigen::Vector2d& lo, Eigen::Vector2d& hi) {
    lo.setConstant(std::numeric_limits<double>::infinity());
    hi = -lo;
    for (int k = 0; k <= coarse; ++k) {
      const geometry::Pose2 p = poseOf(v, std::min(d0 + k * kCoarse, end));
      lo = lo.cwiseMin(p.position());
      hi = hi.cwiseMax(p.position());
    }
    const btCollisionShape* shape = objects_[static_cast<std::size_t>(v + 1)]->getCollisionShape();
    btVector3 c;
    btScalar r;
    shape->getBoundingSphere(c, r);
    const double pad = 0.5 * g * corner_ * kCoarse + r;
    lo.array() -= pad;
    hi.array() += pad;
  };
  Eigen::Vector2d selfLo, selfHi;
  sweptBox(self, selfLo, selfHi);
  std::vector<int>& near = near_;
  near.clear();
  for (int v = -1; v < static_cast<int>(team.followers().size()); ++v) {
    if (v == self) continue;
    Eigen::Vector2d lo, hi;
    sweptBox(v, lo, hi);
    btCollisionObject* obj = objects_[static_cast<std::size_t>(v + 1)].get();
    if ((lo.array() <= selfHi.array()).all() && (hi.array() >= selfLo.array()).all()) {
      near.push_back(v);
    } else {
      // Parked far below the plane, apart from everything.
      btTransform t;
      t.setIdentity();
      t.setOrigin(btVector3(0, 0, -1e7 - 1e3 * (v + 1)));
      obj->setWorldTransform(t);
      world_->updateSingleAabb(obj);
    }
  }
  culled_ += static_cast<std::int64_t>(team.followers().size()) - static_cast<std::int64_t>(near.size());
  btCollisionObject* selfObj = objects_[follower + 1].get();
  if (near.empty()) return std::nullopt;
  const int n = static_cast<int>(std::ceil((end - d0) / step));
  for (int k = 0; k <= n; ++k) {
    const double d = std::min(d0 + k * step, end);
    ++samples_;
    selfObj->setWorldTransform(transformOf(candidate(d)));
    world_->updateSingleAabb(selfObj);
    for (int v : near) {
      btCollisionObject* obj = objects_[static_cast<std::size_t>(v + 1)].get();
      obj->setWorldTransform(transformOf(team.predictPose(v, d)));
      world_->updateSingleAabb(obj);
    }
    AnyPenetration cb;
    cb.self = selfObj;
    world_->contactTest(selfObj, cb);
    if (cb.other != -2) return std::make_pair(cb.other, d);
  }
  return std::nullopt;
}

std::optional<std::pair<int, double>> BulletPlanChecker::firstConflict(const Team& team, std::size_t follower,
                                                                       const control::AcquisitionPlan& plan) {
  const Slot target = team.followers()[follower].reference;
  const double d1 = plan.d0 + plan.length;
  // The candidate: on its curve, then in its slot.
  return check(team, follower, plan.d0, d1, true, std::max(plan.hMax, 1.0 + std::abs(target.q) * team.admissible().curvatureBound()),
               [&](double d) { return d <= d1 ? plan.poseAt(d) : team.slotPose(d + target.p, target.q); });
}

std::optional<std::pair<int, double>> BulletPlanChecker::firstConflictMotion(const Team& team, std::size_t follower,
                                                                             const control::Controls& c, double horizon) {
  const double d0 = team.leaderDistance();
  const double uL = std::max(team.leaderControls().u, 1e-9);
  const geometry::Pose2 start = team.followers()[follower].pose;
  return check(team, follower, d0, d0 + horizon, false, c.u / uL,
               [&](double d) { return geometry::advanceArc(start, c.K, c.u * (d - d0) / uL); });
}

}  // namespace formations::bullet
