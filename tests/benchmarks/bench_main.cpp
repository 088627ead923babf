// formations_benchmarks: Google Benchmark's main, plus a global operator new that counts every
// allocation, so that benchmarks can report allocations per step (the hot path allocates nothing
// in steady state). It sees our code and the standard library; Bullet allocates through
// btAlignedAlloc (malloc), which it does not see. See CMakeLists.txt beside this file for how to
// build and run, and summarize.py for the tables.
#include "scenes.h"

#include <benchmark/benchmark.h>

#include <atomic>
#include <cstdlib>
#include <new>

namespace {
std::atomic<std::int64_t> gAllocations{0};
}  // namespace

std::int64_t formations::bench::allocations() noexcept { return gAllocations.load(std::memory_order_relaxed); }

void* operator new(std::size_t size) {
  gAllocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(size ? size : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t size) { return operator new(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept {
  gAllocations.fetch_add(1, std::memory_order_relaxed);
  return std::malloc(size ? size : 1);
}
void* operator new[](std::size_t size, const std::nothrow_t& tag) noexcept { return operator new(size, tag); }
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }

BENCHMARK_MAIN();
