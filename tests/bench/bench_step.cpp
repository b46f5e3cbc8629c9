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
// as the model's TaskRunner); StreamingBatch: B streams of the full scene
// stepped by one StepMany call (time per batch), with `threads` as above.
// Threads are not pinned (the machine may be shared); --sharp_pin=1 pins them.
// The model, its input and output live in static storage.
//
// Weights (random, not trained; timing does not depend on their values): the
// blob given by --sharp_blob, else $SHARP_BENCH_BLOB, else
// $SHARP_TESTDATA/rt_seed1.bin, else the build tree's fixture
// (<build>/testdata/rt_seed1.bin, made by ctest's make_test_blobs), else one
// built now with codegen/sharp-random-checkpoint and sharp-convert.
#include <benchmark/benchmark.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "sharp/blob/blob_loader.h"
#include "sharp/engine_config.h"
#include "sharp/model/model_io.h"
#include "sharp/model/sharp_model.h"
#include "sharp/model/step_trace.h"
#include "sharp/ops/gemm.h"
#include "sharp/parallel.h"
#include "sharp/status.h"
#include "sharp_platform/file.h"
#include "sharp_platform/worker_pool.h"

namespace {

using Cfg = sharp::Av2Default;
using Model = sharp::SharpModel<Cfg>;

// Static storage: the model is megabytes.
Model g_model;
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
sharp::ModelInput<BatchCfg> g_batch_input;
sharp::ModelOutput<BatchCfg> g_batch_output[kMaxBatch];

// Deterministic pseudo-random numbers (no <random>: identical on every libstdc++).
struct Lcg {
  uint64_t s;
  float Uniform(float lo, float hi) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return lo + (hi - lo) * static_cast<float>((s >> 40) & 0xFFFFFF) / 16777216.0f;
  }
};

// A plausible scene in the focal frame: agents moving along lanes within
// +-80 m, full 1 s histories (a few agents partially observed), 20-point lanes.
template <class C>
void MakeScene(int num_agents, int num_lanes, float spread, sharp::ModelInput<C>* in) {
  std::memset(static_cast<void*>(in), 0, sizeof(*in));
  Lcg rng{12345};
  constexpr int T = C::kHistorySteps, P = C::kLanePoints;
  in->num_agents = num_agents;
  in->num_lanes = num_lanes;
  for (int n = 0; n < num_agents; ++n) {
    const float heading = n == 0 ? 0.0f : rng.Uniform(-3.1f, 3.1f);
    const float speed = rng.Uniform(0.0f, 12.0f);
    const int first_valid = (n % 7 == 3) ? 4 : 0;  // some agents observed for part of the window
    for (int t = 0; t < T; ++t) {
      const bool valid = t >= first_valid;
      in->x_valid_mask[n][t] = valid;
      const bool diff = valid && t > first_valid;
      in->x_positions_diff[n][t][0] = diff ? speed * 0.1f * std::cos(heading) : 0.0f;
      in->x_positions_diff[n][t][1] = diff ? speed * 0.1f * std::sin(heading) : 0.0f;
      in->x_velocity_diff[n][t] = diff ? rng.Uniform(-0.2f, 0.2f) : 0.0f;
      in->x_angles[n][t] = valid ? heading : 0.0f;
    }
    in->x_key_valid_mask[n] = true;
    in->x_type[n] = n == 0 ? 0 : n % C::kActorTypes;
    in->x_centers[n][0] = n == 0 ? 0.0f : rng.Uniform(-spread, spread);
    in->x_centers[n][1] = n == 0 ? 0.0f : rng.Uniform(-spread, spread);
    in->agent_ids[n] = 1000 + 17 * n;
  }
  for (int m = 0; m < num_lanes; ++m) {
    const float lane_spread = 1.75f * spread;
    const float cx = rng.Uniform(-lane_spread, lane_spread), cy = rng.Uniform(-lane_spread, lane_spread);
    const float a = rng.Uniform(-3.1f, 3.1f);
    for (int p = 0; p < P; ++p) {
      const float s = (static_cast<float>(p) - 9.5f) * 1.2f;
      in->lane_positions[m][p][0] = cx + s * std::cos(a);
      in->lane_positions[m][p][1] = cy + s * std::sin(a);
      in->lane_valid_mask[m][p] = true;
    }
    in->lane_centers[m][0] = cx;
    in->lane_centers[m][1] = cy;
    in->lane_angles[m] = a;
    in->lane_key_valid_mask[m] = true;
    in->lane_ids[m] = 3000.0f + 0.37f * static_cast<float>(m);
  }
  in->origin[0] = 4821.4f;
  in->origin[1] = -1936.5f;
  in->theta = 0.6f;
  in->timestamp = 5.0f;
}

bool FileExists(const std::string& p) {
  std::FILE* f = std::fopen(p.c_str(), "rb");
  if (f) std::fclose(f);
  return f != nullptr;
}

std::string FindOrBuildBlob(const std::string& flag) {
  if (!flag.empty()) return flag;
  if (const char* e = std::getenv("SHARP_BENCH_BLOB")) return e;
  if (const char* d = std::getenv("SHARP_TESTDATA")) {
    const std::string p = std::string(d) + "/rt_seed1.bin";
    if (FileExists(p)) return p;
  }
#ifdef SHARP_DEFAULT_TESTDATA
  {
    const std::string p = std::string(SHARP_DEFAULT_TESTDATA) + "/rt_seed1.bin";
    if (FileExists(p)) return p;
  }
#endif
#if defined(SHARP_SOURCE_DIR) && defined(SHARP_PYTHON)
  const char* tmp = std::getenv("TMPDIR");
  const std::string base = std::string(tmp ? tmp : "/tmp") + "/sharp_bench_seed1";
  if (FileExists(base + ".bin")) return base + ".bin";
  const std::string src = SHARP_SOURCE_DIR;
  const std::string cmd = std::string(SHARP_PYTHON) + " " + src + "/codegen/sharp-random-checkpoint --seed 1 " + base +
                          ".ckpt >/dev/null && " + SHARP_PYTHON + " " + src + "/codegen/sharp-convert --quiet " +
                          base + ".ckpt " + base + ".bin";
  std::fprintf(stderr, "sharp_bench_step: building a random-weight blob: %s\n", cmd.c_str());
  if (std::system(cmd.c_str()) == 0 && FileExists(base + ".bin")) return base + ".bin";
#endif
  return "";
}

bool Setup(const std::string& flag) {
  const std::string path = FindOrBuildBlob(flag);
  if (path.empty()) {
    std::fprintf(stderr, "sharp_bench_step: no weight blob (give --sharp_blob=PATH or SHARP_BENCH_BLOB)\n");
    return false;
  }
  if (!sharp::platform::ReadFileAligned(path.c_str(), &g_blob_file)) {
    std::fprintf(stderr, "sharp_bench_step: cannot read %s\n", path.c_str());
    return false;
  }
  sharp::Status s = sharp::LoadWeightBlob(g_blob_file.data(), g_blob_file.size(), Cfg::kModel, &g_blob);
  if (s == sharp::Status::kOk) s = g_model.Init(g_blob);
  if (s == sharp::Status::kOk) s = g_batch_model.Init(g_blob);
  if (s != sharp::Status::kOk) {
    std::fprintf(stderr, "sharp_bench_step: %s: %s (a biased AV2 blob is needed)\n", path.c_str(),
                 sharp::StatusName(s));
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
  MakeScene(static_cast<int>(state.range(0)), static_cast<int>(state.range(1)), static_cast<float>(state.range(2)),
            &g_input);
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

// A later step: the stream has memory of the previous step (1 s earlier).
void BM_StreamingStep(benchmark::State& state) {
  Scene(state);
  const float t0 = g_input.timestamp;
  g_model.ResetStream(0);
  if (!StepOk(state, g_model.Step(0, g_input, &g_output))) return;
  int since_reset = 0;
  for (auto _ : state) {
    if (++since_reset > 50) {  // keep timestamps small: restart the stream now and then
      state.PauseTiming();
      g_model.ResetStream(0);
      g_input.timestamp = t0;
      g_model.Step(0, g_input, &g_output);
      since_reset = 1;
      state.ResumeTiming();
    }
    g_input.timestamp += 1.0f;
    if (!StepOk(state, g_model.Step(0, g_input, &g_output))) break;
    benchmark::DoNotOptimize(g_output.y_hat[0][0][0]);
  }
  SetCounters(state, true);
}

// B streams of the full scene stepped together (StepMany), 1 s apart.
void BM_StreamingBatch(benchmark::State& state) {
  const int batch = static_cast<int>(state.range(0));
  MakeScene(64, 256, 80.0f, &g_batch_input);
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
