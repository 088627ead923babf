#pragma once
/// @file
/// Acquiring a slot from any pose: Hermite curves in the leader's frame (Eqs. 12–14).
#include <formations/control/admissible.h>
#include <formations/control/limits.h>
#include <formations/geometry/leader_path.h>

#include <optional>

namespace formations::control {

/// The cubic Hermite curve of Eq. 12 in metres: C(τ) = h00·P1 + h01·P4 + h10·T1 + h11·T4 with
/// T = Δd·R, so that C = Δd·H and dC/dd = H'(τ). World frame (the leader's frame at the start
/// of the acquisition, fixed in the world once planned).
struct HermiteCurve {
  /// P1: start point, world frame, m (the follower's position when planned); P4: end point, m.
  Eigen::Vector2d P1{0, 0}, P4{0, 0};  ///< end points, m
  /// T1: start tangent dC/dτ, world frame, m (along the follower's heading); T4: end tangent, m.
  Eigen::Vector2d T1{0, 0}, T4{0, 0};  ///< end tangents dC/dτ, m

  /// C(τ), m.
  Eigen::Vector2d point(double tau) const noexcept;
  /// dC/dτ, m.
  Eigen::Vector2d tangent(double tau) const noexcept;
  /// d²C/dτ², m.
  Eigen::Vector2d second(double tau) const noexcept;
};

/// Eqs. 13–14 for a curve C(τ) traversed while the leader covers Δd = `length` metres:
/// u = u_L·|H'|, K = (H'×H'')/(Δd·|H'|³) with H = C/Δd. std::nullopt where |H'| = 0.
std::optional<Controls> hermiteControls(double uL, const HermiteCurve& curve, double length, double tau) noexcept;

/// A committed acquisition: the follower drives `curve` while the leader goes from d0 to
/// d0 + length, then holds `target` in static formation.
struct AcquisitionPlan {
  /// The curve the follower drives, world frame, m (Eq. 12).
  HermiteCurve curve;
  double d0 = 0.0;       ///< leader distance at the start, m
  double length = 1.0;   ///< Δd, m
  double KL = 0.0;       ///< leader curvature the target prediction assumed, 1/m
  double hMin = 1.0;     ///< min of |H'| over the curve (follower speed / leader speed)
  double hMax = 1.0;     ///< max of |H'|
  double r1Scale = 1.0;  ///< factor on the speed-continuous |R1|
  double r4Scale = 1.0;  ///< factor on the speed-continuous |R4|
  double p = 0.0;        ///< slot the curve ends in: along the leader's path, m
  double q = 0.0;        ///< slot the curve ends in: offset from the leader's path, m

  /// Pose on the curve at leader distance d (m), world frame; clamped to the ends.
  geometry::Pose2 poseAt(double d) const noexcept;
};

/// What planAcquisition needs to know.
struct AcquisitionRequest {
  geometry::Pose2 follower;     ///< current follower pose, world
  double followerSpeed = 0.0;   ///< current follower speed, m/s (R1 keeps it continuous)
  VehicleLimits limits;         ///< the follower's limits
  /// Target slot p, curvilinear along the leader's path, m (<= 0: behind the leader); q below.
  double p = 0.0, q = 0.0;      ///< target slot, m
  double uL = 1.0;              ///< leader speed now, m/s (the plan must admit it)
  double KL = 0.0;              ///< leader curvature now, 1/m (the prediction holds it)
  double minLength = 1.0;       ///< shortest Δd to consider, m
  double maxLength = 1e5;       ///< longest Δd to consider, m
  double r1Scale = 1.0;         ///< factor on |R1| (collision resolution may reshape)
  double r4Scale = 1.0;         ///< factor on |R4|
};

/// Plans the shortest Hermite acquisition (up to the scan's resolution, refined by bisection)
/// whose controls stay inside the follower's limits at every τ (checked at 256 points, with a
/// relative margin) and admit the current leader speed. P1/R1 come from the follower's actual
/// pose; P4/R4 from the slot at d + Δd + p on the leader's path: the recorded path where that
/// lies behind the leader, the arc of curvature K_L ahead of it otherwise. |R1| = u_f/u_L and
/// |R4| = N1 keep the speed continuous at both ends (docs/paper-notes.md). std::nullopt if no Δd works.
std::optional<AcquisitionPlan> planAcquisition(const geometry::LeaderPath& path, const AcquisitionRequest& request) noexcept;

/// Where a slot (p, q) will be when the leader has covered `length` metres beyond the end of
/// `path`: on the recorded path if d + length + p lies behind the leader now, else on the arc of
/// curvature K_L ahead of it. Returns the slot's pose (heading along the path) and sets N1 to
/// 1 − q·K there.
geometry::Pose2 predictedSlot(const geometry::LeaderPath& path, double KL, double length, double p, double q,
                              double* N1 = nullptr) noexcept;

/// The relative margin inside the limits that plans keep (their extremes are sampled).
inline constexpr double kAcquisitionMargin = 1e-3;

}  // namespace formations::control
