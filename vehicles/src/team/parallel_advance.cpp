// The followers' advance over the worker pool: chunks of followers, their events merged in
// follower order so that the result is the same for every thread count.
#include "team/motion_kernel.h"

namespace formations {

AdvanceCounts Team::advanceRange(std::size_t begin, std::size_t end, ChunkEvents* sink) noexcept {
  const double dBegin = advance_.job.dBegin, L = advance_.job.L, uL = advance_.job.uL, dt = advance_.job.dt;
  AdvanceCounts counts;
  for (std::size_t i = begin; i < end; ++i) {
    Hot& hot = hot_[i];
    if (rows_.active && hot.phase == Phase::kStatic && rows_.rows[rows_.rowOf[i]].p == hot.slot.p) {
      // A static follower of an indexed row: its row's pieces (prepareRows), the same bits as
      // advanceStaticRange() walking its own window.
      const StaticRow& row = rows_.rows[rows_.rowOf[i]];
      FollowerState& f = followers_[i];
      const LimitBounds& lim = rows_.typeBounds[f.type];
      Pose2 pose = f.pose;
      Controls controls = f.controls;
      const double q = hot.slot.q;
      const StaticPiece* piece = rows_.pieces.data() + row.first;
      for (std::size_t k = 0; k < row.count; ++k) applyStaticPiece(sink, i, pose, controls, q, uL, piece[k], lim);
      f.pose = pose;
      f.controls = controls;
      f.reference = hot.slot;
      if (pose.theta == row.thetaEnd) {
        f.headingOf = pose.theta;
        f.cosTheta = row.cosEnd;
        f.sinTheta = row.sinEnd;
      }
      hot.cursor = row.cursor;
      counts.watched += hot.exact ? 0 : 1;
      continue;
    }
    counts.rowMisses += advanceFollower(sink, i, dBegin, L, uL, dt) ? 0 : 1;
    counts.nonStatic += hot.phase != Phase::kStatic ? 1 : 0;
    counts.watched += hot.acquiring() || !hot.exact ? 1 : 0;
  }
  return counts;
}

void Team::advanceChunk(void* team, std::size_t chunk) noexcept {
  Team& t = *static_cast<Team*>(team);
  ChunkEvents& ce = t.log_.chunks[chunk];
  ce.events.clear();
  ce.overflow.fill(0);
  const std::size_t n = t.followers_.size(), chunks = t.log_.chunks.size();
  const std::size_t begin = chunk * n / chunks, end = (chunk + 1) * n / chunks;
  ce.counts = t.advanceRange(begin, end, &ce);
}

void Team::advanceAll(double dBegin, double L, double uL, double dt) noexcept {
  // Followers are independent given the leader's path: each advance reads the path, the spec
  // and its own state and writes only its own state (and events). Chunks run on the pool; their
  // events are merged in follower order, so the result is the same for any thread count.
  const std::size_t n = followers_.size();
  prepareRows(dBegin, dBegin + L);
  advance_.job = {dBegin, L, uL, dt};
  if (log_.chunks.empty()) {
    const AdvanceCounts c = advanceRange(0, n, nullptr);
    advance_.nonStatic = c.nonStatic;
    advance_.allExact = c.watched == 0;
    if (c.rowMisses > 0) rows_.valid = false;  // a slot changed: index the rows again next step
    return;
  }
  advance_.pool.run(&Team::advanceChunk, this, log_.chunks.size());
  advance_.nonStatic = 0;
  std::size_t watched = 0;
  for (const ChunkEvents& ce : log_.chunks) {
    for (const Event& e : ce.events) {
      ++log_.totals[static_cast<int>(e.kind)];
      if (log_.events.size() >= kEventCapacity) {
        ++log_.dropped;
      } else {
        log_.events.push_back(e);
      }
    }
    // A chunk overflowed only after kEventCapacity events of its own: the store is full by now.
    for (std::size_t k = 0; k < ce.overflow.size(); ++k) {
      log_.totals[k] += ce.overflow[k];
      log_.dropped += ce.overflow[k];
    }
    advance_.nonStatic += ce.counts.nonStatic;
    watched += ce.counts.watched;
    if (ce.counts.rowMisses > 0) rows_.valid = false;
  }
  advance_.allExact = watched == 0;
}

}  // namespace formations
