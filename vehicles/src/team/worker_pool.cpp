// The worker pool of Team's parallel advance: its threads and their job hand-over.
#include <formations/detail/team_state.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <system_error>
#include <thread>

namespace formations::detail {
namespace {

// How long run() spins for the workers' last chunks before it sleeps: it has just been
// running, and on a loaded machine a thread that sleeps may wait a whole time slice to run again.
constexpr std::chrono::microseconds kSpin{200};

inline void relax() noexcept {
#if defined(__x86_64__) || defined(__i386__)
  __builtin_ia32_pause();
#endif
}

}  // namespace

// One job at a time: run() publishes it under the mutex with a new generation and wakes the
// workers; every thread, the caller included, claims chunks from an atomic counter until none
// is left. run() returns once every chunk is done and no worker still holds the job, so the
// next job never meets a worker of the last one; a worker that wakes late finds no chunk left
// and leaves before the next job is published.
struct WorkerPool::State {
  std::mutex mutex;
  std::condition_variable wake;  // workers: a new generation, or stop
  std::condition_variable idle;  // run(): the job is finished
  std::vector<std::thread> workers;
  std::uint64_t generation = 0;
  bool stopping = false;
  Job job = nullptr;
  void* context = nullptr;
  std::size_t chunks = 0;
  std::atomic<int> busy{0};  // workers inside the job (changed under the mutex or after it)
  std::atomic<std::size_t> next{0};
  std::atomic<std::size_t> done{0};

  void work() noexcept {
    for (std::size_t c; (c = next.fetch_add(1, std::memory_order_relaxed)) < chunks;) {
      job(context, c);
      done.fetch_add(1, std::memory_order_release);
    }
  }

  void loop() noexcept {
    std::uint64_t seen = 0;
    std::unique_lock<std::mutex> lock(mutex);
    for (;;) {
      wake.wait(lock, [&] { return stopping || generation != seen; });
      if (stopping) return;
      seen = generation;
      busy.fetch_add(1, std::memory_order_relaxed);
      lock.unlock();
      work();
      lock.lock();
      if (busy.fetch_sub(1, std::memory_order_release) == 1) idle.notify_all();
    }
  }

  // Until `ready()` holds: spinning first, then asleep on `idle`.
  template <class Ready>
  void await(Ready ready) noexcept {
    const auto until = std::chrono::steady_clock::now() + kSpin;
    for (int k = 1; !ready(); ++k) {
      relax();
      if (k % 64 == 0 && std::chrono::steady_clock::now() > until) {
        std::unique_lock<std::mutex> lock(mutex);
        idle.wait(lock, ready);
        return;
      }
    }
  }
};

WorkerPool::WorkerPool(int threads) { start(threads); }

WorkerPool::WorkerPool(const WorkerPool& other) { start(other.threads_); }

WorkerPool& WorkerPool::operator=(const WorkerPool& other) {
  if (this != &other) {
    stop();
    start(other.threads_);
  }
  return *this;
}

WorkerPool::WorkerPool(WorkerPool&& other) noexcept : state_(std::move(other.state_)), threads_(other.threads_) {
  other.threads_ = 1;
}

WorkerPool& WorkerPool::operator=(WorkerPool&& other) noexcept {
  if (this != &other) {
    stop();
    state_ = std::move(other.state_);
    threads_ = other.threads_;
    other.threads_ = 1;
  }
  return *this;
}

WorkerPool::~WorkerPool() { stop(); }

void WorkerPool::start(int threads) {
  threads_ = 1;
  if (threads <= 1) return;
  state_ = std::make_unique<State>();
  state_->workers.reserve(static_cast<std::size_t>(threads - 1));
  try {
    for (int k = 1; k < threads; ++k) state_->workers.emplace_back([s = state_.get()] { s->loop(); });
  } catch (const std::system_error&) {
    // The system gave fewer threads than asked: run with those (results do not depend on it).
  }
  threads_ = 1 + static_cast<int>(state_->workers.size());
  if (threads_ == 1) state_.reset();
}

void WorkerPool::stop() noexcept {
  if (!state_) return;
  {
    std::lock_guard<std::mutex> lock(state_->mutex);
    state_->stopping = true;
  }
  state_->wake.notify_all();
  for (std::thread& t : state_->workers) t.join();
  state_.reset();
  threads_ = 1;
}

void WorkerPool::run(Job job, void* context, std::size_t chunks) noexcept {
  if (!state_ || chunks <= 1) {
    for (std::size_t c = 0; c < chunks; ++c) job(context, c);
    return;
  }
  State& s = *state_;
  // A worker that woke only after the last job had finished may still be looking for chunks of
  // it: let it leave before the job's fields change.
  s.await([&] { return s.busy.load(std::memory_order_acquire) == 0; });
  {
    std::unique_lock<std::mutex> lock(s.mutex);
    // Workers enter a job only under the mutex: checked again here, none can slip in.
    s.idle.wait(lock, [&] { return s.busy.load(std::memory_order_relaxed) == 0; });
    s.job = job;
    s.context = context;
    s.chunks = chunks;
    s.next.store(0, std::memory_order_relaxed);
    s.done.store(0, std::memory_order_relaxed);
    ++s.generation;
  }
  s.wake.notify_all();
  s.work();
  s.await([&] { return s.done.load(std::memory_order_acquire) >= chunks && s.busy.load(std::memory_order_acquire) == 0; });
}

}  // namespace formations::detail
