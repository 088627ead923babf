// Team::step per follower in each mode, the pieces a static follower's step is made of, and the
// leader history's memory over a long run.
#include "scenes.h"

#include <formations/geometry/arc.h>
#include <formations/scenario/scenario.h>

#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <random>

namespace formations::bench {
namespace {

using benchmark::Counter;

// Seconds per follower update (the console shows it with an SI prefix, e.g. "120n").
Counter perItem(double items) { return Counter(items, Counter::kIsIterationInvariantRate | Counter::kInvert); }

// Marks the run as failed if the team did anything a steady static run must not.
void checkClean(benchmark::State& state, const Team& team) {
  if (team.limitViolations() > 0) state.SkipWithError("follower limit violation");
  if (team.eventTotal(EventKind::kSpeedRatioNonPositive) > 0) state.SkipWithError("speed ratio <= 0");
  if (team.eventTotal(EventKind::kReacquire) > 0) state.SkipWithError("a static follower left its slot");
}

// ------------------------------------------------------------------------------ static

// Static followers: per step the leader's controls, clampLeader's pass over every follower, the
// reacquire check (slotError) and the piecewise-exact step (Eq. 9) of each follower.
// Steps `team` (n followers) for the benchmark's iterations and reports allocations per step,
// items (follower updates) and the time per follower.
void stepStatic(benchmark::State& state, Team& team, int n) {
  const std::int64_t allocs = allocations();
  for (auto _ : state) team.step(kDt);
  state.counters["allocs_per_step"] = static_cast<double>(allocations() - allocs) / static_cast<double>(state.iterations());
  checkClean(state, team);
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["per_follower"] = perItem(n);
}

void BM_FollowerStatic(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Team team(warmStaticTeam(n, Layout::kTiled));
  stepStatic(state, team, n);
  state.counters["history_segments"] = static_cast<double>(team.path().size());
}
BENCHMARK(BM_FollowerStatic)->Arg(100)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMicrosecond);

// BM_FollowerStatic with no two followers at the same p (Layout::kTiledStaggered): none shares
// the pieces of its row, so each walks the leader's path and turns its own chord directions.
void BM_FollowerStaticUnshared(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Team team(warmStaticTeam(n, Layout::kTiledStaggered));
  stepStatic(state, team, n);
}
BENCHMARK(BM_FollowerStaticUnshared)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);

// BM_FollowerStatic with the followers advanced on `threads` threads (Team::setThreads; teams
// under 512 followers run on one whatever is asked), timed by the wall clock: the speed-up of 2
// threads over 1 at each n, meaningful on an otherwise idle machine only.
void BM_FollowerStaticThreads(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Team team(warmStaticTeam(n, Layout::kTiled));
  team.setThreads(static_cast<int>(state.range(1)));
  stepStatic(state, team, n);
  state.counters["threads_used"] = team.threads();
}
BENCHMARK(BM_FollowerStaticThreads)
    ->ArgsProduct({{1000, 10000, 100000}, {1, 2}})
    ->ArgNames({"n", "threads"})
    ->UseRealTime()
    ->Unit(benchmark::kMicrosecond);

// Two copies of the warmed team, one stepped on 1 thread and one on 2, alternately, each step
// timed by the wall clock: the speed-up of the second thread under the same machine load.
void BM_FollowerStaticThreadsInterleaved(benchmark::State& state) {
  using Clock = std::chrono::steady_clock;
  const int n = static_cast<int>(state.range(0));
  Team one(warmStaticTeam(n, Layout::kTiled)), two(one);
  one.setThreads(1);
  two.setThreads(2);
  double tOne = 0.0, tTwo = 0.0;
  for (auto _ : state) {
    const Clock::time_point t0 = Clock::now();
    one.step(kDt);
    const Clock::time_point t1 = Clock::now();
    two.step(kDt);
    tTwo += std::chrono::duration<double>(Clock::now() - t1).count();
    tOne += std::chrono::duration<double>(t1 - t0).count();
  }
  checkClean(state, one);
  checkClean(state, two);
  // The two copies drive the same steps: their followers must agree bit for bit.
  for (std::size_t i = 0; i < one.followers().size(); ++i)
    if (one.followers()[i].pose.x != two.followers()[i].pose.x || one.followers()[i].pose.y != two.followers()[i].pose.y)
      state.SkipWithError("1 and 2 threads disagree");
  const double steps = static_cast<double>(state.iterations());
  state.counters["wall_per_follower_1"] = tOne / steps / n;
  state.counters["wall_per_follower_2"] = tTwo / steps / n;
  state.counters["speedup"] = tOne / tTwo;
  state.counters["threads_used"] = two.threads();
}
BENCHMARK(BM_FollowerStaticThreadsInterleaved)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMicrosecond);

// ------------------------------------------------------------------------------ switching

// A warmed team of n followers switching from the grid to its mirror image over 1000 km of
// leader distance, so that every step of the benchmark falls inside the switch.
const Team& switchingTeam(int n) {
  static std::map<int, std::unique_ptr<Team>> cache;
  auto& slot = cache[n];
  if (slot) return *slot;
  TeamSpec spec = staticSpec(n, Layout::kTiled);
  spec.formations.push_back(grid("mirror", n, Layout::kTiled, true));
  slot = std::make_unique<Team>(std::move(spec));
  warmUp(*slot);
  slot->requestSwitch({slot->leaderDistance() + 1.0, "mirror", 1e6, PProfile::kCubic});
  for (int k = 0; k < 100000 && slot->followers().front().mode != FollowerMode::kSwitching; ++k) slot->step(kDt);
  return *slot;
}

void BM_FollowerSwitching(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  Team team(switchingTeam(n));
  const std::int64_t allocs = allocations();
  for (auto _ : state) team.step(kDt);
  state.counters["allocs_per_step"] = static_cast<double>(allocations() - allocs) / static_cast<double>(state.iterations());
  std::int64_t switching = 0;
  for (const FollowerState& f : team.followers()) switching += f.mode == FollowerMode::kSwitching;
  if (switching != n) state.SkipWithError("not every follower was switching");
  if (team.limitViolations() > 0) state.SkipWithError("follower limit violation");
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["per_follower"] = perItem(n);
}
BENCHMARK(BM_FollowerSwitching)->Arg(100)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);

// ------------------------------------------------------------------------------ acquiring

// n followers that start 200 m behind their slots (2 m to the side) behind a straight leader,
// each on a committed Hermite curve (no collision checker; tiled slots, so curves share
// places). Built and planned once per n.
struct Acquiring {
  std::unique_ptr<Team> planned;  // right after the step that planned every curve
  std::int64_t episode = 0;       // steps during which every follower is still on its curve
};

const Acquiring& acquiringTeam(int n) {
  static std::map<int, Acquiring> cache;
  Acquiring& a = cache[n];
  if (a.planned) return a;
  TeamSpec s;
  s.vehicleTypes = {car(), fastCar()};
  s.leaderType = "fast_car";
  s.controller = straightLeader();
  s.formations = {grid("grid", n, Layout::kTiled)};
  s.assignSlots = false;  // least-distance assignment is O(n^3): not what this measures
  for (const Slot& slot : s.formations.front().slots) s.followers.push_back({"car", geometry::Pose2{slot.p - 200.0, slot.q + 2.0, 0.0}});
  s.schedule = {{0.0, "grid", 0.0, PProfile::kCubic}};
  a.planned = std::make_unique<Team>(std::move(s));
  a.planned->step(kDt);
  double end = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < a.planned->followers().size(); ++i) {
    const control::AcquisitionPlan* plan = a.planned->acquisition(i);
    end = plan ? std::min(end, plan->d0 + plan->length) : -1.0;
  }
  const double perStep = a.planned->leaderControls().u * kDt;
  a.episode = std::max<std::int64_t>(0, static_cast<std::int64_t>((end - a.planned->leaderDistance()) / perStep) - 2);
  return a;
}

void BM_FollowerAcquiring(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Acquiring& a = acquiringTeam(n);
  if (a.episode < 10) {
    state.SkipWithError("curves too short or not planned");
    return;
  }
  auto team = std::make_unique<Team>(*a.planned);
  std::int64_t inEpisode = 0, allocs = 0;
  for (auto _ : state) {
    if (inEpisode == a.episode) {
      // Back to the start of the curves before any follower reaches its slot.
      state.PauseTiming();
      team = std::make_unique<Team>(*a.planned);
      inEpisode = 0;
      state.ResumeTiming();
    }
    const std::int64_t before = allocations();
    team->step(kDt);
    allocs += allocations() - before;
    ++inEpisode;
  }
  state.counters["allocs_per_step"] = static_cast<double>(allocs) / static_cast<double>(state.iterations());
  for (std::size_t i = 0; i < team->followers().size(); ++i)
    if (!team->acquisition(i)) state.SkipWithError("a follower left its curve");
  if (team->limitViolations() > 0) state.SkipWithError("follower limit violation");
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["per_follower"] = perItem(n);
  state.counters["episode_steps"] = static_cast<double>(a.episode);
}
BENCHMARK(BM_FollowerAcquiring)->Arg(100)->Arg(1000)->Arg(10000)->Unit(benchmark::kMicrosecond);

// ------------------------------------------------------------------------------ kernels
// What a static follower's step is made of, one operation at a time, on the leader history of
// the warmed 10 000-follower grid, and a lower bound for the whole step: the same exact pieces
// over contiguous per-follower arrays, with nothing else per follower.

constexpr int kKernelFollowers = 10000;

// One exact arc (Eq. 1): sinc of the half turn and a sincos of the chord direction.
void BM_Kernel_AdvanceArc(benchmark::State& state) {
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> K(-0.05, 0.05), L(0.0, 0.4), th(-3.0, 3.0);
  std::vector<geometry::Pose2> poses(1024);
  std::vector<double> ks(1024), ls(1024);
  for (std::size_t i = 0; i < poses.size(); ++i) {
    poses[i] = {0.0, 0.0, th(rng)};
    ks[i] = K(rng);
    ls[i] = L(rng);
  }
  std::size_t i = 0;
  for (auto _ : state) {
    const geometry::Pose2 p = geometry::advanceArc(poses[i], ks[i], ls[i]);
    benchmark::DoNotOptimize(p);
    i = (i + 1) & 1023;
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Kernel_AdvanceArc);

// LeaderPath::find(s): binary search over the retained segments, at random s.
void BM_Kernel_PathFind(benchmark::State& state) {
  const geometry::LeaderPath& path = warmStaticTeam(kKernelFollowers, Layout::kTiled).path();
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> s(path.beginS(), path.endS());
  std::vector<double> at(1024);
  for (double& v : at) v = s(rng);
  std::size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(path.find(at[i]));
    i = (i + 1) & 1023;
  }
  state.SetItemsProcessed(state.iterations());
  state.counters["segments"] = static_cast<double>(path.size());
}
BENCHMARK(BM_Kernel_PathFind);

// Team::slotError(i) for every follower: what the reacquire check in updateAcquisitions costs
// each static follower each step (pointAt and poseAt: two binary searches, two arcs).
void BM_Kernel_SlotError(benchmark::State& state) {
  const Team& team = warmStaticTeam(kKernelFollowers, Layout::kTiled);
  const std::size_t n = team.followers().size();
  for (auto _ : state)
    for (std::size_t i = 0; i < n; ++i) benchmark::DoNotOptimize(team.slotError(i));
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(n));
  state.counters["per_follower"] = perItem(static_cast<double>(n));
}
BENCHMARK(BM_Kernel_SlotError)->Unit(benchmark::kMicrosecond);

// The floor of a static step: the leader appends one arc, and each follower walks its cursor
// over the segments under [d + p, d + L + p] and drives one exact arc of Eq. 9 per segment,
// from structure-of-arrays state. Nothing else (no speed clamp pass, no reacquire check, no
// events): what Team::step's per-follower cost could come down to.
void BM_Kernel_StaticFloor(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  const Team& warm = warmStaticTeam(n, Layout::kTiled);
  geometry::LeaderPath path = warm.path();
  std::vector<double> p(n), q(n), u(n), K(n);
  std::vector<geometry::Pose2> pose(n);
  std::vector<geometry::LeaderPath::Index> cursor(n);
  const Formation& f = warm.formations().front();
  for (int i = 0; i < n; ++i) {
    p[i] = f.slots[i].p;
    q[i] = f.slots[i].q;
    pose[i] = warm.followers()[i].pose;
    cursor[i] = path.find(path.endS() + p[i]);
  }
  const double uL = warm.leaderControls().u, minP = *std::min_element(p.begin(), p.end());
  double t = warm.time();
  const double Kc = warm.admissible().curvatureBound();
  for (auto _ : state) {
    t += kDt;
    const double KL = 0.5 * Kc * std::sin(2.0 * 3.14159265358979323846 * t / 20.0), L = uL * kDt;
    const double dBegin = path.endS();
    path.append(KL, L, uL);
    const geometry::LeaderPath::Index last = path.endIndex() - 1;
    for (int i = 0; i < n; ++i) {
      double s = dBegin + p[i];
      const double sb = s + L;
      auto j = path.find(s, cursor[i]);
      while (s < sb) {
        const geometry::PathSegment seg = path.segment(j);
        const double e = j >= last ? sb : std::min(sb, seg.endS());
        const double N = 1.0 - q[i] * seg.K;
        pose[i] = geometry::advanceArc(pose[i], seg.K / N, (e - s) * N);
        u[i] = uL * N;
        K[i] = seg.K / N;
        s = e;
        if (s < sb) ++j;
      }
      cursor[i] = j;
    }
    path.trimBefore(path.endS() + minP - 50.0);
  }
  benchmark::DoNotOptimize(pose.data());
  state.SetItemsProcessed(state.iterations() * n);
  state.counters["per_follower"] = perItem(n);
}
BENCHMARK(BM_Kernel_StaticFloor)->Arg(10000)->Arg(100000)->Unit(benchmark::kMicrosecond);

// ------------------------------------------------------------------------------ history memory

// LeaderPath::memoryBytes after `seconds` of simulated time on the default scenario (a switch,
// then turns held for the rest of the run): independent of the run's length when trimming works.
void BM_LeaderHistory(benchmark::State& state) {
  const std::int64_t seconds = state.range(0);
  const scenario::Scenario sc = scenario::loadScenario(FORMATIONS_ASSETS_DIR "/scenarios/default.json");
  const std::int64_t steps = static_cast<std::int64_t>(std::llround(static_cast<double>(seconds) / sc.dt));
  std::size_t bytes = 0, segments = 0, peakSegments = 0;
  for (auto _ : state) {
    Team team(sc.freshTeamSpec());
    for (std::int64_t k = 0; k < steps; ++k) {
      team.step(sc.dt);
      peakSegments = std::max(peakSegments, team.path().size());
    }
    bytes = team.path().memoryBytes();
    segments = team.path().size();
  }
  state.counters["history_bytes"] = static_cast<double>(bytes);
  state.counters["history_segments"] = static_cast<double>(segments);
  state.counters["peak_segments"] = static_cast<double>(peakSegments);
  state.counters["steps"] = static_cast<double>(steps);
}
BENCHMARK(BM_LeaderHistory)->Arg(60)->Arg(3600)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace formations::bench
