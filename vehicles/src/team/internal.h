#pragma once
// What the files of Team share: its constants and small helpers (private to the core).
#include <formations/control/assignment.h>
#include <formations/control/static_formation.h>
#include <formations/control/switching.h>
#include <formations/geometry/arc.h>
#include <formations/team.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

namespace formations {

namespace {

using control::Controls;
using geometry::Pose2;
// Team's components and their parts, by the names the stage files use.
using detail::AdvanceCounts, detail::ChunkEvents, detail::LimitBounds, detail::PendingSwitch, detail::RowOffsets,
    detail::Phase, detail::StaticPiece, detail::StaticRow, detail::Switch, detail::TypeOffsets;
using Hot = detail::FollowerHot;
using Cold = detail::FollowerCold;

constexpr std::size_t kEventCapacity = 4096;
constexpr double kLimitSlack = 1e-9;  // relative, for rounding in limit checks
constexpr double kPlanMargin = 1e-6;  // relative, switch plans keep this far inside the limits
constexpr int kRetrySteps = 30;       // steps between acquisition planning attempts after a failure
constexpr int kMaxWaitSteps = 1200;   // longest a follower waits for earlier ones before planning anyway
constexpr int kSwapSteps = 600;      // steps of failed curve searches after which a follower may trade slots with a static neighbour
constexpr double kSwapReach = 1.75;  // slots in its row or column at most this many times the nearest slot's distance along that axis from a follower's own are its neighbours for swapSlots
constexpr int kYieldSteps = 30;      // a fallback with no free motion asks the follower it would meet within this many steps to give way (yieldTo)
constexpr int kYieldChain = 3;       // at most this many followers give way to one (yieldTo)
constexpr int kTrappedSteps = 3600;   // steps waiting for a curve after which a follower drifts back out of a gap
constexpr double kCompletionTolerance = 5e-3;  // m: a curve that ends farther from its slot is followed by another
constexpr double kDetourFactor = 4.0;  // a curve whose remaining Δd exceeds this many times the follower's distance to its slot is a detour (shortenDetours)
constexpr double kShorterShare = 0.75; // shortenDetours takes a free curve at most this share of the detour's remaining Δd

inline bool finite(double v) { return std::isfinite(v); }

// sin and cos of x (rad): below 0.1 (the turns within one step) their Taylor series to x⁹ and
// x¹⁰, whose next terms are below 3e-18 relative, as sinc's in arc.cpp; std::sin/cos beyond.
inline void smallSinCos(double x, double& s, double& c) noexcept {
  if (std::abs(x) < 0.1) {
    const double x2 = x * x;
    s = x * (1.0 + x2 * (-1.0 / 6.0 + x2 * (1.0 / 120.0 + x2 * (-1.0 / 5040.0 + x2 * (1.0 / 362880.0)))));
    c = 1.0 + x2 * (-0.5 + x2 * (1.0 / 24.0 + x2 * (-1.0 / 720.0 + x2 * (1.0 / 40320.0 + x2 * (-1.0 / 3628800.0)))));
    return;
  }
  s = std::sin(x);
  c = std::cos(x);
}

inline std::string num(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.17g", v);
  return buf;
}

// Shortest switch accepted (leader distance, m): far below anything physical, far above the
// lengths whose squares underflow in the profile's second derivatives.
constexpr double kMinSwitchLength = 1e-6;

// Gauss–Legendre nodes and weights on [0, 1], 3 points (exact for degree 5).
constexpr double kGaussX[3] = {0.5 - 0.3872983346207417, 0.5, 0.5 + 0.3872983346207417};
constexpr double kGaussW[3] = {5.0 / 18.0, 8.0 / 18.0, 5.0 / 18.0};

// Chunks per thread of the parallel advance: more than one, so that a thread that starts late
// (a loaded machine) leaves its share to the others.
constexpr std::size_t kChunksPerThread = 4;
constexpr int kMaxThreads = 256;

inline control::SwitchProfile profileOf(double d0, double d1, const Slot& a, const Slot& b, PProfile pr) {
  return {a.p, a.q, b.p, b.q, d0, d1 - d0, pr == PProfile::kCubic};
}

}  // namespace

}  // namespace formations
