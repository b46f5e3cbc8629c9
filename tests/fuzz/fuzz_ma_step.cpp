// libFuzzer target: engine::MultiAgentWorldEngine::Step (the multi-agent
// step) on fuzzed scenes (fuzz_scene.h): a stream of 1-4 steps per input
// from a fresh engine; the targets are the rows (row 0 the reference agent),
// so rows join, leave and reorder between steps.
//
// Rule ("finite or error"): the returned status equals result.status; an
// accepted step has num_rows = num_targets, bad_row = -1, every row kOk with
// finite trajectories, probabilities and frame, and every world finite
// (probability, logit, one trajectory per row); a refused step names its bad
// row (-1 or a row index). A violation aborts (libFuzzer saves the input).
//
// Weights: $SHARP_FUZZ_MA_BLOB, a multi-agent AV2 blob (rt_ma_seed4.bin of
// tests/make_test_blobs.sh). Capacity: 4 rows of 8 agents / 32 lanes.
#include <cstdint>
#include <cstdio>

#include "fuzz_common.h"
#include "fuzz_scene.h"
#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine_config.h"

namespace {

using Cfg = sharp::Av2MaEngineConfig<8, 32, 4>;
using Engine = sharp::engine::MultiAgentWorldEngine<Cfg>;

Engine g_engine;
sharp::scene::SceneInput g_scene;
Engine::Result g_result;

[[noreturn]] void Report(int step, int row, const char* what) {
  std::fprintf(stderr, "step %d row/world %d: %s\n", step, row, what);
  sharp::fuzz::Violation("MultiAgentWorldEngine: kOk with non-finite output");
}

void CheckAccepted(int step) {
  using sharp::fuzz::AllFinite;
  const int n = g_result.num_rows;
  for (int r = 0; r < n; ++r) {
    const Engine::RowResult& row = g_result.rows[r];
    if (row.status != sharp::Status::kOk) Report(step, r, "a row of an accepted step is not kOk");
    if (!AllFinite(&row.trajectories[0][0][0], sizeof row.trajectories / sizeof(double))) {
      Report(step, r, "row trajectories");
    }
    if (!AllFinite(row.probabilities, Engine::kK)) Report(step, r, "row probabilities");
    if (!AllFinite(row.origin, 2) || !std::isfinite(row.theta)) Report(step, r, "row origin/theta");
  }
  for (int k = 0; k < Engine::kK; ++k) {
    const auto& w = g_result.worlds[k];
    if (!std::isfinite(w.probability) || !std::isfinite(w.logit)) Report(step, k, "world probability/logit");
    if (!AllFinite(&w.trajectories[0][0][0], static_cast<size_t>(n) * Engine::kTf * 2)) {
      Report(step, k, "world trajectories");
    }
  }
}

// What the run exercised, printed at exit (docs/hardening.md records it).
struct Counts {
  uint64_t inputs = 0, steps = 0, accepted = 0, rows_ok = 0, rows_error = 0;
} g_counts;
// $SHARP_FUZZ_TRACE set: every step's status on stderr (to read a saved input).
bool g_trace = false;

void PrintCounts() {
  std::fprintf(stderr, "%s: %llu inputs, %llu steps, %llu accepted, %llu rows kOk, %llu rows refused\n", "fuzz_ma_step",
               static_cast<unsigned long long>(g_counts.inputs), static_cast<unsigned long long>(g_counts.steps),
               static_cast<unsigned long long>(g_counts.accepted), static_cast<unsigned long long>(g_counts.rows_ok),
               static_cast<unsigned long long>(g_counts.rows_error));
}

}  // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***) {
  std::atexit(PrintCounts);
  g_trace = std::getenv("SHARP_FUZZ_TRACE") != nullptr;
  const sharp::WeightBlob& blob = sharp::fuzz::LoadBlobFromEnv("SHARP_FUZZ_MA_BLOB", Cfg::kModel);
  if (g_engine.Init(blob) != sharp::Status::kOk) {
    std::fprintf(stderr, "fuzz setup: MultiAgentWorldEngine::Init failed\n");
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
    const sharp::Status s = g_engine.Step(g_scene, &g_result);
    ++g_counts.steps;
    if (g_trace) {
      std::fprintf(stderr, "step %d: time %.17g, %d tracks, %d lanes, %d targets -> %s\n", step, g_scene.time_s,
                   g_scene.num_tracks, g_scene.num_lanes, g_scene.num_targets, sharp::StatusName(s));
    }
    sharp::fuzz::Feature(step * 2 + (s == sharp::Status::kOk ? 1 : 0));
    sharp::fuzz::Feature(64 + static_cast<int>(s) % 64);
    if (s == sharp::Status::kOk) {
      ++g_counts.accepted;
      g_counts.rows_ok += static_cast<uint64_t>(g_result.num_rows);
      const int mag = sharp::fuzz::MagnitudeBucket(g_scene);
      bool streaming = false;
      for (int r = 0; r < g_result.num_rows; ++r) streaming = streaming || !g_result.rows[r].new_stream;
      sharp::fuzz::Feature((streaming ? 192 : 128) + mag);
      sharp::fuzz::Feature(256 + g_result.num_rows);
    } else if (g_result.bad_row >= 0) {
      ++g_counts.rows_error;
    }
    if (s != g_result.status) sharp::fuzz::Violation("MultiAgentWorldEngine: status differs from result.status");
    if (s == sharp::Status::kOk) {
      if (g_result.num_rows != g_scene.num_targets || g_result.bad_row != -1) {
        sharp::fuzz::Violation("MultiAgentWorldEngine: accepted step with wrong num_rows / bad_row");
      }
      CheckAccepted(step);
    } else if (g_result.bad_row < -1 || g_result.bad_row >= Engine::kMaxRows) {
      sharp::fuzz::Violation("MultiAgentWorldEngine: bad_row out of range");
    }
  }
  return 0;
}
