// Acquisition planning: 50 followers that start away from their slots plan their Hermite curves,
// with BulletPlanChecker checking every candidate against the rest of the team (and the checked
// fallback motions of those that must wait), or without a checker. Each iteration runs a new
// team until every follower has committed a curve, or for at most kWindow steps.
#include "scenes.h"

#include <formations/bullet/plan_checker.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

namespace formations::bench {
namespace {

using benchmark::Counter;

constexpr int kPlanFollowers = 50;
constexpr int kWindow = 300;  // steps (5 s)

enum class Start {
  kSpread,  // each car 40 m behind and 10 m left of its slot: parallel curves, no conflicts
  kPacked,  // 6 m x 3.2 m in a slightly turned block: curves spread out and pass close by
};

TeamSpec acquisitionSpec(int n, Start start) {
  TeamSpec s;
  s.vehicleTypes = {car(), fastCar()};
  s.leaderType = "fast_car";
  s.controller = straightLeader();
  s.formations = {grid("grid", n)};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  const int cols = 7;
  for (int i = 0; i < n; ++i) {
    const Slot& slot = s.formations.front().slots[static_cast<std::size_t>(i)];
    const double x = start == Start::kSpread ? slot.p - 40.0 : -40.0 - 6.0 * (i / cols);
    const double y = start == Start::kSpread ? slot.q + 10.0 : 10.0 + 3.2 * (i % cols - 0.5 * (cols - 1));
    s.followers.push_back({"car", geometry::Pose2{x + jitter(rng), y + jitter(rng), 0.1 + 0.1 * jitter(rng)}});
  }
  s.schedule = {{0.0, "grid", 0.0, PProfile::kCubic}};
  return s;
}

void BM_AcquirePlan(benchmark::State& state, Start start, bool checked) {
  const int n = static_cast<int>(state.range(0));
  const TeamSpec spec = acquisitionSpec(n, start);
  std::int64_t plans = 0, checks = 0, samples = 0, steps = 0;
  double worst = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    auto team = std::make_unique<Team>(spec);
    std::unique_ptr<bullet::BulletPlanChecker> checker;
    if (checked) {
      checker = std::make_unique<bullet::BulletPlanChecker>(*team);
      team->setPlanChecker(checker.get());
    }
    state.ResumeTiming();
    for (int k = 0; k < kWindow && team->eventTotal(EventKind::kAcquireStarted) < n; ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      team->step(kDt);
      worst = std::max(worst, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
      ++steps;
    }
    state.PauseTiming();
    plans += team->eventTotal(EventKind::kAcquireStarted) + team->eventTotal(EventKind::kAcquireReplanned);
    if (checker) {
      checks += checker->checks();
      samples += checker->samples();
    }
    team.reset();
    checker.reset();
    state.ResumeTiming();
  }
  const double runs = static_cast<double>(state.iterations());
  state.SetItemsProcessed(plans);  // committed plans per second
  state.counters["per_plan"] = Counter(static_cast<double>(plans), Counter::kIsRate | Counter::kInvert);
  state.counters["per_check"] = checks ? Counter(static_cast<double>(checks), Counter::kIsRate | Counter::kInvert) : Counter(0.0);
  state.counters["plans"] = static_cast<double>(plans) / runs;
  state.counters["steps"] = static_cast<double>(steps) / runs;
  state.counters["checks_per_plan"] = plans ? static_cast<double>(checks) / static_cast<double>(plans) : 0.0;
  state.counters["samples_per_check"] = checks ? static_cast<double>(samples) / static_cast<double>(checks) : 0.0;
  state.counters["worst_step_ms"] = 1e3 * worst;
}
BENCHMARK_CAPTURE(BM_AcquirePlan, spread_checked, Start::kSpread, true)->Arg(kPlanFollowers)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_AcquirePlan, spread_unchecked, Start::kSpread, false)->Arg(kPlanFollowers)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_AcquirePlan, packed_checked, Start::kPacked, true)->Arg(kPlanFollowers)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_AcquirePlan, packed_unchecked, Start::kPacked, false)->Arg(kPlanFollowers)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace formations::bench
