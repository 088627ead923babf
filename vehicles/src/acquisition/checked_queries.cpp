// Plan-checker queries, counted per step (Team::stepChecks, Team::stepCheckWork).
#include "team/internal.h"

namespace formations {

namespace {

template <class Query>
std::optional<std::pair<int, double>> counted(detail::Acquisitions& a, Query&& query) noexcept {
  const std::int64_t w0 = a.checker->work();
  auto conflict = query(*a.checker);
  ++a.stepChecks;
  a.stepWork += a.checker->work() - w0;
  return conflict;
}

}  // namespace

std::optional<std::pair<int, double>> Team::checkPlan(std::size_t i, const control::AcquisitionPlan& plan) noexcept {
  return counted(acquisition_, [&](PlanChecker& c) { return c.firstConflict(*this, i, plan); });
}

std::optional<std::pair<int, double>> Team::checkMotion(std::size_t i, const Controls& c, double horizon) noexcept {
  return counted(acquisition_, [&](PlanChecker& k) { return k.firstConflictMotion(*this, i, c, horizon); });
}

std::optional<std::pair<int, double>> Team::checkPredicted(std::size_t i, double end) noexcept {
  return counted(acquisition_, [&](PlanChecker& c) { return c.firstConflictPredicted(*this, i, end); });
}

}  // namespace formations
