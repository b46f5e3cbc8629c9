// A fixed pool of worker threads for parallel loops.
//
//   WorkerPool pool;
//   pool.Init(2);                        // creates 1 thread (the caller is worker 0)
//   pool.ParallelFor(n, fn, ctx);        // fn(ctx, i, worker) for i in [0, n)
//
// Threads are created only by Init (and joined by Shutdown or the
// destructor). ParallelFor allocates nothing and takes no lock: it publishes
// the loop through atomics, runs tasks on the caller too, and waits for the
// workers at a barrier (spin, then futex sleep). Idle workers spin briefly
// and then sleep on a futex until the next loop. Tasks are taken from a
// shared counter, so which worker runs which task varies; code whose results
// must not depend on that (the engine) writes per-task outputs only.
//
// The member functions match the core's TaskRunner (sharp/parallel.h), which
// this layer does not depend on: wrap a pool with sharp::TaskRunnerFor.
//
// Not reentrant: ParallelFor must not be called from a task, nor from two
// threads at once.
#pragma once

#include <atomic>
#include <cstdint>
#include <thread>

namespace sharp::platform {

class WorkerPool {
 public:
  using TaskFn = void (*)(void* ctx, int task, int worker);
  static constexpr int kMaxThreads = 64;

  WorkerPool() = default;
  ~WorkerPool() { Shutdown(); }
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Starts threads - 1 workers (1 <= threads <= kMaxThreads). pin: worker w
  // is pinned to CPU w modulo the CPUs available (the caller is not pinned).
  // False (and no threads) on a bad count, if already started, or if a
  // thread cannot be created.
  bool Init(int threads, bool pin = false);
  // Stops and joins the workers; the pool can be Init-ed again.
  void Shutdown();

  int workers() const { return threads_; }
  void ParallelFor(int n, TaskFn fn, void* ctx);

 private:
  void WorkerMain(int id, uint32_t seen);
  void RunTasks(int id);

  int threads_ = 1;
  std::thread workers_[kMaxThreads];
  // The current loop (written before generation_ is bumped).
  TaskFn fn_ = nullptr;
  void* ctx_ = nullptr;
  int n_ = 0;
  alignas(64) std::atomic<uint32_t> generation_{0};
  std::atomic<int> sleepers_{0};
  std::atomic<bool> stop_{false};
  alignas(64) std::atomic<int> next_{0};
  alignas(64) std::atomic<uint32_t> pending_{0};
  std::atomic<int> caller_sleeping_{0};
};

}  // namespace sharp::platform
