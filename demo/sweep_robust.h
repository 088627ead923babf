#pragma once
/// @file
/// formation_sweep robust: the robustness goal of acquisition as a sweep. The baseline's checked
/// runs are compared with the same scenes run with the inflation fraction scaled by 0.9 and 1.1,
/// the plan budget halved and doubled, and another thread count: per variation, the successes
/// (in formation with no contact), the scenes a variation turns from success into failure and
/// the change of the median formation time.
#include "sweep_family.h"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace formations::demo {

/// The robustness goal: no variation changes the median formation time by more than this, %.
constexpr double kRobustMedianChangePercent = 15.0;

/// One set of run settings of the robustness sweep.
struct RobustVariation {
  std::string name;        ///< "baseline", "inflation_x0.9", "inflation_x1.1", "budget_half", "budget_double", "threads_2"
  SweepSettings settings;  ///< what the scenes are run with
};

/// The baseline and its variations: inflation scale × 0.9 and × 1.1, plan budget halved
/// (rounded up) and doubled (at most kMaxPlanBudget), and 2 threads (1 when the baseline has 2)
/// with parallel_min_followers 1, so that even a small team runs on the thread pool.
std::vector<RobustVariation> robustVariations(const SweepSettings& baseline);

/// What the summary needs of one checked run.
struct RobustRun {
  std::optional<double> formationTime;  ///< s; std::nullopt: not in formation at the end
  std::int64_t contactPairs = 0;        ///< distinct pairs of vehicles that overlapped
  /// In formation with no contact.
  bool success() const noexcept { return formationTime.has_value() && contactPairs == 0; }
};

/// One variation against the baseline, over the same scenes.
struct RobustSummary {
  int scenes = 0;
  int successes = 0;          ///< of the variation
  int baselineSuccesses = 0;
  int successToFailure = 0;   ///< scenes that succeed in the baseline and fail in the variation
  /// Median formation time over every scene, a scene not in formation counting as infinitely
  /// slow (the mean of the two middle values for an even count), s; std::nullopt when infinite.
  std::optional<double> median, baselineMedian;
  std::optional<double> changePercent;  ///< 100 · (median / baselineMedian − 1), where both exist
  /// No success turned into a failure, and |changePercent| <= kRobustMedianChangePercent.
  bool withinGoal = false;
};

/// The median as RobustSummary::median defines it, of `times` (std::nullopt: not in formation).
std::optional<double> robustMedian(const std::vector<std::optional<double>>& times);

/// Compares `variation` with `baseline`, run k of each being the same scene.
RobustSummary summarizeRobust(const std::vector<RobustRun>& baseline, const std::vector<RobustRun>& variation);

}  // namespace formations::demo
