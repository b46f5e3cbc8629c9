// The co-runner of --corunner: memory traffic on the other CPUs while the
// step is measured, so the timings include what a neighbour's bandwidth and
// last-level-cache use do to the step. Debian's stress-ng where it is on the
// PATH (--vm workers on the other CPUs), else one built-in thread per other
// CPU that reads and writes a buffer larger than the last-level cache.
#pragma once

#include <sys/types.h>

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>
#include <vector>

namespace sharp::wcet {

// The CPUs of the calling thread's affinity mask but `measured` (-1: the
// one it runs on now). Call it before the thread is pinned.
std::vector<int> OtherCpus(int measured);

class CoRunner {
 public:
  CoRunner() = default;
  ~CoRunner() { Stop(); }
  CoRunner(const CoRunner&) = delete;
  CoRunner& operator=(const CoRunner&) = delete;

  // Starts one worker on each of `cpus` (OtherCpus), each over `bytes`.
  // kind(): "stress-ng", "builtin", or "none" without CPUs; detail(): how.
  void Start(const std::vector<int>& cpus, size_t bytes);
  void Stop();
  const std::string& kind() const { return kind_; }
  const std::string& detail() const { return detail_; }

 private:
  bool StartStressNg(const std::vector<int>& cpus, size_t bytes);
  void StartBuiltin(const std::vector<int>& cpus, size_t bytes);

  std::string kind_ = "none";
  std::string detail_;
  pid_t child_ = -1;  // stress-ng, leader of its own process group
  std::atomic<bool> stop_{false};
  std::vector<std::thread> threads_;
  std::vector<std::unique_ptr<uint8_t[]>> buffers_;
};

}  // namespace sharp::wcet
