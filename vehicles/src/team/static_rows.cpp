// Static followers (Eq. 9): the pieces of the leader's path under a projection window, walked
// once per row of followers that share a slot p.
#include "team/motion_kernel.h"

namespace formations {

LimitBounds Team::limitBounds(const control::VehicleLimits& lim) noexcept {
  return {lim, lim.u_min * (1.0 - kLimitSlack), lim.u_max * (1.0 + kLimitSlack), -lim.K_max * (1.0 + kLimitSlack),
          lim.K_max * (1.0 + kLimitSlack)};
}

void Team::advanceStaticRange(ChunkEvents* sink, std::size_t i, const Slot& slot, double da, double db, double uL) noexcept {
  FollowerState& f = followers_[i];
  const LimitBounds lim = limitBounds(spec_.vehicleTypes[f.type].limits);
  Hot& hot = hot_[i];
  hot.cursor = walkStatic(da + slot.p, db + slot.p, hot.cursor, [&](const StaticPiece& piece) {
    applyStaticPiece(sink, i, f.pose, f.controls, slot.q, uL, piece, lim);
  });
}

template <class Fn>
geometry::LeaderPath::Index Team::walkStatic(double sa, double sb, geometry::LeaderPath::Index hint,
                                             Fn&& emit) const noexcept {
  // Eq. 9 makes a follower in its slot move exactly along the slot curve of the leader's
  // recorded path, which pointAt()/poseAt() evaluate in closed form per segment: from the
  // segment's start pose and the arc length s − s0 into it. The follower's pose is integrated
  // (arcs), so three roundings of the recorded path must enter it as they enter that closed
  // form, or they accumulate over a long run (a 24 h soak drifted by 5.8e-4 m):
  //  - arc length: the next segment starts at s0 + length rounded to the grid of s0 (an ulp is
  //    1e-9 m at 8e6 m), so pieces are measured inside the segment and a segment is left at
  //    its own length, not at the rounded s0 + length;
  //  - heading: the path's heading at σ into a segment is θ0 + K·σ rounded (θ is not wrapped,
  //    its ulp grows with every turn of a loop), so the follower turns by the difference of
  //    those rounded values, which keeps an exact follower's heading bit-equal to the path's;
  //  - the heading's rounding at a segment end turns the next segment (and with it the slot at
  //    offset q) about the path point: the follower turns by the same angle about that point.
  // (This relies on a·b + c being rounded twice, as in arc.cpp: no FMA contraction, no -ffast-math.)
  // The pieces depend on the window [sa, sb] only, not on q: every follower of a row (same p)
  // drives the same ones (prepareRows). One sincos per window: the chord directions of its
  // pieces are the first piece's start heading turned by small angles (series, smallSinCos).
  double s = sa;
  auto j = path_.find(s, hint);
  bool first = true;
  double theta0 = 0.0, c0 = 1.0, s0 = 0.0;
  geometry::PathSegment outside;  // the straight prehistory or extension, when j is not retained
  while (s < sb) {
    const bool retained = j >= path_.firstIndex() && j < path_.endIndex();
    if (!retained) outside = path_.segment(j);
    const geometry::PathSegment& seg = retained ? path_.retained(j) : outside;
    const bool last = j + 1 >= path_.endIndex();
    // Arc length where the next segment begins (the prehistory ends where the retained path begins).
    const double segEnd = j < path_.firstIndex() ? path_.beginS() : seg.endS();
    const bool leaves = !last && sb >= segEnd;
    // Arc lengths into the segment (exact differences, Sterbenz); inside one segment
    // b − a equals sb − s.
    const double a = s - seg.s0, b = leaves ? seg.length : sb - seg.s0;
    StaticPiece piece;
    piece.K = seg.K;
    // ℓ < 0 by at most half an ulp of s when the previous step ended past the segment's exact end.
    piece.len = b - a;
    piece.theta = seg.start.theta + seg.K * a;
    piece.dTheta = (seg.start.theta + seg.K * b) - piece.theta;
    if (piece.len != 0.0) {
      const double half = 0.5 * (seg.K * piece.len);
      piece.sincHalf = geometry::sinc(half);
      if (first) {
        theta0 = piece.theta;
        c0 = std::cos(theta0);
        s0 = std::sin(theta0);
        first = false;
      }
      double sr = 0.0, cr = 1.0;
      smallSinCos((piece.theta - theta0) + half, sr, cr);
      piece.c = c0 * cr - s0 * sr;
      piece.s = s0 * cr + c0 * sr;
    }
    if (leaves && seg.K != 0.0) {
      // The next segment's heading θ0 + K·L as rounded, minus its exact value (TwoSum, fma):
      // a turn of some 1e-13 rad about the next segment's start, applied to first order.
      const double turn = seg.K * seg.length, turnError = std::fma(seg.K, seg.length, -turn);
      const double next = seg.start.theta + turn, back = next - seg.start.theta;
      const double sumError = (seg.start.theta - (next - back)) + (turn - back);
      piece.kink = -(sumError + turnError);
      if (piece.kink != 0.0) {
        const Pose2& pivot = path_.retained(j + 1).start;  // j + 1 < endIndex(): not the last
        piece.px = pivot.x;
        piece.py = pivot.y;
      }
    }
    emit(piece);
    if (!leaves) break;
    s = segEnd;
    ++j;
  }
  return j;
}

void Team::prepareRows(double dBegin, double dEnd) noexcept {
  // The pieces of every row for this step, before the followers (and the threads) run: a
  // follower of a row only applies them (advanceRange), with the same bits as walking its
  // own window. Only where rows are shared; a formation of distinct p's walks per follower.
  const std::size_t n = followers_.size();
  if (!rows_.valid) {
    // Only when slots have changed (a switch or an acquisition ended): this allocates.
    std::vector<double> ps;
    ps.reserve(n);
    for (const Hot& hot : hot_) ps.push_back(hot.slot.p);
    std::sort(ps.begin(), ps.end());
    ps.erase(std::unique(ps.begin(), ps.end()), ps.end());
    rows_.rows.clear();
    rows_.rows.shrink_to_fit();
    rows_.rows.reserve(ps.size());
    for (double p : ps) rows_.rows.push_back(StaticRow{p, 0, 0, path_.find(dBegin + p)});
    rows_.rowOf.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const double p = hot_[i].slot.p;
      const auto it = std::lower_bound(rows_.rows.begin(), rows_.rows.end(), p, [](const StaticRow& r, double v) { return r.p < v; });
      rows_.rowOf[i] = static_cast<std::uint32_t>(it - rows_.rows.begin());
    }
    rows_.pieces.reserve(4 * rows_.rows.size());
    rows_.valid = true;
  }
  rows_.active = n >= 4 && 2 * rows_.rows.size() <= n;
  if (!rows_.active) return;
  rows_.typeBounds.resize(spec_.vehicleTypes.size());
  for (std::size_t k = 0; k < rows_.typeBounds.size(); ++k) rows_.typeBounds[k] = limitBounds(spec_.vehicleTypes[k].limits);
  rows_.pieces.clear();
  for (StaticRow& r : rows_.rows) {
    r.first = rows_.pieces.size();
    r.cursor = walkStatic(dBegin + r.p, dEnd + r.p, r.cursor, [&](const StaticPiece& piece) { rows_.pieces.push_back(piece); });
    r.count = rows_.pieces.size() - r.first;
    // The heading an exact follower of the row ends the step with, for FollowerState::cosTheta.
    r.thetaEnd = std::numeric_limits<double>::quiet_NaN();
    if (r.count > 0) {
      const StaticPiece& back = rows_.pieces.back();
      r.thetaEnd = back.theta + back.dTheta;
      r.cosEnd = std::cos(r.thetaEnd);
      r.sinEnd = std::sin(r.thetaEnd);
    }
  }
}

}  // namespace formations
