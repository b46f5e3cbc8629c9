// What every engine's measurement shares: the options, the files, the
// clocks, the cache evictor and the co-runner, and what a run measured.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "cache_evict.h"
#include "corunner.h"
#include "counters.h"
#include "mark_recorder.h"
#include "options.h"
#include "sharp/status.h"
#include "sharp_platform/file.h"

namespace sharp::wcet {

struct StepSample {
  uint64_t wall_ns = 0;
  uint64_t cpu_ns = 0;
  uint64_t cycles = 0;
  Status status = Status::kOk;
  int32_t failed_rows = 0;  // rows (targets) of the step whose status is not kOk
};

struct Measurement {
  std::vector<StepSample> steps;
  MarkRecorder marks;
  std::string error;         // why the run did not happen ("" when it did)
  std::string kernel_set;
  std::string panels;        // where the packed weights are: companion | buffer
  std::string capacity;      // the engine's configuration in words
  long marks_per_step = 0;   // of the last warm-up step
  long failed_rows = 0;      // over the measured steps
  long failed_warmup = 0;    // warm-up steps that were not kOk
};

struct Environment {
  Options options;
  platform::AlignedFile blob;
  platform::AlignedFile pack;  // empty without --pack
  CacheEvictor evictor;        // allocated for --mode cold only
  CycleCounter cycles;
  CoRunner corunner;
  size_t llc_bytes = 0;        // 0: unknown
  std::string llc_source;
  std::vector<int> corunner_cpus;  // the other CPUs, read before pinning
  size_t buffer_bytes = 0;     // the evictor's and each co-runner worker's: 2 x LLC, 64 MiB if unknown
  std::string mlock;           // "yes" or why not
  std::string cpu_state;       // "3" (pinned), "-1 (not pinned)" or why the pinning was refused
  std::string rt_state;        // "off", "SCHED_FIFO 10" or why it was refused
  std::string cycles_state;    // the counter, or why there is none

  // Right before the first measured step: the co-runner, locked memory.
  void BeginMeasurement();
  // Right after the last.
  void EndMeasurement();
};

}  // namespace sharp::wcet
