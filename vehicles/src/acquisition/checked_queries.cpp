// Plan-checker queries, counted per step (Team::stepChecks, Team::stepCheckWork).
#include "team/internal.h"

namespace formations {

std::optional<std::pair<int, double>> Team::checkPlan(std::size_t i, const control::AcquisitionPlan& plan) noexcept {
  const std::int64_t w0 = acquisition_.checker->work();
  auto conflict = acquisition_.checker->firstConflict(*this, i, plan);
  ++acquisition_.stepChecks;
  acquisition_.stepWork += acquisition_.checker->work() - w0;
  return conflict;
}

std::optional<std::pair<int, double>> Team::checkMotion(std::size_t i, const Controls& c, double horizon) noexcept {
  const std::int64_t w0 = acquisition_.checker->work();
  auto conflict = acquisition_.checker->firstConflictMotion(*this, i, c, horizon);
  ++acquisition_.stepChecks;
  acquisition_.stepWork += acquisition_.checker->work() - w0;
  return conflict;
}

}  // namespace formations
