#pragma once
/// @file
/// Clearance of a static formation behind a turning leader: the largest leader curvature at
/// which no two vehicles' footprints meet.
#include <limits>
#include <vector>

namespace formations::control {

/// The gap (m) the team's clearance bound keeps between footprints: Team inflates each
/// footprint by half of it on every side, so that at the bound bodies do not touch to rounding
/// (a collision check of exactly touching boxes reports overlaps of 1e-12 m).
inline constexpr double kClearanceGap = 1e-3;

/// One vehicle of a formation as the clearance bound sees it: its slot (the leader: (0, 0)) and
/// its footprint, a length × width box along the path heading at its slot.
struct ClearanceMember {
  double p = 0.0;       ///< curvilinear arc-length offset, m
  double q = 0.0;       ///< curvilinear lateral offset, m (left positive)
  double length = 0.0;  ///< footprint extent along the heading, m
  double width = 0.0;   ///< footprint extent across the heading, m
};

/// Pose of the point at slot (p, q) behind a leader at the origin heading along +x whose whole
/// path has the constant curvature K (1/m), and the path heading there (rad).
struct ClearancePose {
  double x = 0.0;      ///< m, leader frame
  double y = 0.0;      ///< m, leader frame
  double theta = 0.0;  ///< path heading at the slot, rad
};
/// The slot pose above (closed form, exact for K = 0 too).
ClearancePose slotPoseOnArc(double p, double q, double K) noexcept;

/// Whether the footprints of `a` and `b` overlap (interiors meet) when the leader's path is an
/// arc of constant curvature K (1/m), each body heading along the path at its slot.
bool footprintsOverlap(const ClearanceMember& a, const ClearanceMember& b, double K) noexcept;

/// A clearance bound and the pair that binds it.
struct ClearanceBound {
  /// The largest Kc (1/m, <= the search limit) such that for every constant leader curvature K
  /// with |K| <= Kc no two members' footprints overlap; infinity when none meet up to the limit.
  double K = std::numeric_limits<double>::infinity();
  int a = -1;  ///< one member of the binding pair (an index into the members given); −1 when none binds
  int b = -1;  ///< the other member of the binding pair; −1 when none binds
  double contactK = 0.0;  ///< the signed curvature just above Kc at which they meet, 1/m
};

/// The clearance bound of `members` searched over |K| <= kSearch (1/m). Members that overlap
/// at K = 0 bind it with Kc = 0. Curvilinear coordinates compress the inside of a turn (two
/// slots at the same q and Δp apart are (1 − q·K)·Δp apart along the slot curve) and the bodies
/// turn with the path (by K·Δp relative to each other); both are in the exact poses used.
/// A constant curvature is the worst case for two slots at the same q (Schur's comparison
/// theorem: a curve whose curvature never exceeds an arc's has a chord no shorter).
/// The search is exact up to 1e-12 relative: it marches K with steps that the boxes' separation
/// (a lower bound of their distance) and a bound on their relative motion per unit K make safe,
/// so no contact between two steps is missed.
/// With `skipOverlapping`, pairs that overlap at K = 0 are left out instead.
/// Pairs that cannot meet within the search are culled by p and q, so a formation of many rows
/// costs about as many pair checks as it has near neighbours.
ClearanceBound clearanceBound(const std::vector<ClearanceMember>& members, double kSearch, bool skipOverlapping = false);

namespace detail {
/// clearanceBound without culling in q: every pair within reach along p is checked, in the same
/// order, so the result (bound, pair and bits) is the same; for tests and benchmarks.
ClearanceBound clearanceBoundEveryPair(const std::vector<ClearanceMember>& members, double kSearch,
                                       bool skipOverlapping = false);
}  // namespace detail

}  // namespace formations::control
