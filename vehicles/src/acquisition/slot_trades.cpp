// Slot swaps and trades between followers that block each other's way into their slots.
#include "team/internal.h"

namespace formations {

void Team::swapSlots(std::size_t i) noexcept {
  // Follower i has searched for a conflict-free curve into its slot for kSwapSteps and found
  // none: typically it is outside a dense formation, beside or behind a row whose slots are
  // held, and every way in passes a neighbour. It takes instead the slot of a static neighbour
  // of its type next to its own in its row or column (at most kSwapReach slot spacings away)
  // that is nearer to it, and that neighbour moves one slot over into the freed slot: first
  // holding its old slot as a staging slot (static, Eq. 9), then by an ordinary checked curve.
  // i's target comes one slot nearer; repeated, it works outwards until a curve is free.
  Hot& hot = hot_[i];
  Cold& cold = cold_[i];
  cold.swapMark = cold.waited;
  if (schedule_.running) return;
  FollowerState& f = followers_[i];
  const double spacing = slotSpacing(i);
  const double d = path_.endS();
  const Eigen::Vector2d mine = slotPose(d + hot.slot.p, hot.slot.q).position();
  const double own = (mine - f.pose.position()).norm();
  // Rows and columns may be spaced differently: a neighbour is measured against the nearest
  // slot along its own axis (the next row in the column, the next slot in the row).
  double alongP = std::numeric_limits<double>::infinity(), alongQ = alongP;
  for (std::size_t j = 0; j < followers_.size(); ++j) {
    if (j == i) continue;
    const Slot& os = hot_[j].slot;
    if (os.q == hot.slot.q && os.p != hot.slot.p) alongP = std::min(alongP, std::abs(os.p - hot.slot.p));
    if (os.p == hot.slot.p && os.q != hot.slot.q) alongQ = std::min(alongQ, std::abs(os.q - hot.slot.q));
  }
  std::size_t best = i;
  double bestDistance = own - 0.5 * spacing;  // a real step nearer, not a tie
  for (std::size_t j = 0; j < followers_.size(); ++j) {
    const Hot& oHot = hot_[j];
    if (j == i || oHot.phase != Phase::kStatic || followers_[j].type != f.type) continue;
    // Only along a row or a column: a diagonal move would cross the lanes of two other slots.
    if (oHot.slot.p != hot.slot.p && oHot.slot.q != hot.slot.q) continue;
    const double reach = oHot.slot.q == hot.slot.q ? alongP : alongQ;
    if (std::abs(oHot.slot.p - hot.slot.p) + std::abs(oHot.slot.q - hot.slot.q) > kSwapReach * reach) continue;
    const Eigen::Vector2d theirs = slotPose(d + oHot.slot.p, oHot.slot.q).position();
    const double dist = (theirs - f.pose.position()).norm();
    // The neighbour's slot must lie between i and i's slot (i beyond it, seen from i's slot):
    // its move into i's slot then leads away from i, not through it.
    const Eigen::Vector2d across = theirs - mine;
    if (!((f.pose.position() - mine).dot(across) > across.squaredNorm())) continue;
    if (dist < bestDistance) {
      best = j;
      bestDistance = dist;
    }
  }
  if (best == i) return;
  Hot& oHot = hot_[best];
  Cold& oCold = cold_[best];
  std::swap(f.slot, followers_[best].slot);
  std::swap(hot.slot, oHot.slot);
  cold.neighbour = -1.0;
  oCold.neighbour = -1.0;
  cold.conflictReported = false;
  cold.episodeReported = false;
  // The neighbour holds where it is (its old slot) as a staging slot, then plans into i's old slot.
  oCold.stage = hot.slot;
  oHot.exact = false;
  oCold.retryIn = 0;
  oCold.waited = 0;
  oCold.swapMark = 0;
  oCold.episodeReported = false;
  oCold.conflictReported = false;
  oHot.cursor = path_.find(d + oCold.stage.p);
  setPhase(best, Phase::kStaged);
  touch(i);
  report(EventKind::kSlotsSwapped, static_cast<int>(i), static_cast<double>(best),
         std::hypot(oHot.slot.p - hot.slot.p, oHot.slot.q - hot.slot.q));
}

bool Team::tradeTargets(std::size_t i) noexcept {
  // Follower i has found no free curve for kSwapSteps. Where another follower of its type that
  // has no curve either (waiting or on a fallback motion) is nearer to i's slot than to its
  // own, and i nearer to that one's (by at least half a slot spacing in all), the two trade
  // targets: typically each blocks the other's way, sitting in or before its slot. Every
  // trade shortens the summed distance of the waiting followers to their slots, so trades
  // cannot cycle while they stand still, and a ring of followers each in the next one's slot
  // comes apart pair by pair.
  Hot& hot = hot_[i];
  if (schedule_.running) return false;
  const double d = path_.endS();
  const FollowerState& f = followers_[i];
  const Eigen::Vector2d mine = slotPose(d + hot.slot.p, hot.slot.q).position();
  std::size_t best = i;
  double bestGain = 0.5 * slotSpacing(i);
  for (std::size_t j = 0; j < followers_.size(); ++j) {
    const Hot& oHot = hot_[j];
    if (j == i || followers_[j].type != f.type || (oHot.phase != Phase::kWaiting && oHot.phase != Phase::kFallback)) continue;
    const Eigen::Vector2d theirs = slotPose(d + oHot.slot.p, oHot.slot.q).position();
    const Eigen::Vector2d& a = f.pose.position();
    const Eigen::Vector2d& b = followers_[j].pose.position();
    // Both must come nearer: a trade that helps one at the other's cost only moves the block.
    const double gainA = (mine - a).norm() - (theirs - a).norm(), gainB = (theirs - b).norm() - (mine - b).norm();
    const double gain = gainA + gainB;
    if (gainA > 0.0 && gainB > 0.0 && gain > bestGain) {
      best = j;
      bestGain = gain;
    }
  }
  if (best == i) return false;
  Hot& oHot = hot_[best];
  std::swap(followers_[i].slot, followers_[best].slot);
  std::swap(hot.slot, oHot.slot);
  for (std::size_t k : {i, best}) {
    Cold& c = cold_[k];
    c.neighbour = -1.0;
    c.retryIn = 0;
    c.swapMark = c.waited;
    c.episodeReported = false;
    c.conflictReported = false;
    touch(k);
  }
  report(EventKind::kSlotsSwapped, static_cast<int>(i), static_cast<double>(best),
         std::hypot(oHot.slot.p - hot.slot.p, oHot.slot.q - hot.slot.q));
  return true;
}

bool Team::tradeStages(std::size_t i) noexcept {
  // Two followers each holding, as a staging slot, the slot the other is to take (after a swap,
  // one may stage in the slot the other then heads for): neither can enter while the other is
  // there. They trade slots and are in them already: both static from here.
  Hot& hot = hot_[i];
  Cold& cold = cold_[i];
  for (std::size_t j = 0; j < followers_.size(); ++j) {
    Hot& oHot = hot_[j];
    Cold& oCold = cold_[j];
    if (j == i || oHot.phase != Phase::kStaged) continue;
    if (oCold.stage.p != hot.slot.p || oCold.stage.q != hot.slot.q || cold.stage.p != oHot.slot.p || cold.stage.q != oHot.slot.q) continue;
    std::swap(followers_[i].slot, followers_[j].slot);
    std::swap(hot.slot, oHot.slot);
    const double d = path_.endS();
    for (std::size_t k : {i, j}) {
      Hot& xHot = hot_[k];
      Cold& xCold = cold_[k];
      xCold.neighbour = -1.0;
      xHot.cursor = path_.find(d + xHot.slot.p);
      setPhase(k, Phase::kStatic);
    }
    report(EventKind::kSlotsSwapped, static_cast<int>(i), static_cast<double>(j),
           std::hypot(hot.slot.p - oHot.slot.p, hot.slot.q - oHot.slot.q));
    return true;
  }
  return false;
}

}  // namespace formations
