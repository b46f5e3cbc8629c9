// Google Benchmark: one step of SharpModel<Av2Default> on 1 or 2 threads, and
// a batch of B streams stepped together (StepMany).
//
//   sharp_bench_step [--sharp_blob=PATH] [Google Benchmark flags]
//
// Scenes: full (64 agents, 256 lanes: the capacity) and typical (40 agents,
// 180 lanes: the customer's typical AV2 scene), every token valid, agents
// within +-80 m and lane centres within +-140 m of the focal agent; plus
// "dense", the full scene packed into +-30 m / +-52 m, so that the
// target-centric sets (tokens within 30 m of each mode's endpoint, the
// streaming step's data-dependent cost) are large. The counter target_set is
// the mean set size per mode of the measured step.
// Benchmarks: FirstStep (a stream's first step: no memory, no target-centric
// context or relay) and StreamingStep (every later step: memory read,
// target-centric encoder, trajectory relay; timestamps 1 s apart), each with
// the argument `threads` (1: serial; 2: a platform WorkerPool of 2 threads
// as the model's TaskRunner); StreamingStepBlocks: StreamingStep with the
// engine's timing hook on, per-block wall time per step as counters;
// StreamingBatch: B streams of the full scene
// stepped by one StepMany call (time per batch), with `threads` as above.
// Threads are not pinned (the machine may be shared); --sharp_pin=1 pins them.
// The model, its input and output live in static storage. Scenes and the
// blob search are tests/bench/bench_common.h's (MakeSceneOf, FindOrBuildBlob).
//
// Weights (random, not trained; timing does not depend on their values): the
// blob given by --sharp_blob, else $SHARP_BENCH_BLOB, else
// $SHARP_TESTDATA/rt_seed1.bin, else the build tree's fixture
// (<build>/testdata/rt_seed1.bin, made by ctest's make_test_blobs), else one
// built now with codegen/sharp-random-checkpoint and sharp-convert.
#include <benchmark/benchmark.h>

#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "bench_common.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/engine_config.h"
#include "sharp/model/model_io.h"
#include "sharp/model/sharp_model.h"
#include "sharp/model/step_trace.h"
#include "sharp/ops/gemm.h"
#include "sharp/parallel.h"
#include "sharp/status.h"
#include "sharp/timing_hook.h"
#include "sharp_platform/file.h"
#include "sharp_platform/kernel_env.h"
#include "sharp_platform/worker_pool.h"

namespace {

using Cfg = sharp::Av2Default;
using Model = sharp::SharpModel<Cfg>;

// Static storage: the model is megabytes.
Model g_model;
sharp::model::PanelBuffer<Model> g_panels;  // packed at Init, as before the companion file
sharp::ModelInput<Cfg> g_input;
sharp::ModelOutput<Cfg> g_output;
sharp::WeightBlob g_blob;
sharp::StepTrace<Cfg> g_trace;
sharp::platform::AlignedFile g_blob_file;
sharp::platform::WorkerPool g_pool;
sharp::TaskRunnerFor<sharp::platform::WorkerPool> g_runner(&g_pool);

// Batches: a model with 16 streams.
using BatchCfg = sharp::Av2EngineConfig<64, 256, true, 16>;
using BatchModel = sharp::SharpModel<BatchCfg>;
constexpr int kMaxBatch = BatchCfg::kMaxStreams;
BatchModel g_batch_model;
sharp::model::PanelBuffer<BatchModel> g_batch_panels;
sharp::ModelInput<BatchCfg> g_batch_input;
sharp::ModelOutput<BatchCfg> g_batch_output[kMaxBatch];

bool Setup(const std::string& flag) {
  const std::string path = sharp::bench::LoadBenchBlob(flag, "sharp_bench_step", &g_blob_file, &g_blob);
  if (path.empty()) return false;
  sharp::Status s = g_model.Init(g_blob, g_panels.panels());
  if (s == sharp::Status::kOk) s = g_batch_model.Init(g_blob, g_batch_panels.panels());
  if (s != sharp::Status::kOk) {
    std::fprintf(stderr, "sharp_bench_step: %s: Init: %s\n", path.c_str(), sharp::StatusName(s));
    return false;
  }
  std::fprintf(stderr, "sharp_bench_step: weights %s\n", path.c_str());
  return true;
}

bool StepOk(benchmark::State& state, sharp::Status s) {
  if (s == sharp::Status::kOk) return true;
  state.SkipWithError(sharp::StatusName(s));
  return false;
}

// Scene sizes as counters; for streaming steps also the mean target-set size.
void SetCounters(benchmark::State& state, bool streaming) {
  state.counters["agents"] = static_cast<double>(state.range(0));
  state.counters["lanes"] = static_cast<double>(state.range(1));
  if (!streaming) return;
  // One traced step (outside the timing) for the mean target-centric set size.
  g_input.timestamp += 1.0f;
  if (g_model.Step(0, g_input, &g_output, &g_trace) != sharp::Status::kOk) return;
  double sum = 0.0;
  for (int k = 0; k < Cfg::kNumModes; ++k) sum += g_trace.target_count[k];
  state.counters["target_set"] = sum / Cfg::kNumModes;
}

void Scene(benchmark::State& state) {
  const float spread = static_cast<float>(state.range(2));
  sharp::bench::MakeSceneOf<Cfg>(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), spread,
                                 1.75f * spread, 0, &g_input);
  g_model.SetTaskRunner(state.range(3) > 1 ? &g_runner : nullptr);
  state.counters["threads"] = static_cast<double>(state.range(3) > 1 ? g_pool.workers() : 1);
}

// A stream's first step (no memory).
void BM_FirstStep(benchmark::State& state) {
  Scene(state);
  for (auto _ : state) {
    state.PauseTiming();
    g_model.ResetStream(0);
    state.ResumeTiming();
    if (!StepOk(state, g_model.Step(0, g_input, &g_output))) break;
    benchmark::DoNotOptimize(g_output.y_hat[0][0][0]);
  }
  SetCounters(state, false);
}

// Streaming steps of the scene (1 s apart) with `hook` on the timed steps
// only (not on the untimed first steps of the restarts); the number timed.
int64_t StreamingLoop(benchmark::State& state, const sharp::TimingHook& hook) {
  const float t0 = g_input.timestamp;
  g_model.ResetStream(0);
  if (!StepOk(state, g_model.Step(0, g_input, &g_output))) return 0;
  g_model.SetTimingHook(hook);
  int since_reset = 0;
  int64_t steps = 0;
  for (auto _ : state) {
    if (++since_reset > 50) {  // keep timestamps small: restart the stream now and then
      state.PauseTiming();
      g_model.SetTimingHook(sharp::TimingHook{});
      g_model.ResetStream(0);
      g_input.timestamp = t0;
      g_model.Step(0, g_input, &g_output);
      g_model.SetTimingHook(hook);
      since_reset = 1;
      state.ResumeTiming();
    }
    g_input.timestamp += 1.0f;
    if (!StepOk(state, g_model.Step(0, g_input, &g_output))) break;
    ++steps;
    benchmark::DoNotOptimize(g_output.y_hat[0][0][0]);
  }
  g_model.SetTimingHook(sharp::TimingHook{});
  return steps;
}

// A later step: the stream has memory of the previous step (1 s earlier).
void BM_StreamingStep(benchmark::State& state) {
  Scene(state);
  StreamingLoop(state, sharp::TimingHook{});
  SetCounters(state, true);
}

// B streams of the full scene stepped together (StepMany), 1 s apart.
void BM_StreamingBatch(benchmark::State& state) {
  const int batch = static_cast<int>(state.range(0));
  sharp::bench::MakeSceneOf<BatchCfg>(64, 256, 80.0f, 140.0f, 0, &g_batch_input);
  g_batch_model.SetTaskRunner(state.range(1) > 1 ? &g_runner : nullptr);
  BatchModel::StepRequest req[kMaxBatch];
  for (int i = 0; i < batch; ++i) {
    req[i].stream = i;
    req[i].input = &g_batch_input;
    req[i].output = &g_batch_output[i];
  }
  const float t0 = g_batch_input.timestamp;
  auto restart = [&]() {
    for (int i = 0; i < batch; ++i) g_batch_model.ResetStream(i);
    g_batch_input.timestamp = t0;
    return g_batch_model.StepMany(req, batch);
  };
  if (!StepOk(state, restart())) return;
  int since_reset = 0;
  for (auto _ : state) {
    if (++since_reset > 50) {
      state.PauseTiming();
      restart();
      since_reset = 1;
      state.ResumeTiming();
    }
    g_batch_input.timestamp += 1.0f;
    if (!StepOk(state, g_batch_model.StepMany(req, batch))) break;
    benchmark::DoNotOptimize(g_batch_output[0].y_hat[0][0][0]);
  }
  state.counters["batch"] = batch;
  state.counters["threads"] = static_cast<double>(state.range(1) > 1 ? g_pool.workers() : 1);
  state.counters["ms_per_step"] = benchmark::Counter(static_cast<double>(batch) * 1e-3,
                                                     benchmark::Counter::kIsIterationInvariantRate |
                                                         benchmark::Counter::kInvert);
}

// Per-block wall time inside real streaming steps (the engine's timing hook,
// steady_clock on the calling thread; a block's time spans its parallel
// part). Counters: mean ms per step of each model block, and "other" (the
// step minus its blocks: compaction, x = tokens + pos, memory reprojection).
struct BlockClock {
  static constexpr int kBlocks = 32;
  std::chrono::steady_clock::time_point start[kBlocks];
  double total_ns[kBlocks] = {};
  static void Mark(void* ctx, const sharp::TimingMark& m) {
    if (m.worker != 0) return;
    BlockClock* c = static_cast<BlockClock*>(ctx);
    const int b = static_cast<int>(m.block);
    if (b < 0 || b >= kBlocks) return;
    const auto now = std::chrono::steady_clock::now();
    if (!m.end) {
      c->start[b] = now;
    } else {
      c->total_ns[b] += static_cast<double>(std::chrono::duration_cast<std::chrono::nanoseconds>(now - c->start[b]).count());
    }
  }
};

void BM_StreamingStepBlocks(benchmark::State& state) {
  Scene(state);
  static BlockClock clock;
  clock = BlockClock{};
  const int64_t steps = StreamingLoop(state, sharp::TimingHook{&BlockClock::Mark, &clock});
  if (steps == 0) return;
  using B = sharp::TimedBlock;
  const B blocks[] = {B::kEncoders, B::kTargetCentricEncoder, B::kContextStreamer, B::kSceneEncoder,
                      B::kMultimodalDecoder, B::kAuxiliaryPredictor, B::kTrajectoryRelay, B::kOutputs};
  double inside = 0.0;
  for (B b : blocks) {
    const double ms = clock.total_ns[static_cast<int>(b)] * 1e-6 / static_cast<double>(steps);
    inside += ms;
    std::string name = sharp::TimedBlockName(b) + 1;  // drop the leading 'k'
    state.counters[name] = ms;
  }
  const double step_ms = clock.total_ns[static_cast<int>(B::kModelStep)] * 1e-6 / static_cast<double>(steps);
  state.counters["step"] = step_ms;
  state.counters["other"] = step_ms - inside;
}

void Scenes(benchmark::internal::Benchmark* b) {
  b->ArgNames({"agents", "lanes", "spread_m", "threads"});
  for (int threads : {1, 2}) {
    b->Args({64, 256, 80, threads});  // full
    b->Args({40, 180, 80, threads});  // typical
    b->Args({64, 256, 30, threads});  // dense
  }
  b->Unit(benchmark::kMillisecond);
  b->Threads(1);
  b->UseRealTime();
  b->Repetitions(5);
  b->ReportAggregatesOnly(true);
}

BENCHMARK(BM_FirstStep)->Apply(Scenes);
BENCHMARK(BM_StreamingStep)->Apply(Scenes);
BENCHMARK(BM_StreamingStepBlocks)
    ->ArgNames({"agents", "lanes", "spread_m", "threads"})
    ->Args({64, 256, 80, 1})
    ->Args({64, 256, 80, 2})
    ->Args({40, 180, 80, 1})
    ->Args({40, 180, 80, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);
BENCHMARK(BM_StreamingBatch)
    ->ArgNames({"B", "threads"})
    ->Args({16, 1})
    ->Args({16, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->Iterations(3)
    ->Repetitions(3)
    ->ReportAggregatesOnly(true);

}  // namespace

int main(int argc, char** argv) {
  std::string blob_flag;
  bool pin = false;
  std::vector<char*> args;
  for (int i = 0; i < argc; ++i) {
    const char* kFlag = "--sharp_blob=";
    const char* kPin = "--sharp_pin=";
    if (std::strncmp(argv[i], kFlag, std::strlen(kFlag)) == 0) {
      blob_flag = argv[i] + std::strlen(kFlag);
    } else if (std::strncmp(argv[i], kPin, std::strlen(kPin)) == 0) {
      pin = std::atoi(argv[i] + std::strlen(kPin)) != 0;
    } else {
      args.push_back(argv[i]);
    }
  }
  int n = static_cast<int>(args.size());
  benchmark::Initialize(&n, args.data());
  if (!sharp::platform::UseKernelSetFromEnvironment()) {  // SHARP_KERNELS=sse2|avx2|avx512: time one set
    std::fprintf(stderr, "sharp_bench_step: SHARP_KERNELS=%s: not a kernel set this build and CPU run\n",
                 std::getenv("SHARP_KERNELS"));
    return 1;
  }
  if (benchmark::ReportUnrecognizedArguments(n, args.data())) return 2;
  if (!Setup(blob_flag)) return 1;
  if (!g_pool.Init(2, pin)) {
    std::fprintf(stderr, "sharp_bench_step: cannot start 2 worker threads\n");
    return 1;
  }
  benchmark::AddCustomContext("engine", "SharpModel<Av2Default>, random weights");
  benchmark::AddCustomContext("gemm_isa", sharp::ops::GemmIsaName());
  benchmark::AddCustomContext("model_bytes", std::to_string(sizeof(Model)));
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
