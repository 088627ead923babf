#include <formations/control/clearance.h>

#include <algorithm>
#include <cmath>

namespace formations::control {

namespace {

double sinc(double x) noexcept {
  if (std::abs(x) < 1e-4) return 1.0 - x * x / 6.0;
  return std::sin(x) / x;
}

struct Box {
  double cx, cy, ux, uy, hl, hw;  // centre, heading unit vector, half extents
};

Box boxOf(const ClearanceMember& m, double K) noexcept {
  const ClearancePose s = slotPoseOnArc(m.p, m.q, K);
  return {s.x, s.y, std::cos(s.theta), std::sin(s.theta), 0.5 * m.length, 0.5 * m.width};
}

// Half the extent of box b projected on the unit axis (ax, ay).
double radiusOn(const Box& b, double ax, double ay) noexcept {
  return b.hl * std::abs(b.ux * ax + b.uy * ay) + b.hw * std::abs(-b.uy * ax + b.ux * ay);
}

// Separating-axis gap: the largest separation of the projections over the four box axes.
// Positive: the boxes are apart by at least that much; <= 0: they overlap (or touch at 0).
double separation(const Box& a, const Box& b) noexcept {
  const double dx = b.cx - a.cx, dy = b.cy - a.cy;
  const double axes[4][2] = {{a.ux, a.uy}, {-a.uy, a.ux}, {b.ux, b.uy}, {-b.uy, b.ux}};
  double gap = -std::numeric_limits<double>::infinity();
  for (const auto& ax : axes)
    gap = std::max(gap, std::abs(dx * ax[0] + dy * ax[1]) - radiusOn(a, ax[0], ax[1]) - radiusOn(b, ax[0], ax[1]));
  return gap;
}

double separationAt(const ClearanceMember& a, const ClearanceMember& b, double K) noexcept {
  return separation(boxOf(a, K), boxOf(b, K));
}

// First curvature K in (0, kSearch] (times `sign`) where the pair's footprints overlap, or
// infinity. In a's frame b moves, per unit K, at most Δp²/2 + |Δp|·(|q_b| + half diagonal of
// b) (the arc's chord, b's offset along the normal and its corners turning by K·Δp); the
// separation is a lower bound of the distance, so a step of separation / rate cannot skip a
// contact.
double firstContact(const ClearanceMember& a, const ClearanceMember& b, double sign, double kSearch) noexcept {
  const double dp = std::abs(b.p - a.p);
  // Either member may play a's role; the bound holds for the one with the smaller rate.
  const double hb = 0.5 * std::hypot(b.length, b.width), ha = 0.5 * std::hypot(a.length, a.width);
  const double rate = 0.5 * dp * dp + dp * std::min(std::abs(b.q) + hb, std::abs(a.q) + ha) + 1e-300;
  // Steps never shorter than kTouch m of motion: a graze shallower than that may be missed.
  constexpr double kTouch = 1e-9;
  double gap = separationAt(a, b, 0.0);
  if (gap <= 0.0) return 0.0;
  double safe = 0.0, K = 0.0;
  for (int it = 0;; ++it) {
    if (safe >= kSearch || it >= 10000000) return std::numeric_limits<double>::infinity();
    K = std::min(kSearch, safe + std::max(gap, kTouch) / rate);
    gap = separationAt(a, b, sign * K);
    if (gap <= 0.0) break;
    safe = K;
  }
  // Apart over [0, safe], overlapping at K: bisect for the first overlap.
  double lo = safe, hi = K;
  for (int it = 0; it < 200 && hi - lo > 1e-13 * hi; ++it) {
    const double mid = 0.5 * (lo + hi);
    (separationAt(a, b, sign * mid) > 0.0 ? lo : hi) = mid;
  }
  return lo;
}

}  // namespace

ClearancePose slotPoseOnArc(double p, double q, double K) noexcept {
  // Centre of the turn at (0, 1/K); the slot at angle K·p around it, radius 1/K − q. Written
  // with sinc so that K = 0 is the straight line (p, q).
  const double phi = K * p;
  const double x = (1.0 - q * K) * p * sinc(phi);
  const double y = q * std::cos(phi) + p * std::sin(0.5 * phi) * sinc(0.5 * phi);
  return {x, y, phi};
}

bool footprintsOverlap(const ClearanceMember& a, const ClearanceMember& b, double K) noexcept {
  return separationAt(a, b, K) < 0.0;
}

ClearanceBound clearanceBound(const std::vector<ClearanceMember>& members, double kSearch, bool skipOverlapping) {
  ClearanceBound out;
  const std::size_t n = members.size();
  if (!(kSearch > 0.0)) kSearch = 0.0;
  // Sort by p so that the pairs too far apart along the path to meet within kSearch are skipped.
  std::vector<std::size_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = i;
  std::sort(order.begin(), order.end(), [&](std::size_t x, std::size_t y) { return members[x].p < members[y].p; });
  double maxHalf = 0.0, maxQ = 0.0;
  for (const ClearanceMember& m : members) {
    maxHalf = std::max(maxHalf, 0.5 * std::hypot(m.length, m.width));
    maxQ = std::max(maxQ, std::abs(m.q));
  }
  const auto pastNear = [&](std::size_t x, double kMax) {
    // Pairs at least this far apart along p, but less than 1/kMax, cannot meet: the path
    // between them is an arc of turn < 1 rad, whose chord is >= sinc(1/2)·Δp > 0.95·Δp, and
    // each centre is at most max |q| off it.
    const double far = (2.0 * maxQ + 2.0 * maxHalf) / 0.95;
    const double wrap = kMax > 0.0 ? 1.0 / kMax : std::numeric_limits<double>::infinity();
    return std::pair<double, double>{members[order[x]].p + far, members[order[x]].p + wrap};
  };
  for (std::size_t x = 0; x < n; ++x) {
    const ClearanceMember& a = members[order[x]];
    const double ha = 0.5 * std::hypot(a.length, a.width);
    for (std::size_t y = x + 1; y < n; ++y) {
      const double kMax = std::min(kSearch, out.K);
      const ClearanceMember& b = members[order[y]];
      const auto [nearEnd, wrapStart] = pastNear(x, kMax);
      if (b.p > nearEnd && b.p < wrapStart) {
        // Skip to the first member that could meet a by wrapping around a full turn.
        const auto it = std::lower_bound(order.begin() + static_cast<std::ptrdiff_t>(y), order.end(), wrapStart,
                                         [&](std::size_t m, double v) { return members[m].p < v; });
        y = static_cast<std::size_t>(it - order.begin());
        if (y >= n) break;
        --y;
        continue;
      }
      const double dp = b.p - a.p, dq = b.q - a.q;
      const double hb = 0.5 * std::hypot(b.length, b.width);
      // Straight-line distance minus the most the pair can move relative to each other up to
      // kMax: beyond the bodies' reach they cannot meet.
      const double reach = kMax * (0.5 * dp * dp + dp * (std::abs(b.q) + hb));
      if (std::hypot(dp, dq) - reach > ha + hb) continue;
      if (skipOverlapping && !(separationAt(a, b, 0.0) > 0.0)) continue;
      for (double sign : {1.0, -1.0}) {
        const double k = firstContact(a, b, sign, kMax);
        if (k < out.K) {
          out.K = k;
          out.a = static_cast<int>(order[x]);
          out.b = static_cast<int>(order[y]);
          out.contactK = sign * k;
        }
      }
    }
  }
  return out;
}

}  // namespace formations::control
