#pragma once
// The gate of follower motion (Team::drive) and one piece of a static follower's step
// (Team::applyStaticPiece), inline for the loops that call them per follower and piece.
#include "team/internal.h"

namespace formations {

template <class Exact>
inline void Team::drive(ChunkEvents* sink, std::size_t i, Pose2& pose, Controls& controls, const Controls& c, double time,
                        const LimitBounds& lim, Exact&& exact) noexcept {
  // Every control law is meant to stay inside the limits (the admissible set, the checked
  // switch and acquisition plans), but a plan is checked at samples and the leader's speed is
  // chosen from sampled ranges: between samples a piece may leave the limits by a little. The
  // guarantee is this gate, not those checks.
  const Controls inside = control::clampToLimits(lim.exact, c);
  if (c.u >= lim.uLo && c.u <= lim.uHi && c.K >= lim.kLo && c.K <= lim.kHi) {
    exact(pose);  // inside up to rounding: the producer's own motion, bit for bit
  } else {
    report(sink, EventKind::kFollowerClamped, static_cast<int>(i), c.u, c.K);
    hot_[i].exact = false;
    pose = geometry::advanceArc(pose, inside.K, inside.u * time);
  }
  controls = inside;
  if (!lim.exact.admits(inside, 0.0)) report(sink, EventKind::kLimitViolation, static_cast<int>(i), inside.u, inside.K);
}

inline void Team::applyStaticPiece(ChunkEvents* sink, std::size_t i, Pose2& pose, Controls& controls, double q, double uL,
                                   const StaticPiece& piece, const LimitBounds& lim) noexcept {
  if (piece.len != 0.0) {
    // Eq. 9 over one piece of constant leader curvature K: an exact arc of curvature K/N and
    // length N·ℓ (turn K·ℓ), which keeps the follower at (p, q) for any past path.
    const double N = control::speedRatio(q, piece.K);
    if (N > 0.0) {
      const Controls c{uL * N, piece.K / N};
      drive(sink, i, pose, controls, c, piece.len / uL, lim, [&](Pose2& at) {
        const double chord = (piece.len * N) * piece.sincHalf;
        double dx = piece.c, dy = piece.s;
        // A follower whose heading is not the path's (it acquired its slot, or was disturbed):
        // the chord direction turned by the difference.
        const double off = at.theta - piece.theta;
        if (off != 0.0) {
          double so = 0.0, co = 1.0;
          smallSinCos(off, so, co);
          dx = piece.c * co - piece.s * so;
          dy = piece.s * co + piece.c * so;
        }
        at.x += chord * dx;
        at.y += chord * dy;
        at.theta += piece.dTheta;
      });
    } else {
      // Safe command: keep the previous controls rather than stop or reverse.
      report(sink, EventKind::kSpeedRatioNonPositive, static_cast<int>(i), piece.K, q);
      const Controls held = controls;
      const double time = piece.len / uL;
      drive(sink, i, pose, controls, held, time, lim, [&](Pose2& at) { at = geometry::advanceArc(at, held.K, held.u * time); });
      hot_[i].exact = false;
    }
  }
  if (piece.kink != 0.0) {
    const double rx = pose.x - piece.px, ry = pose.y - piece.py;
    pose.x -= piece.kink * ry;
    pose.y += piece.kink * rx;
  }
}

}  // namespace formations
