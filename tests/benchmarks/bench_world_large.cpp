// BM_WorldStepLarge/<mode>/N: one whole world step (stepSimulation: the action's pre-tick and
// writes, Bullet's collision detection, solver and contact monitoring) with N kinematic vehicles
// and a crate on every 1000th vehicle's roof, for N = 10 000 and 100 000, and 1 000 000 when
// the environment variable FORMATIONS_BENCH_1M is set (about 7 GB; a few minutes per mode, most
// of it warming the team):
//   bare  the same boxes moved by a trivial action (every box a body in the world);
//   all   FormationAction with Residency::kAll (every vehicle a body in the world);
//   all_dw  the same in a bullet::DynamicsWorld (no saveKinematicState for the vehicles);
//   near  FormationAction with Residency::kNear (only vehicles near another vehicle or a
//         non-static body are in the world).
// Run them on their own (they take minutes to build and warm):
//   formations_benchmarks --benchmark_filter='BM_WorldStepLarge' --benchmark_repetitions=3
#include "scenes.h"

#include <BulletCollision/BroadphaseCollision/btDbvtBroadphase.h>

#include <benchmark/benchmark.h>

#include <cstdlib>
#include <string>

namespace formations::bench {
namespace {

using benchmark::Counter;

// One crate per this many vehicles.
constexpr int kCrateEvery = 1000;

enum class LargeMode { kBare, kAll, kAllDynamicsWorld, kNear };

std::unique_ptr<World> makeLargeWorld(LargeMode mode, int n) {
  std::unique_ptr<World> w;
  switch (mode) {
    case LargeMode::kBare: w = bareWorld(n); break;
    case LargeMode::kAll: w = formationWorld(n); break;
    case LargeMode::kAllDynamicsWorld: w = formationWorld(n, Broadphase::kDbvt, 1, {}, true); break;
    case LargeMode::kNear: {
      bullet::ActionOptions o;
      o.residency = bullet::Residency::kNear;
      w = formationWorld(n, Broadphase::kDbvt, 1, o);
      break;
    }
  }
  addCrates(*w, n, kCrateEvery);
  return w;
}

void BM_WorldStepLarge(benchmark::State& state, LargeMode mode) {
  const int n = static_cast<int>(state.range(0));
  static std::string builtFor;
  static std::unique_ptr<World> world;
  const std::string key = std::to_string(static_cast<int>(mode)) + "/" + std::to_string(n);
  if (builtFor != key || !world) {
    world.reset();  // the previous one first: these worlds are large
    world = makeLargeWorld(mode, n);
    for (int k = 0; k < 10; ++k) world->step();  // past the broadphase's first sorting steps
    builtFor = key;
  }
  World& w = *world;
  for (auto _ : state) w.step();

  int touching = 0;
  for (int m = 0; m < w.dispatcher->getNumManifolds(); ++m)
    if (w.dispatcher->getManifoldByIndexInternal(m)->getNumContacts() > 0) ++touching;
  std::int64_t vehiclePairs = 0;
  std::size_t resident = w.vehicles;
  for (auto& a : w.actions)
    if (auto* f = dynamic_cast<bullet::FormationAction*>(a.get())) {
      vehiclePairs += f->contactPairsTotal();
      resident = f->bodiesInWorld();
    }
  state.counters["Hz"] = Counter(1.0, Counter::kIsIterationInvariantRate);
  state.counters["per_vehicle"] = Counter(static_cast<double>(w.vehicles), Counter::kIsIterationInvariantRate | Counter::kInvert);
  state.counters["vehicles"] = static_cast<double>(w.vehicles);
  state.counters["in_world"] = static_cast<double>(resident);
  state.counters["touching_manifolds"] = touching;
  state.counters["contact_pairs_total"] = static_cast<double>(vehiclePairs);
  // The share of broadphase box updates that refit a leaf of the tree (Bullet's own estimate).
  state.counters["refit_ratio"] = static_cast<double>(static_cast<btDbvtBroadphase*>(w.broadphase.get())->m_updates_ratio);
  state.counters["pairs"] = static_cast<double>(w.broadphase->getOverlappingPairCache()->getNumOverlappingPairs());
}

void registerLarge() {
  const bool million = std::getenv("FORMATIONS_BENCH_1M") != nullptr;
  const std::pair<const char*, LargeMode> modes[] = {{"bare", LargeMode::kBare}, {"all", LargeMode::kAll},
                                                      {"all_dw", LargeMode::kAllDynamicsWorld},
                                                      {"near", LargeMode::kNear}};
  for (const auto& [name, mode] : modes) {
    auto* b = benchmark::RegisterBenchmark((std::string("BM_WorldStepLarge/") + name).c_str(),
                                           [mode = mode](benchmark::State& s) { BM_WorldStepLarge(s, mode); });
    b->Arg(10000)->Arg(100000)->Unit(benchmark::kMillisecond);
    if (million) b->Arg(1000000);
  }
}
const bool registered = (registerLarge(), true);

}  // namespace
}  // namespace formations::bench
