// Google Benchmark: one multi-agent step (MultiAgentModel<Av2MaDefault>) of
// one scene of 8 rows at full capacity (64 agents / 256 lanes per row), on 1
// or 2 threads.
//
//   sharp_bench_ma_step [--sharp_blob=PATH] [Google Benchmark flags]
//
// Benchmarks: MaFirstStep (every row's stream is new: no memory, no
// target-centric context, no relay) and MaStreamingStep (every row streams,
// timestamps 1 s apart), with the argument `threads` (1: serial; 2: a platform
// WorkerPool of 2 threads as the model's TaskRunner: rows on different
// workers). Each row's scene is bench_common.h's MakeSceneOf (agents within
// +-80 m, lane centres within +-140 m, every token valid) with its own seed.
// The counter ms_per_row is the step time divided by the rows.
//
// Weights (random; timing does not depend on their values): --sharp_blob,
// else $SHARP_BENCH_MA_BLOB, else $SHARP_TESTDATA/rt_ma_seed4.bin, else the
// build tree's fixture, else one made now with codegen/ (--multi-agent).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "bench_common.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/engine_config.h"
#include "sharp/model/multi_agent_model.h"
#include "sharp/parallel.h"
#include "sharp/status.h"
#include "sharp_platform/file.h"
#include "sharp_platform/worker_pool.h"

namespace {

using Cfg = sharp::Av2MaDefault;
using Model = sharp::MultiAgentModel<Cfg>;
constexpr int kRows = Cfg::kMaxRows;

// Static storage: the model is tens of megabytes.
Model g_model;
sharp::model::PanelBuffer<Model> g_panels;  // packed at Init into this buffer
sharp::ModelInput<Cfg> g_rows[kRows];
const sharp::ModelInput<Cfg>* g_row_ptrs[kRows];
int g_streams[kRows];
sharp::MultiAgentOutput<Cfg> g_output;
sharp::WeightBlob g_blob;
sharp::platform::AlignedFile g_blob_file;
sharp::platform::WorkerPool g_pool;
sharp::TaskRunnerFor<sharp::platform::WorkerPool> g_runner(&g_pool);

std::string FindMaBlob(const std::string& flag) {
  using sharp::bench::FileExists;
  if (!flag.empty()) return flag;
  if (const char* e = std::getenv("SHARP_BENCH_MA_BLOB")) return e;
  if (const char* d = std::getenv("SHARP_TESTDATA")) {
    const std::string p = std::string(d) + "/rt_ma_seed4.bin";
    if (FileExists(p)) return p;
  }
  const std::string fixture = std::string(SHARP_DEFAULT_TESTDATA) + "/rt_ma_seed4.bin";
  if (FileExists(fixture)) return fixture;
  const char* tmp = std::getenv("TMPDIR");
  const std::string base = std::string(tmp ? tmp : "/tmp") + "/sharp_bench_ma_seed4";
  if (FileExists(base + ".bin")) return base + ".bin";
  const std::string src = SHARP_SOURCE_DIR;
  const std::string cmd = std::string(SHARP_PYTHON) + " " + src + "/codegen/sharp-random-checkpoint --multi-agent --seed 4 " +
                          base + ".ckpt >/dev/null && " + SHARP_PYTHON + " " + src + "/codegen/sharp-convert --quiet " +
                          base + ".ckpt " + base + ".bin";
  std::fprintf(stderr, "sharp_bench_ma_step: building a random MA blob: %s\n", cmd.c_str());
  if (std::system(cmd.c_str()) == 0 && FileExists(base + ".bin")) return base + ".bin";
  return "";
}

bool Setup(const std::string& flag) {
  const std::string path = FindMaBlob(flag);
  if (path.empty() || !sharp::platform::ReadFileAligned(path.c_str(), &g_blob_file)) {
    std::fprintf(stderr, "sharp_bench_ma_step: no MA weight blob (%s)\n", path.c_str());
    return false;
  }
  sharp::Status s = sharp::LoadWeightBlob(g_blob_file.data(), g_blob_file.size(), Cfg::kModel, &g_blob);
  if (s == sharp::Status::kOk) s = g_model.Init(g_blob, g_panels.panels());
  if (s != sharp::Status::kOk) {
    std::fprintf(stderr, "sharp_bench_ma_step: %s: %s\n", path.c_str(), sharp::StatusName(s));
    return false;
  }
  for (int r = 0; r < kRows; ++r) {
    sharp::bench::MakeSceneOf<Cfg>(64, 256, 80.0f, 140.0f, static_cast<uint64_t>(r), &g_rows[r]);
    g_row_ptrs[r] = &g_rows[r];
    g_streams[r] = r;
  }
  std::fprintf(stderr, "sharp_bench_ma_step: weights %s, build %s\n", path.c_str(), sharp::bench::BuildIsa());
  return true;
}

void Reset(float t0) {
  for (int r = 0; r < kRows; ++r) {
    g_model.ResetStream(r);
    g_rows[r].timestamp = t0;
  }
}

void Advance() {
  for (int r = 0; r < kRows; ++r) g_rows[r].timestamp += 1.0f;
}

bool StepOk(benchmark::State& state, sharp::Status s) {
  if (s == sharp::Status::kOk) return true;
  state.SkipWithError(sharp::StatusName(s));
  return false;
}

void Configure(benchmark::State& state) {
  g_model.SetTaskRunner(state.range(0) > 1 ? &g_runner : nullptr);
  state.counters["threads"] = static_cast<double>(state.range(0) > 1 ? g_pool.workers() : 1);
  state.counters["rows"] = kRows;
  state.counters["ms_per_row"] = benchmark::Counter(
      static_cast<double>(kRows) * 1e-3, benchmark::Counter::kIsIterationInvariantRate | benchmark::Counter::kInvert);
}

void BM_MaFirstStep(benchmark::State& state) {
  Configure(state);
  for (auto _ : state) {
    state.PauseTiming();
    Reset(5.0f);
    state.ResumeTiming();
    if (!StepOk(state, g_model.Step(g_streams, g_row_ptrs, kRows, &g_output))) break;
    benchmark::DoNotOptimize(g_output.world_pi[0]);
  }
}

void BM_MaStreamingStep(benchmark::State& state) {
  Configure(state);
  Reset(5.0f);
  if (!StepOk(state, g_model.Step(g_streams, g_row_ptrs, kRows, &g_output))) return;
  int since_reset = 0;
  for (auto _ : state) {
    if (++since_reset > 50) {  // keep timestamps small
      state.PauseTiming();
      Reset(5.0f);
      g_model.Step(g_streams, g_row_ptrs, kRows, &g_output);
      since_reset = 1;
      state.ResumeTiming();
    }
    Advance();
    if (!StepOk(state, g_model.Step(g_streams, g_row_ptrs, kRows, &g_output))) break;
    benchmark::DoNotOptimize(g_output.world_pi[0]);
  }
}

// The consistency module alone over 8 rows (inputs: the rows' modes and
// outputs of one real step), on 1 thread: the MA step's cost beyond 8 SA rows.
sharp::model::MultiAgentWeights g_ma_weights;
alignas(64) float g_packed[Model::kPackedConsistencyFloats];
alignas(64) float g_arena[Model::kConsistencyArenaFloats];
float g_x_modes[kRows][Cfg::kNumModes][Cfg::kEmbedDim];
float g_origin[kRows][2], g_theta[kRows];
float g_world_y[Cfg::kNumModes][kRows][Cfg::kFutureSteps][2];
float g_world_x[Cfg::kNumModes][kRows][Cfg::kEmbedDim];
float g_world_pi[Cfg::kNumModes];
sharp::ops::GemmScratch g_gemm;

void BM_ConsistencyModule(benchmark::State& state) {
  if (sharp::model::ResolveMultiAgentWeights(g_blob, sharp::SharpModel<Cfg>::kDims, &g_ma_weights) !=
      sharp::Status::kOk) {
    state.SkipWithError("MA weights");
    return;
  }
  sharp::model::PackConsistencyWeights(&g_ma_weights.consistency, g_packed, Model::kPackedConsistencyFloats);
  g_model.SetTaskRunner(nullptr);
  Reset(5.0f);
  if (!StepOk(state, g_model.Step(g_streams, g_row_ptrs, kRows, &g_output))) return;
  for (int r = 0; r < kRows; ++r) {
    std::memcpy(g_x_modes[r], g_model.stream_state(r)->x_mode, sizeof g_x_modes[r]);
    g_origin[r][0] = g_rows[r].origin[0];
    g_origin[r][1] = g_rows[r].origin[1];
    g_theta[r] = g_rows[r].theta;
  }
  sharp::model::Exec ex;
  ex.gemm = &g_gemm;
  for (auto _ : state) {
    sharp::model::ConsistencyModule<Cfg>::Forward(g_ma_weights.consistency, kRows, &g_x_modes[0][0][0], g_origin,
                                                  g_theta, &g_output.y_hat[0][0][0][0], &g_world_y[0][0][0][0],
                                                  &g_world_x[0][0][0], g_world_pi,
                                                  sharp::model::Scratch(g_arena, Model::kConsistencyArenaFloats), ex,
                                                  nullptr);
    benchmark::DoNotOptimize(g_world_pi[0]);
  }
}

BENCHMARK(BM_ConsistencyModule)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_MaFirstStep)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_MaStreamingStep)->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  std::string blob_flag;
  int out = 1;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    if (std::strncmp(a, "--sharp_blob=", 13) == 0) {
      blob_flag = a + 13;
    } else {
      argv[out++] = argv[i];
    }
  }
  argc = out;
  if (!Setup(blob_flag)) return 1;
  if (!g_pool.Init(2)) {
    std::fprintf(stderr, "sharp_bench_ma_step: cannot start 2 worker threads\n");
    return 1;
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
