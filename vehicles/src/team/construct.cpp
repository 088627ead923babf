// Team's constructor: builds the team from a checked spec (spec_check.cpp), assigns slots and sets
// the initial state.
#include "team/spec_check.h"

#include <thread>

namespace formations {

Team::Team(TeamSpec spec) : spec_(std::move(spec)) {
  detail::SpecFacts facts = detail::checkSpecFacts(spec_);
  const std::size_t n = spec_.followers.size();
  followers_.resize(n);
  hot_.resize(n);
  cold_.resize(n);
  for (std::size_t i = 0; i < n; ++i) followers_[i].type = facts.types[i];
  bounds_.leaderType = facts.leaderType;
  bounds_.admissible = std::move(facts.admissible);
  bounds_.clearance = facts.clearance;
  bounds_.minP = facts.minP;
  schedule_.formation = facts.formation;
  schedule_.pending = std::move(facts.pending);
  const Pose2& lp = spec_.leaderPose;

  // --- initial state: the leader drove straight before t = 0, every follower sits in its slot
  const double dStart = spec_.leaderDistance;
  path_ = geometry::LeaderPath(lp, dStart);
  const Formation& f0 = spec_.formations[schedule_.formation];
  for (std::size_t i = 0; i < n; ++i) followers_[i].slot = static_cast<int>(i);
  if (spec_.assignSlots) {
    // Followers that start away from their slots trade slots within their vehicle type so that
    // the total distance to the slots is least: their curves then cross as little as possible.
    for (std::size_t t = 0; t < spec_.vehicleTypes.size(); ++t) {
      std::vector<std::size_t> group;
      for (std::size_t i = 0; i < n; ++i)
        if (spec_.followers[i].pose && followers_[i].type == static_cast<int>(t)) group.push_back(i);
      if (group.size() < 2) continue;
      std::vector<std::vector<double>> cost(group.size(), std::vector<double>(group.size()));
      for (std::size_t r = 0; r < group.size(); ++r)
        for (std::size_t c = 0; c < group.size(); ++c) {
          const Slot& s = f0.slots[group[c]];
          cost[r][c] = (path_.pointAt(dStart + s.p, s.q) - spec_.followers[group[r]].pose->position()).norm();
        }
      const std::vector<int> assigned = control::minimumCostAssignment(cost);
      for (std::size_t r = 0; r < group.size(); ++r) followers_[group[r]].slot = static_cast<int>(group[assigned[r]]);
    }
  }
  for (std::size_t i = 0; i < n; ++i) {
    const Slot s = f0.slots[followers_[i].slot];
    hot_[i].slot = s;
    const Eigen::Vector2d x = path_.pointAt(dStart + s.p, s.q);
    followers_[i].pose = {x.x(), x.y(), path_.poseAt(dStart + s.p).theta};
    followers_[i].reference = s;
    setPhase(i, Phase::kStatic, false);  // a new team: every prediction is of the first generation
    hot_[i].cursor = path_.firstIndex() - 1;
  }
  leaderControls_ = {bounds_.admissible.straightSpeeds().lo, 0.0};
  for (std::size_t i = 0; i < n; ++i) {
    // In its slot on the straight prehistory: Eq. 9 with K = 0.
    const control::VehicleLimits& lim = spec_.vehicleTypes[followers_[i].type].limits;
    followers_[i].controls = control::clampToLimits(lim, {leaderControls_.u, 0.0});
    if (!spec_.followers[i].pose) continue;
    // Starts elsewhere: acquires its slot (Hermite curve) from its first step on.
    followers_[i].pose = *spec_.followers[i].pose;
    setPhase(i, Phase::kWaiting, false);
    hot_[i].exact = false;
  }
  log_.events.reserve(kEventCapacity);
  for (std::size_t i = 0; i < n; ++i) advance_.nonStatic += hot_[i].acquiring() ? 1 : 0;
  governor_.typeOffsets.resize(spec_.vehicleTypes.size());

  setThreads(spec_.threads);
}

}  // namespace formations
