// How a block runs: on which threads, with which per-thread scratch.
//
// Blocks split their work into independent tasks (rows of a GEMM, heads of
// an attention, agent or lane chunks of an encoder, modes of the decoder)
// and run them through Exec::For. A task writes only its own rows of shared
// buffers and takes temporaries from its worker's scratch, so the results do
// not depend on the number of workers or on which worker ran which task.
// With one worker (the default) every task runs in order on the caller.
#pragma once

#include <cstddef>

#include "sharp/model/scratch.h"
#include "sharp/ops/gemm.h"
#include "sharp/parallel.h"

namespace sharp::model {

// Float scratch: a block takes its shared buffers from the Scratch it is
// given, plus one slice per worker for the temporaries of its tasks (its
// *ScratchFloats function says how much for `workers` workers).
struct Exec {
  TaskRunner* runner = nullptr;        // null: serial
  int workers = 1;                     // runner->workers(), or 1
  ops::GemmScratch* gemm = nullptr;    // [workers]: worker w's GEMM packing buffer

  bool parallel() const { return runner != nullptr && workers > 1; }
  // The same resources, serially on worker w (inside a task of w).
  Exec Serial(int w) const {
    Exec e;
    e.gemm = gemm + w;
    return e;
  }

  // f(task, worker) for task in [0, n).
  template <class F>
  void For(int n, F& f) const {
    if (n <= 0) return;
    if (!parallel() || n == 1) {
      for (int i = 0; i < n; ++i) f(i, 0);
      return;
    }
    runner->ParallelFor(
        n, [](void* ctx, int task, int w) { (*static_cast<F*>(ctx))(task, w); }, &f);
  }

  // Row ranges for `rows` rows: tasks of whole multiples of `grain` rows, at
  // most one per worker (one task when serial). One, not two: a block's
  // phases (projections, then out-projection and MLP) then split the rows
  // the same way, so a worker usually goes on with the rows it wrote, and
  // 3-4 % of a 2-thread step (64/256 and 40/180) is saved against two per
  // worker (sharp_bench_step, interleaved rounds).
  int RowTasks(int rows, int grain) const {
    if (!parallel() || rows <= grain) return 1;
    const int max_tasks = (rows + grain - 1) / grain;
    const int want = workers;
    return want < max_tasks ? want : max_tasks;
  }
  // [*begin, *end) of task t of RowTasks(rows, grain).
  static void RowRange(int rows, int grain, int tasks, int t, int* begin, int* end) {
    const int units = (rows + grain - 1) / grain;
    const int b = units * t / tasks, e = units * (t + 1) / tasks;
    *begin = b * grain;
    *end = e * grain < rows ? e * grain : rows;
  }

  // f(row_begin, row_end, worker) over rows split into tasks.
  template <class F>
  void ForRows(int rows, int grain, F& f) const {
    if (rows <= 0) return;
    const int tasks = RowTasks(rows, grain);
    auto run = [&](int t, int w) {
      int b, e;
      RowRange(rows, grain, tasks, t, &b, &e);
      if (b < e) f(b, e, w);
    };
    For(tasks, run);
  }
};

// Rows per task unit: a multiple of every GEMM tile height.
inline constexpr int kRowGrain = 24;

}  // namespace sharp::model
