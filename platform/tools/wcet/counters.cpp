#include "counters.h"

#include <errno.h>
#include <time.h>
#include <unistd.h>

#include <cstring>

#if defined(__linux__)
#include <linux/perf_event.h>
#include <sys/syscall.h>
#endif

namespace sharp::wcet {

uint64_t ThreadCpuNanos() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<uint64_t>(ts.tv_nsec);
}

CycleCounter::~CycleCounter() {
  if (fd_ >= 0) close(fd_);
}

std::string CycleCounter::Open() {
#if defined(__linux__) && defined(SYS_perf_event_open)
  perf_event_attr attr{};
  std::memset(&attr, 0, sizeof attr);
  attr.type = PERF_TYPE_HARDWARE;
  attr.size = sizeof attr;
  attr.config = PERF_COUNT_HW_CPU_CYCLES;
  attr.exclude_kernel = 1;  // the step runs in user space; also what paranoid level 2 allows
  attr.exclude_hv = 1;
  // pid 0, cpu -1: this thread, on whichever CPU it runs.
  const long fd = syscall(SYS_perf_event_open, &attr, 0, -1, -1, 0);
  if (fd < 0) return std::string("perf_event_open: ") + std::strerror(errno);
  fd_ = static_cast<int>(fd);
  uint64_t v = 0;
  if (read(fd_, &v, sizeof v) != static_cast<ssize_t>(sizeof v)) {
    close(fd_);
    fd_ = -1;
    return "perf_event_open: the counter does not read";
  }
  return "";
#else
  return "perf_event_open: not on this OS";
#endif
}

uint64_t CycleCounter::Read() const {
  uint64_t v = 0;
  if (fd_ < 0 || read(fd_, &v, sizeof v) != static_cast<ssize_t>(sizeof v)) return 0;
  return v;
}

}  // namespace sharp::wcet
