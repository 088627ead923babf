#include <formations/geometry/arc.h>
#include <formations/geometry/leader_path.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace formations::geometry {
namespace {

constexpr double kTwoPi = 6.28318530717958647692;

Eigen::Vector2d rotate(const Eigen::Vector2d& v, double theta) {
  const double c = std::cos(theta), s = std::sin(theta);
  return {c * v.x() - s * v.y(), s * v.x() + c * v.y()};
}

}  // namespace

Pose2 PathSegment::poseAt(double s) const noexcept { return advanceArc(start, K, s - s0); }

LeaderPath::LeaderPath(const Pose2& start, double s0) : origin_(start), endS_(s0), endPose_(start) {}

void LeaderPath::grow(std::size_t minCapacity) {
  std::size_t cap = 16;
  while (cap < minCapacity || cap < 2 * buffer_.size()) cap *= 2;
  std::vector<PathSegment> next(cap);
  for (Index i = first_; i < endIndex(); ++i) next[static_cast<std::size_t>(i) & (cap - 1)] = at(i);
  buffer_.swap(next);
}

void LeaderPath::append(double K, double L, double u) {
  assert(L >= 0.0 && std::isfinite(K) && std::isfinite(L));
  if (count_ + 1 > buffer_.size()) grow(count_ + 1);
  at(endIndex()) = PathSegment{endS_, endPose_, K, L, u};
  ++count_;
  endPose_ = advanceArc(endPose_, K, L);
  endS_ += L;
}

void LeaderPath::trimBefore(double s) noexcept {
  // The newest segment always stays, so the prehistory never replaces a part of the path
  // that a follower at p <= 0 can still need.
  while (count_ > 1 && at(first_).endS() <= s) {
    origin_ = at(first_ + 1).start;
    ++first_;
    --count_;
  }
}

PathSegment LeaderPath::segment(Index i) const noexcept {
  if (count_ == 0 || i < first_) {
    const Pose2 start = count_ ? at(first_).start : endPose_;
    return PathSegment{beginS(), start, 0.0, 0.0, 0.0};
  }
  if (i >= endIndex()) return PathSegment{endS_, endPose_, 0.0, 0.0, 0.0};
  return at(i);
}

LeaderPath::Index LeaderPath::find(double s) const noexcept {
  if (count_ == 0 || s < at(first_).s0) return first_ - 1;
  Index lo = first_, hi = endIndex() - 1;  // invariant: at(lo).s0 <= s
  while (lo < hi) {
    const Index mid = lo + (hi - lo + 1) / 2;
    if (at(mid).s0 <= s) lo = mid; else hi = mid - 1;
  }
  return lo;
}

LeaderPath::Index LeaderPath::findFrom(double s, Index hint) const noexcept {
  if (hint < first_ - 1 || hint >= endIndex() || (hint >= first_ && at(hint).s0 > s)) return find(s);
  while (hint + 1 < endIndex() && at(hint + 1).s0 <= s) ++hint;
  return hint;
}

Pose2 LeaderPath::poseAt(double s) const noexcept {
  if (s >= endS_) return advanceArc(endPose_, 0.0, s - endS_);
  return segment(find(s)).poseAt(s);
}

double LeaderPath::curvatureAt(double s) const noexcept {
  if (count_ == 0 || s < beginS() || s >= endS_) return 0.0;
  return at(find(s)).K;
}

Eigen::Vector2d LeaderPath::pointAt(double s, double q) const noexcept {
  const PathSegment seg = s >= endS_ ? segment(endIndex()) : segment(find(s));
  return seg.start.position() + rotate(arcOffset(seg.K, s - seg.s0, q), seg.start.theta);
}

std::optional<Curvilinear> LeaderPath::project(const Eigen::Vector2d& point, double sMin,
                                               double sMax) const noexcept {
  std::optional<Curvilinear> best;
  auto consider = [&](const PathSegment& seg, double lo, double hi) {
    // lo/hi: the part of the segment's own arc-length range that may hold the foot.
    lo = std::max(lo, sMin);
    hi = std::min(hi, sMax);
    if (lo > hi) return;
    const Eigen::Vector2d local = rotate(point - seg.start.position(), -seg.start.theta);
    const double a = local.x(), b = local.y();
    auto accept = [&](double sigma) {
      const double s = seg.s0 + sigma;
      if (s < lo || s > hi) return;
      const double phi = seg.K * sigma;
      const Eigen::Vector2d foot = arcOffset(seg.K, sigma, 0.0);
      const double q = (local - foot).dot(Eigen::Vector2d(-std::sin(phi), std::cos(phi)));
      if (1.0 - q * seg.K <= 0.0) return;
      if (!best || std::abs(q) < std::abs(best->q)) best = Curvilinear{s, q};
    };
    if (seg.K == 0.0) {
      accept(a);
      return;
    }
    // The foot's direction from the centre of turning is parallel to the point's, with the
    // point on the side where N > 0: φ = atan2(K·a, 1 − K·b), repeated every full turn.
    const double phi0 = std::atan2(seg.K * a, 1.0 - seg.K * b);
    const double turns = std::floor(std::abs(seg.K) * std::max(std::abs(lo - seg.s0), std::abs(hi - seg.s0)) / kTwoPi) + 1.0;
    for (double k = -turns; k <= turns; k += 1.0) accept((phi0 + kTwoPi * k) / seg.K);
  };

  const double inf = std::numeric_limits<double>::infinity();
  if (sMin < beginS()) consider(segment(first_ - 1), -inf, beginS());
  const Index iEnd = std::min(endIndex(), find(sMax) + 1);
  for (Index i = std::max(first_, find(sMin)); i < iEnd; ++i) {
    const PathSegment& seg = at(i);
    consider(seg, seg.s0, seg.endS());
  }
  if (sMax > endS_) consider(segment(endIndex()), endS_, inf);
  return best;
}

}  // namespace formations::geometry
