#include "summary.h"

#include <algorithm>
#include <cinttypes>
#include <map>

#include "sharp/timing_hook.h"

namespace sharp::wcet {
namespace {

struct Stats {
  double median_us, p99_us, max_us;
};

// Nearest-rank quantiles of nanosecond values, in microseconds.
Stats Of(std::vector<uint64_t> v) {
  if (v.empty()) return Stats{0, 0, 0};
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  const double median = n % 2 ? static_cast<double>(v[n / 2]) : 0.5 * static_cast<double>(v[n / 2 - 1] + v[n / 2]);
  size_t r99 = static_cast<size_t>(0.99 * static_cast<double>(n) + 0.999999);
  r99 = std::min(std::max<size_t>(r99, 1), n);
  return Stats{median * 1e-3, static_cast<double>(v[r99 - 1]) * 1e-3, static_cast<double>(v.back()) * 1e-3};
}

}  // namespace

void PrintSummary(std::FILE* f, const Measurement& m, const std::vector<BlockTime>& blocks) {
  std::vector<uint64_t> wall, cpu;
  for (const StepSample& s : m.steps) {
    wall.push_back(s.wall_ns);
    cpu.push_back(s.cpu_ns);
  }
  const Stats w = Of(wall), c = Of(cpu);
  std::fprintf(f, "sharp_wcet: %zu steps: wall median %.1f us, p99 %.1f us, max %.1f us; cpu median %.1f us, max %.1f us\n",
               m.steps.size(), w.median_us, w.p99_us, w.max_us, c.median_us, c.max_us);
  std::map<int, std::vector<uint64_t>> per_block;
  for (const BlockTime& b : blocks) per_block[static_cast<int>(b.begin.block)].push_back(b.wall_ns);
  for (const auto& [block, times] : per_block) {
    const Stats s = Of(times);
    std::fprintf(f, "  %-22s %7zu x  median %9.1f us  max %9.1f us\n",
                 TimedBlockName(static_cast<TimedBlock>(block)), times.size(), s.median_us, s.max_us);
  }
}

}  // namespace sharp::wcet
