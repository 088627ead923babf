// Acquisition planning: the step in which 50 followers that start away from their slots plan
// their Hermite curves, with BulletPlanChecker checking every candidate against the rest of the
// team (and the checked fallback motions of those that must wait), or without a checker.
#include "scenes.h"

#include <formations/bullet/plan_checker.h>

#include <benchmark/benchmark.h>

#include <cmath>
#include <random>

namespace formations::bench {
namespace {

using benchmark::Counter;

constexpr int kPlanFollowers = 50;

// 50 cars packed 6 m x 3.2 m in a slightly turned block 40 m behind and 10 m left of a grid
// that spaces them 8 m x 5 m: their curves spread out and pass close to one another.
TeamSpec acquisitionSpec(int n) {
  TeamSpec s;
  s.vehicleTypes = {car(), fastCar()};
  s.leaderType = "fast_car";
  s.controller = straightLeader();
  s.formations = {grid("grid", n)};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> jitter(-0.3, 0.3);
  const int cols = 7;
  for (int i = 0; i < n; ++i) {
    const double x = -40.0 - 6.0 * (i / cols), y = 10.0 + 3.2 * (i % cols - 0.5 * (cols - 1));
    s.followers.push_back({"car", geometry::Pose2{x + jitter(rng), y + jitter(rng), 0.1 + 0.1 * jitter(rng)}});
  }
  s.schedule = {{0.0, "grid", 0.0, PProfile::kCubic}};
  return s;
}

void BM_AcquirePlan(benchmark::State& state, bool checked) {
  const int n = static_cast<int>(state.range(0));
  const TeamSpec spec = acquisitionSpec(n);
  std::int64_t planned = 0, checks = 0, samples = 0, culled = 0, conflicts = 0;
  for (auto _ : state) {
    state.PauseTiming();
    auto team = std::make_unique<Team>(spec);
    std::unique_ptr<bullet::BulletPlanChecker> checker;
    if (checked) {
      checker = std::make_unique<bullet::BulletPlanChecker>(*team);
      team->setPlanChecker(checker.get());
    }
    state.ResumeTiming();
    team->step(kDt);  // every follower plans (or fails and picks a checked fallback) in this step
    state.PauseTiming();
    for (std::size_t i = 0; i < team->followers().size(); ++i) planned += team->acquisition(i) != nullptr;
    conflicts += team->eventTotal(EventKind::kAcquireConflict);
    if (checker) {
      checks += checker->checks();
      samples += checker->samples();
      culled += checker->culled();
    }
    team.reset();
    checker.reset();
    state.ResumeTiming();
  }
  const double runs = static_cast<double>(state.iterations());
  state.SetItemsProcessed(state.iterations() * n);  // plans (attempts) per second
  state.counters["per_plan"] = Counter(n, Counter::kIsIterationInvariantRate | Counter::kInvert);
  state.counters["planned_share"] = static_cast<double>(planned) / (runs * n);
  state.counters["checks_per_plan"] = static_cast<double>(checks) / (runs * n);
  state.counters["samples_per_plan"] = static_cast<double>(samples) / (runs * n);
  state.counters["culled_per_check"] = checks ? static_cast<double>(culled) / static_cast<double>(checks) : 0.0;
  state.counters["conflicts_per_step"] = static_cast<double>(conflicts) / runs;
}
BENCHMARK_CAPTURE(BM_AcquirePlan, checked, true)->Arg(kPlanFollowers)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_AcquirePlan, unchecked, false)->Arg(kPlanFollowers)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace formations::bench
