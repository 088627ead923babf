#pragma once
/// @file
/// The leader's past path, indexed by its arc length.
#include <formations/geometry/pose.h>

#include <cassert>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

namespace formations::geometry {

/// One exact piece of the leader's path: an arc of constant curvature.
struct PathSegment {
  double s0 = 0.0;      ///< leader arc length at the segment's start, m
  Pose2 start;          ///< leader pose at s0, world frame
  double K = 0.0;       ///< curvature, 1/m (positive turns left)
  double length = 0.0;  ///< arc length, m (>= 0)
  double u = 0.0;       ///< leader speed while driving it, m/s

  /// Arc length at the segment's end, m.
  double endS() const noexcept { return s0 + length; }
  /// Pose at arc length s (m); exact for any s, also outside [s0, endS()].
  Pose2 poseAt(double s) const noexcept;
};

/// A point in curvilinear coordinates relative to a LeaderPath.
struct Curvilinear {
  double s = 0.0;  ///< arc length of the projection point on the path, m
  double q = 0.0;  ///< signed offset along the path's left normal at s, m
};

/// The leader's past path as a sequence of exact arcs, indexed by arc length (m).
/// Before its first retained segment the path is the straight line along that segment's
/// starting heading (the leader drove straight before t = 0; docs/paper-notes.md, Conventions).
/// History is kept in a ring buffer, so trimming and appending allocate nothing once the
/// retained length has reached its steady size.
class LeaderPath {
 public:
  /// Absolute index of a segment (it stays valid while the segment is retained).
  using Index = std::int64_t;

  /// A path that so far is only the straight prehistory through `start` (world frame) at arc
  /// length `s0` (m).
  explicit LeaderPath(const Pose2& start = {}, double s0 = 0.0);

  /// Appends an arc of curvature K (1/m) and length L (m, >= 0) driven at speed u (m/s).
  void append(double K, double L, double u);
  /// Drops every segment that ends at or before arc length s (m); the path before the first
  /// retained segment becomes its straight extension.
  void trimBefore(double s) noexcept;

  /// Arc length of the newest point, m.
  double endS() const noexcept { return endS_; }
  /// Pose at the newest point (the leader's current pose), world frame.
  const Pose2& endPose() const noexcept { return endPose_; }
  /// Arc length where the retained segments begin (m); before it the path is a straight line.
  double beginS() const noexcept { return count_ ? at(first_).s0 : endS_; }

  /// Number of retained segments.
  std::size_t size() const noexcept { return count_; }
  /// Absolute index of the oldest retained segment.
  Index firstIndex() const noexcept { return first_; }
  /// One past the absolute index of the newest segment.
  Index endIndex() const noexcept { return first_ + static_cast<Index>(count_); }
  /// The segment with absolute index i; firstIndex()-1 is the straight prehistory (it has
  /// length 0 and is valid for every s <= beginS()); endIndex() is the straight extension
  /// beyond endS() (only for extrapolation).
  PathSegment segment(Index i) const noexcept;
  /// The retained segment with absolute index i, firstIndex() <= i < endIndex(): segment(i)
  /// without its copy and its checks, for hot loops.
  const PathSegment& retained(Index i) const noexcept {
    assert(i >= first_ && i < endIndex());
    return at(i);
  }
  /// Absolute index of the segment containing arc length s (m) in O(log n): the newest one
  /// with s0 <= s, firstIndex()-1 when s lies before every retained segment.
  Index find(double s) const noexcept;
  /// As find(s), walking forward from `hint` when it is valid (amortised O(1) for increasing s).
  Index find(double s, Index hint) const noexcept {
    if (hint < first_ || hint >= endIndex() || at(hint).s0 > s) return findFrom(s, hint);
    while (hint + 1 < endIndex() && at(hint + 1).s0 <= s) ++hint;
    return hint;
  }

  /// Pose of the path at arc length s (m), world frame; straight before beginS() and after endS().
  Pose2 poseAt(double s) const noexcept;
  /// Curvature at arc length s (m), 1/m; 0 outside the retained segments.
  double curvatureAt(double s) const noexcept;
  /// Position of the point with curvilinear coordinates (s, q) (Eq. 3 of the paper, exact form
  /// of docs/paper-notes.md): γ(s) + q·n(s), world frame, m.
  Eigen::Vector2d pointAt(double s, double q) const noexcept;

  /// The projection of `point` (world, m) onto the path between arc lengths sMin and sMax: the
  /// path point whose normal passes through `point`, on the side where N = 1 − q·K > 0, with the
  /// smallest |q|. Exact per segment. std::nullopt when no normal within [sMin, sMax] does.
  std::optional<Curvilinear> project(const Eigen::Vector2d& point, double sMin,
                                     double sMax) const noexcept;

  /// Bytes held by the segment buffer (capacity, not size).
  std::size_t memoryBytes() const noexcept { return buffer_.capacity() * sizeof(PathSegment); }

 private:
  const PathSegment& at(Index i) const noexcept {
    return buffer_[static_cast<std::size_t>(i) & (buffer_.size() - 1)];
  }
  PathSegment& at(Index i) noexcept {
    return buffer_[static_cast<std::size_t>(i) & (buffer_.size() - 1)];
  }
  void grow(std::size_t minCapacity);
  Index findFrom(double s, Index hint) const noexcept;

  std::vector<PathSegment> buffer_;  // power-of-two ring, indexed by absolute index
  Index first_ = 0;
  std::size_t count_ = 0;
  Pose2 origin_;  // start of the straight prehistory when no segment is retained
  double endS_ = 0.0;
  Pose2 endPose_;
};

}  // namespace formations::geometry
