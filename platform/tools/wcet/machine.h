// What sharp_wcet records about the machine, and how it places its thread:
// CPU model and count, the kernel, pinning, SCHED_FIFO, locked memory.
#pragma once

#include <string>

namespace sharp::wcet {

// "AMD EPYC 7B13; 2 cpus online; Linux 6.1.0 x86_64" (one line).
std::string MachineLine();

// CPUs online (sysconf), at least 1.
int OnlineCpus();

// Pins the calling thread to `cpu`; "" on success, else why not.
std::string PinThread(int cpu);

// The calling thread under SCHED_FIFO at `priority`; "" on success, else why not.
std::string MakeRealtime(int priority);

// mlockall of the pages mapped now (call it after every allocation: no page
// faults mid-run, and no allocation can fail on the lock limit); "" or why not.
std::string LockMemory();

}  // namespace sharp::wcet
