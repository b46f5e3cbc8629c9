// libFuzzer target: engine::WorldEngine::Step on fuzzed scenes (fuzz_scene.h),
// a stream of 1-4 steps per input from a fresh engine.
//
// Rule ("finite or error"): every step's status equals
// result.status; an accepted step has one row per target and a refused one
// none; every row is either an error status or kOk with finite trajectories,
// probabilities, frame (origin, theta) and others' trajectories. A violation
// aborts (the input is saved by libFuzzer).
//
// Weights: $SHARP_FUZZ_BLOB, a single-agent AV2 blob (e.g. rt_seed1.bin made
// by tests/make_test_blobs.sh). Capacity: 8 agents, 32 lanes per target, 4
// stream slots, 4 result rows: small, so a step takes milliseconds.
#include <cstdint>
#include <cstdio>

#include "fuzz_common.h"
#include "fuzz_scene.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"

namespace {

using Cfg = sharp::Av2EngineConfig<8, 32, true, 4>;
using Engine = sharp::engine::WorldEngine<Cfg>;
using Result = sharp::engine::WorldStepResult<Cfg, 4>;

Engine g_engine;
sharp::scene::SceneInput g_scene;
Result g_result;
const sharp::WeightBlob* g_blob = nullptr;

void CheckRow(const Engine::TargetResult& r, int step, int row) {
  if (r.status != sharp::Status::kOk) return;
  const char* bad = nullptr;
  if (!sharp::fuzz::AllFinite(&r.trajectories[0][0][0], sizeof r.trajectories / sizeof(double))) {
    bad = "trajectories";
  } else if (!sharp::fuzz::AllFinite(r.probabilities, Engine::kK)) {
    bad = "probabilities";
  } else if (!sharp::fuzz::AllFinite(r.origin, 2) || !std::isfinite(r.theta)) {
    bad = "origin/theta";
  } else if (r.num_others < 0 || r.num_others > Cfg::kMaxAgents - 1) {
    bad = "num_others";
  } else if (!sharp::fuzz::AllFinite(&r.others[0][0][0], static_cast<size_t>(r.num_others) * Engine::kTf * 2)) {
    bad = "others";
  }
  if (bad != nullptr) {
    std::fprintf(stderr, "step %d row %d (track %lld): kOk with non-finite %s\n", step, row,
                 static_cast<long long>(r.track_id), bad);
    sharp::fuzz::Violation("WorldEngine: a kOk row holds non-finite output");
  }
}

// What the run exercised, printed at exit (docs/hardening.md records it).
struct Counts {
  uint64_t inputs = 0, steps = 0, accepted = 0, rows_ok = 0, rows_error = 0;
} g_counts;
// $SHARP_FUZZ_TRACE set: every step's status on stderr (to read a saved input).
bool g_trace = false;

void PrintCounts() {
  std::fprintf(stderr, "%s: %llu inputs, %llu steps, %llu accepted, %llu rows kOk, %llu rows refused\n", "fuzz_world_step",
               static_cast<unsigned long long>(g_counts.inputs), static_cast<unsigned long long>(g_counts.steps),
               static_cast<unsigned long long>(g_counts.accepted), static_cast<unsigned long long>(g_counts.rows_ok),
               static_cast<unsigned long long>(g_counts.rows_error));
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::atexit(PrintCounts);
  g_trace = std::getenv("SHARP_FUZZ_TRACE") != nullptr;
  g_blob = &sharp::fuzz::LoadBlobFromEnv("SHARP_FUZZ_BLOB", Cfg::kModel);
  if (g_engine.Init(*g_blob) != sharp::Status::kOk) {
    std::fprintf(stderr, "fuzz setup: WorldEngine::Init failed\n");
    std::exit(2);
  }
  return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  sharp::fuzz::ByteReader in(data, size);
  g_engine.Reset();
  ++g_counts.inputs;
  const int steps = 1 + in.U8() % 4;
  for (int step = 0; step < steps; ++step) {
    sharp::fuzz::DecodeScene(in, step, sharp::fuzz::FuzzSceneLimits{}, &g_scene);
    g_result.num_targets = -7;
    const sharp::Status s = g_engine.Step(g_scene, &g_result);
    ++g_counts.steps;
    if (g_trace) {
      std::fprintf(stderr, "step %d: time %.17g, %d tracks, %d lanes, %d targets -> %s\n", step, g_scene.time_s,
                   g_scene.num_tracks, g_scene.num_lanes, g_scene.num_targets, sharp::StatusName(s));
    }
    sharp::fuzz::Feature(step * 2 + (s == sharp::Status::kOk ? 1 : 0));
    if (s == sharp::Status::kOk) {
      ++g_counts.accepted;
      const int mag = sharp::fuzz::MagnitudeBucket(g_scene);
      for (int t = 0; t < g_result.num_targets; ++t) {
        const Engine::TargetResult& r = g_result.targets[t];
        ++(r.status == sharp::Status::kOk ? g_counts.rows_ok : g_counts.rows_error);
        sharp::fuzz::Feature(64 + static_cast<int>(r.status) % 64);
        if (r.status == sharp::Status::kOk) sharp::fuzz::Feature((r.new_stream ? 128 : 192) + mag);
      }
    }
    if (s != g_result.status) sharp::fuzz::Violation("WorldEngine: returned status differs from result.status");
    if (s != sharp::Status::kOk) {
      if (g_result.num_targets != 0) sharp::fuzz::Violation("WorldEngine: a refused step has rows");
      continue;
    }
    if (g_result.num_targets != g_scene.num_targets) sharp::fuzz::Violation("WorldEngine: row count != targets");
    for (int t = 0; t < g_result.num_targets; ++t) CheckRow(g_result.targets[t], step, t);
  }
  return 0;
}
