// A fixed pool of worker threads for parallel loops.
//
//   WorkerPool pool;
//   pool.Init(2);                        // creates 1 thread (the caller is worker 0)
//   pool.ParallelFor(n, fn, ctx);        // fn(ctx, i, worker) for i in [0, n)
//   PoolStatus s = pool.Init(2, o);      // WorkerPoolOptions: stack, priority, CPUs
//
// Threads are created only by Init (joined by Shutdown or the destructor);
// ParallelFor allocates nothing and takes no lock. Its member functions match
// the core's TaskRunner (sharp/parallel.h), which this layer does not depend
// on: wrap a pool with sharp::TaskRunnerFor. Not reentrant: ParallelFor must
// not be called from a task, nor from two threads at once. How it works and
// why the options: the comments of WorkerPool and WorkerPoolOptions below.
#pragma once

#include <pthread.h>

#include <atomic>
#include <cstddef>
#include <cstdint>

namespace sharp::platform {

// Scheduling of the pool's threads.
enum class WorkerPolicy : uint8_t {
  kInherit,     // the creating thread's policy and priority (the default)
  kOther,       // SCHED_OTHER; priority = the Linux nice value (-20..19; lowering it needs privileges)
  kFifo,        // SCHED_FIFO; priority 1..99 (needs CAP_SYS_NICE or an RLIMIT_RTPRIO)
  kRoundRobin,  // SCHED_RR; priority 1..99 (as kFifo)
};

// Options apply to the pool's own threads (workers 1..threads-1), never to
// the caller, whose thread the integrator owns. Why these three: on an ECU
// the planner's deadline is met by giving the workers a real-time priority
// at or below the calling task's, pinning them to the cores reserved for
// perception, and sizing their stacks to what the engine needs (its blocks
// use little stack: the scratch is in the engine object), not to the OS
// default of 8 MiB each.
//
//   WorkerPoolOptions o;                 // or: the workers' stack, priority, CPUs
//   o.stack_bytes = 256 << 10;
//   o.policy = WorkerPolicy::kFifo; o.priority = 10;
//   o.cpu[1] = 3;                        // worker 1 on CPU 3
struct WorkerPoolOptions {
  static constexpr int kMaxThreads = 64;
  // Stack of each worker in bytes; 0: the OS default. At least
  // PTHREAD_STACK_MIN (kPoolBadArgument below it); rounded up to the page size.
  size_t stack_bytes = 0;
  WorkerPolicy policy = WorkerPolicy::kInherit;
  int priority = 0;
  // cpu[w]: the CPU worker w (1..threads-1) is pinned to; -1: not pinned
  // (the default). cpu[0] is ignored (the caller is not the pool's).
  int cpu[kMaxThreads];
  WorkerPoolOptions() {
    for (int& c : cpu) c = -1;
  }
};

// Init's outcome. On any refusal no thread is left running.
enum class PoolStatus : uint8_t {
  kPoolOk,
  kPoolBadArgument,       // threads outside 1..kMaxThreads, stack below the minimum, priority
                          // outside the policy's range, cpu outside 0..CPU_SETSIZE-1
  kPoolAlreadyStarted,    // Init twice without Shutdown
  kPoolStackRefused,      // the OS refused the stack size
  kPoolPriorityRefused,   // the OS refused the policy or priority (usually: not privileged)
  kPoolAffinityRefused,   // the OS refused a CPU (not online or not in the process's set)
  kPoolThreadFailed,      // a thread could not be created (resources)
};

// Stable name ("kPoolPriorityRefused"); never null.
const char* PoolStatusName(PoolStatus s);

// Threads are created only by Init (and joined by Shutdown or the
// destructor). ParallelFor allocates nothing and takes no lock: it publishes
// the loop through atomics, runs tasks on the caller too, and waits for the
// workers at a barrier (spin, then futex sleep). Idle workers spin briefly
// and then sleep on a futex until the next loop. Tasks are taken from a
// shared counter, so which worker runs which task varies; code whose results
// must not depend on that (the engine) writes per-task outputs only.
class WorkerPool {
 public:
  using TaskFn = void (*)(void* ctx, int task, int worker);
  static constexpr int kMaxThreads = WorkerPoolOptions::kMaxThreads;

  WorkerPool() = default;
  ~WorkerPool() { Shutdown(); }
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Starts threads - 1 workers (1 <= threads <= kMaxThreads) with `options`.
  PoolStatus Init(int threads, const WorkerPoolOptions& options);
  // The same with default options; pin: worker w is pinned to CPU w modulo
  // the CPUs available. False (and no threads) on any refusal.
  bool Init(int threads, bool pin = false);
  // Stops and joins the workers; the pool can be Init-ed again.
  void Shutdown();

  int workers() const { return threads_; }
  void ParallelFor(int n, TaskFn fn, void* ctx);

 private:
  struct Start {
    WorkerPool* pool;
    int id;
    uint32_t seen;
    int nice;            // applied by the worker itself (kOther), else 0
    bool apply_nice;
    std::atomic<int> result;  // 0 pending, 1 ok, 2 nice refused
  };
  static void* Entry(void* arg);
  void WorkerMain(int id, uint32_t seen);
  void RunTasks(int id);

  int threads_ = 1;
  pthread_t workers_[kMaxThreads] = {};
  bool running_[kMaxThreads] = {};
  Start start_[kMaxThreads];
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
