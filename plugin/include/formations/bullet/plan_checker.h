#pragma once
/// @file
/// Collision checking of acquisition curves with Bullet's collision world.
#include <formations/bullet/precision.h>
#include <formations/plan_checker.h>
#include <formations/team.h>

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

class btBoxShape;
class btCollisionObject;
class btCollisionWorld;
class btCollisionConfiguration;
class btCollisionDispatcher;
class btBroadphaseInterface;
class btOverlappingPairCache;

namespace formations::bullet {
inline namespace FORMATIONS_BULLET_PRECISION_NAMESPACE {

/// A vehicle's inflated box seen from above, as the checker's conservative advancement uses it.
struct Footprint {
  double hx = 0.0;    ///< half extent along the heading, m
  double hy = 0.0;    ///< half extent across the heading, m
  double rate = 1.0;  ///< 1 + (corner distance)·K_max: its points' speed per unit speed of its centre
};

/// Checks a candidate acquisition curve against every other vehicle's predicted motion
/// (Team::predictPose: committed curves, slots, the leader's arc, current controls) over the
/// whole window of the curve, with Bullet's own collision world (dbvt broadphase, then the
/// box–box narrowphase), one collision object per vehicle.
///
/// Sampling: poses are sampled along the shared clock d (leader distance) every `step` metres.
/// A point of vehicle i moves at most g·c·step/2 between a sample and any d within half a step
/// of it, where g bounds every vehicle's |dX/dd| over the window (hMax of committed curves,
/// N = 1 + |q|·K_c for slots, the largest Q of a switch profile, 1 for the leader, u/u_L for
/// vehicles driven by time) and
/// c = max(1 + r·K_max) covers the sweep of a body's corners as it turns. Every box is inflated
/// by a fixed amount δ (a fraction of the smallest half-width), and the step is chosen per check
/// as 2δ/(g·c); so two bodies that overlap anywhere between samples overlap, inflated, at the
/// nearest sample: no overlap slips through. The price is a conservative δ-wide clearance.
///
/// Culling per chunk of the window: every vehicle's positions every `kCoarse` metres of d are
/// boxed over chunks of a few coarse intervals, padded by the distance it can cover between two
/// coarse samples plus its bounding sphere, and compared with the candidate's box in that chunk;
/// vehicles whose boxes do not meet are parked far away for the chunk, and chunks with nobody
/// near are not sampled at all, so the per-sample work (Bullet's broadphase and narrowphase) is
/// only for the vehicles that can be near at that part of the window. The other vehicles' grid
/// positions are kept from check to check (a step's checks share the window's start) until
/// Team::predictionStamp says that vehicle's prediction changed. Within a chunk, samples
/// where the inflated boxes' bounding spheres are apart by G skip the next G/(2g) metres of d
/// (conservative advancement: no centre moves faster than g), so Bullet is asked only where
/// two bodies can touch. Where the candidate holds its slot and another vehicle holds one too
/// (Team::slotHeldFrom), both on the arc of the leader's current controls, the two move as one
/// rigid body: once found apart there, that vehicle is not sampled again in this check, so a
/// long window (another follower's long curve) costs no more than the part where things move.
///
/// Precision: every pose, bound and cull is computed in double; Bullet is asked in a frame
/// centred on the candidate's pose at each sample (offsets taken in double), so its
/// coordinates are a few body lengths whatever the distance from the origin, and the bounding
/// spheres are computed in double. The single-precision adapter so gives the answers of the
/// double one in the tests (FarFromOrigin, 100 km out) and in every shipped scenario; Bullet's
/// float box–box test can still decide a pair that touches to within its rounding (µm)
/// differently, which changes the packed-cars planning benchmark (docs: README, Performance).
class BulletPlanChecker final : public PlanChecker {
 public:
  /// Builds the checker's collision world for `team`'s vehicles. `clearance` (m) is added to
  /// every box as a safety distance (0: bodies may touch but not overlap). The inflation δ is
  /// `inflationFraction` of the smallest half-width, or less where vehicles start packed: the
  /// largest δ at which every two inflated boxes keep a fifth of the gap between their
  /// footprints (0.4 of it for boxes side by side, down to 0.28 for boxes turned 45° against
  /// each other), at least 0.1% of the smallest half-width, so that inflated boxes do not meet
  /// from the first sample on. Throws ConfigError unless `inflationFraction` lies in
  /// (0, kMaxInflationFraction].
  explicit BulletPlanChecker(const Team& team, double clearance = 0.0, double inflationFraction = kDefaultInflationFraction);
  ~BulletPlanChecker() override;
  BulletPlanChecker(const BulletPlanChecker&) = delete;
  BulletPlanChecker& operator=(const BulletPlanChecker&) = delete;

  std::optional<std::pair<int, double>> firstConflict(const Team& team, std::size_t follower,
                                                      const control::AcquisitionPlan& plan) override;
  std::optional<std::pair<int, double>> firstConflictMotion(const Team& team, std::size_t follower,
                                                            const control::Controls& c, double horizon) override;
  std::optional<std::pair<int, double>> firstConflictLeader(const Team& team, const control::Controls& c,
                                                            double horizon) override;
  /// Checks follower `follower`'s own predicted motion (a switch profile) up to `end`, against
  /// the leader and every follower that is not acquiring.
  std::optional<std::pair<int, double>> firstConflictPredicted(const Team& team, std::size_t follower, double end) override;

  /// Candidate curves checked so far.
  std::int64_t checks() const noexcept { return checks_; }
  /// Pose evaluations plus kContactWork per contact query, so far (deterministic).
  std::int64_t work() const noexcept override { return work_; }
  /// Samples of the candidate's motion at which some near vehicle was measured, so far.
  std::int64_t samples() const noexcept { return samples_; }
  /// Vehicles left out of per-sample queries by the swept-box cull, summed over checks.
  std::int64_t culled() const noexcept { return culled_; }
  /// Sample spacing (m of leader distance) of the last check.
  double lastStep() const noexcept { return lastStep_; }
  /// The inflation δ of every box, m.
  double inflation() const noexcept { return inflation_; }
  /// Turns checking off (every candidate passes): for demonstrating what checking prevents.
  void setEnabled(bool enabled) noexcept { enabled_ = enabled; }

 private:
  template <class PoseFn>
  std::optional<std::pair<int, double>> check(const Team& team, int self, double d0, double end,
                                              bool extendWindow, bool skipAcquiring, double selfRate,
                                              std::pair<double, double> selfHold, PoseFn&& candidate);

  std::unique_ptr<btCollisionConfiguration> config_;
  std::unique_ptr<btCollisionDispatcher> dispatcher_;
  // A btNullPairCache: the checker only asks contactTest, which walks the broadphase tree, so
  // no pair is ever needed. Keeping them cost O(N²) pairs (every box starts at the origin) and
  // made teardown O(N²): each removal scanned them all.
  std::unique_ptr<btOverlappingPairCache> pairCache_;
  std::unique_ptr<btBroadphaseInterface> broadphase_;
  std::unique_ptr<btCollisionWorld> world_;
  std::vector<std::unique_ptr<btBoxShape>> shapes_;          // per vehicle (inflated)
  std::vector<std::unique_ptr<btCollisionObject>> objects_;  // leader first, then followers
  double inflation_ = 1.0;  // δ, m
  double corner_ = 1.0;     // c = max(1 + r·K_max)
  double lastStep_ = 0.0;
  std::vector<int> near_;
  struct GridRow {
    std::uint64_t stamp = 0;              // Team::predictionStamp the points are valid for (0: none)
    std::vector<Eigen::Vector2d> points;  // positions at gridD0_ + k·kCoarse, k = 0, 1, ...
    std::vector<std::array<Eigen::Vector2d, 2>> boxes;  // lower and upper corner over chunk 0, 1, ... (unpadded)
  };
  std::vector<GridRow> grid_;             // per vehicle (leader first): its points on the cull grid
  const Team* gridTeam_ = nullptr;        // the team and window start grid_ holds points for
  double gridD0_ = 0.0;
  std::vector<Eigen::Vector2d> selfGrid_; // scratch: the candidate's points on the cull grid
  Eigen::Vector2d endPoint_;              // scratch: a vehicle's position at the window's end
  std::vector<geometry::Pose2> nearPoses_;  // scratch: poses of the near vehicles at a sample
  std::vector<int> nearDue_;                // scratch: per near vehicle, the next sample that measures it
  std::vector<int> nearPosedAt_;            // scratch: per near vehicle, the sample nearPoses_ holds it at
  std::vector<double> rigidFrom_;           // scratch: per vehicle, the d from which it and the candidate move as one body
  std::vector<char> rigidFree_;             // scratch: per vehicle, found free of the candidate where both move as one body
  std::vector<double> radius_;           // bounding-sphere radius of every inflated box, m
  std::vector<Footprint> footprint_;     // every inflated box seen from above
  std::int64_t culled_ = 0;
  bool enabled_ = true;
  std::int64_t checks_ = 0;
  std::int64_t samples_ = 0;
  std::int64_t work_ = 0;
};

}  // namespace FORMATIONS_BULLET_PRECISION_NAMESPACE
}  // namespace formations::bullet
