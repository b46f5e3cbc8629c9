#include "sharp_platform/worker_pool.h"

#include <errno.h>
#include <limits.h>
#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <unistd.h>

#include <thread>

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
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): the futex word of a std::atomic<uint32_t>
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(word), FUTEX_WAIT_PRIVATE, expected, nullptr, nullptr, 0);
#else
  (void)word;
  (void)expected;
  sched_yield();
#endif
}

void FutexWakeAll(std::atomic<uint32_t>* word) {
#if defined(__linux__)
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): the futex word of a std::atomic<uint32_t>
  syscall(SYS_futex, reinterpret_cast<uint32_t*>(word), FUTEX_WAKE_PRIVATE, 0x7fffffff, nullptr, nullptr, 0);
#else
  (void)word;
#endif
}

static_assert(sizeof(std::atomic<uint32_t>) == sizeof(uint32_t), "futex word");

}  // namespace

const char* PoolStatusName(PoolStatus s) {
  switch (s) {
    case PoolStatus::kPoolOk: return "kPoolOk";
    case PoolStatus::kPoolBadArgument: return "kPoolBadArgument";
    case PoolStatus::kPoolAlreadyStarted: return "kPoolAlreadyStarted";
    case PoolStatus::kPoolStackRefused: return "kPoolStackRefused";
    case PoolStatus::kPoolPriorityRefused: return "kPoolPriorityRefused";
    case PoolStatus::kPoolAffinityRefused: return "kPoolAffinityRefused";
    case PoolStatus::kPoolThreadFailed: return "kPoolThreadFailed";
  }
  return "unknown";
}

bool WorkerPool::Init(int threads, bool pin) {
  WorkerPoolOptions o;
  const int cpus = static_cast<int>(std::thread::hardware_concurrency());
  if (pin && cpus > 0) {
    for (int w = 1; w < kMaxThreads; ++w) o.cpu[w] = w % cpus;
  }
  return Init(threads, o) == PoolStatus::kPoolOk;
}

namespace {

int PosixPolicy(WorkerPolicy p) {
  switch (p) {
    case WorkerPolicy::kFifo: return SCHED_FIFO;
    case WorkerPolicy::kRoundRobin: return SCHED_RR;
    default: return SCHED_OTHER;
  }
}

// Validates what can be validated without the OS.
PoolStatus CheckOptions(int threads, const WorkerPoolOptions& o) {
  if (threads < 1 || threads > WorkerPool::kMaxThreads) return PoolStatus::kPoolBadArgument;
  if (o.stack_bytes != 0 && o.stack_bytes < static_cast<size_t>(PTHREAD_STACK_MIN)) return PoolStatus::kPoolBadArgument;
  if (o.policy == WorkerPolicy::kOther && (o.priority < -20 || o.priority > 19)) return PoolStatus::kPoolBadArgument;
  if (o.policy == WorkerPolicy::kFifo || o.policy == WorkerPolicy::kRoundRobin) {
    const int pol = PosixPolicy(o.policy);
    if (o.priority < sched_get_priority_min(pol) || o.priority > sched_get_priority_max(pol)) {
      return PoolStatus::kPoolBadArgument;
    }
  }
  if (o.policy == WorkerPolicy::kInherit && o.priority != 0) return PoolStatus::kPoolBadArgument;
  for (int w = 1; w < threads; ++w) {
    if (o.cpu[w] < -1 || o.cpu[w] >= CPU_SETSIZE) return PoolStatus::kPoolBadArgument;
  }
  return PoolStatus::kPoolOk;
}

}  // namespace

void* WorkerPool::Entry(void* arg) {
  Start* s = static_cast<Start*>(arg);
  int result = 1;
#if defined(__linux__)
  // The nice value is per thread on Linux; a thread sets its own.
  if (s->apply_nice && setpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)), s->nice) != 0) result = 2;
#endif
  s->result.store(result, std::memory_order_release);
  if (result != 1) return nullptr;
  s->pool->WorkerMain(s->id, s->seen);
  return nullptr;
}

PoolStatus WorkerPool::Init(int threads, const WorkerPoolOptions& o) {
  if (threads_ != 1 || running_[1]) return PoolStatus::kPoolAlreadyStarted;
  const PoolStatus valid = CheckOptions(threads, o);
  if (valid != PoolStatus::kPoolOk) return valid;
  stop_.store(false);
  const uint32_t start = generation_.load();  // a worker waits for the first loop after this
  PoolStatus status = PoolStatus::kPoolOk;
  for (int w = 1; w < threads && status == PoolStatus::kPoolOk; ++w) {
    pthread_attr_t attr;
    if (pthread_attr_init(&attr) != 0) {
      status = PoolStatus::kPoolThreadFailed;
      break;
    }
    if (o.stack_bytes != 0) {
      const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
      const size_t bytes = (o.stack_bytes + page - 1) / page * page;
      if (pthread_attr_setstacksize(&attr, bytes) != 0) status = PoolStatus::kPoolStackRefused;
    }
    if (status == PoolStatus::kPoolOk && (o.policy == WorkerPolicy::kFifo || o.policy == WorkerPolicy::kRoundRobin)) {
      sched_param sp{};
      sp.sched_priority = o.priority;
      if (pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED) != 0 ||
          pthread_attr_setschedpolicy(&attr, PosixPolicy(o.policy)) != 0 ||
          pthread_attr_setschedparam(&attr, &sp) != 0) {
        status = PoolStatus::kPoolPriorityRefused;
      }
    }
    if (status == PoolStatus::kPoolOk && o.policy == WorkerPolicy::kOther) {
      sched_param sp{};
      if (pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED) != 0 ||
          pthread_attr_setschedpolicy(&attr, SCHED_OTHER) != 0 || pthread_attr_setschedparam(&attr, &sp) != 0) {
        status = PoolStatus::kPoolPriorityRefused;
      }
    }
#if defined(__linux__)
    if (status == PoolStatus::kPoolOk && o.cpu[w] >= 0) {
      cpu_set_t set;
      CPU_ZERO(&set);
      CPU_SET(static_cast<size_t>(o.cpu[w]), &set);
      if (pthread_attr_setaffinity_np(&attr, sizeof set, &set) != 0) status = PoolStatus::kPoolAffinityRefused;
    }
#endif
    if (status == PoolStatus::kPoolOk) {
      Start& s = start_[w];
      s.pool = this;
      s.id = w;
      s.seen = start;
      s.apply_nice = o.policy == WorkerPolicy::kOther;
      s.nice = o.priority;
      s.result.store(0);
      const int e = pthread_create(&workers_[w], &attr, &WorkerPool::Entry, &s);
      if (e == 0) {
        running_[w] = true;
        // Wait for the worker's own setup (its nice value) to report.
        while (s.result.load(std::memory_order_acquire) == 0) sched_yield();
        if (s.result.load() == 2) status = PoolStatus::kPoolPriorityRefused;
      } else if (e == EPERM) {
        status = PoolStatus::kPoolPriorityRefused;
      } else if (e == EINVAL && o.cpu[w] >= 0) {
        status = PoolStatus::kPoolAffinityRefused;  // a CPU outside the process's set
      } else if (e == EINVAL && o.stack_bytes != 0) {
        status = PoolStatus::kPoolStackRefused;
      } else {
        status = PoolStatus::kPoolThreadFailed;
      }
    }
    pthread_attr_destroy(&attr);
  }
  if (status != PoolStatus::kPoolOk) {
    threads_ = threads;  // Shutdown joins every started worker
    Shutdown();
    return status;
  }
  threads_ = threads;
  return PoolStatus::kPoolOk;
}

void WorkerPool::Shutdown() {
  stop_.store(true);
  generation_.fetch_add(1);
  FutexWakeAll(&generation_);
  for (int w = 1; w < kMaxThreads; ++w) {
    if (running_[w]) {
      pthread_join(workers_[w], nullptr);
      running_[w] = false;
    }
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
