#include "machine.h"

#include <errno.h>
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/utsname.h>
#include <unistd.h>

#include <cstdio>
#include <cstring>

namespace sharp::wcet {
namespace {

// The value of the first /proc/cpuinfo line whose key is `key`, "" if none.
std::string CpuInfoValue(const char* key) {
  std::FILE* f = std::fopen("/proc/cpuinfo", "r");
  if (f == nullptr) return "";
  char line[512];
  std::string value;
  const size_t n = std::strlen(key);
  while (value.empty() && std::fgets(line, sizeof line, f) != nullptr) {
    if (std::strncmp(line, key, n) != 0) continue;
    const char* colon = std::strchr(line, ':');
    if (colon == nullptr) continue;
    value = colon + 1;
  }
  // NOLINTNEXTLINE(cert-err33-c): closing a stream only read: nothing to report
  std::fclose(f);
  while (!value.empty() && (value.front() == ' ' || value.front() == '\t')) value.erase(0, 1);
  while (!value.empty() && (value.back() == '\n' || value.back() == ' ')) value.pop_back();
  return value;
}

// x86: "model name"; ARM: "Hardware", else the implementer/part numbers.
std::string CpuModel() {
  for (const char* key : {"model name", "Hardware", "Processor", "cpu model"}) {
    std::string v = CpuInfoValue(key);
    if (!v.empty()) return v;
  }
  const std::string impl = CpuInfoValue("CPU implementer"), part = CpuInfoValue("CPU part");
  if (!impl.empty()) return "CPU implementer " + impl + " part " + part;
  return "unknown CPU";
}

std::string Errno(const char* what, int e) { return std::string(what) + ": " + std::strerror(e); }

}  // namespace

int OnlineCpus() {
  const long n = sysconf(_SC_NPROCESSORS_ONLN);
  return n > 0 ? static_cast<int>(n) : 1;
}

std::string MachineLine() {
  utsname u{};
  std::string os = "unknown OS";
  if (uname(&u) == 0) os = std::string(u.sysname) + " " + u.release + " " + u.machine;
  return CpuModel() + "; " + std::to_string(OnlineCpus()) + " cpus online; " + os;
}

std::string PinThread(int cpu) {
  if (cpu < 0 || cpu >= CPU_SETSIZE) return "cpu out of range";
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(static_cast<size_t>(cpu), &set);
  const int e = pthread_setaffinity_np(pthread_self(), sizeof set, &set);
  return e == 0 ? "" : Errno("pthread_setaffinity_np", e);
}

std::string MakeRealtime(int priority) {
  sched_param p{};
  std::memset(&p, 0, sizeof p);
  p.sched_priority = priority;
  const int e = pthread_setschedparam(pthread_self(), SCHED_FIFO, &p);
  return e == 0 ? "" : Errno("pthread_setschedparam(SCHED_FIFO)", e);
}

std::string LockMemory() {
  return mlockall(MCL_CURRENT) == 0 ? "" : Errno("mlockall", errno);
}

}  // namespace sharp::wcet
