#include <formations/control/clearance.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>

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

namespace {

// The members sorted by p, split into cells of p (contiguous runs of the sorted order), each
// cell's members also sorted by q: the pairs that can pass clearanceBound's reach test are
// found cell by cell with a binary search in q instead of a walk over every later member.
class CellsByP {
 public:
  CellsByP(const std::vector<ClearanceMember>& members, const std::vector<std::size_t>& order) {
    const std::size_t n = order.size();
    if (n == 0) return;
    const double lo = members[order.front()].p, hi = members[order.back()].p;
    // About √n cells: a formation's rows fall in cells of their own, and a walk over the cells
    // in reach stays short next to the members it visits.
    const double width = (hi - lo) / std::ceil(std::sqrt(static_cast<double>(n)));
    std::size_t begin = 0;
    while (begin < n) {
      std::size_t end = begin + 1;
      const double cellLo = members[order[begin]].p;
      const double cellHi = width > 0.0 ? cellLo + width : cellLo;
      while (end < n && members[order[end]].p <= cellHi) ++end;
      cells_.push_back({begin, end, members[order[end - 1]].p});
      begin = end;
    }
    byQ_.reserve(n);
    for (std::size_t y = 0; y < n; ++y) byQ_.push_back({members[order[y]].q, y});
    for (const Cell& c : cells_)
      std::sort(byQ_.begin() + static_cast<std::ptrdiff_t>(c.begin), byQ_.begin() + static_cast<std::ptrdiff_t>(c.end));
    cellOf_.resize(n);
    for (std::size_t k = 0; k < cells_.size(); ++k)
      for (std::size_t y = cells_[k].begin; y < cells_[k].end; ++y) cellOf_[y] = k;
  }

  struct Cell {
    std::size_t begin, end;  // positions in the sorted order
    double maxP;             // p of its last member
  };
  struct Entry {
    double q;
    std::size_t y;  // position in the sorted order
    bool operator<(const Entry& o) const noexcept { return q < o.q || (q == o.q && y < o.y); }
  };
  const std::vector<Cell>& cells() const noexcept { return cells_; }
  std::size_t cellOf(std::size_t y) const noexcept { return cellOf_[y]; }
  // Positions y in (after, before) of cell k with q in [qLo, qHi], appended to out.
  void collect(std::size_t k, double qLo, double qHi, std::size_t after, std::size_t before, std::vector<std::size_t>& out) const {
    const auto first = byQ_.begin() + static_cast<std::ptrdiff_t>(cells_[k].begin);
    const auto last = byQ_.begin() + static_cast<std::ptrdiff_t>(cells_[k].end);
    for (auto it = std::lower_bound(first, last, Entry{qLo, 0}); it != last && it->q <= qHi; ++it)
      if (it->y > after && it->y < before) out.push_back(it->y);
  }

 private:
  std::vector<Cell> cells_;
  std::vector<Entry> byQ_;
  std::vector<std::size_t> cellOf_;
};

ClearanceBound clearanceBoundImpl(const std::vector<ClearanceMember>& members, double kSearch, bool skipOverlapping,
                                  bool cull) {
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
  // Pairs at least this far apart along p, but less than 1/kMax, cannot meet: the path between
  // them is an arc of turn < 1 rad, whose chord is >= sinc(1/2)·Δp > 0.95·Δp, and each centre
  // is at most max |q| off it.
  const double far = (2.0 * maxQ + 2.0 * maxHalf) / 0.95;
  const auto pastNear = [&](std::size_t x, double kMax) {
    const double wrap = kMax > 0.0 ? 1.0 / kMax : std::numeric_limits<double>::infinity();
    return std::pair<double, double>{members[order[x]].p + far, members[order[x]].p + wrap};
  };
  // One pair in the sorted order, searched up to the current bound.
  const auto visit = [&](std::size_t x, std::size_t y, double kMax) {
    const ClearanceMember& a = members[order[x]];
    const ClearanceMember& b = members[order[y]];
    const double ha = 0.5 * std::hypot(a.length, a.width);
    const double dp = b.p - a.p, dq = b.q - a.q;
    const double hb = 0.5 * std::hypot(b.length, b.width);
    // Straight-line distance minus the most the pair can move relative to each other up to
    // kMax: beyond the bodies' reach they cannot meet.
    const double reach = kMax * (0.5 * dp * dp + dp * (std::abs(b.q) + hb));
    if (std::hypot(dp, dq) - reach > ha + hb) return;
    if (skipOverlapping && !(separationAt(a, b, 0.0) > 0.0)) return;
    for (double sign : {1.0, -1.0}) {
      const double k = firstContact(a, b, sign, kMax);
      if (k < out.K) {
        out.K = k;
        out.a = static_cast<int>(order[x]);
        out.b = static_cast<int>(order[y]);
        out.contactK = sign * k;
      }
    }
  };
  const CellsByP cells = cull ? CellsByP(members, order) : CellsByP({}, {});
  std::vector<std::size_t> candidates;
  for (std::size_t x = 0; x < n; ++x) {
    const ClearanceMember& a = members[order[x]];
    std::size_t y = x + 1;
    // The members up to a.p + far, in the same order as the walk below, but only those the
    // reach test can let through; skipped pairs change nothing, so the bound, its pair and its
    // bits are those of the walk over every member.
    if (cull) {
      const double kMax0 = std::min(kSearch, out.K);
      const double nearEnd = a.p + far;
      const std::size_t yNear = static_cast<std::size_t>(
          std::upper_bound(order.begin() + static_cast<std::ptrdiff_t>(y), order.end(), nearEnd,
                           [&](double v, std::size_t m) { return v < members[m].p; }) -
          order.begin());
      const double ha = 0.5 * std::hypot(a.length, a.width);
      candidates.clear();
      for (std::size_t k = cells.cellOf(x); k < cells.cells().size() && cells.cells()[k].begin < yNear; ++k) {
        const CellsByP::Cell& cell = cells.cells()[k];
        const double D = std::min(cell.maxP, nearEnd) - a.p;  // >= every Δp in the cell
        if (!(kMax0 * D <= 0.5)) {
          // Turns of more than half a radian: the whole cell.
          for (std::size_t c = std::max(cell.begin, x + 1); c < std::min(cell.end, yNear); ++c) candidates.push_back(c);
          continue;
        }
        // The reach test passes only if |Δq| <= ha + hb + kMax·(Δp²/2 + Δp·(|b.q| + hb)), with
        // Δp <= D, hb <= maxHalf and |b.q| <= |a.q| + |Δq|; solved for |Δq|, with room for the
        // rounding of the test.
        const double w = (ha + maxHalf + kMax0 * (0.5 * D * D + D * (std::abs(a.q) + maxHalf))) / (1.0 - kMax0 * D);
        const double reachQ = w * (1.0 + 1e-9) + 1e-9 * (1.0 + std::abs(a.q) + D);
        cells.collect(k, a.q - reachQ, a.q + reachQ, x, yNear, candidates);
      }
      std::sort(candidates.begin(), candidates.end());
      for (std::size_t c : candidates) visit(x, c, std::min(kSearch, out.K));
      y = yNear;
    }
    for (; y < n; ++y) {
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
      visit(x, y, kMax);
    }
  }
  return out;
}

}  // namespace

ClearanceBound clearanceBound(const std::vector<ClearanceMember>& members, double kSearch, bool skipOverlapping) {
  return clearanceBoundImpl(members, kSearch, skipOverlapping, true);
}

namespace detail {

ClearanceBound clearanceBoundEveryPair(const std::vector<ClearanceMember>& members, double kSearch, bool skipOverlapping) {
  return clearanceBoundImpl(members, kSearch, skipOverlapping, false);
}

}  // namespace detail

}  // namespace formations::control
