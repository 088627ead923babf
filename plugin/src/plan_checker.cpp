#include <formations/bullet/plan_checker.h>

#include <formations/geometry/arc.h>

#include <btBulletCollisionCommon.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <string>

namespace formations::bullet {
inline namespace FORMATIONS_BULLET_PRECISION_NAMESPACE {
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

// Work of one Bullet contact query per body placed for it (transform, AABB update, broadphase
// and narrowphase), in pose evaluations: a rough calibration of work() on this machine.
constexpr std::int64_t kContactWork = 4;

// A candidate that holds no slot in its window (a constant motion, a switch profile).
constexpr std::pair<double, double> kNoSlot{std::numeric_limits<double>::infinity(), 0.0};

// The gap between two rectangles (half extents hx, hy about their centres, x axes along ta and
// tb, centre of b at `between` from a's) along a unit axis: how far apart their projections are,
// <= 0 if the projections overlap.
double gapAlong(const Eigen::Vector2d& between, const Eigen::Vector2d& ta, const Footprint& a,
                const Eigen::Vector2d& tb, const Footprint& b, const Eigen::Vector2d& axis) {
  const Eigen::Vector2d na(-ta.y(), ta.x()), nb(-tb.y(), tb.x());
  const double ea = a.hx * std::abs(ta.dot(axis)) + a.hy * std::abs(na.dot(axis));
  const double eb = b.hx * std::abs(tb.dot(axis)) + b.hy * std::abs(nb.dot(axis));
  return std::abs(between.dot(axis)) - ea - eb;
}

// The largest gap between the two rectangles along their four edge normals: a lower bound on
// their distance, as every projection onto an axis is 1-Lipschitz; <= 0 if they meet.
double separatingGap(const Eigen::Vector2d& between, const Eigen::Vector2d& ta, const Footprint& a,
                     const Eigen::Vector2d& tb, const Footprint& b) {
  const Eigen::Vector2d na(-ta.y(), ta.x()), nb(-tb.y(), tb.x());
  double best = -std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& axis : {ta, na, tb, nb}) best = std::max(best, gapAlong(between, ta, a, tb, b, axis));
  return best;
}

// The largest δ for which the two footprints, each grown by δ in both half extents, stay
// `keep` (m) apart. Growing both boxes by δ narrows the gap along a unit axis n by
// δ·(|t_a·n| + |n_a·n| + |t_b·n| + |n_b·n|), up to 2√2·δ for boxes turned 45° from n (not 2δ),
// and two rectangles are apart by at least `keep` exactly when one of their four edge normals
// says so. Negative if they are not `keep` apart even at δ = 0.
double largestInflation(const Eigen::Vector2d& between, const Eigen::Vector2d& ta, const Footprint& a,
                        const Eigen::Vector2d& tb, const Footprint& b, double keep) {
  const Eigen::Vector2d na(-ta.y(), ta.x()), nb(-tb.y(), tb.x());
  double best = -std::numeric_limits<double>::infinity();
  for (const Eigen::Vector2d& axis : {ta, na, tb, nb}) {
    const double wa = std::abs(ta.dot(axis)) + std::abs(na.dot(axis)), wb = std::abs(tb.dot(axis)) + std::abs(nb.dot(axis));
    best = std::max(best, (gapAlong(between, ta, a, tb, b, axis) - keep) / (wa + wb));
  }
  return best;
}

// A pose in the frame whose origin is `origin` (world frame, m): the offset is taken in double,
// so Bullet sees small coordinates whatever its precision and wherever the vehicles are.
btTransform transformOf(const geometry::Pose2& p, const Eigen::Vector2d& origin) {
  btTransform t;
  t.setIdentity();
  t.setOrigin(btVector3(p.x - origin.x(), p.y - origin.y(), 0));
  t.setRotation(btQuaternion(btVector3(0, 0, 1), p.theta));
  return t;
}

}  // namespace

BulletPlanChecker::BulletPlanChecker(const Team& team, double clearance, double inflationFraction)
    : config_(std::make_unique<btDefaultCollisionConfiguration>()),
      dispatcher_(std::make_unique<btCollisionDispatcher>(config_.get())),
      pairCache_(std::make_unique<btNullPairCache>()),
      broadphase_(std::make_unique<btDbvtBroadphase>(pairCache_.get())),
      world_(std::make_unique<btCollisionWorld>(dispatcher_.get(), broadphase_.get(), config_.get())) {
  if (!(inflationFraction > 0.0 && inflationFraction <= kMaxInflationFraction))
    throw ConfigError("inflation_fraction", "must be in (0, " + std::to_string(kMaxInflationFraction) +
                                                "] (of the smallest half-width), got " + std::to_string(inflationFraction));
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
  // Bodies that start packed (a block) could not be told apart if their inflated boxes met:
  // every motion of either would conflict from the first sample on. The inflation is then the
  // largest δ at which every pair of inflated boxes keeps a fifth of its gap (0.4 of the gap for
  // two boxes side by side, less for boxes turned against each other; see largestInflation),
  // with a floor of 0.1% of the smallest half-width against a zero sampling step. Pairs are
  // found by a sweep along x over the bodies' circumradii.
  {
    struct Body {
      Eigen::Vector2d x, t;
      Footprint fp;
      double r;
    };
    std::vector<Body> bodies;
    auto add = [&](const geometry::Pose2& p, int type) {
      const VehicleType& vt = types[type];
      const Footprint fp{0.5 * vt.length + clearance, 0.5 * vt.width + clearance, 1.0};
      bodies.push_back({p.position(), Eigen::Vector2d(std::cos(p.theta), std::sin(p.theta)), fp, std::hypot(fp.hx, fp.hy)});
    };
    add(team.leaderPose(), team.leaderType());
    for (const auto& f : team.followers()) add(f.pose, f.type);
    std::sort(bodies.begin(), bodies.end(), [](const Body& a, const Body& b) { return a.x.x() < b.x.x(); });
    double rMax = 0.0;
    for (const Body& b : bodies) rMax = std::max(rMax, b.r);
    const double reach = 2.0 * std::sqrt(2.0) * inflation_;  // the most two grown boxes can lose of a gap
    double delta = inflation_;
    for (std::size_t a = 0; a < bodies.size(); ++a)
      for (std::size_t b = a + 1; b < bodies.size() && bodies[b].x.x() - bodies[a].x.x() <= 2.0 * rMax + reach; ++b) {
        const Eigen::Vector2d between = bodies[b].x - bodies[a].x;
        if (between.norm() > bodies[a].r + bodies[b].r + reach) continue;
        const double g = separatingGap(between, bodies[a].t, bodies[a].fp, bodies[b].t, bodies[b].fp);
        if (!(g > 0.0)) continue;  // bodies that start overlapping say nothing of the packing
        delta = std::min(delta, largestInflation(between, bodies[a].t, bodies[a].fp, bodies[b].t, bodies[b].fp, 0.2 * g));
      }
    inflation_ = std::max(delta, 1e-3 * minHalf);
  }
  for (std::size_t k = 0; k < typeOf.size(); ++k) {
    const VehicleType& vt = types[typeOf[k]];
    const double grow = clearance + inflation_;
    auto shape = std::make_unique<btBoxShape>(btVector3(0.5 * vt.length + grow, 0.5 * vt.width + grow, 0.5 * vt.height));
    auto obj = std::make_unique<btCollisionObject>();
    obj->setCollisionShape(shape.get());
    obj->setUserIndex(static_cast<int>(k) - 1);  // −1 leader, i follower i
    // Where the vehicle starts, not all at the origin: the broadphase tests each new box against
    // the ones in it, and a pile of boxes in one place made building the world O(N²).
    const geometry::Pose2 start = k == 0 ? team.leaderPose() : team.followers()[k - 1].pose;
    btTransform at;
    at.setIdentity();
    at.setOrigin(btVector3(static_cast<btScalar>(start.x), static_cast<btScalar>(start.y), 0));
    at.setRotation(btQuaternion(btVector3(0, 0, 1), static_cast<btScalar>(start.theta)));
    obj->setWorldTransform(at);
    world_->addCollisionObject(obj.get());
    // The box's bounding sphere as Bullet's getBoundingSphere computes it (half the diagonal of
    // its AABB, whose half extents are (h − margin) + margin), but in double whatever btScalar
    // is: a radius rounded to float would move the culling and skipping bounds, and with them
    // the first conflict found.
    const double margin = static_cast<double>(shape->getMargin());
    auto withMargin = [margin](double h) { return 2.0 * ((h - margin) + margin); };
    const double ex = withMargin(0.5 * vt.length + grow), ey = withMargin(0.5 * vt.width + grow),
                 ez = withMargin(0.5 * vt.height);
    const double r = std::sqrt(ex * ex + ey * ey + ez * ez) * 0.5;
#ifndef NDEBUG
    {
      btVector3 center;
      btScalar bulletR;
      shape->getBoundingSphere(center, bulletR);
      // The same bits as Bullet's where btScalar is double; rounded to float otherwise.
      assert(sizeof(btScalar) == sizeof(double) ? r == static_cast<double>(bulletR)
                                                : std::abs(r - static_cast<double>(bulletR)) <= 1e-6 * r);
    }
#endif
    radius_.push_back(r);
    const double hx = 0.5 * vt.length + grow, hy = 0.5 * vt.width + grow;
    footprint_.push_back({hx, hy, 1.0 + std::hypot(hx, hy) * vt.limits.K_max});
    shapes_.push_back(std::move(shape));
    objects_.push_back(std::move(obj));
  }
}

BulletPlanChecker::~BulletPlanChecker() {
  for (auto& o : objects_) world_->removeCollisionObject(o.get());
}

template <class PoseFn>
std::optional<std::pair<int, double>> BulletPlanChecker::check(const Team& team, int self, double d0,
                                                               double end, bool extendWindow, bool skipAcquiring,
                                                               double selfRate, std::pair<double, double> selfHold,
                                                               PoseFn&& candidate) {
  ++checks_;
  if (!enabled_) return std::nullopt;
  // g: the largest |dX/dd| of any vehicle over the window. For a curve the window also extends
  // while any other committed curve or a switch still runs (the candidate then sits in its
  // slot, where that curve or a switching follower may pass); a short constant motion is
  // checked over its own horizon only.
  double g = std::max(1.0, selfRate);
  double qMax = 0.0;
  const double uL = std::max(team.leaderControls().u, 1e-9);
  for (std::size_t j = 0; j < team.followers().size(); ++j) {
    const FollowerState& f = team.followers()[j];
    qMax = std::max(qMax, std::abs(f.reference.q));
    if (static_cast<int>(j) == self) continue;
    if (const auto* other = team.acquisition(j)) {
      if (extendWindow) end = std::max(end, other->d0 + other->length);
      g = std::max(g, other->hMax);
    } else if (f.mode == FollowerMode::kAcquiring) {
      g = std::max(g, f.controls.u / uL);
    } else {
      g = std::max(g, team.switchRate(j));  // 0 unless it switches
    }
  }
  if (extendWindow) end = std::max(end, team.switchEndDistance());
  g = std::max(g, 1.0 + qMax * team.admissible().curvatureBound());
  const double step = 2.0 * inflation_ / (g * corner_);
  lastStep_ = step;

  const std::size_t selfSlot = static_cast<std::size_t>(self + 1);  // in objects_, radius_, footprint_
  const int nv = static_cast<int>(team.followers().size()) + 1;  // leader first
  // Cull per window chunk: every vehicle's positions every kCoarse metres of d, boxed over a
  // chunk of kChunk coarse intervals and padded by the distance it can cover between two coarse
  // samples (g·c·kCoarse/2) plus its bounding sphere. Vehicles whose boxes miss the candidate's
  // in a chunk are parked far away for that chunk; a chunk with nobody near is skipped.
  constexpr double kCoarse = 10.0;
  constexpr int kChunk = 4;
  const int coarse = std::max(1, static_cast<int>(std::ceil((end - d0) / kCoarse)));
  // Grid points, each evaluated only when a chunk needs it. The other vehicles' points at
  // d0 + k·kCoarse are kept across checks (the checks of a step share d0) for as long as their
  // Team::predictionStamp is unchanged; the candidate's own and those at the window's end are
  // this check's alone.
  if (&team != gridTeam_ || d0 != gridD0_) {
    gridTeam_ = &team;
    gridD0_ = d0;
    for (GridRow& row : grid_) row.stamp = 0;
  }
  grid_.resize(static_cast<std::size_t>(nv));
  selfGrid_.clear();
  auto rowOf = [&](int v) -> GridRow& {
    GridRow& row = grid_[static_cast<std::size_t>(v + 1)];
    const std::uint64_t stamp = team.predictionStamp(v);
    if (row.stamp != stamp) {
      row.stamp = stamp;
      row.points.clear();
      row.boxes.clear();
    }
    return row;
  };
  auto gridPoint = [&](int v, int k) -> const Eigen::Vector2d& {
    const std::size_t kk = static_cast<std::size_t>(k);
    if (v == self) {
      for (std::size_t m = selfGrid_.size(); m <= kk; ++m) {
        selfGrid_.push_back(candidate(std::min(d0 + static_cast<double>(m) * kCoarse, end)).position());
        ++work_;
      }
      return selfGrid_[kk];
    }
    if (!(d0 + k * kCoarse < end)) {
      ++work_;
      endPoint_ = team.predictPose(v, end).position();
      return endPoint_;
    }
    GridRow& row = rowOf(v);
    for (std::size_t m = row.points.size(); m <= kk; ++m) {
      row.points.push_back(team.predictPose(v, d0 + static_cast<double>(m) * kCoarse).position());
      ++work_;
    }
    return row.points[kk];
  };
  auto pointsBox = [&](int v, int c, Eigen::Vector2d& lo, Eigen::Vector2d& hi) {
    lo.setConstant(std::numeric_limits<double>::infinity());
    hi = -lo;
    for (int k = c * kChunk; k <= std::min((c + 1) * kChunk, coarse); ++k) {
      const Eigen::Vector2d& x = gridPoint(v, k);
      lo = lo.cwiseMin(x);
      hi = hi.cwiseMax(x);
    }
  };
  auto chunkBox = [&](int v, int c, Eigen::Vector2d& lo, Eigen::Vector2d& hi) {
    // Another vehicle's box over a whole chunk inside the window is kept with its points.
    const int last = (c + 1) * kChunk;
    if (v == self || last > coarse || !(d0 + last * kCoarse < end)) {
      pointsBox(v, c, lo, hi);
    } else {
      GridRow& row = rowOf(v);
      while (static_cast<int>(row.boxes.size()) <= c) {
        pointsBox(v, static_cast<int>(row.boxes.size()), lo, hi);
        row.boxes.push_back({lo, hi});
      }
      lo = row.boxes[static_cast<std::size_t>(c)][0];
      hi = row.boxes[static_cast<std::size_t>(c)][1];
    }
    const double pad = 0.5 * g * corner_ * kCoarse + radius_[static_cast<std::size_t>(v + 1)];
    lo.array() -= pad;
    hi.array() += pad;
  };
  auto park = [&](int v) {
    btTransform t;
    t.setIdentity();
    t.setOrigin(btVector3(0, 0, -1e7 - 1e3 * (v + 1)));
    btCollisionObject* obj = objects_[static_cast<std::size_t>(v + 1)].get();
    obj->setWorldTransform(t);
    world_->updateSingleAabb(obj);
  };
  for (int v = -1; v + 1 < nv; ++v)
    if (v != self) park(v);
  // Where the candidate and another vehicle both hold slots whose points lie ahead of the
  // recorded path (on the arc of the leader's current controls), the two move as one rigid body
  // and their gap stays as it is: once found free there, that vehicle is free for the rest of the
  // window (a long window of a team in its slots is otherwise sampled to its end, pair by pair).
  rigidFrom_.assign(static_cast<std::size_t>(nv), std::numeric_limits<double>::infinity());
  rigidFree_.assign(static_cast<std::size_t>(nv), 0);
  if (std::isfinite(selfHold.first)) {
    const double now = team.leaderDistance();
    for (int v = -1; v + 1 < nv; ++v) {
      if (v == self) continue;
      const auto [from, p] = team.slotHeldFrom(v);
      rigidFrom_[static_cast<std::size_t>(v + 1)] = std::max({selfHold.first, from, now - std::min(selfHold.second, p)});
    }
  }
  std::vector<int>& near = near_;
  near.clear();
  std::vector<int>& due = nearDue_;         // per near vehicle: the next sample that must measure it
  std::vector<int>& posedAt = nearPosedAt_;  // per near vehicle: the sample nearPoses_ holds it at
  due.clear();
  btCollisionObject* selfObj = objects_[selfSlot].get();
  const double chunkLength = kChunk * kCoarse;
  const int n = static_cast<int>(std::ceil((end - d0) / step));
  int chunk = -1;
  for (int k = 0; k <= n; ++k) {
    const double d = std::min(d0 + k * step, end);
    const int c = std::min(static_cast<int>((d - d0) / chunkLength), (coarse - 1) / kChunk);
    if (c != chunk) {
      chunk = c;
      for (int v : near) park(v);
      near.clear();
      Eigen::Vector2d selfLo, selfHi;
      chunkBox(self, c, selfLo, selfHi);
      for (int v = -1; v + 1 < nv; ++v) {
        if (v == self) continue;
        if (skipAcquiring && v >= 0 && team.followers()[static_cast<std::size_t>(v)].mode == FollowerMode::kAcquiring) continue;
        if (rigidFree_[static_cast<std::size_t>(v + 1)]) continue;
        Eigen::Vector2d lo, hi;
        chunkBox(v, c, lo, hi);
        if ((lo.array() <= selfHi.array()).all() && (hi.array() >= selfLo.array()).all()) near.push_back(v);
      }
      culled_ += nv - 1 - static_cast<std::int64_t>(near.size());
      nearPoses_.resize(std::max(nearPoses_.size(), near.size()));
      if (near.empty()) {
        // Nobody near in this chunk: jump to its last sample (the first of the next chunk is
        // then boxed with the next chunk).
        const double chunkEnd = d0 + (c + 1) * chunkLength;
        const int last = static_cast<int>(std::ceil((chunkEnd - d0) / step)) - 1;
        if (last > k) k = last;
        continue;
      }
      due.assign(near.size(), k);  // every near vehicle is measured at the chunk's first sample
      posedAt.assign(near.size(), -1);
    }
    if (near.empty()) continue;
    ++samples_;
    ++work_;
    // Conservative advancement, pair by pair: two bodies cannot overlap for the next `clear`
    // metres of d, the larger of two bounds: the bounding spheres of the inflated boxes apart
    // by G, whose centres move at most g per metre of d (G/2g); and the footprints apart by at
    // least F along one of their edge normals (a separating axis), whose points move at most
    // g·c_i (c_i = 1 + ρ_i·K_max,i for a point ρ_i from the centre), F/(g·(c_a + c_b)). Each
    // near vehicle is measured again only at the first sample past its own bound (never past
    // this chunk: new vehicles may be near in the next), and Bullet is asked only at a sample
    // where some pair's bound is not positive, so the samples Bullet sees, and its answers, are
    // those of measuring every pair at every sample.
    const geometry::Pose2 selfPose = candidate(d);
    const Footprint& selfFp = footprint_[selfSlot];
    const Eigen::Vector2d selfT(std::cos(selfPose.theta), std::sin(selfPose.theta));
    const double chunkEnd = d0 + (chunk + 1) * chunkLength;
    const int lastInChunk = static_cast<int>(std::ceil((chunkEnd - d0) / step)) - 1;
    // Bounds reach no further than the chunk's end (nor than the next sample where the window's
    // last samples lie past the last chunk's end: the chunk index is capped).
    const int limit = std::max(lastInChunk, k) + 1;
    int next = limit;
    bool close = false;
    for (std::size_t m = 0; m < near.size(); ++m) {
      if (due[m] > k) {
        next = std::min(next, due[m]);
        continue;
      }
      nearPoses_[m] = team.predictPose(near[m], d);
      posedAt[m] = k;
      ++work_;
      const std::size_t o = static_cast<std::size_t>(near[m] + 1);
      const Eigen::Vector2d between = nearPoses_[m].position() - selfPose.position();
      double clear = (between.norm() - (radius_[selfSlot] + radius_[o])) / (2.0 * g);
      if (clear < (limit - 1 - k) * step) {  // the spheres alone do not clear the pair up to `limit`
        const Footprint& fp = footprint_[o];
        const Eigen::Vector2d t(std::cos(nearPoses_[m].theta), std::sin(nearPoses_[m].theta));
        clear = std::max(clear, separatingGap(between, selfT, selfFp, t, fp) / (g * (selfFp.rate + fp.rate)));
      }
      if (clear > 0.0 && d >= rigidFrom_[o]) {
        rigidFree_[o] = 1;  // apart now, and for good
        due[m] = limit;
      } else if (clear > 0.0) {
        const double skip = std::floor(clear / step);
        due[m] = skip >= limit - 1 - k ? limit : k + static_cast<int>(skip) + 1;
      } else {
        due[m] = k + 1;
        close = true;
      }
      next = std::min(next, due[m]);
    }
    if (!close) {
      k = next - 1;  // the loop's ++k goes on at `next`
      continue;
    }
    // Bullet decides in a frame centred on the candidate, not in world coordinates: 100 km from
    // the origin a float world coordinate is good to 4 mm only, a float offset of a few body
    // lengths to a micrometre, so single and double precision give the same answers.
    const Eigen::Vector2d frame = selfPose.position();
    selfObj->setWorldTransform(transformOf(selfPose, frame));
    world_->updateSingleAabb(selfObj);
    for (std::size_t m = 0; m < near.size(); ++m) {
      if (posedAt[m] != k) {  // cleared by an earlier bound, but placed with the others
        nearPoses_[m] = team.predictPose(near[m], d);
        ++work_;
      }
      btCollisionObject* obj = objects_[static_cast<std::size_t>(near[m] + 1)].get();
      obj->setWorldTransform(transformOf(nearPoses_[m], frame));
      world_->updateSingleAabb(obj);
    }
    work_ += kContactWork * (static_cast<std::int64_t>(near.size()) + 1);
    AnyPenetration cb;
    cb.self = selfObj;
    world_->contactTest(selfObj, cb);
    if (cb.other != -2) return std::make_pair(cb.other, d);
    for (std::size_t m = 0; m < near.size(); ++m) {
      const std::size_t o = static_cast<std::size_t>(near[m] + 1);
      if (d >= rigidFrom_[o]) {
        rigidFree_[o] = 1;  // Bullet found the pair apart, and they move as one from here
        due[m] = limit;
      }
    }
    next = limit;
    for (std::size_t m = 0; m < near.size(); ++m) next = std::min(next, due[m]);
    k = next - 1;
  }
  return std::nullopt;
}

std::optional<std::pair<int, double>> BulletPlanChecker::firstConflict(const Team& team, std::size_t follower,
                                                                       const control::AcquisitionPlan& plan) {
  // The slot the curve ends in (a staging slot for the first segment of a two-part approach).
  const Slot target{plan.p, plan.q};
  const double d1 = plan.d0 + plan.length;
  // The candidate: on its curve, then in its slot.
  return check(team, static_cast<int>(follower), plan.d0, d1, true, false, std::max(plan.hMax, 1.0 + std::abs(target.q) * team.admissible().curvatureBound()),
               std::make_pair(d1, target.p), [&](double d) { return d <= d1 ? plan.poseAt(d) : team.slotPose(d + target.p, target.q); });
}

std::optional<std::pair<int, double>> BulletPlanChecker::firstConflictMotion(const Team& team, std::size_t follower,
                                                                             const control::Controls& c, double horizon) {
  const double d0 = team.leaderDistance();
  const double uL = std::max(team.leaderControls().u, 1e-9);
  const geometry::Pose2 start = team.followers()[follower].pose;
  return check(team, static_cast<int>(follower), d0, d0 + horizon, false, false, c.u / uL, kNoSlot,
               [&](double d) { return geometry::advanceArc(start, c.K, c.u * (d - d0) / uL); });
}

std::optional<std::pair<int, double>> BulletPlanChecker::firstConflictLeader(const Team& team, const control::Controls& c,
                                                                             double horizon) {
  const double d0 = team.leaderDistance();
  const geometry::Pose2 start = team.leaderPose();
  return check(team, -1, d0, d0 + horizon, false, false, 1.0, kNoSlot,
               [&](double d) { return geometry::advanceArc(start, c.K, d - d0); });
}

std::optional<std::pair<int, double>> BulletPlanChecker::firstConflictPredicted(const Team& team, std::size_t follower,
                                                                                double end) {
  const double d0 = team.leaderDistance();
  const FollowerState& f = team.followers()[follower];
  const double rate = std::max(team.switchRate(follower), 1.0 + std::abs(f.reference.q) * team.admissible().curvatureBound());
  return check(team, static_cast<int>(follower), d0, std::max(end, d0), false, true, rate, kNoSlot,
               [&](double d) { return team.predictPose(static_cast<int>(follower), d); });
}

}  // namespace FORMATIONS_BULLET_PRECISION_NAMESPACE
}  // namespace formations::bullet
