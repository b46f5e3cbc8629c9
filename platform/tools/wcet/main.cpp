// sharp_wcet: timings of one engine stepping a full-capacity scene, per step
// and per timed block, as CSV for WCET evidence on the target (docs/wcet.md;
// usage: options.h, --help). Exit 0 when every measured step and every row
// of it returned kOk, 1 otherwise (or when it could not run), 2 usage.
#include <cstdio>
#include <string>
#include <vector>

#include "cache_evict.h"
#include "corunner.h"
#include "csv_out.h"
#include "engines.h"
#include "environment.h"
#include "machine.h"
#include "options.h"
#include "summary.h"
#include "sharp_platform/file.h"
#include "sharp_platform/kernel_env.h"

namespace sharp::wcet {
namespace {

constexpr int kRtPriority = 10;  // low in the FIFO range: above every normal thread, below the kernel's

bool ReadInputs(Environment* env) {
  const Options& o = env->options;
  if (!platform::ReadFileAligned(o.weights.c_str(), &env->blob)) {
    std::fprintf(stderr, "sharp_wcet: cannot read %s\n", o.weights.c_str());
    return false;
  }
  if (!o.pack.empty() && !platform::ReadFileAligned(o.pack.c_str(), &env->pack)) {
    std::fprintf(stderr, "sharp_wcet: cannot read %s\n", o.pack.c_str());
    return false;
  }
  return true;
}

// Pinning, priority, the cycle counter and the buffers; what was refused
// is said on stderr and in the header, and the run goes on.
void Place(Environment* env) {
  const Options& o = env->options;
  env->corunner_cpus = OtherCpus(o.cpu);  // before the pinning narrows this thread's mask
  env->cpu_state = "-1 (not pinned)";
  if (o.cpu >= 0) {
    const std::string why = PinThread(o.cpu);
    env->cpu_state = why.empty() ? std::to_string(o.cpu) : "-1 (pinning to " + std::to_string(o.cpu) + " refused: " + why + ")";
    if (!why.empty()) std::fprintf(stderr, "sharp_wcet: --cpu %d refused (%s); not pinned\n", o.cpu, why.c_str());
  }
  env->rt_state = "off";
  if (o.rt) {
    const std::string why = MakeRealtime(kRtPriority);
    env->rt_state = why.empty() ? "SCHED_FIFO " + std::to_string(kRtPriority) : "refused (" + why + ")";
    if (!why.empty()) std::fprintf(stderr, "sharp_wcet: --rt refused (%s); SCHED_OTHER\n", why.c_str());
  }
  const std::string why = env->cycles.Open();
  env->cycles_state = why.empty() ? "perf_event_open PERF_COUNT_HW_CPU_CYCLES (user space, this thread)"
                                  : "unavailable (" + why + ")";
  env->llc_bytes = LastLevelCacheBytes(&env->llc_source);
  env->buffer_bytes = env->llc_bytes > 0 ? 2 * env->llc_bytes : size_t{64} << 20;
  if (o.cold) env->evictor.Init(env->buffer_bytes);
}

int Run(Environment& env, Measurement* m) {
  const Options& o = env.options;
  if (o.engine == "ma") return RunMultiAgent(env, m);
  if (o.preset == "av1") return RunWorldAv1(env, m);
  if (o.preset == "nus") return RunWorldNuscenes(env, m);
  return RunWorldAv2(env, m);
}

int Main(int argc, char** argv) {
  static Environment env;  // the evictor and the files: megabytes, not on the stack
  const int parsed = ParseOptions(argc, argv, &env.options);
  if (parsed == 3) return 0;
  if (parsed != 0) return 2;
  const Options& o = env.options;
  if (o.targets > MaxTargets(o)) {
    std::fprintf(stderr, "sharp_wcet: --targets %d: the %s engine takes at most %d\n", o.targets, o.engine.c_str(),
                 MaxTargets(o));
    return 2;
  }
  if (!platform::UseKernelSetFromEnvironment()) {
    std::fprintf(stderr, "sharp_wcet: SHARP_KERNELS: not a kernel set this build and CPU run\n");
    return 1;
  }
  if (!ReadInputs(&env)) return 1;
  Place(&env);
  static Measurement m;
  if (Run(env, &m) != 0) {
    std::fprintf(stderr, "sharp_wcet: %s: %s\n", o.weights.c_str(), m.error.c_str());
    return 1;
  }
  size_t unpaired = 0;
  const std::vector<BlockTime> blocks = m.marks.Blocks(&unpaired);
  std::string error;
  if (!WriteCsv(o.csv, MakeHeader(env, m, blocks.size(), unpaired), m, blocks, env.cycles.available(), &error)) {
    std::fprintf(stderr, "sharp_wcet: %s\n", error.c_str());
    return 1;
  }
  PrintSummary(stdout, m, blocks);
  bool ok = m.failed_rows == 0 && m.marks.dropped() == 0;
  for (const StepSample& s : m.steps) ok = ok && s.status == Status::kOk;
  if (!ok) std::fprintf(stderr, "sharp_wcet: a step or a row was not kOk (see %s)\n", o.csv.c_str());
  return ok ? 0 : 1;
}

}  // namespace
}  // namespace sharp::wcet

int main(int argc, char** argv) { return sharp::wcet::Main(argc, argv); }
