#include "sweep_robust.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace formations::demo {

std::vector<RobustVariation> robustVariations(const SweepSettings& baseline) {
  std::vector<RobustVariation> out;
  out.push_back({"baseline", baseline});
  auto add = [&](const char* name, auto change) {
    SweepSettings s = baseline;
    change(s);
    out.push_back({name, s});
  };
  add("inflation_x0.9", [](SweepSettings& s) { s.inflationScale *= 0.9; });
  add("inflation_x1.1", [](SweepSettings& s) { s.inflationScale = std::min(s.inflationScale * 1.1, kMaxInflationScale); });
  add("budget_half", [](SweepSettings& s) { s.planBudget = (s.planBudget + 1) / 2; });
  add("budget_double", [](SweepSettings& s) { s.planBudget = std::min(2 * s.planBudget, kMaxPlanBudget); });
  const bool two = baseline.threads == 2;
  add(two ? "threads_1" : "threads_2", [two](SweepSettings& s) {
    s.threads = two ? 1 : 2;
    s.parallelMinFollowers = 1;
  });
  return out;
}

std::optional<double> robustMedian(const std::vector<std::optional<double>>& times) {
  if (times.empty()) return std::nullopt;
  std::vector<double> t;
  for (const auto& x : times) t.push_back(x ? *x : std::numeric_limits<double>::infinity());
  std::sort(t.begin(), t.end());
  const std::size_t n = t.size();
  const double m = n % 2 == 1 ? t[n / 2] : 0.5 * (t[n / 2 - 1] + t[n / 2]);
  if (!std::isfinite(m)) return std::nullopt;
  return m;
}

RobustSummary summarizeRobust(const std::vector<RobustRun>& baseline, const std::vector<RobustRun>& variation) {
  assert(baseline.size() == variation.size());
  RobustSummary s;
  s.scenes = static_cast<int>(variation.size());
  std::vector<std::optional<double>> a, b;
  for (std::size_t k = 0; k < variation.size(); ++k) {
    s.baselineSuccesses += baseline[k].success() ? 1 : 0;
    s.successes += variation[k].success() ? 1 : 0;
    s.successToFailure += baseline[k].success() && !variation[k].success() ? 1 : 0;
    a.push_back(baseline[k].formationTime);
    b.push_back(variation[k].formationTime);
  }
  s.baselineMedian = robustMedian(a);
  s.median = robustMedian(b);
  if (s.median && s.baselineMedian && *s.baselineMedian > 0) s.changePercent = 100.0 * (*s.median / *s.baselineMedian - 1.0);
  s.withinGoal = s.successToFailure == 0 && s.changePercent && std::abs(*s.changePercent) <= kRobustMedianChangePercent;
  return s;
}

}  // namespace formations::demo
