// Shared pieces of the measurement tools in tests/bench: the engine
// configuration they time, deterministic synthetic scenes, the
// weight-blob search, clocks, token counts of a step and the worst-case
// target-set forcing.
//
// Tool code: may allocate and use the C library; the engine objects it
// creates are still placed in static storage by the callers.
#pragma once

#include <time.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "flop_model.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/engine_config.h"
#include "sharp/model/model_io.h"
#include "sharp/model/sharp_model.h"
#include "sharp/model/step_trace.h"
#include "sharp/ops/kernel_set.h"
#include "sharp/status.h"
#include "sharp_platform/file.h"

namespace sharp::bench {

// The timed configuration: the AV2 default capacities (64 agents, 256 lanes,
// biased interaction) with 64 streams, so that B = 1..64 targets can each
// keep a stream. Per-stream work is that of sharp::Av2Default.
inline constexpr int kMaxTargets = 64;
using Cfg = Av2EngineConfig<64, 256, true, kMaxTargets>;
using Model = SharpModel<Cfg>;
using Input = ModelInput<Cfg>;
using Output = ModelOutput<Cfg>;
using Trace = StepTrace<Cfg>;

// Deterministic pseudo-random numbers (no <random>: identical on every libstdc++).
struct Lcg {
  uint64_t s;
  float Uniform(float lo, float hi) {
    s = s * 6364136223846793005ull + 1442695040888963407ull;
    return lo + (hi - lo) * static_cast<float>((s >> 40) & 0xFFFFFF) / 16777216.0f;
  }
};

// Scene kinds of the measurements (all tokens key-valid).
//   kFull:    64 agents / 256 lanes (the capacity), agents within +-80 m,
//             lane centres within +-140 m (as bench_step.cpp's "full").
//   kTypical: 40 agents / 180 lanes, same spread (the customer's typical scene).
//   kWorst:   64 / 256 packed into +-20 m (every token within 28.3 m of the
//             focal agent); with ForceEndpointsAtFocal before a streaming step
//             every target set holds every token: the step's upper bound.
enum class SceneKind { kFull, kTypical, kWorst };

inline const char* SceneName(SceneKind k) {
  return k == SceneKind::kFull ? "full" : k == SceneKind::kTypical ? "typical" : "worst";
}
inline int SceneAgents(SceneKind k) { return k == SceneKind::kTypical ? 40 : 64; }
inline int SceneLanes(SceneKind k) { return k == SceneKind::kTypical ? 180 : 256; }

// A plausible scene in the focal frame: agents moving along random headings
// within +-spread, full 1 s histories (every 7th agent observed for the last 6
// steps only), 20-point straight lanes with centres within +-lane_spread.
// `seed` changes every value, never a count or a mask. Any engine
// configuration C (bench_step.cpp times sharp::Av2Default).
template <class C>
void MakeSceneOf(int num_agents, int num_lanes, float spread, float lane_spread, uint64_t seed, ModelInput<C>* in) {
  std::memset(static_cast<void*>(in), 0, sizeof(*in));
  Lcg rng{12345 + 7919 * seed};
  constexpr int T = C::kHistorySteps, P = C::kLanePoints;
  in->num_agents = num_agents;
  in->num_lanes = num_lanes;
  for (int n = 0; n < num_agents; ++n) {
    const float heading = n == 0 ? rng.Uniform(-0.2f, 0.2f) : rng.Uniform(-3.1f, 3.1f);
    const float speed = rng.Uniform(0.5f, 12.0f);
    const int first_valid = (n % 7 == 3) ? 4 : 0;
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
    in->agent_ids[n] = 1000 + 17 * n + 100000 * static_cast<int64_t>(seed % 1000);
  }
  for (int m = 0; m < num_lanes; ++m) {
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
    in->lane_ids[m] = 3000.0f + 0.37f * static_cast<float>(m) + static_cast<float>(seed % 1000);
  }
  in->origin[0] = 4821.4f + rng.Uniform(-500.0f, 500.0f);
  in->origin[1] = -1936.5f + rng.Uniform(-500.0f, 500.0f);
  in->theta = rng.Uniform(-3.0f, 3.0f);
  in->timestamp = 5.0f;
}

// The scene of one kind (sizes and spreads above).
inline void MakeScene(SceneKind kind, uint64_t seed, Input* in) {
  const float spread = kind == SceneKind::kWorst ? 20.0f : 80.0f;
  const float lane_spread = kind == SceneKind::kWorst ? 20.0f : 140.0f;
  MakeSceneOf<Cfg>(SceneAgents(kind), SceneLanes(kind), spread, lane_spread, seed, in);
}

// Makes the stream's previous predictions all zero, so that at its next step
// every mode's endpoint is the focal agent (0, 0) of the new frame (the
// re-projection of a zero trajectory is zero). With a kWorst scene every token
// is then within the 30 m target radius: all target sets are full.
// Bench-only: it writes the engine's stream state through const_cast (the
// model object itself is not const, so this is defined); the state stays a
// valid one (finite predictions).
inline void ForceEndpointsAtFocal(Model* model, int stream) {
  auto* st = const_cast<StreamState<Cfg>*>(model->stream_state(stream));
  if (st != nullptr) std::memset(st->glo_y_hat, 0, sizeof st->glo_y_hat);
}

// Token counts of the step that `trace` recorded, with the memory counts of
// the stream state BEFORE that step (pass the counts of the previous step).
inline StepCounts CountsFromTrace(const Trace& t, int memory_agents, int memory_lanes) {
  StepCounts c;
  for (int r = 0; r < t.num_agents; ++r) c.agents += t.token_valid[r] ? 1 : 0;
  for (int r = 0; r < t.num_lanes; ++r) c.lanes += t.token_valid[t.num_agents + r] ? 1 : 0;
  c.has_previous = t.has_previous;
  if (c.has_previous) {
    c.memory_agents = memory_agents;
    c.memory_lanes = memory_lanes;
    for (int k = 0; k < Cfg::kNumModes && k < 6; ++k) c.target_count[k] = t.target_count[k];
  }
  return c;
}

// Wall and calling-thread CPU clocks, in nanoseconds.
inline uint64_t WallNanos() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<uint64_t>(ts.tv_nsec);
}
inline uint64_t ThreadCpuNanos() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<uint64_t>(ts.tv_nsec);
}
inline uint64_t ProcessCpuNanos() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<uint64_t>(ts.tv_sec) * 1000000000ull + static_cast<uint64_t>(ts.tv_nsec);
}

inline bool FileExists(const std::string& p) {
  std::FILE* f = std::fopen(p.c_str(), "rb");
  if (f) std::fclose(f);
  return f != nullptr;
}

// Weights (random, seed 1, biased; timing does not depend on their values):
// `flag`, else $SHARP_BENCH_BLOB, else $SHARP_TESTDATA/rt_seed1.bin, else
// the build tree's fixture, else one made now with codegen/ into $TMPDIR.
inline std::string FindOrBuildBlob(const std::string& flag, const char* tool) {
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
  std::fprintf(stderr, "%s: building a random-weight blob: %s\n", tool, cmd.c_str());
  if (std::system(cmd.c_str()) == 0 && FileExists(base + ".bin")) return base + ".bin";
#endif
  (void)tool;
  return "";
}

// The blob FindOrBuildBlob finds, read into `file` and loaded into `blob`
// for the AV2 model (biased interaction). Returns its path, or "" after
// printing why to stderr.
inline std::string LoadBenchBlob(const std::string& flag, const char* tool, platform::AlignedFile* file,
                                 WeightBlob* blob) {
  const std::string path = FindOrBuildBlob(flag, tool);
  if (path.empty()) {
    std::fprintf(stderr, "%s: no weight blob (give one, or set SHARP_BENCH_BLOB or SHARP_TESTDATA)\n", tool);
    return "";
  }
  if (!platform::ReadFileAligned(path.c_str(), file)) {
    std::fprintf(stderr, "%s: cannot read %s\n", tool, path.c_str());
    return "";
  }
  const Status s = LoadWeightBlob(file->data(), file->size(), Cfg::kModel, blob);
  if (s != Status::kOk) {
    std::fprintf(stderr, "%s: %s: %s (a biased AV2 blob is needed)\n", tool, path.c_str(), StatusName(s));
    return "";
  }
  return path;
}

// Kernel set the library runs (sharp/ops/kernel_set.h), and whether the whole
// build is -march=native, for reports.
inline const char* BuildIsa() {
  static char text[64];
  std::snprintf(text, sizeof text, "%s kernels%s", sharp::ops::KernelSetName(sharp::ops::ActiveKernelSet()),
#if defined(__AVX512F__) || defined(__AVX2__)
                " (-march=native build)"
#else
                ""
#endif
  );
  return text;
}

}  // namespace sharp::bench
