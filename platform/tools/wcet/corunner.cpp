#include "corunner.h"

#include <fcntl.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#if defined(__linux__)
#include <sys/prctl.h>
#endif

#include <chrono>
#include <cstdlib>
#include <cstring>

namespace sharp::wcet {

std::vector<int> OtherCpus(int measured) {
  cpu_set_t set;
  CPU_ZERO(&set);
  std::vector<int> cpus;
  if (sched_getaffinity(0, sizeof set, &set) != 0) return cpus;
  const int skip = measured >= 0 ? measured : sched_getcpu();
  for (int c = 0; c < CPU_SETSIZE; ++c) {
    if (CPU_ISSET(static_cast<size_t>(c), &set) && c != skip) cpus.push_back(c);
  }
  return cpus;
}

namespace {

// An executable `name` in a directory of $PATH, "" if none.
std::string FindOnPath(const char* name) {
  const char* path = std::getenv("PATH");
  std::string dirs = path != nullptr ? path : "/usr/bin:/bin";
  size_t start = 0;
  while (start <= dirs.size()) {
    size_t end = dirs.find(':', start);
    if (end == std::string::npos) end = dirs.size();
    std::string file = dirs.substr(start, end - start) + "/" + name;
    if (end > start && access(file.c_str(), X_OK) == 0) return file;
    start = end + 1;
  }
  return "";
}

std::string CpuList(const std::vector<int>& cpus) {
  std::string s;
  for (int c : cpus) s += (s.empty() ? "" : ",") + std::to_string(c);
  return s;
}

// Streams over the buffer, reading and writing every 64-byte line, until stop.
void Enemy(std::atomic<bool>* stop, uint8_t* p, size_t bytes, int cpu) {
  cpu_set_t set;
  CPU_ZERO(&set);
  CPU_SET(static_cast<size_t>(cpu), &set);
  pthread_setaffinity_np(pthread_self(), sizeof set, &set);
  while (!stop->load(std::memory_order_relaxed)) {
    for (size_t i = 0; i < bytes; i += 64) p[i] = static_cast<uint8_t>(p[i] + 1);
  }
}

}  // namespace

void CoRunner::Start(const std::vector<int>& cpus, size_t bytes) {
  if (cpus.empty()) {
    kind_ = "none";
    detail_ = "no other CPU in the affinity mask";
    return;
  }
  if (!StartStressNg(cpus, bytes)) StartBuiltin(cpus, bytes);
}

bool CoRunner::StartStressNg(const std::vector<int>& cpus, size_t bytes) {
  const std::string exe = FindOnPath("stress-ng");
  if (exe.empty()) return false;
  const std::string n = std::to_string(cpus.size()), mib = std::to_string(bytes >> 20) + "M", list = CpuList(cpus);
  const char* argv[] = {exe.c_str(), "--vm", n.c_str(), "--vm-bytes", mib.c_str(), "--vm-keep", "--taskset",
                        list.c_str(), "--quiet", nullptr};
  const pid_t pid = fork();
  if (pid < 0) return false;
  if (pid == 0) {
    setpgid(0, 0);  // its own group: Stop ends stress-ng and its workers, nothing else
#if defined(__linux__)
    // Outside the terminal's group, so a Ctrl-C would not reach it: it ends
    // with this process instead (stress-ng then ends its workers).
    prctl(PR_SET_PDEATHSIG, SIGTERM);
#endif
    const int null = open("/dev/null", O_RDWR);
    if (null >= 0) {
      dup2(null, 1);
      dup2(null, 2);
    }
    // NOLINTNEXTLINE(cppcoreguidelines-pro-type-const-cast): execv's historical char* const* signature
    execv(exe.c_str(), const_cast<char* const*>(argv));
    _exit(127);
  }
  setpgid(pid, pid);
  child_ = pid;
  // Running after a moment (its workers have mapped their buffers), or it failed.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  int status = 0;
  if (waitpid(pid, &status, WNOHANG) == pid) {
    child_ = -1;
    return false;
  }
  kind_ = "stress-ng";
  detail_ = exe + " --vm " + n + " --vm-bytes " + mib + " --vm-keep --taskset " + list;
  return true;
}

void CoRunner::StartBuiltin(const std::vector<int>& cpus, size_t bytes) {
  stop_.store(false);
  for (int c : cpus) {
    buffers_.emplace_back(new uint8_t[bytes]);
    std::memset(buffers_.back().get(), 1, bytes);
    threads_.emplace_back(Enemy, &stop_, buffers_.back().get(), bytes, c);
  }
  kind_ = "builtin";
  detail_ = std::to_string(cpus.size()) + " thread(s) on CPU " + CpuList(cpus) + ", each reading and writing " +
            std::to_string(bytes >> 20) + " MiB line by line";
}

void CoRunner::Stop() {
  if (child_ > 0) {
    kill(-child_, SIGTERM);  // the group Start made: stress-ng and its workers
    int status = 0;
    waitpid(child_, &status, 0);
    child_ = -1;
  }
  stop_.store(true);
  for (std::thread& t : threads_) t.join();
  threads_.clear();
  buffers_.clear();
}

}  // namespace sharp::wcet
