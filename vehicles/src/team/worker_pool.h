#pragma once
// Team's worker threads (private to the core; Team holds one through detail::PoolHandle).
#include <formations/detail/team_state.h>

#include <cstddef>
#include <memory>

namespace formations {

namespace detail {

/// A small persistent pool of worker threads that runs the chunks of one job at a time (Team's
/// parallel follower updates). Copying makes a new pool with as many threads; the destructor
/// joins them.
class WorkerPool {
 public:
  /// A job: called once for every chunk index in [0, chunks), on any of the threads.
  using Job = void (*)(void* context, std::size_t chunk) noexcept;
  /// A pool of `threads` threads in all, the caller of run() included (threads - 1 workers).
  explicit WorkerPool(int threads = 1);
  /// A new pool with as many threads as `other`.
  WorkerPool(const WorkerPool& other);
  /// Replaces this pool by one with as many threads as `other`.
  WorkerPool& operator=(const WorkerPool& other);
  /// Takes over the threads of `other` (which is left with none besides the caller).
  WorkerPool(WorkerPool&& other) noexcept;
  /// Takes over the threads of `other`.
  WorkerPool& operator=(WorkerPool&& other) noexcept;
  /// Stops and joins the workers.
  ~WorkerPool();
  /// Threads that run(), the caller included, spreads chunks over (>= 1).
  int threads() const noexcept { return threads_; }
  /// Runs job(context, c) for every chunk c in [0, chunks) and returns when all have finished;
  /// the caller takes chunks too. Allocates nothing.
  void run(Job job, void* context, std::size_t chunks) noexcept;

 private:
  struct State;
  void start(int threads);
  void stop() noexcept;
  std::unique_ptr<State> state_;
  int threads_ = 1;
};

}  // namespace detail

}  // namespace formations
