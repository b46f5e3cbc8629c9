// The per-step clocks beside the monotonic wall clock (sharp_platform/clock.h):
// the thread's CPU time and, where the kernel lets us read it, the thread's
// CPU cycle counter (perf_event_open, PERF_COUNT_HW_CPU_CYCLES, user space).
#pragma once

#include <cstdint>
#include <string>

namespace sharp::wcet {

// CLOCK_THREAD_CPUTIME_ID of the calling thread, nanoseconds.
uint64_t ThreadCpuNanos();

// The calling thread's cycle counter. Not available in many containers and
// VMs (perf_event_paranoid, no PMU): then Open says why and the CSV leaves
// the cycles column empty.
class CycleCounter {
 public:
  CycleCounter() = default;
  ~CycleCounter();
  CycleCounter(const CycleCounter&) = delete;
  CycleCounter& operator=(const CycleCounter&) = delete;

  // "" when the counter is open and reads, else why not.
  std::string Open();
  bool available() const { return fd_ >= 0; }
  // Cycles so far; 0 when not available.
  uint64_t Read() const;

 private:
  int fd_ = -1;
};

}  // namespace sharp::wcet
