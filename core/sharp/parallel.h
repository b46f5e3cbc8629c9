// The core's view of threads: an abstract task runner.
//
// The core never creates threads or touches the OS; an integrator that wants
// parallel steps hands the engine a TaskRunner (the platform layer has one:
// sharp_platform/worker_pool.h, threads created once at initialisation).
//
//   ParallelFor(n, fn, ctx): calls fn(ctx, i, worker) exactly once for every
//   i in [0, n), on `workers()` threads at most (the caller included, as
//   worker 0), each call with the id 0 <= worker < workers() of the thread
//   that runs it; returns when all n calls have returned. Which worker runs
//   which i is unspecified (the engine's results never depend on it: every
//   task writes its own outputs and uses its worker's scratch only).
//   Must not allocate, and must not be called from inside a task. The
// engine's outputs are the same bits for every runner and worker count.
#pragma once

namespace sharp {

using TaskFn = void (*)(void* ctx, int task, int worker);

class TaskRunner {
 public:
  virtual int workers() const = 0;
  virtual void ParallelFor(int n, TaskFn fn, void* ctx) = 0;

 protected:
  ~TaskRunner() = default;
};

// Runs every task on the calling thread, in order (the default).
// NOLINTNEXTLINE(cppcoreguidelines-virtual-class-destructor): final; the base destructor is protected
class SerialRunner final : public TaskRunner {
 public:
  int workers() const override { return 1; }
  void ParallelFor(int n, TaskFn fn, void* ctx) override {
    for (int i = 0; i < n; ++i) fn(ctx, i, 0);
  }
};

// Adapts any object with the same two members (e.g. the platform's
// WorkerPool, which does not depend on the core) to the interface.
template <class Pool>
class TaskRunnerFor final : public TaskRunner {
 public:
  explicit TaskRunnerFor(Pool* pool) : pool_(pool) {}
  int workers() const override { return pool_->workers(); }
  void ParallelFor(int n, TaskFn fn, void* ctx) override { pool_->ParallelFor(n, fn, ctx); }

 private:
  Pool* pool_;
};

}  // namespace sharp
