// sharp_wcet's command line: what to measure and how (docs/wcet.md).
//
//   sharp_wcet --weights FILE [--pack FILE] --engine world|ma [--preset av2|av1|nus]
//              --targets N --samples S --mode warm|cold [--warmup W] [--corunner]
//              [--cpu C] [--rt] [--profile-full-target-sets] --csv OUT.csv
#pragma once

#include <string>

namespace sharp::wcet {

struct Options {
  std::string weights;
  std::string pack;      // the blob's companion file of packed panels; empty: packed at Init
  std::string engine;    // world | ma
  std::string preset = "av2";
  std::string csv;
  int targets = 0;       // targets (world) or rows (ma) per step
  long samples = 0;      // measured steps
  long warmup = 2;       // unmeasured steps before them (the first is a stream's first step)
  bool cold = false;     // evict the caches before every measured step
  bool corunner = false; // memory-bandwidth co-runner on the other cores
  int cpu = -1;          // pin the measuring thread; -1: not pinned
  bool rt = false;       // SCHED_FIFO where permitted
  bool full_target_sets = false;  // SetProfileFullTargetSets: every target set full (profiling only)
};

// 0: parsed; 2: usage error (printed to stderr with the usage); 3: --help (printed).
int ParseOptions(int argc, char** argv, Options* o);

}  // namespace sharp::wcet
