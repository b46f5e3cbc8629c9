// Google Benchmark: the B = 1 streaming step of each non-AV2 preset at its
// default capacity, on 1 and 2 threads (AV2: sharp_bench_step).
//
//   sharp_bench_presets [--sharp_av1_blob=PATH] [--sharp_nus_blob=PATH] [--sharp_custom_blob=PATH]
//                       [Google Benchmark flags]
//
// Presets: Av1Default (64 agents, 256 lanes), NuscenesDefault (64, 128) and
// the custom D = 64 / 4 heads / K = 4 / depths 2-2-1-1 set over AV2 data at
// 64 / 256 (docs/presets.md). The scene is the full one of
// bench_common.h (every token valid, agents within +-80 m, lane centres within
// +-140 m) at the capacity; streaming steps are the presets' official step
// spacing apart (AV1 0.5 s = 5 frames, nuScenes 0.5 s = 1 frame, custom over
// AV2 1 s), so the relay and the target-centric encoder run every step.
// Weights (random; timing does not depend on their values): the flag, else
// $SHARP_TESTDATA/rt_{av1_seed21,nus_seed22,custom_seed23}.bin, else the build
// tree's fixture, else one built now with sharp-random-checkpoint --preset.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "bench_common.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/engine_config.h"
#include "sharp/model/model_io.h"
#include "sharp/model/sharp_model.h"
#include "sharp/parallel.h"
#include "sharp/status.h"
#include "sharp_platform/file.h"
#include "sharp_platform/worker_pool.h"

namespace {

using CustomSmall = sharp::EngineConfig<sharp::CustomModel<sharp::Av2Model, 64, 4, 4, 2, 2, 1, 1>,
                                        sharp::Capacity<64, 256>>;

sharp::platform::WorkerPool g_pool;
sharp::TaskRunnerFor<sharp::platform::WorkerPool> g_runner(&g_pool);

bool Exists(const std::string& p) {
  std::FILE* f = std::fopen(p.c_str(), "rb");
  if (f == nullptr) return false;
  std::fclose(f);
  return true;
}

// The blob of one preset: flag, $SHARP_TESTDATA, the build tree's fixture, or built now.
std::string FindPresetBlob(const std::string& flag, const char* fixture, const char* make_args) {
  if (!flag.empty()) return flag;
  if (const char* d = std::getenv("SHARP_TESTDATA")) {
    const std::string p = std::string(d) + "/" + fixture;
    if (Exists(p)) return p;
  }
#ifdef SHARP_DEFAULT_TESTDATA
  {
    const std::string p = std::string(SHARP_DEFAULT_TESTDATA) + "/" + fixture;
    if (Exists(p)) return p;
  }
#endif
#if defined(SHARP_SOURCE_DIR) && defined(SHARP_PYTHON)
  const char* tmp = std::getenv("TMPDIR");
  const std::string base = std::string(tmp ? tmp : "/tmp") + "/sharp_bench_" + fixture;
  if (Exists(base)) return base;
  const std::string src = SHARP_SOURCE_DIR;
  const std::string cmd = std::string(SHARP_PYTHON) + " " + src + "/codegen/sharp-random-checkpoint " + make_args +
                          " " + base + ".ckpt >/dev/null && " + SHARP_PYTHON + " " + src +
                          "/codegen/sharp-convert --quiet " + base + ".ckpt " + base;
  std::fprintf(stderr, "sharp_bench_presets: building a random-weight blob: %s\n", cmd.c_str());
  if (std::system(cmd.c_str()) == 0 && Exists(base)) return base;
#endif
  (void)make_args;
  return "";
}

// One preset's engine in static storage (megabytes), loaded once.
template <class Cfg>
struct PresetEngine {
  static sharp::SharpModel<Cfg> model;
  static sharp::ModelInput<Cfg> input;
  static sharp::ModelOutput<Cfg> output;
  static sharp::WeightBlob blob;
  static sharp::platform::AlignedFile file;
  static bool ready;
  static std::string path;

  static bool Load() {
    if (path.empty()) return false;
    sharp::Status s = sharp::Status::kInvalidArgument;
    if (sharp::platform::ReadFileAligned(path.c_str(), &file)) {
      s = sharp::LoadWeightBlob(file.data(), file.size(), Cfg::kModel, &blob);
      if (s == sharp::Status::kOk) s = model.Init(blob);
    }
    ready = s == sharp::Status::kOk;
    std::fprintf(stderr, "sharp_bench_presets: %s blob %s: %s\n", Cfg::kModel.preset, path.c_str(),
                 sharp::StatusName(s));
    return ready;
  }
};
template <class Cfg> sharp::SharpModel<Cfg> PresetEngine<Cfg>::model;
template <class Cfg> sharp::ModelInput<Cfg> PresetEngine<Cfg>::input;
template <class Cfg> sharp::ModelOutput<Cfg> PresetEngine<Cfg>::output;
template <class Cfg> sharp::WeightBlob PresetEngine<Cfg>::blob;
template <class Cfg> sharp::platform::AlignedFile PresetEngine<Cfg>::file;
template <class Cfg> bool PresetEngine<Cfg>::ready = false;
template <class Cfg> std::string PresetEngine<Cfg>::path;

// Seconds between streaming steps: the preset's official step spacing.
template <class Cfg>
constexpr float StepSeconds() {
  return Cfg::kPreset == sharp::Preset::kAv1 ? 0.5f : Cfg::kPreset == sharp::Preset::kNuscenes ? 0.5f : 1.0f;
}

template <class Cfg>
void BM_PresetStreamingStep(benchmark::State& state) {
  using E = PresetEngine<Cfg>;
  if (!E::ready) {
    state.SkipWithError("no blob for this preset");
    return;
  }
  sharp::bench::MakeSceneOf<Cfg>(Cfg::kMaxAgents, Cfg::kMaxLanes, 80.0f, 140.0f, 0, &E::input);
  // MakeSceneOf observes some agents from step 4 on: with T_h = 2 (nuScenes)
  // they would have no valid step; those are observed at the last step.
  for (int n = 0; n < Cfg::kMaxAgents; ++n) E::input.x_valid_mask[n][Cfg::kHistorySteps - 1] = true;
  E::model.SetTaskRunner(state.range(0) > 1 ? &g_runner : nullptr);
  const float t0 = E::input.timestamp;
  E::model.ResetStream(0);
  const sharp::Status first = E::model.Step(0, E::input, &E::output);
  if (first != sharp::Status::kOk) {
    state.SkipWithError(sharp::StatusName(first));
    return;
  }
  int since_reset = 0;
  for (auto _ : state) {
    if (++since_reset > 50) {  // keep timestamps small: restart the stream now and then
      state.PauseTiming();
      E::model.ResetStream(0);
      E::input.timestamp = t0;
      E::model.Step(0, E::input, &E::output);
      since_reset = 1;
      state.ResumeTiming();
    }
    E::input.timestamp += StepSeconds<Cfg>();
    const sharp::Status s = E::model.Step(0, E::input, &E::output);
    if (s != sharp::Status::kOk) {
      state.SkipWithError(sharp::StatusName(s));
      break;
    }
    benchmark::DoNotOptimize(E::output.y_hat[0][0][0]);
  }
  state.counters["agents"] = Cfg::kMaxAgents;
  state.counters["lanes"] = Cfg::kMaxLanes;
  state.counters["threads"] = static_cast<double>(state.range(0) > 1 ? g_pool.workers() : 1);
  E::model.SetTaskRunner(nullptr);
}

BENCHMARK_TEMPLATE(BM_PresetStreamingStep, sharp::Av1Default)->Name("Av1/StreamingStep")->ArgName("threads")
    ->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_TEMPLATE(BM_PresetStreamingStep, sharp::NuscenesDefault)->Name("Nuscenes/StreamingStep")
    ->ArgName("threads")->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK_TEMPLATE(BM_PresetStreamingStep, CustomSmall)->Name("CustomD64K4/StreamingStep")->ArgName("threads")
    ->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

// --name=VALUE flags of this tool (removed from argv before Google Benchmark's parsing).
std::string TakeFlag(int* argc, char** argv, const char* name) {
  const std::string prefix = std::string("--") + name + "=";
  std::string value;
  int w = 1;
  for (int r = 1; r < *argc; ++r) {
    if (std::strncmp(argv[r], prefix.c_str(), prefix.size()) == 0) {
      value = argv[r] + prefix.size();
    } else {
      argv[w++] = argv[r];
    }
  }
  *argc = w;
  return value;
}

}  // namespace

int main(int argc, char** argv) {
  const std::string av1 = TakeFlag(&argc, argv, "sharp_av1_blob");
  const std::string nus = TakeFlag(&argc, argv, "sharp_nus_blob");
  const std::string custom = TakeFlag(&argc, argv, "sharp_custom_blob");
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 2;
  if (!g_pool.Init(2)) {
    std::fprintf(stderr, "sharp_bench_presets: cannot start 2 worker threads\n");
    return 1;
  }
  PresetEngine<sharp::Av1Default>::path = FindPresetBlob(av1, "rt_av1_seed21.bin", "--seed 21 --preset av1");
  PresetEngine<sharp::NuscenesDefault>::path = FindPresetBlob(nus, "rt_nus_seed22.bin", "--seed 22 --preset nus");
  PresetEngine<CustomSmall>::path = FindPresetBlob(
      custom, "rt_custom_seed23.bin",
      "--seed 23 --preset av2 --embed-dim 64 --num-heads 4 --num-modes 4 --encoder-depth 2 --decoder-depth 2 "
      "--target-blocks 1 --interaction-blocks 1");
  const bool ok = PresetEngine<sharp::Av1Default>::Load() & PresetEngine<sharp::NuscenesDefault>::Load() &
                  PresetEngine<CustomSmall>::Load();
  benchmark::AddCustomContext("kernels", sharp::bench::BuildIsa());
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return ok ? 0 : 1;
}
