// Plan-checker queries, counted per step (Team::stepChecks, Team::stepCheckWork).
#include "team/internal.h"

namespace formations {

std::optional<std::pair<int, double>> Team::checkPlan(std::size_t i, const control::AcquisitionPlan& plan) noexcept {
  const std::int64_t w0 = checker_->work();
  auto conflict = checker_->firstConflict(*this, i, plan);
  ++stepChecks_;
  stepWork_ += checker_->work() - w0;
  return conflict;
}

std::optional<std::pair<int, double>> Team::checkMotion(std::size_t i, const Controls& c, double horizon) noexcept {
  const std::int64_t w0 = checker_->work();
  auto conflict = checker_->firstConflictMotion(*this, i, c, horizon);
  ++stepChecks_;
  stepWork_ += checker_->work() - w0;
  return conflict;
}

}  // namespace formations
