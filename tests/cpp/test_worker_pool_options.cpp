// The bundled worker pool's thread options (platform/sharp_platform/worker_pool.h):
// stack size, scheduling policy and priority, CPU affinity, each checked from
// inside a worker thread, and each refusal reported as its PoolStatus. Where
// the OS refuses (real-time priority without privileges) the test accepts the
// refusal status and checks that no thread was left running.
#include <gtest/gtest.h>

#include <pthread.h>
#include <sched.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <atomic>
#include <cstdio>

#include "sharp_platform/worker_pool.h"

namespace sharp::platform {
namespace {

#define EXPECT_POOL(expr, want) EXPECT_STREQ(PoolStatusName(expr), PoolStatusName(want))

// What worker 1 saw of its own thread.
struct Seen {
  std::atomic<int> ran{0};
  size_t stack = 0;
  int policy = -1;
  int priority = -100;
  int nice = -100;
  cpu_set_t cpus;
};

// Runs loops until worker 1 has run a task (tasks are taken from a shared
// counter, so the caller may take them all in one loop).
void ObserveWorker1(WorkerPool* pool, Seen* seen) {
  for (int rep = 0; rep < 2000 && seen->ran.load() == 0; ++rep) {
    pool->ParallelFor(
        64,
        [](void* c, int, int worker) {
          Seen* s = static_cast<Seen*>(c);
          if (worker != 1) {
            for (volatile int i = 0; i < 20000; ++i) {
            }
            return;
          }
          if (s->ran.load() != 0) return;
          pthread_attr_t a;
          if (pthread_getattr_np(pthread_self(), &a) == 0) {
            pthread_attr_getstacksize(&a, &s->stack);
            pthread_attr_destroy(&a);
          }
          sched_param sp{};
          pthread_getschedparam(pthread_self(), &s->policy, &sp);
          s->priority = sp.sched_priority;
          s->nice = getpriority(PRIO_PROCESS, static_cast<id_t>(syscall(SYS_gettid)));
          CPU_ZERO(&s->cpus);
          pthread_getaffinity_np(pthread_self(), sizeof s->cpus, &s->cpus);
          s->ran.store(1);
        },
        seen);
  }
}

TEST(WorkerPoolOptionsTest, StackSizeIsTheRequestedOne) {
  WorkerPool pool;
  WorkerPoolOptions o;
  o.stack_bytes = 256 * 1024 + 100;  // rounded up to the page size
  EXPECT_POOL(pool.Init(2, o), PoolStatus::kPoolOk);
  ASSERT_EQ(pool.workers(), 2);
  Seen seen;
  ObserveWorker1(&pool, &seen);
  ASSERT_EQ(seen.ran.load(), 1);
  const size_t page = static_cast<size_t>(sysconf(_SC_PAGESIZE));
  EXPECT_EQ(seen.stack, (o.stack_bytes + page - 1) / page * page);
}

TEST(WorkerPoolOptionsTest, AffinityPinsTheWorker) {
  cpu_set_t allowed;
  CPU_ZERO(&allowed);
  ASSERT_EQ(sched_getaffinity(0, sizeof allowed, &allowed), 0);
  int last = -1;
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(c, &allowed)) last = c;
  }
  ASSERT_GE(last, 0);
  WorkerPool pool;
  WorkerPoolOptions o;
  o.cpu[1] = last;
  EXPECT_POOL(pool.Init(2, o), PoolStatus::kPoolOk);
  Seen seen;
  ObserveWorker1(&pool, &seen);
  ASSERT_EQ(seen.ran.load(), 1);
  EXPECT_EQ(CPU_COUNT(&seen.cpus), 1);
  EXPECT_TRUE(CPU_ISSET(last, &seen.cpus));
  pool.Shutdown();
  // A CPU the process may not use is the OS's refusal, not a crash.
  int outside = -1;
  for (int c = CPU_SETSIZE - 1; c >= 0 && outside < 0; --c) {
    if (!CPU_ISSET(c, &allowed)) outside = c;
  }
  if (outside >= 0) {
    o.cpu[1] = outside;
    EXPECT_POOL(pool.Init(2, o), PoolStatus::kPoolAffinityRefused);
    EXPECT_EQ(pool.workers(), 1);
  }
}

TEST(WorkerPoolOptionsTest, NiceValueOfTheWorkers) {
  WorkerPool pool;
  WorkerPoolOptions o;
  o.policy = WorkerPolicy::kOther;
  const int base = getpriority(PRIO_PROCESS, 0);
  o.priority = base < 19 ? base + 1 : 19;  // lowering the priority needs no privilege
  EXPECT_POOL(pool.Init(2, o), PoolStatus::kPoolOk);
  Seen seen;
  ObserveWorker1(&pool, &seen);
  ASSERT_EQ(seen.ran.load(), 1);
  EXPECT_EQ(seen.policy, SCHED_OTHER);
  EXPECT_EQ(seen.nice, o.priority);
}

TEST(WorkerPoolOptionsTest, RealTimePriorityOrTheOsRefusal) {
  WorkerPool pool;
  WorkerPoolOptions o;
  o.policy = WorkerPolicy::kFifo;
  o.priority = 1;
  const PoolStatus s = pool.Init(2, o);
  if (s == PoolStatus::kPoolPriorityRefused) {
    EXPECT_EQ(pool.workers(), 1);  // nothing left running
    std::printf("SCHED_FIFO refused by the OS here (not privileged): kPoolPriorityRefused\n");
    return;
  }
  EXPECT_POOL(s, PoolStatus::kPoolOk);
  Seen seen;
  ObserveWorker1(&pool, &seen);
  ASSERT_EQ(seen.ran.load(), 1);
  EXPECT_EQ(seen.policy, SCHED_FIFO);
  EXPECT_EQ(seen.priority, 1);
}

TEST(WorkerPoolOptionsTest, BadOptionsAreRefusedBeforeAnyThread) {
  WorkerPool pool;
  WorkerPoolOptions o;
  EXPECT_POOL(pool.Init(0, o), PoolStatus::kPoolBadArgument);
  EXPECT_POOL(pool.Init(WorkerPool::kMaxThreads + 1, o), PoolStatus::kPoolBadArgument);
  o.stack_bytes = 1024;
  EXPECT_POOL(pool.Init(2, o), PoolStatus::kPoolBadArgument);
  o = WorkerPoolOptions();
  o.policy = WorkerPolicy::kFifo;
  o.priority = 0;  // SCHED_FIFO priorities start at 1
  EXPECT_POOL(pool.Init(2, o), PoolStatus::kPoolBadArgument);
  o.priority = 100;
  EXPECT_POOL(pool.Init(2, o), PoolStatus::kPoolBadArgument);
  o = WorkerPoolOptions();
  o.policy = WorkerPolicy::kOther;
  o.priority = 20;
  EXPECT_POOL(pool.Init(2, o), PoolStatus::kPoolBadArgument);
  o = WorkerPoolOptions();
  o.priority = 3;  // a priority without a policy
  EXPECT_POOL(pool.Init(2, o), PoolStatus::kPoolBadArgument);
  o = WorkerPoolOptions();
  o.cpu[1] = CPU_SETSIZE;
  EXPECT_POOL(pool.Init(2, o), PoolStatus::kPoolBadArgument);
  EXPECT_EQ(pool.workers(), 1);
  EXPECT_POOL(pool.Init(2, WorkerPoolOptions()), PoolStatus::kPoolOk);
  EXPECT_POOL(pool.Init(2, WorkerPoolOptions()), PoolStatus::kPoolAlreadyStarted);
  EXPECT_EQ(pool.workers(), 2);
}

}  // namespace
}  // namespace sharp::platform
