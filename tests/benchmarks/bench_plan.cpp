// Acquisition planning: 50 followers that start away from their slots plan their Hermite curves,
// with BulletPlanChecker checking every candidate against the rest of the team (and the checked
// fallback motions of those that must wait), or without a checker. Each iteration runs a new
// team until every follower has committed a curve, or for at most kWindow steps. BM_AcquireScene
// runs one scene of the collision sweep (50 aircraft at random poses) to the end: every step's
// planning cost counted, per committed plan, and how many followers got into formation.
#include "scenes.h"
#include "sweep_scene.h"

#include <formations/bullet/plan_checker.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <random>

#include <time.h>

namespace formations::bench {
namespace {

using benchmark::Counter;

// CPU time of the calling thread, s (Team steps on it: planning and checks are serial).
double threadSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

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
  std::int64_t plans = 0, checks = 0, samples = 0, steps = 0, committed = 0;
  int worstChecks = 0, maxChecks = 0;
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
      team->clearEvents();
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (wall > worst) {
        worst = wall;
        worstChecks = team->stepChecks();
      }
      maxChecks = std::max(maxChecks, team->stepChecks());
      ++steps;
    }
    state.PauseTiming();
    plans += team->eventTotal(EventKind::kAcquireStarted) + team->eventTotal(EventKind::kAcquireReplanned);
    for (std::size_t i = 0; i < team->followers().size(); ++i)
      committed += team->acquisition(i) != nullptr || team->followers()[i].mode == FollowerMode::kStatic;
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
  // Followers on a committed curve (or already in their slot) when the window ends.
  state.counters["committed"] = static_cast<double>(committed) / (runs * n);
  state.counters["checks_per_plan"] = plans ? static_cast<double>(checks) / static_cast<double>(plans) : 0.0;
  state.counters["samples_per_check"] = checks ? static_cast<double>(samples) / static_cast<double>(checks) : 0.0;
  state.counters["worst_step_ms"] = 1e3 * worst;
  state.counters["worst_step_checks"] = worstChecks;  // checker queries in the slowest step
  state.counters["max_step_checks"] = maxChecks;      // most checker queries in any step
}
// One whole scene per iteration (at most 400 s simulated), checked. per_plan: time of all steps
// (planning, checks, fallbacks and the motion itself) per committed curve; in_formation: the
// fraction of followers static at the end; worst_step_ms: the slowest step; swaps: slot trades
// (kSlotsSwapped) per run.
void BM_AcquireScene(benchmark::State& state, TeamSpec (*scene)(int n)) {
  const int n = static_cast<int>(state.range(0));
  const TeamSpec spec = scene(n);
  std::int64_t plans = 0, checks = 0, steps = 0, inFormation = 0, conflicts = 0, resolved = 0, swaps = 0, maxWork = 0;
  int worstChecks = 0, worstCpuChecks = 0, maxChecks = 0;
  double worst = 0.0, worstCpu = 0.0;
  for (auto _ : state) {
    state.PauseTiming();
    auto team = std::make_unique<Team>(spec);
    auto checker = std::make_unique<bullet::BulletPlanChecker>(*team);
    team->setPlanChecker(checker.get());
    state.ResumeTiming();
    for (int k = 0; k < static_cast<int>(400.0 / kDt); ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      const double c0 = threadSeconds();
      team->step(kDt);
      const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      const double cpu = threadSeconds() - c0;
      if (wall > worst) {
        worst = wall;
        worstChecks = team->stepChecks();
      }
      if (cpu > worstCpu) {
        worstCpu = cpu;
        worstCpuChecks = team->stepChecks();
      }
      maxChecks = std::max(maxChecks, team->stepChecks());
      maxWork = std::max(maxWork, team->stepCheckWork());
      ++steps;
      team->clearEvents();
      bool all = true;
      for (const auto& f : team->followers()) all = all && f.mode == FollowerMode::kStatic;
      if (all) break;
    }
    state.PauseTiming();
    plans += team->eventTotal(EventKind::kAcquireStarted) + team->eventTotal(EventKind::kAcquireReplanned);
    checks += checker->checks();
    conflicts += team->eventTotal(EventKind::kAcquireConflict);
    resolved += team->eventTotal(EventKind::kConflictResolved);
    swaps += team->eventTotal(EventKind::kSlotsSwapped);
    for (const auto& f : team->followers()) inFormation += f.mode == FollowerMode::kStatic;
    team.reset();
    checker.reset();
    state.ResumeTiming();
  }
  const double runs = static_cast<double>(state.iterations());
  state.counters["per_plan"] = Counter(static_cast<double>(plans), Counter::kIsRate | Counter::kInvert);
  state.counters["plans"] = static_cast<double>(plans) / runs;
  state.counters["sim_s"] = static_cast<double>(steps) * kDt / runs;
  state.counters["checks_per_plan"] = plans ? static_cast<double>(checks) / static_cast<double>(plans) : 0.0;
  state.counters["in_formation"] = static_cast<double>(inFormation) / (runs * n);
  state.counters["conflicts"] = static_cast<double>(conflicts) / runs;
  state.counters["resolved"] = static_cast<double>(resolved) / runs;
  state.counters["swaps"] = static_cast<double>(swaps) / runs;
  state.counters["worst_step_ms"] = 1e3 * worst;
  state.counters["worst_step_checks"] = worstChecks;  // checker queries in the slowest step (wall clock)
  state.counters["worst_cpu_step_ms"] = 1e3 * worstCpu;  // this thread's CPU time: less sensitive to load
  state.counters["worst_cpu_step_checks"] = worstCpuChecks;
  state.counters["max_step_checks"] = maxChecks;  // most checker queries in any step
  state.counters["max_step_work"] = static_cast<double>(maxWork);
  state.counters["mean_step_ms"] = Counter(static_cast<double>(steps), Counter::kIsRate | Counter::kInvert);
}
// The sweep's scene (tests/sweep_scene.h), leader straight or turning; and BM_AcquirePlan's
// packed block of cars run to the end.
TeamSpec sweepStraight(int n) { return formations::testing::benchmarkSweepScene(n, 0.0); }
TeamSpec sweepTurning(int n) { return formations::testing::benchmarkSweepScene(n, 0.0015); }
TeamSpec packedCars(int n) { return acquisitionSpec(n, Start::kPacked); }
BENCHMARK_CAPTURE(BM_AcquireScene, straight, sweepStraight)->Arg(kPlanFollowers)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_AcquireScene, turning, sweepTurning)->Arg(kPlanFollowers)->Iterations(1)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_AcquireScene, packed_cars, packedCars)->Arg(kPlanFollowers)->Iterations(1)->Unit(benchmark::kMillisecond);

BENCHMARK_CAPTURE(BM_AcquirePlan, spread_checked, Start::kSpread, true)->Arg(kPlanFollowers)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_AcquirePlan, spread_unchecked, Start::kSpread, false)->Arg(kPlanFollowers)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_AcquirePlan, packed_checked, Start::kPacked, true)->Arg(kPlanFollowers)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_AcquirePlan, packed_unchecked, Start::kPacked, false)->Arg(kPlanFollowers)->Unit(benchmark::kMillisecond);

// The checker's collision world for n static followers (one box per vehicle): building it, and
// tearing it down (the demo's exit). Teardown should grow like n, not n².
void BM_PlanCheckerBuild(benchmark::State& state) {
  const Team team(staticSpec(static_cast<int>(state.range(0)), Layout::kGrid));
  for (auto _ : state) {
    auto checker = std::make_unique<bullet::BulletPlanChecker>(team);
    benchmark::DoNotOptimize(checker.get());
    state.PauseTiming();
    checker.reset();
    state.ResumeTiming();
  }
  state.SetComplexityN(state.range(0));
}
void BM_PlanCheckerTeardown(benchmark::State& state) {
  const Team team(staticSpec(static_cast<int>(state.range(0)), Layout::kGrid));
  for (auto _ : state) {
    state.PauseTiming();
    auto checker = std::make_unique<bullet::BulletPlanChecker>(team);
    state.ResumeTiming();
    checker.reset();
  }
  state.SetComplexityN(state.range(0));
}
BENCHMARK(BM_PlanCheckerBuild)->Arg(500)->Arg(1000)->Arg(2000)->Arg(3000)->Unit(benchmark::kMillisecond)->Complexity();
BENCHMARK(BM_PlanCheckerTeardown)->Arg(500)->Arg(1000)->Arg(2000)->Arg(3000)->Unit(benchmark::kMillisecond)->Complexity();

}  // namespace
}  // namespace formations::bench
