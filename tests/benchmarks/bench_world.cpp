// Whole Bullet world steps with N kinematic vehicles: moved by a trivial action (bare) or by
// FormationAction (one team of N − 1 followers, or N/50 teams of 49), and the same bare world
// with other broadphases and settings.
#include "scenes.h"

#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>

#include <benchmark/benchmark.h>

#include <chrono>
#include <ctime>
#include <functional>
#include <string>

namespace formations::bench {
namespace {

using benchmark::Counter;

// The first steps after the bodies enter the broadphase cost more (the dbvt sorts its new
// leaves between its two trees): not part of the steady state the benchmarks measure.
void settle(World& w) {
  for (int k = 0; k < 10; ++k) w.step();
}

// The world of the last benchmark, kept while the next one asks for the same: the estimation
// runs and repetitions of one benchmark then build (and warm) it once.
World& cachedWorld(const std::string& key, const std::function<std::unique_ptr<World>()>& make) {
  static std::string currentKey;
  static std::unique_ptr<World> current;
  if (key != currentKey || !current) {
    current.reset();  // free the previous one first: 100 000-vehicle worlds are large
    current = make();
    currentKey = key;
    settle(*current);
  }
  return *current;
}

// Counters every world benchmark reports: seconds per vehicle, steps per second (Hz, from CPU
// time like the rest), vehicle pairs in the broadphase, manifolds and vehicle contacts.
void reportWorld(benchmark::State& state, World& w) {
  const double n = static_cast<double>(w.vehicles);
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(w.vehicles));
  state.counters["per_vehicle"] = Counter(n, Counter::kIsIterationInvariantRate | Counter::kInvert);
  state.counters["Hz"] = Counter(1.0, Counter::kIsIterationInvariantRate);
  state.counters["vehicles"] = n;
  state.counters["pairs"] = static_cast<double>(w.broadphase->getOverlappingPairCache()->getNumOverlappingPairs());
  state.counters["manifolds"] = static_cast<double>(w.dispatcher->getNumManifolds());
  std::int64_t contacts = 0;
  for (auto& a : w.actions)
    if (auto* f = dynamic_cast<bullet::FormationAction*>(a.get())) contacts += f->contactPairsTotal();
  state.counters["contact_pairs_total"] = static_cast<double>(contacts);
}

enum class Mode { kBare, kFormation, kBareTeams, kTeams, kBarePredict, kFormationPredict, kFormationThreads2, kBareFat, kFormationDw };

std::unique_ptr<World> makeWorld(Mode mode, int n) {
  switch (mode) {
    case Mode::kBare: return bareWorld(n);
    case Mode::kFormation: return formationWorld(n);
    case Mode::kBareTeams: {
      BareOptions o;
      o.layout = BareLayout::kTeams;
      return bareWorld(n, o);
    }
    case Mode::kTeams: return formationTeamsWorld(n);
    case Mode::kBarePredict: {
      BareOptions o;
      o.broadphase = Broadphase::kDbvtPredict;
      return bareWorld(n, o);
    }
    case Mode::kFormationPredict: return formationWorld(n, Broadphase::kDbvtPredict);
    case Mode::kFormationThreads2: return formationWorld(n, Broadphase::kDbvt, 2);
    case Mode::kBareFat: {
      BareOptions o;
      o.fatLeaves = true;
      return bareWorld(n, o);
    }
    case Mode::kFormationDw: return formationWorld(n, Broadphase::kDbvt, 1, {}, true);
  }
  return nullptr;
}

void BM_WorldStep(benchmark::State& state, Mode mode) {
  const int n = static_cast<int>(state.range(0));
  World& w = cachedWorld("world/" + std::to_string(static_cast<int>(mode)) + "/" + std::to_string(n),
                         [&] { return makeWorld(mode, n); });
  const std::int64_t allocs = allocations();
  for (auto _ : state) w.step();
  state.counters["allocs_per_step"] = static_cast<double>(allocations() - allocs) / static_cast<double>(state.iterations());
  reportWorld(state, w);
}

#define FORMATIONS_WORLD_SIZES Arg(100)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond)
BENCHMARK_CAPTURE(BM_WorldStep, bare, Mode::kBare)->FORMATIONS_WORLD_SIZES;
BENCHMARK_CAPTURE(BM_WorldStep, formation, Mode::kFormation)->FORMATIONS_WORLD_SIZES;
BENCHMARK_CAPTURE(BM_WorldStep, bare_teams, Mode::kBareTeams)->FORMATIONS_WORLD_SIZES;
BENCHMARK_CAPTURE(BM_WorldStep, teams, Mode::kTeams)->FORMATIONS_WORLD_SIZES;
// The two worlds of BM_WorldStepInterleaved's fair ratio, each on its own (for profiling): the
// bare mover keeping its leaves as FormationAction does, and the formation in a DynamicsWorld.
BENCHMARK_CAPTURE(BM_WorldStep, bare_fat_leaves, Mode::kBareFat)->FORMATIONS_WORLD_SIZES;
BENCHMARK_CAPTURE(BM_WorldStep, formation_dw, Mode::kFormationDw)->FORMATIONS_WORLD_SIZES;
// The same two worlds with the dbvt's velocity prediction (the best broadphase setting below).
BENCHMARK_CAPTURE(BM_WorldStep, bare_predict, Mode::kBarePredict)->FORMATIONS_WORLD_SIZES;
BENCHMARK_CAPTURE(BM_WorldStep, formation_predict, Mode::kFormationPredict)->FORMATIONS_WORLD_SIZES;
// formation/N with the team's followers advanced on 2 threads. Timed by the wall clock (the
// other thread's CPU time is not this thread's): compare with the real_time of bare/N and of
// formation/N in the JSON, and only on an otherwise idle machine.
BENCHMARK_CAPTURE(BM_WorldStep, formation_threads2, Mode::kFormationThreads2)->FORMATIONS_WORLD_SIZES->UseRealTime();

// ------------------------------------------------------------------------------ interleaved

double threadSeconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

// bare/N, bare/N with FormationAction's leaves, formation/N and formation/N in a
// bullet::DynamicsWorld stepped alternately in one loop, each timed by this thread's CPU clock:
// the ratios then see the same machine load.
void BM_WorldStepInterleaved(benchmark::State& state) {
  const int n = static_cast<int>(state.range(0));
  static int builtFor = -1;
  static std::unique_ptr<World> bare, bareFat, formation, formationDw;
  if (builtFor != n) {
    bare.reset();
    bareFat.reset();
    formation.reset();
    formationDw.reset();
    bare = bareWorld(n);
    BareOptions fat;
    fat.fatLeaves = true;
    bareFat = bareWorld(n, fat);
    formation = formationWorld(n);
    formationDw = formationWorld(n, Broadphase::kDbvt, 1, {}, true);
    settle(*bare);
    settle(*bareFat);
    settle(*formation);
    settle(*formationDw);
    builtFor = n;
  }
  double tBare = 0.0, tBareFat = 0.0, tFormation = 0.0, tFormationDw = 0.0;
  for (auto _ : state) {
    const double t0 = threadSeconds();
    bare->step();
    const double t1 = threadSeconds();
    bareFat->step();
    const double t2 = threadSeconds();
    formation->step();
    const double t3 = threadSeconds();
    formationDw->step();
    tFormationDw += threadSeconds() - t3;
    tFormation += t3 - t2;
    tBareFat += t2 - t1;
    tBare += t1 - t0;
  }
  const double steps = static_cast<double>(state.iterations());
  state.counters["bare_per_vehicle"] = tBare / steps / n;
  state.counters["bare_fat_leaves_per_vehicle"] = tBareFat / steps / n;
  state.counters["formation_per_vehicle"] = tFormation / steps / n;
  // Formation step time over the bare world's, Bullet refitting every leaf there ...
  state.counters["ratio"] = tFormation / tBare;
  // ... and over a bare world whose mover keeps its leaves as FormationAction does: the
  // action's own cost (team step, pose and velocity writes, contact monitoring) on top of the
  // same Bullet work.
  state.counters["ratio_fat_leaves"] = tFormation / tBareFat;
  state.counters["formation_Hz"] = steps / tFormation;
  // The formation world as a bullet::DynamicsWorld (no saveKinematicState for the vehicles).
  state.counters["formation_dw_per_vehicle"] = tFormationDw / steps / n;
  state.counters["ratio_dw"] = tFormationDw / tBare;
  state.counters["ratio_dw_fat_leaves"] = tFormationDw / tBareFat;
}
BENCHMARK(BM_WorldStepInterleaved)->FORMATIONS_WORLD_SIZES;

// formation/N with the team on 1 thread and on 2 threads, stepped alternately, each step timed
// by the wall clock (both see the same machine load): the speed-up of the whole world step.
void BM_WorldStepThreadsInterleaved(benchmark::State& state) {
  using Clock = std::chrono::steady_clock;
  const int n = static_cast<int>(state.range(0));
  static int builtFor = -1;
  static std::unique_ptr<World> one, two;
  if (builtFor != n) {
    one.reset();
    two.reset();
    one = formationWorld(n, Broadphase::kDbvt, 1);
    two = formationWorld(n, Broadphase::kDbvt, 2);
    settle(*one);
    settle(*two);
    builtFor = n;
  }
  double tOne = 0.0, tTwo = 0.0;
  for (auto _ : state) {
    const Clock::time_point t0 = Clock::now();
    one->step();
    const Clock::time_point t1 = Clock::now();
    two->step();
    tTwo += std::chrono::duration<double>(Clock::now() - t1).count();
    tOne += std::chrono::duration<double>(t1 - t0).count();
  }
  const double steps = static_cast<double>(state.iterations());
  state.counters["wall_Hz_1"] = steps / tOne;
  state.counters["wall_Hz_2"] = steps / tTwo;
  state.counters["speedup"] = tOne / tTwo;
}
BENCHMARK(BM_WorldStepThreadsInterleaved)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);

// ------------------------------------------------------------------------------ broadphase

// A bare world on the straight grid of a new team (rows of vehicles side by side at equal x).
enum class Variant {
  kDbvt,          // btDbvtBroadphase as btDiscreteDynamicsWorld users build it
  kDbvtStill,     // ... with the bodies rewritten in place, never moving
  kDbvtNoForce,   // ... with setForceUpdateAllAabbs(false)
  kDbvtPredict,   // ... with setVelocityPrediction(0.5): fat leaves stretched along the motion
  kDbvtDeferred,  // ... with m_deferedcollide: one tree-vs-tree pass per step instead of a query per moved leaf
  kDbvtPredictDeferred,  // both
  kAxisSweep32,   // bt32BitAxisSweep3 over ±100 km
  kSimple,        // btSimpleBroadphase (all pairs)
  kDense,         // dbvt, columns 2.1 m apart: neighbours' boxes 0.1 m apart, AABB pairs reach the narrowphase
  kDenseNoPairs,  // the same layout with vehicle–vehicle pairs masked out
};

void BM_Broadphase(benchmark::State& state, Variant v) {
  const int n = static_cast<int>(state.range(0));
  BareOptions o;
  o.layout = BareLayout::kStraightGrid;
  switch (v) {
    case Variant::kDbvt: break;
    case Variant::kDbvtStill: o.moving = false; break;
    case Variant::kDbvtNoForce: o.forceUpdateAllAabbs = false; break;
    case Variant::kDbvtPredict: o.broadphase = Broadphase::kDbvtPredict; break;
    case Variant::kDbvtDeferred: break;
    case Variant::kDbvtPredictDeferred: o.broadphase = Broadphase::kDbvtPredictDeferred; break;
    case Variant::kAxisSweep32: o.broadphase = Broadphase::kAxisSweep32; break;
    case Variant::kSimple: o.broadphase = Broadphase::kSimple; break;
    case Variant::kDense: o.columnSpacing = 2.1; break;
    case Variant::kDenseNoPairs:
      o.columnSpacing = 2.1;
      o.mask = bullet::kVehicleMask & ~bullet::kVehicleGroup;
      break;
  }
  World& w = cachedWorld("broadphase/" + std::to_string(static_cast<int>(v)) + "/" + std::to_string(n), [&] {
    std::unique_ptr<World> world = bareWorld(n, o);
    if (v == Variant::kDbvtDeferred) static_cast<btDbvtBroadphase*>(world->broadphase.get())->m_deferedcollide = true;
    return world;
  });
  for (auto _ : state) w.step();
  reportWorld(state, w);
}

#define FORMATIONS_BROADPHASE(name, variant) \
  BENCHMARK_CAPTURE(BM_Broadphase, name, variant)->Arg(1000)->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond)
FORMATIONS_BROADPHASE(dbvt, Variant::kDbvt);
FORMATIONS_BROADPHASE(dbvt_still, Variant::kDbvtStill);
FORMATIONS_BROADPHASE(dbvt_no_force_update, Variant::kDbvtNoForce);
FORMATIONS_BROADPHASE(dbvt_predict, Variant::kDbvtPredict);
FORMATIONS_BROADPHASE(dbvt_deferred, Variant::kDbvtDeferred);
FORMATIONS_BROADPHASE(dbvt_predict_deferred, Variant::kDbvtPredictDeferred);
FORMATIONS_BROADPHASE(dense, Variant::kDense);
FORMATIONS_BROADPHASE(dense_no_pairs, Variant::kDenseNoPairs);
// Sweep and prune: 2.3 us per vehicle at 10 000 (the sorts along each axis dominate); 100 000
// took 5 minutes to build and 1.9 s per step once, so it is left out.
BENCHMARK_CAPTURE(BM_Broadphase, axis_sweep_32, Variant::kAxisSweep32)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond);
// All pairs every step: 100 000 would take minutes per step.
BENCHMARK_CAPTURE(BM_Broadphase, simple, Variant::kSimple)->Arg(1000)->Arg(10000)->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace formations::bench
