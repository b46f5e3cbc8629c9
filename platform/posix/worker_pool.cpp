#include "sharp_platform/worker_pool.h"

#include <pthread.h>
#include <sched.h>

#if defined(__linux__)
#include <linux/futex.h>
#include <sys/syscall.h>
#include <unistd.h>
#endif

#if defined(__x86_64__) || defined(__i386__)
#include <immintrin.h>
#define SHARP_CPU_RELAX() _mm_pause()
#else
#define SHARP_CPU_RELAX() ((void)0)
#endif

namespace sharp::platform {
namespace {

// Spins before sleeping: long enough to bridge the short serial parts between
// the parallel loops of one engine step (tens of microseconds).
constexpr int kSpinIterations = 1 << 12;

void FutexWait(std::atomic<uint32_t>* word, uint32_t expected) {
#if defined(__linux__)
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(word), FUTEX_WAIT_PRIVATE, expected, nullptr, nullptr, 0);
#else
  (void)word;
  (void)expected;
  sched_yield();
#endif
}

void FutexWakeAll(std::atomic<uint32_t>* word) {
#if defined(__linux__)
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(word), FUTEX_WAKE_PRIVATE, 0x7fffffff, nullptr, nullptr, 0);
#else
  (void)word;
#endif
}

static_assert(sizeof(std::atomic<uint32_t>) == sizeof(uint32_t), "futex word");

}  // namespace

bool WorkerPool::Init(int threads, bool pin) {
  if (threads < 1 || threads > kMaxThreads || threads_ != 1 || workers_[1].joinable()) return false;
  stop_.store(false);
  const int cpus = static_cast<int>(std::thread::hardware_concurrency());
  const uint32_t start = generation_.load();  // a worker waits for the first loop after this
  for (int w = 1; w < threads; ++w) {
    workers_[w] = std::thread(&WorkerPool::WorkerMain, this, w, start);
    if (!workers_[w].joinable()) {
      threads_ = w;
      Shutdown();
      return false;
    }
    if (pin && cpus > 0) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(w % cpus, &set);
      pthread_setaffinity_np(workers_[w].native_handle(), sizeof set, &set);
    }
  }
  threads_ = threads;
  return true;
}

void WorkerPool::Shutdown() {
  stop_.store(true);
  generation_.fetch_add(1);
  FutexWakeAll(&generation_);
  for (int w = 1; w < kMaxThreads; ++w) {
    if (workers_[w].joinable()) workers_[w].join();
  }
  threads_ = 1;
}

void WorkerPool::RunTasks(int id) {
  for (;;) {
    const int i = next_.fetch_add(1, std::memory_order_relaxed);
    if (i >= n_) return;
    fn_(ctx_, i, id);
  }
}

void WorkerPool::WorkerMain(int id, uint32_t seen) {
  for (;;) {
    // Wait for the next loop: spin, then sleep on the generation word.
    uint32_t g = generation_.load(std::memory_order_acquire);
    for (int s = 0; g == seen && s < kSpinIterations; ++s) {
      SHARP_CPU_RELAX();
      g = generation_.load(std::memory_order_acquire);
    }
    while (g == seen) {
      sleepers_.fetch_add(1);
      FutexWait(&generation_, seen);
      sleepers_.fetch_sub(1);
      g = generation_.load(std::memory_order_acquire);
    }
    seen = g;
    if (stop_.load()) return;
    RunTasks(id);
    if (pending_.fetch_sub(1) == 1 && caller_sleeping_.load() != 0) {  // seq_cst: see the barrier
      FutexWakeAll(&pending_);
    }
  }
}

void WorkerPool::ParallelFor(int n, TaskFn fn, void* ctx) {
  if (n <= 0) return;
  if (threads_ == 1 || n == 1) {
    for (int i = 0; i < n; ++i) fn(ctx, i, 0);
    return;
  }
  fn_ = fn;
  ctx_ = ctx;
  n_ = n;
  next_.store(0, std::memory_order_relaxed);
  pending_.store(static_cast<uint32_t>(threads_ - 1), std::memory_order_relaxed);
  generation_.fetch_add(1);  // seq_cst: publishes the loop, ordered before reading sleepers_
  if (sleepers_.load() > 0) FutexWakeAll(&generation_);
  RunTasks(0);
  // Barrier: every worker has left RunTasks (so all tasks are done).
  uint32_t p = pending_.load(std::memory_order_acquire);
  for (int s = 0; p != 0 && s < kSpinIterations; ++s) {
    SHARP_CPU_RELAX();
    p = pending_.load(std::memory_order_acquire);
  }
  while (p != 0) {
    caller_sleeping_.store(1);
    p = pending_.load();
    if (p != 0) FutexWait(&pending_, p);
    caller_sleeping_.store(0);
    p = pending_.load(std::memory_order_acquire);
  }
}

}  // namespace sharp::platform
