// Google Benchmark: what subnormal operands cost. The worst model step
// (bench_common.h's worst scene, 64 agents / 256 lanes, every target set of
// 320 tokens, one thread) on three kinds of values, in one run:
//
//   normal            the scene and weights as they are
//   subnormal_inputs  every continuous input (positions, diffs, speeds,
//                     centres, angles, lane points) scaled by 2^-130: the
//                     first layers of the encoders, the NeRF pose features
//                     and the target-centric geometry get subnormal operands
//   subnormal_norms   every LayerNorm gain and bias of the blob scaled by
//                     2^-130: every LayerNorm output is subnormal, so the
//                     GEMM after each of them (QKV, MLP in, heads) multiplies
//                     subnormal activations, and what follows (bias-driven
//                     values, softmax over equal logits) is normal again
//
// each with the MXCSR as the library runs (ftz:0, IEEE subnormals) and with
// FTZ and DAZ set (ftz:1: subnormals flushed to zero, which changes the bits;
// the library never sets them). SHARP_KERNELS picks the kernel set.
//
//   sharp_bench_subnormal [--sharp_blob=PATH] [Google Benchmark flags]
#include <benchmark/benchmark.h>
#include <xmmintrin.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <string>

#include "bench_common.h"
#include "sharp_platform/kernel_env.h"

namespace {

using namespace sharp::bench;

constexpr float kTiny = 7.346839692639297e-40f;  // 2^-130: subnormal, and so is |x| * 2^-130 for |x| < 2^4

Model g_model[2];  // 0: the blob as it is, 1: LayerNorm parameters scaled
sharp::model::PanelBuffer<Model> g_panels[2];
sharp::WeightBlob g_blob[2];
sharp::platform::AlignedFile g_file[2];
Input g_prev, g_in;
Output g_out;
std::string g_blob_flag;

enum Kind { kNormal, kSubnormalInputs, kSubnormalNorms };

void Scale(float* x, size_t n) {
  for (size_t i = 0; i < n; ++i) x[i] *= kTiny;
}

// Every continuous value of a model input times 2^-130 (counts, masks, ids kept).
void ScaleInput(Input* in) {
  Scale(&in->x_positions_diff[0][0][0], sizeof in->x_positions_diff / sizeof(float));
  Scale(&in->x_velocity_diff[0][0], sizeof in->x_velocity_diff / sizeof(float));
  Scale(&in->x_angles[0][0], sizeof in->x_angles / sizeof(float));
  Scale(&in->x_centers[0][0], sizeof in->x_centers / sizeof(float));
  Scale(&in->lane_positions[0][0][0], sizeof in->lane_positions / sizeof(float));
  Scale(&in->lane_centers[0][0], sizeof in->lane_centers / sizeof(float));
  Scale(in->lane_angles, sizeof in->lane_angles / sizeof(float));
}

// Every LayerNorm weight and bias of a loaded blob times 2^-130, in place
// (the file buffer is ours; the loader checked the CRC before).
int ScaleNorms(const sharp::WeightBlob& blob) {
  int tensors = 0;
  for (size_t i = 0; i < sharp::blob::kTensorCount; ++i) {
    const auto id = static_cast<sharp::blob::TensorId>(i);
    const std::string name = sharp::blob::kTensorTable[i].name;
    if (name.find("norm") == std::string::npos || blob.tensor(id) == nullptr) continue;
    Scale(const_cast<float*>(blob.tensor(id)), static_cast<size_t>(blob.numel(id)));
    ++tensors;
  }
  return tensors;
}

// The worst step of `kind` (a first step, the endpoints onto the focal agent,
// the measured step), into g_out; false if refused.
bool WorstStep(Kind kind, float t) {
  Model& m = g_model[kind == kSubnormalNorms ? 1 : 0];
  MakeScene(SceneKind::kWorst, 2, &g_prev);
  MakeScene(SceneKind::kWorst, 1, &g_in);
  if (kind == kSubnormalInputs) {
    ScaleInput(&g_prev);
    ScaleInput(&g_in);
  }
  m.ResetStream(0);
  g_prev.timestamp = t;
  g_in.timestamp = t + 1.0f;
  const bool ok = m.Step(0, g_prev, &g_out) == sharp::Status::kOk;
  ForceEndpointsAtFocal(&m, 0);
  return ok && m.Step(0, g_in, &g_out) == sharp::Status::kOk;
}

// Whether a kind's outputs change under FTZ/DAZ (they do not when every
// subnormal term is absorbed by a bias: below half an ulp of it).
bool ChangesUnderFtz(Kind kind) {
  static float ieee[sizeof g_out.y_hat / sizeof(float)];
  WorstStep(kind, 5.0f);
  std::memcpy(ieee, g_out.y_hat, sizeof ieee);
  const unsigned mxcsr = _mm_getcsr();
  _mm_setcsr(mxcsr | 0x8040u);
  WorstStep(kind, 5.0f);
  _mm_setcsr(mxcsr);
  return std::memcmp(ieee, g_out.y_hat, sizeof ieee) != 0;
}

// args {kind, ftz}
void BM_WorstStepValues(benchmark::State& state) {
  const Kind kind = static_cast<Kind>(state.range(0));
  const bool ftz = state.range(1) != 0;
  Model& m = g_model[kind == kSubnormalNorms ? 1 : 0];
  MakeScene(SceneKind::kWorst, 2, &g_prev);
  MakeScene(SceneKind::kWorst, 1, &g_in);
  if (kind == kSubnormalInputs) {
    ScaleInput(&g_prev);
    ScaleInput(&g_in);
  }
  const unsigned mxcsr = _mm_getcsr();
  if (ftz) _mm_setcsr(mxcsr | 0x8040u);  // FTZ (bit 15) and DAZ (bit 6)
  float t = 5.0f;
  bool ok = true;
  for (auto _ : state) {
    state.PauseTiming();  // the memory: a first step, then the endpoints onto the focal agent
    m.ResetStream(0);
    g_prev.timestamp = t;
    g_in.timestamp = t + 1.0f;
    ok = m.Step(0, g_prev, &g_out) == sharp::Status::kOk;
    ForceEndpointsAtFocal(&m, 0);
    state.ResumeTiming();
    ok = ok && m.Step(0, g_in, &g_out) == sharp::Status::kOk;
    if (!ok) break;
  }
  _mm_setcsr(mxcsr);
  if (!ok) state.SkipWithError("step refused");
  static const char* const kNames[] = {"normal", "subnormal_inputs", "subnormal_norms"};
  state.SetLabel(std::string(kNames[kind]) + (ftz ? ", FTZ+DAZ" : ", IEEE") + ", " + BuildIsa());
}

BENCHMARK(BM_WorstStepValues)
    ->ArgNames({"kind", "ftz"})
    ->ArgsProduct({{kNormal, kSubnormalInputs, kSubnormalNorms}, {0, 1}})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime()
    ->MinTime(1.0);

}  // namespace

int main(int argc, char** argv) {
  int out = 1;  // our flag out of argv before Google Benchmark reads it
  for (int i = 1; i < argc; ++i) {
    if (std::strncmp(argv[i], "--sharp_blob=", 13) == 0) g_blob_flag = argv[i] + 13;
    else argv[out++] = argv[i];
  }
  argc = out;
  if (!sharp::platform::UseKernelSetFromEnvironment()) {
    std::fprintf(stderr, "sharp_bench_subnormal: SHARP_KERNELS: not a kernel set this build and CPU run\n");
    return 1;
  }
  for (int b = 0; b < 2; ++b) {
    if (LoadBenchBlob(g_blob_flag, "sharp_bench_subnormal", &g_file[b], &g_blob[b]).empty()) return 1;
  }
  const int scaled = ScaleNorms(g_blob[1]);
  for (int b = 0; b < 2; ++b) {
    if (g_model[b].Init(g_blob[b], g_panels[b].panels()) != sharp::Status::kOk) {
      std::fprintf(stderr, "sharp_bench_subnormal: Init failed\n");
      return 1;
    }
  }
  std::fprintf(stderr, "sharp_bench_subnormal: %d LayerNorm tensors scaled by 2^-130\n", scaled);
  for (Kind k : {kNormal, kSubnormalInputs, kSubnormalNorms}) {
    std::fprintf(stderr, "sharp_bench_subnormal: kind %d: outputs %s under FTZ/DAZ\n", static_cast<int>(k),
                 ChangesUnderFtz(k) ? "differ" : "are bit-identical");
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
