// Google Benchmark: the worst world-level steps, on the worst scene of
// sharp/engine/worst_scene.h with SetProfileFullTargetSets (every target set
// holds every token): WorldEngine<Av2WorldDefault> for 1, 8 and 16 targets,
// MultiAgentWorldEngine<Av2MaDefault> for 8 rows; first and streaming steps;
// 1 and 2 threads (a platform WorkerPool as the engine's TaskRunner).
//
//   sharp_bench_world_step [--sharp_blob=PATH] [--sharp_ma_blob=PATH] [Google Benchmark flags]
//
// A streaming iteration is the next step of the same streams, 1 s later, on
// the scene of the other of two seeds (same ids and capacities, other values);
// a first iteration resets the engine (untimed) before its step. Counter
// ms_per_row: the step time divided by the rows. SHARP_KERNELS picks the
// kernel set. Weights as world_bench_common.h (random; timing does not depend
// on their values).
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <string>

#include "sharp/parallel.h"
#include "sharp_platform/kernel_env.h"
#include "sharp_platform/worker_pool.h"
#include "world_bench_common.h"

namespace {

using namespace sharp::bench;

World g_world;
MaWorld g_ma;
WorldResult g_world_result;
MaResult g_ma_result;
sharp::scene::SceneInput g_scenes[2];
sharp::WeightBlob g_blob, g_ma_blob;
sharp::platform::AlignedFile g_file, g_ma_file;
sharp::platform::WorkerPool g_pool;
sharp::TaskRunnerFor<sharp::platform::WorkerPool> g_runner(&g_pool);
std::string g_blob_flag, g_ma_blob_flag;

// The benchmark of one engine: args {targets, streaming (0/1), threads}.
template <class Engine, class Result>
void RunSteps(benchmark::State& state, Engine* engine, Result* result) {
  const int targets = static_cast<int>(state.range(0));
  const bool streaming = state.range(1) != 0;
  const int threads = static_cast<int>(state.range(2));
  if (engine->SetTaskRunner(threads > 1 ? &g_runner : nullptr) != sharp::Status::kOk) {
    state.SkipWithError("SetTaskRunner refused");
    return;
  }
  for (int i = 0; i < 2; ++i) WorstStepScene(targets, 1 + i, 1, sharp::engine::kWorstSceneRadiusM, &g_scenes[i]);
  engine->Reset();
  double t = 1.0;
  if (streaming) {  // the streams' memory: a first step before the timed ones
    g_scenes[1].time_s = t;
    t += 1.0;
    engine->Step(g_scenes[1], result);
  }
  int i = 0;
  for (auto _ : state) {
    sharp::scene::SceneInput& scene = g_scenes[i++ % 2];
    if (!streaming) {
      state.PauseTiming();
      engine->Reset();
      state.ResumeTiming();
    }
    scene.time_s = t;
    t += 1.0;
    if (engine->Step(scene, result) != sharp::Status::kOk || RowsStatus(*result) != sharp::Status::kOk) {
      state.SkipWithError("step failed");
      break;
    }
  }
  state.counters["ms_per_row"] = benchmark::Counter(targets * 1e-3, benchmark::Counter::kIsIterationInvariantRate |
                                                                       benchmark::Counter::kInvert);
  state.SetLabel(std::string(BuildIsa()) + (streaming ? ", streaming" : ", first"));
  engine->SetTaskRunner(nullptr);
}

void BM_WorldStep(benchmark::State& state) { RunSteps(state, &g_world, &g_world_result); }
void BM_MaStep(benchmark::State& state) { RunSteps(state, &g_ma, &g_ma_result); }

BENCHMARK(BM_WorldStep)
    ->ArgNames({"targets", "streaming", "threads"})
    ->ArgsProduct({{1, 8, 16}, {0, 1}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(0.5);
BENCHMARK(BM_MaStep)
    ->ArgNames({"rows", "streaming", "threads"})
    ->ArgsProduct({{8}, {0, 1}, {1, 2}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(0.5);

}  // namespace

int main(int argc, char** argv) {
  int out = 1;  // our flags out of argv before Google Benchmark reads it
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--sharp_blob=", 0) == 0) g_blob_flag = a.substr(13);
    else if (a.rfind("--sharp_ma_blob=", 0) == 0) g_ma_blob_flag = a.substr(16);
    else argv[out++] = argv[i];
  }
  argc = out;
  if (!sharp::platform::UseKernelSetFromEnvironment()) {
    std::fprintf(stderr, "sharp_bench_world_step: SHARP_KERNELS: not a kernel set this build and CPU run\n");
    return 1;
  }
  const std::string blob = FindOrBuildBlob(g_blob_flag, "sharp_bench_world_step");
  if (!LoadBlobFor<WorldCfg>(blob, "sharp_bench_world_step", &g_file, &g_blob) ||
      !LoadBlobFor<MaCfg>(FindMaBlob(g_ma_blob_flag), "sharp_bench_world_step", &g_ma_file, &g_ma_blob)) {
    return 1;
  }
  g_world.SetProfileFullTargetSets(true);
  g_ma.SetProfileFullTargetSets(true);
  if (g_world.Init(g_blob) != sharp::Status::kOk || g_ma.Init(g_ma_blob) != sharp::Status::kOk || !g_pool.Init(2)) {
    std::fprintf(stderr, "sharp_bench_world_step: Init failed\n");
    return 1;
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
