// sharp_time_steps: timing, latency-distribution, stack and single-step modes
// of the C++ engine, for tests/bench/compare_pytorch.py, run_benchmarks.sh,
// check_instruction_invariance.sh and docs/performance.md.
//
//   sharp_time_steps steps   --weights BLOB [--reps N] [--threads T] [--api step|many|auto]
//                            [--json FILE] STEP_DIR...
//       The official-format .npy step directories (batch row b = stream b, as
//       sharp_tensor_replay), run in order N times (after one untimed traced
//       pass that records the token and target-set counts for the FLOP model);
//       per step the wall and thread-CPU time of the B rows. JSON on stdout
//       (or FILE): per step the median, min, all repetitions and the FLOPs.
//   sharp_time_steps latency --weights BLOB [--steps N=10000] [--scene full|typical|worst]
//                            [--warmup W=16] [--pin CPU] [--raw FILE] [--json FILE]
//       One stream, a first step, W untimed streaming steps (caches and
//       branch predictors in their steady state, as in an ECU cycle), then N
//       timed streaming steps 1 s apart, cycling
//       through 8 scenes of equal counts (different values); per-step wall and
//       thread-CPU latency: median, p90, p99, p99.9, max; involuntary context
//       switches and the CPUs' worth of other processes' work during the run
//       (/proc/stat minus this process: interference). --raw writes every
//       step's wall and CPU nanoseconds as text. --pin runs the thread on one
//       CPU (sched_setaffinity); the tool also tries mlockall (no page faults
//       mid-run) and reports whether it could. After every timed step it also
//       times a control: a register-only chain of float operations calibrated
//       (during the warm-up) to the step's median duration, whose work is
//       exactly the same every time. Its distribution is what the machine
//       itself adds (frequency, other tenants, interrupts): a step's tail
//       beyond the control's is the engine's.
//   sharp_time_steps stack   --weights BLOB [--scene worst] [--limit-kib K]
//       Runs a first and a streaming step on a thread whose stack (1 MiB, ours)
//       is painted with a pattern, and reports the high-water mark minus that
//       of an idle thread (thread descriptor and TLS); where the engine takes
//       a TaskRunner, again with 2 workers whose helper thread also runs on a
//       painted stack (caller and worker reported apart). Exit 1 if any is
//       above K KiB (default 64): a deterministic bound check for ctest.
//   sharp_time_steps once    --weights BLOB [--scene full] [--seed S] [--streaming]
//       Runs one measured step (after an untimed first step for --streaming;
//       endpoints forced onto the focal agent for the worst scene) between
//       callgrind client requests (valgrind --tool=callgrind
//       --instr-atstart=no --collect-atstart=no counts exactly that step) and
//       prints its token and target-set counts as one JSON line.
//
// Threads (steps mode): --threads T runs the engine with a
// sharp_platform::WorkerPool of T (the caller included) through
// SharpModel::SetTaskRunner; --api step|many|auto chooses Step per row or
// StepMany of the B rows (auto: StepMany when B > 1). Both are detected at
// compile time: where the engine lacks them the JSON says "supported": false
// and why, without timing. Exit: 0 ok, 1 failure, 2 usage.
#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/resource.h>

#include <algorithm>
#include <atomic>
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#if defined(__has_include)
#if __has_include(<valgrind/callgrind.h>)
#include <valgrind/callgrind.h>
#define SHARP_HAVE_CALLGRIND_H 1
#endif
#endif

#include <type_traits>
#include <utility>

#include "bench_common.h"
#include "common/batch_io.h"
#include "flop_model.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/status.h"
#include "sharp_platform/file.h"

// Threads and the batch step API, where the engine has them (PerfA's worker
// pool, SharpModel::SetTaskRunner / StepMany): detected at compile time, so
// this tool builds against engines with and without them.
#if defined(__has_include)
#if __has_include("sharp/parallel.h") && __has_include("sharp_platform/worker_pool.h")
#include "sharp/parallel.h"
#include "sharp_platform/kernel_env.h"
#include "sharp_platform/worker_pool.h"
#define SHARP_BENCH_HAVE_POOL 1
#endif
#endif

namespace {

using namespace sharp::bench;

#ifdef SHARP_BENCH_HAVE_POOL
template <class M, class = void>
struct HasSetTaskRunner : std::false_type {};
template <class M>
struct HasSetTaskRunner<M, std::void_t<decltype(std::declval<M&>().SetTaskRunner(
                               static_cast<sharp::TaskRunner*>(nullptr)))>> : std::true_type {};
#endif
template <class M, class = void>
struct HasStepMany : std::false_type {};
template <class M>
struct HasStepMany<M, std::void_t<typename M::StepRequest,
                                  decltype(std::declval<M&>().StepMany(
                                      static_cast<typename M::StepRequest*>(nullptr), 0))>> : std::true_type {};

constexpr bool kHaveStepMany = HasStepMany<Model>::value;

// Most workers the engine accepts (1 without thread support).
template <class M>
constexpr int MaxWorkers() {
#ifdef SHARP_BENCH_HAVE_POOL
  if constexpr (HasSetTaskRunner<M>::value) return M::kMaxWorkers;
#endif
  return 1;
}

Model g_model;
sharp::model::PanelBuffer<Model> g_panels;  // packed at Init into this buffer
Input g_input;
Output g_output;
Trace g_trace;
sharp::WeightBlob g_blob;
sharp::platform::AlignedFile g_blob_file;

struct Options {
  std::string mode;
  std::string weights;
  std::string json;
  std::string raw;
  std::string scene = "full";
  int reps = 10;
  int threads = 1;
  std::string api = "auto";  // step | many | auto (many when B > 1 and the engine has StepMany)
  long steps = 10000;
  int seed = 0;
  bool streaming = false;
  long limit_kib = 64;
  long warmup = 16;
  int pin = -1;  // CPU for latency mode, -1: not pinned
  std::vector<std::string> dirs;
};

int Usage(const char* why) {
  if (why) std::fprintf(stderr, "sharp_time_steps: %s\n", why);
  std::fprintf(stderr,
               "usage: sharp_time_steps steps   --weights BLOB [--reps N] [--threads T] [--api step|many|auto]"
               " [--json FILE] STEP_DIR...\n"
               "       sharp_time_steps latency --weights BLOB [--steps N] [--scene full|typical|worst] [--warmup W]"
               " [--pin CPU] [--raw FILE] [--json FILE]\n"
               "       sharp_time_steps stack   --weights BLOB [--scene S] [--limit-kib K]\n"
               "       sharp_time_steps once    --weights BLOB [--scene S] [--seed N] [--streaming]\n");
  return 2;
}

bool ParseScene(const std::string& s, SceneKind* k) {
  if (s == "full") *k = SceneKind::kFull;
  else if (s == "typical") *k = SceneKind::kTypical;
  else if (s == "worst") *k = SceneKind::kWorst;
  else return false;
  return true;
}

bool Load(const Options& o) {
  const std::string path = LoadBenchBlob(o.weights, "sharp_time_steps", &g_blob_file, &g_blob);
  if (path.empty()) return false;
  const sharp::Status s = g_model.Init(g_blob, g_panels.panels());
  if (s != sharp::Status::kOk) {
    std::fprintf(stderr, "sharp_time_steps: %s: Init: %s\n", path.c_str(), sharp::StatusName(s));
    return false;
  }
  return true;
}

// Output goes to --json FILE or stdout.
struct Out {
  std::FILE* f = stdout;
  explicit Out(const std::string& path) {
    if (!path.empty()) f = std::fopen(path.c_str(), "w");
  }
  ~Out() {
    if (f && f != stdout) std::fclose(f);
  }
};

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  // Nearest rank: the smallest value with at least q of the samples <= it.
  size_t idx = static_cast<size_t>(q * static_cast<double>(v.size()) + 0.999999999);
  if (idx < 1) idx = 1;
  if (idx > v.size()) idx = v.size();
  return v[idx - 1];
}

double Median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

void PrintFlops(std::FILE* f, const StepFlops& x) {
  std::fprintf(f,
               "{\"agent_encoder\": %.0f, \"lane_encoder\": %.0f, \"pos_embed\": %.0f, \"target_centric\": %.0f, "
               "\"streamer\": %.0f, \"scene_encoder\": %.0f, \"decoder\": %.0f, \"auxiliary\": %.0f, \"relay\": %.0f, "
               "\"total\": %.0f}",
               x.agent_encoder, x.lane_encoder, x.pos_embed, x.target_centric, x.streamer, x.scene_encoder, x.decoder,
               x.auxiliary, x.relay, x.total());
}

void PrintList(std::FILE* f, const std::vector<double>& v, int prec) {
  std::fputc('[', f);
  for (size_t i = 0; i < v.size(); ++i) std::fprintf(f, "%s%.*f", i ? ", " : "", prec, v[i]);
  std::fputc(']', f);
}

// Busy CPU seconds of the whole machine so far (/proc/stat: user, nice,
// system, irq, softirq, steal), 0 where unavailable. With this process's CPU
// time it gives the load of OTHER processes during a measurement.
double MachineBusySeconds() {
  std::FILE* f = std::fopen("/proc/stat", "r");
  if (!f) return 0.0;
  unsigned long long v[8] = {0, 0, 0, 0, 0, 0, 0, 0};
  const int got = std::fscanf(f, "cpu %llu %llu %llu %llu %llu %llu %llu %llu", &v[0], &v[1], &v[2], &v[3], &v[4],
                              &v[5], &v[6], &v[7]);
  std::fclose(f);
  if (got < 8) return 0.0;
  const double hz = 100.0;  // USER_HZ
  return static_cast<double>(v[0] + v[1] + v[2] + v[5] + v[6] + v[7]) / hz;
}

// CPUs' worth of other processes' work between two samples.
struct OtherLoad {
  double busy0 = MachineBusySeconds();
  uint64_t own0 = ProcessCpuNanos();
  uint64_t wall0 = WallNanos();
  double Cpus() const {
    const double wall = static_cast<double>(WallNanos() - wall0) * 1e-9;
    const double own = static_cast<double>(ProcessCpuNanos() - own0) * 1e-9;
    const double busy = MachineBusySeconds() - busy0;
    return wall > 0 && busy > 0 ? (busy - own > 0 ? busy - own : 0.0) / wall : 0.0;
  }
};

long InvoluntarySwitches() {
  rusage ru;
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_nivcsw;
}

// ---------------------------------------------------------------- steps
// The engine's threads for the timed runs: a worker pool of `threads`
// (the caller included) handed to the model, or none.
struct Threads {
#ifdef SHARP_BENCH_HAVE_POOL
  sharp::platform::WorkerPool pool;
  sharp::TaskRunnerFor<sharp::platform::WorkerPool> runner{&pool};
#endif
  // "" on success, else why not.
  template <class M>
  std::string Attach(M* model, int threads) {
    if (threads == 1) return "";
    if (threads < 1) return "bad thread count";
#ifdef SHARP_BENCH_HAVE_POOL
    if constexpr (HasSetTaskRunner<M>::value) {
      if (threads > M::kMaxWorkers) return "the engine configuration allows at most " + std::to_string(M::kMaxWorkers) + " workers";
      if (!pool.Init(threads)) return "WorkerPool::Init failed";
      if (model->SetTaskRunner(&runner) != sharp::Status::kOk) return "SetTaskRunner refused";
      return "";
    } else {
      return "the engine has no SetTaskRunner (thread API)";
    }
#else
    (void)model;
    return "the engine has no worker pool (sharp_platform/worker_pool.h)";
#endif
  }
};

// The B rows' steps of one step directory: StepMany (many) or Step per row.
template <class M>
bool RunRows(M* model, bool many, const std::vector<Input>& in, std::vector<Output>* out) {
  const int B = static_cast<int>(in.size());
  if constexpr (HasStepMany<M>::value) {
    if (many) {
      typename M::StepRequest req[kMaxTargets];
      for (int b = 0; b < B; ++b) {
        req[b].stream = b;
        req[b].input = &in[b];
        req[b].output = &(*out)[b];
      }
      return model->StepMany(req, B) == sharp::Status::kOk;
    }
  }
  bool ok = true;
  for (int b = 0; b < B; ++b) ok = model->Step(b, in[b], &(*out)[b]) == sharp::Status::kOk && ok;
  return ok;
}

int ModeSteps(const Options& o) {
  Out out(o.json);
  if (!out.f) return Usage("cannot write --json file");
  static Threads threads;
  const std::string why = threads.Attach(&g_model, o.threads);
  if (!why.empty()) {
    std::fprintf(out.f,
                 "{\"tool\": \"sharp_time_steps\", \"mode\": \"steps\", \"threads\": %d, \"supported\": false, "
                 "\"why\": \"%s\"}\n",
                 o.threads, why.c_str());
    return 0;
  }
  std::vector<sharp::tools::StepBatch> steps(o.dirs.size());
  for (size_t i = 0; i < o.dirs.size(); ++i) {
    std::string error;
    if (!sharp::tools::ReadStepBatch(o.dirs[i], sharp::tools::LimitsOf<Cfg>(), &steps[i], &error)) {
      std::fprintf(stderr, "sharp_time_steps: %s\n", error.c_str());
      return 1;
    }
    if (steps[i].B != steps[0].B || steps[i].B > kMaxTargets) {
      std::fprintf(stderr, "sharp_time_steps: %s: batch of %d rows (need the same B <= %d in every step)\n",
                   o.dirs[i].c_str(), steps[i].B, kMaxTargets);
      return 1;
    }
  }
  const int B = steps[0].B;
  const size_t S = steps.size();
  // Inputs of every (step, row), filled once (the timing covers Step only).
  std::vector<std::vector<Input>> inputs(S, std::vector<Input>(static_cast<size_t>(B)));
  for (size_t i = 0; i < S; ++i) {
    for (int b = 0; b < B; ++b) sharp::tools::FillModelInput<Cfg>(steps[i], b, &inputs[i][b]);
  }
  // Untimed traced pass: counts for the FLOP model, statuses.
  std::vector<StepFlops> flops(S);
  std::vector<double> reference_flops(S, 0.0);  // the PyTorch reference's own arithmetic (flop_model.h)
  std::vector<std::vector<StepCounts>> counts(S, std::vector<StepCounts>(static_cast<size_t>(B)));
  for (int b = 0; b < B; ++b) g_model.ResetStream(b);
  for (size_t i = 0; i < S; ++i) {
    for (int b = 0; b < B; ++b) {
      const sharp::Status st = g_model.Step(b, inputs[i][b], &g_output, &g_trace);
      if (st != sharp::Status::kOk) {
        std::fprintf(stderr, "sharp_time_steps: %s row %d: %s\n", o.dirs[i].c_str(), b, sharp::StatusName(st));
        return 1;
      }
      const int ma = i ? counts[i - 1][b].agents : 0, ml = i ? counts[i - 1][b].lanes : 0;
      counts[i][b] = CountsFromTrace(g_trace, ma, ml);
      const StepFlops f = CountStepFlops(counts[i][b]);
      StepCounts ref = counts[i][b];
      ref.reference_layout = true;
      reference_flops[i] += CountStepFlops(ref).total();
      StepFlops& acc = flops[i];
      acc.agent_encoder += f.agent_encoder;
      acc.lane_encoder += f.lane_encoder;
      acc.pos_embed += f.pos_embed;
      acc.target_centric += f.target_centric;
      acc.streamer += f.streamer;
      acc.scene_encoder += f.scene_encoder;
      acc.decoder += f.decoder;
      acc.auxiliary += f.auxiliary;
      acc.relay += f.relay;
    }
  }
  // API of the timed runs.
  bool many = false;
  if (o.api == "many") {
    if (!kHaveStepMany) {
      std::fprintf(out.f, "{\"tool\": \"sharp_time_steps\", \"mode\": \"steps\", \"threads\": %d, "
                          "\"supported\": false, \"why\": \"the engine has no StepMany (batch API)\"}\n", o.threads);
      return 0;
    }
    many = true;
  } else if (o.api == "auto") {
    many = kHaveStepMany && B > 1;
  } else if (o.api != "step") {
    return Usage("--api must be step, many or auto");
  }
  const char* api = many ? "SharpModel::StepMany of the B rows" : "SharpModel::Step per row, rows in order";
  std::vector<Output> outputs(static_cast<size_t>(B));
  std::vector<std::vector<double>> wall(S), cpu(S), proc(S);
  const long csw0 = InvoluntarySwitches();
  const OtherLoad other;
  bool ok = true;
  for (int r = 0; r < o.reps; ++r) {
    for (int b = 0; b < B; ++b) g_model.ResetStream(b);
    for (size_t i = 0; i < S; ++i) {
      const uint64_t w0 = WallNanos(), c0 = ThreadCpuNanos(), p0 = ProcessCpuNanos();
      ok = RunRows(&g_model, many, inputs[i], &outputs) && ok;
      const uint64_t p1 = ProcessCpuNanos(), c1 = ThreadCpuNanos(), w1 = WallNanos();
      wall[i].push_back(static_cast<double>(w1 - w0) * 1e-6);
      cpu[i].push_back(static_cast<double>(c1 - c0) * 1e-6);
      proc[i].push_back(static_cast<double>(p1 - p0) * 1e-6);
    }
  }
  const long csw = InvoluntarySwitches() - csw0;
  const double other_cpus = other.Cpus();
  if (!ok) {
    std::fprintf(stderr, "sharp_time_steps: a timed step failed\n");
    return 1;
  }
  std::FILE* f = out.f;
  std::fprintf(f,
               "{\"tool\": \"sharp_time_steps\", \"mode\": \"steps\", \"supported\": true, \"threads\": %d, "
               "\"max_workers\": %d, \"api\": \"%s\", \"isa\": \"%s\", \"batch\": %d, \"reps\": %d, "
               "\"involuntary_context_switches\": %ld, \"other_processes_cpus\": %.2f, \"steps\": [\n",
               o.threads, MaxWorkers<Model>(), api, BuildIsa(), B, o.reps, csw, other_cpus);
  for (size_t i = 0; i < S; ++i) {
    int na = 0, nl = 0, nt = 0;
    double tsum = 0;
    for (int b = 0; b < B; ++b) {
      na += counts[i][b].agents;
      nl += counts[i][b].lanes;
      for (int k = 0; k < Cfg::kNumModes; ++k) tsum += counts[i][b].target_count[k];
      nt += counts[i][b].has_previous ? 1 : 0;
    }
    std::fprintf(f, "  {\"dir\": \"%s\", \"has_previous_rows\": %d, \"agents\": %d, \"lanes\": %d, ", o.dirs[i].c_str(),
                 nt, na, nl);
    std::fprintf(f, "\"mean_target_set\": %.3f, \"flops\": ", nt ? tsum / (nt * Cfg::kNumModes) : 0.0);
    PrintFlops(f, flops[i]);
    std::fprintf(f, ", \"reference_flops\": %.0f", reference_flops[i]);
    std::fprintf(f,
                 ", \"median_ms\": %.4f, \"min_ms\": %.4f, \"median_cpu_ms\": %.4f, \"median_process_cpu_ms\": %.4f, "
                 "\"wall_ms\": ",
                 Median(wall[i]), *std::min_element(wall[i].begin(), wall[i].end()), Median(cpu[i]), Median(proc[i]));
    PrintList(f, wall[i], 4);
    std::fprintf(f, ", \"cpu_ms\": ");
    PrintList(f, cpu[i], 4);
    std::fprintf(f, "}%s\n", i + 1 < S ? "," : "");
  }
  std::fprintf(f, "]}\n");
  return 0;
}

// ---------------------------------------------------------------- latency
constexpr int kCycle = 8;

// The control: n iterations of 8 independent multiply-add chains in
// registers (no memory traffic, no branches but the loop's); the result is
// returned so that the loop is not removed.
__attribute__((noinline)) float ControlWork(long n) {
  float x[8] = {1.0f, 1.1f, 1.2f, 1.3f, 1.4f, 1.5f, 1.6f, 1.7f};
  for (long i = 0; i < n; ++i) {
    for (float& v : x) v = v * 0.999999f + 1e-7f;
    __asm__ volatile("" : "+x"(x[0]), "+x"(x[1]), "+x"(x[2]), "+x"(x[3]), "+x"(x[4]), "+x"(x[5]), "+x"(x[6]),
                     "+x"(x[7]));
  }
  return x[0] + x[1] + x[2] + x[3] + x[4] + x[5] + x[6] + x[7];
}
Input g_scenes[kCycle];

int ModeLatency(const Options& o, SceneKind kind) {
  Out out(o.json);
  if (!out.f) return Usage("cannot write --json file");
  for (int i = 0; i < kCycle; ++i) MakeScene(kind, static_cast<uint64_t>(i), &g_scenes[i]);
  bool pinned = false;
  if (o.pin >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(o.pin, &set);
    pinned = sched_setaffinity(0, sizeof set, &set) == 0;
    if (!pinned) std::fprintf(stderr, "sharp_time_steps: could not pin to CPU %d\n", o.pin);
  }
  const bool locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  g_model.ResetStream(0);
  float t = 5.0f;
  g_scenes[0].timestamp = t;
  uint64_t w0 = WallNanos(), c0 = ThreadCpuNanos();
  if (g_model.Step(0, g_scenes[0], &g_output) != sharp::Status::kOk) return 1;
  const double first_wall = static_cast<double>(WallNanos() - w0) * 1e-6;
  const double first_cpu = static_cast<double>(ThreadCpuNanos() - c0) * 1e-6;
  std::vector<double> warm_ms;
  for (long s = 0; s < o.warmup; ++s) {
    Input& in = g_scenes[(s + 1) % kCycle];
    t += 1.0f;
    in.timestamp = t;
    if (kind == SceneKind::kWorst) ForceEndpointsAtFocal(&g_model, 0);
    const uint64_t ws = WallNanos();
    if (g_model.Step(0, in, &g_output) != sharp::Status::kOk) return 1;
    warm_ms.push_back(static_cast<double>(WallNanos() - ws) * 1e-6);
  }
  // Control calibrated to the warm-up's median step (best of 5 timings of a probe).
  const double target_ms = warm_ms.empty() ? first_wall : Median(warm_ms);
  const long probe = 200000;
  double probe_ms = 1e30;
  float sink = 0.0f;
  for (int i = 0; i < 5; ++i) {
    const uint64_t ws = WallNanos();
    sink += ControlWork(probe);
    const double ms = static_cast<double>(WallNanos() - ws) * 1e-6;
    if (ms < probe_ms) probe_ms = ms;
  }
  const long control_iters = static_cast<long>(static_cast<double>(probe) * target_ms / probe_ms);
  std::vector<double> wall(static_cast<size_t>(o.steps)), cpu(static_cast<size_t>(o.steps));
  std::vector<double> control(static_cast<size_t>(o.steps));
  const long csw0 = InvoluntarySwitches();
  const OtherLoad other;
  const uint64_t run0 = WallNanos();
  for (long s = 0; s < o.steps; ++s) {
    Input& in = g_scenes[(s + o.warmup + 1) % kCycle];
    t += 1.0f;  // exact in float up to 2^24 s
    in.timestamp = t;
    if (kind == SceneKind::kWorst) ForceEndpointsAtFocal(&g_model, 0);
    w0 = WallNanos();
    c0 = ThreadCpuNanos();
    const sharp::Status st = g_model.Step(0, in, &g_output);
    const uint64_t c1 = ThreadCpuNanos(), w1 = WallNanos();
    if (st != sharp::Status::kOk) {
      std::fprintf(stderr, "sharp_time_steps: step %ld: %s\n", s, sharp::StatusName(st));
      return 1;
    }
    wall[s] = static_cast<double>(w1 - w0) * 1e-6;
    cpu[s] = static_cast<double>(c1 - c0) * 1e-6;
    const uint64_t k0 = WallNanos();
    sink += ControlWork(control_iters);
    control[s] = static_cast<double>(WallNanos() - k0) * 1e-6;
  }
  const double run_s = static_cast<double>(WallNanos() - run0) * 1e-9;
  const long csw = InvoluntarySwitches() - csw0;
  const double other_cpus = other.Cpus();
  // Counts of the streaming step (all equal by construction).
  g_scenes[0].timestamp = t + 1.0f;
  if (kind == SceneKind::kWorst) ForceEndpointsAtFocal(&g_model, 0);
  g_model.Step(0, g_scenes[0], &g_output, &g_trace);
  const StepCounts c = CountsFromTrace(g_trace, SceneAgents(kind), SceneLanes(kind));
  const double flops = CountStepFlops(c).total();
  if (!o.raw.empty()) {
    std::FILE* r = std::fopen(o.raw.c_str(), "w");
    if (r) {
      std::fprintf(r, "# step wall_ms cpu_ms control_wall_ms\n");
      for (long s = 0; s < o.steps; ++s) std::fprintf(r, "%ld %.5f %.5f %.5f\n", s, wall[s], cpu[s], control[s]);
      std::fclose(r);
    }
  }
  double tsum = 0;
  for (int k = 0; k < Cfg::kNumModes; ++k) tsum += c.target_count[k];
  auto stats = [&](const char* name, const std::vector<double>& v) {
    double mean = 0;
    for (double x : v) mean += x;
    mean /= static_cast<double>(v.size());
    std::fprintf(out.f,
                 "  \"%s\": {\"median_ms\": %.4f, \"mean_ms\": %.4f, \"p90_ms\": %.4f, \"p99_ms\": %.4f, "
                 "\"p999_ms\": %.4f, \"max_ms\": %.4f, \"min_ms\": %.4f}",
                 name, Median(v), mean, Quantile(v, 0.90), Quantile(v, 0.99), Quantile(v, 0.999),
                 *std::max_element(v.begin(), v.end()), *std::min_element(v.begin(), v.end()));
  };
  std::fprintf(out.f,
               "{\"tool\": \"sharp_time_steps\", \"mode\": \"latency\", \"isa\": \"%s\", \"scene\": \"%s\", "
               "\"agents\": %d, \"lanes\": %d, \"mean_target_set\": %.2f, \"streaming_steps\": %ld, "
               "\"gflop_per_step\": %.4f, \"run_s\": %.1f, \"involuntary_context_switches\": %ld, "
               "\"other_processes_cpus\": %.2f, \"first_step_ms\": %.4f, \"first_step_cpu_ms\": %.4f, "
               "\"warmup_steps\": %ld, \"pinned_cpu\": %d, \"memory_locked\": %s,\n",
               BuildIsa(), SceneName(kind), c.agents, c.lanes, tsum / Cfg::kNumModes, o.steps, flops * 1e-9, run_s, csw,
               other_cpus, first_wall, first_cpu, o.warmup, pinned ? o.pin : -1, locked ? "true" : "false");
  stats("wall", wall);
  std::fprintf(out.f, ",\n");
  stats("cpu", cpu);
  std::fprintf(out.f, ",\n");
  stats("control_wall", control);
  std::fprintf(out.f, ",\n  \"control_iterations\": %ld, \"control_sink\": %g\n}\n", control_iters,
               static_cast<double>(sink));
  return 0;
}

// ---------------------------------------------------------------- stack
// Two painted stacks: [0] the thread that calls Step, [1] a helper worker
// (2-worker runs). Each thread's descriptor and TLS sit at the top of its
// stack (pthread_attr_setstack), so an idle thread's high-water is
// subtracted.
constexpr size_t kStackBytes = 1u << 20;
constexpr unsigned char kPaint = 0xA5;
alignas(4096) unsigned char g_stack[2][kStackBytes];

void Paint(int i) { std::memset(g_stack[i], kPaint, kStackBytes); }
size_t HighWater(int i) {
  size_t low = 0;
  while (low < kStackBytes && g_stack[i][low] == kPaint) ++low;
  return kStackBytes - low;
}

bool StartOnStack(int i, void* (*fn)(void*), void* arg, pthread_t* th) {
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  const bool ok = pthread_attr_setstack(&attr, g_stack[i], kStackBytes) == 0 && pthread_create(th, &attr, fn, arg) == 0;
  pthread_attr_destroy(&attr);
  return ok;
}

#if defined(SHARP_BENCH_HAVE_POOL)
// A 2-worker TaskRunner whose second worker runs on g_stack[1] (measurement
// only: spin-yield hand-off, no pinning).
class PaintedRunner final : public sharp::TaskRunner {
 public:
  bool Start() { return StartOnStack(1, &PaintedRunner::Main, this, &thread_); }
  void Stop() {
    stop_.store(true);
    pthread_join(thread_, nullptr);
  }
  int workers() const override { return 2; }
  void ParallelFor(int n, sharp::TaskFn fn, void* ctx) override {
    fn_ = fn;
    ctx_ = ctx;
    n_ = n;
    next_.store(0);
    done_.store(0);
    generation_.fetch_add(1);
    Work(0);
    while (done_.load() < n) sched_yield();
  }

 private:
  static void* Main(void* self) {
    auto* r = static_cast<PaintedRunner*>(self);
    unsigned seen = 0;
    while (!r->stop_.load()) {
      const unsigned g = r->generation_.load();
      if (g == seen) {
        sched_yield();
        continue;
      }
      seen = g;
      r->Work(1);
    }
    return nullptr;
  }
  void Work(int worker) {
    for (int i = next_.fetch_add(1); i < n_; i = next_.fetch_add(1)) {
      fn_(ctx_, i, worker);
      done_.fetch_add(1);
    }
  }
  pthread_t thread_{};
  sharp::TaskFn fn_ = nullptr;
  void* ctx_ = nullptr;
  int n_ = 0;
  std::atomic<int> next_{0}, done_{0};
  std::atomic<unsigned> generation_{0};
  std::atomic<bool> stop_{false};
};
#endif

struct StackJob {
  SceneKind kind;
  bool run_steps;
  int workers;
  bool ok;
};

void* StackThread(void* arg) {
  auto* job = static_cast<StackJob*>(arg);
  job->ok = true;
  if (!job->run_steps) return nullptr;
#if defined(SHARP_BENCH_HAVE_POOL)
  PaintedRunner runner;
  if (job->workers > 1) {
    if constexpr (HasSetTaskRunner<Model>::value) {
      job->ok = runner.Start() && g_model.SetTaskRunner(&runner) == sharp::Status::kOk;
    }
  }
#endif
  for (int i = 0; i < 4; ++i) MakeScene(job->kind, static_cast<uint64_t>(i), &g_scenes[i]);
  g_model.ResetStream(0);
  job->ok = job->ok && g_model.Step(0, g_scenes[0], &g_output) == sharp::Status::kOk;  // first step
  g_scenes[1].timestamp = g_scenes[0].timestamp + 1.0f;
  if (job->kind == SceneKind::kWorst) ForceEndpointsAtFocal(&g_model, 0);
  job->ok = job->ok && g_model.Step(0, g_scenes[1], &g_output) == sharp::Status::kOk;  // streaming step
#if defined(SHARP_BENCH_HAVE_POOL)
  if (job->workers > 1) {
    if constexpr (HasSetTaskRunner<Model>::value) g_model.SetTaskRunner(nullptr);
    runner.Stop();
  }
#endif
  return nullptr;
}

void* IdleThread(void*) { return nullptr; }

int ModeStack(const Options& o, SceneKind kind) {
  // Baseline: an idle thread on each stack.
  pthread_t th;
  Paint(0);
  if (!StartOnStack(0, IdleThread, nullptr, &th)) return 1;
  pthread_join(th, nullptr);
  const size_t base = HighWater(0);
  // Serial step.
  StackJob serial{kind, true, 1, false};
  Paint(0);
  if (!StartOnStack(0, StackThread, &serial, &th)) return 1;
  pthread_join(th, nullptr);
  const size_t used = HighWater(0);
  if (!serial.ok) {
    std::fprintf(stderr, "sharp_time_steps: stack measurement failed\n");
    return 1;
  }
  const size_t step = used > base ? used - base : 0;
  const size_t limit = static_cast<size_t>(o.limit_kib) * 1024;
  bool within = step <= limit;
  std::printf(
      "{\"tool\": \"sharp_time_steps\", \"mode\": \"stack\", \"isa\": \"%s\", \"scene\": \"%s\", "
      "\"thread_stack_bytes\": %zu, \"idle_thread_high_water_bytes\": %zu, \"step_thread_high_water_bytes\": %zu, "
      "\"step_stack_bytes\": %zu",
      BuildIsa(), SceneName(kind), kStackBytes, base, used, step);
  // Two workers (caller + one helper), where the engine takes a TaskRunner.
  bool two = false;
#if defined(SHARP_BENCH_HAVE_POOL)
  two = HasSetTaskRunner<Model>::value && MaxWorkers<Model>() >= 2;
#endif
  if (two) {
    StackJob par{kind, true, 2, false};
    Paint(0);
    Paint(1);
    if (!StartOnStack(0, StackThread, &par, &th)) return 1;
    pthread_join(th, nullptr);
    // The helper's own baseline: its loop without tasks is the same code, so
    // subtract the idle-thread value (descriptor + TLS) only.
    const size_t caller = HighWater(0) > base ? HighWater(0) - base : 0;
    const size_t worker = HighWater(1) > base ? HighWater(1) - base : 0;
    within = within && par.ok && caller <= limit && worker <= limit;
    std::printf(", \"two_workers\": {\"ok\": %s, \"caller_stack_bytes\": %zu, \"worker_stack_bytes\": %zu}",
                par.ok ? "true" : "false", caller, worker);
  } else {
    std::printf(", \"two_workers\": \"n/a (no thread API)\"");
  }
  std::printf(", \"limit_bytes\": %zu, \"within_limit\": %s}\n", limit, within ? "true" : "false");
  return within ? 0 : 1;
}

// ---------------------------------------------------------------- once (callgrind)
int ModeOnce(const Options& o, SceneKind kind) {
  MakeScene(kind, static_cast<uint64_t>(o.seed), &g_input);
  g_model.ResetStream(0);
  int ma = 0, ml = 0;
  if (o.streaming) {
    // The memory: a first step on a scene of the same kind (another seed).
    static Input prev;
    MakeScene(kind, static_cast<uint64_t>(o.seed) + 1000, &prev);
    prev.timestamp = g_input.timestamp - 1.0f;
    if (g_model.Step(0, prev, &g_output) != sharp::Status::kOk) return 1;
    if (kind == SceneKind::kWorst) ForceEndpointsAtFocal(&g_model, 0);
    ma = SceneAgents(kind);
    ml = SceneLanes(kind);
  }
  // Warm nothing up: the measured step is the first call of Step on this input,
  // which is what a fresh process does anyway.
#ifdef SHARP_HAVE_CALLGRIND_H
  CALLGRIND_START_INSTRUMENTATION;
  CALLGRIND_TOGGLE_COLLECT;
#endif
  const sharp::Status st = g_model.Step(0, g_input, &g_output);
#ifdef SHARP_HAVE_CALLGRIND_H
  CALLGRIND_TOGGLE_COLLECT;
  CALLGRIND_STOP_INSTRUMENTATION;
#endif
  if (st != sharp::Status::kOk) {
    std::fprintf(stderr, "sharp_time_steps: %s\n", sharp::StatusName(st));
    return 1;
  }
  // Counts of that step: rerun it traced (outside the measurement) from the same state.
  g_model.ResetStream(0);
  if (o.streaming) {
    static Input prev;
    MakeScene(kind, static_cast<uint64_t>(o.seed) + 1000, &prev);
    prev.timestamp = g_input.timestamp - 1.0f;
    g_model.Step(0, prev, &g_output);
    if (kind == SceneKind::kWorst) ForceEndpointsAtFocal(&g_model, 0);
  }
  g_model.Step(0, g_input, &g_output, &g_trace);
  const StepCounts c = CountsFromTrace(g_trace, ma, ml);
  std::printf("{\"mode\": \"once\", \"isa\": \"%s\", \"scene\": \"%s\", \"seed\": %d, \"streaming\": %s, \"agents\": %d, \"lanes\": %d, "
              "\"target_count\": [%d, %d, %d, %d, %d, %d], \"gflop\": %.6f, \"y_hat_0\": %.6f, \"callgrind_h\": %s}\n",
              BuildIsa(), SceneName(kind), o.seed, o.streaming ? "true" : "false", c.agents, c.lanes, c.target_count[0],
              c.target_count[1], c.target_count[2], c.target_count[3], c.target_count[4], c.target_count[5],
              CountStepFlops(c).total() * 1e-9, static_cast<double>(g_output.y_hat[0][59][0]),
#ifdef SHARP_HAVE_CALLGRIND_H
              "true"
#else
              "false"
#endif
  );
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  if (argc < 2) return Usage("no mode given");
  // SHARP_KERNELS=sse2|avx2|avx512: one kernel set (the callgrind check runs SSE2: valgrind 3.19 has no AVX-512).
  if (!sharp::platform::UseKernelSetFromEnvironment()) {
    std::fprintf(stderr, "sharp_time_steps: SHARP_KERNELS=%s: not a kernel set this build and CPU run\n",
                 std::getenv("SHARP_KERNELS"));
    return 1;
  }
  o.mode = argv[1];
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* what) -> const char* {
      if (i + 1 >= argc) {
        Usage((a + " needs " + what).c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--weights") o.weights = value("a file");
    else if (a == "--json") o.json = value("a file");
    else if (a == "--raw") o.raw = value("a file");
    else if (a == "--scene") o.scene = value("full|typical|worst");
    else if (a == "--reps") o.reps = std::atoi(value("a count"));
    else if (a == "--threads") o.threads = std::atoi(value("a count"));
    else if (a == "--api") o.api = value("step|many|auto");
    else if (a == "--steps") o.steps = std::atol(value("a count"));
    else if (a == "--seed") o.seed = std::atoi(value("a number"));
    else if (a == "--warmup") o.warmup = std::atol(value("a count"));
    else if (a == "--pin") o.pin = std::atoi(value("a CPU number"));
    else if (a == "--limit-kib") o.limit_kib = std::atol(value("a size"));
    else if (a == "--streaming") o.streaming = true;
    else if (a == "-h" || a == "--help") return Usage(nullptr);
    else if (!a.empty() && a[0] == '-') return Usage(("unknown option " + a).c_str());
    else o.dirs.push_back(a);
  }
  SceneKind kind;
  if (!ParseScene(o.scene, &kind)) return Usage("--scene must be full, typical or worst");
  if (o.reps < 1 || o.steps < 1) return Usage("--reps and --steps must be >= 1");
  if (o.mode == "steps" && o.dirs.empty()) return Usage("steps: no STEP_DIR given");
  if (o.mode != "steps" && o.mode != "latency" && o.mode != "stack" && o.mode != "once") {
    return Usage("mode must be steps, latency, stack or once");
  }
  if (!Load(o)) return 1;
  if (o.mode == "steps") return ModeSteps(o);
  if (o.mode == "latency") return ModeLatency(o, kind);
  if (o.mode == "stack") return ModeStack(o, kind);
  return ModeOnce(o, kind);
}
