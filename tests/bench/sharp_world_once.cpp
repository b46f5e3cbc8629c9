// sharp_world_once: exactly one world-level step between callgrind client
// requests, for instruction counts of the engines' worst steps
// (check_instruction_invariance.sh, gen_instruction_table.sh).
//
//   sharp_world_once --engine world|ma --targets N [--seed S] [--radius M]
//                    [--streaming] [--weights BLOB]
//
// The engine (world: WorldEngine<Av2WorldDefault>, 1..16 targets; ma:
// MultiAgentWorldEngine<Av2MaDefault>, 1..8 rows) runs with
// SetProfileFullTargetSets(true) on the worst scene of sharp/engine/
// worst_scene.h (every track and lane valid and within reach of every
// target; --radius: the token spread, default kWorstSceneRadiusM; <= 50 keeps
// every token). --streaming: an untimed first step on the same ids with other
// values (seed + 1000), then the measured one 1 s later. Run under
//   valgrind --tool=callgrind --instr-atstart=no --collect-atstart=no
// the totals are that step's instructions. Prints one JSON line: what ran and
// the counts that make two runs comparable (rows, tokens of every row).
// SHARP_KERNELS picks the kernel set; one thread. Exit 0 ok, 1 failure, 2 usage.
#include <valgrind/callgrind.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>

#include "sharp_platform/kernel_env.h"
#include "world_bench_common.h"

namespace {

using namespace sharp::bench;

World g_world;
MaWorld g_ma;
WorldResult g_world_result;
MaResult g_ma_result;
sharp::scene::SceneInput g_scene;
sharp::WeightBlob g_blob;
sharp::platform::AlignedFile g_file;

struct Options {
  std::string engine = "world";
  std::string weights;
  int targets = 1;
  int seed = 1;
  double radius = sharp::engine::kWorstSceneRadiusM;
  bool streaming = false;
};

int Usage(const char* why) {
  if (why) std::fprintf(stderr, "sharp_world_once: %s\n", why);
  std::fprintf(stderr,
               "usage: sharp_world_once --engine world|ma --targets N [--seed S] [--radius M] [--streaming]"
               " [--weights BLOB]\n");
  return 2;
}

// Runs the (first and) measured step of `engine`; prints the JSON line.
template <class Engine, class Result, class C>
int Run(const Options& o, Engine* engine, Result* result, int max_targets) {
  if (o.targets < 1 || o.targets > max_targets) return Usage("--targets out of range for this engine");
  const std::string path = o.engine == "ma" ? FindMaBlob(o.weights) : FindOrBuildBlob(o.weights, "sharp_world_once");
  if (!LoadBlobFor<C>(path, "sharp_world_once", &g_file, &g_blob)) return 1;
  engine->SetProfileFullTargetSets(true);
  if (engine->Init(g_blob) != sharp::Status::kOk) return 1;
  if (o.streaming) {
    WorstStepScene(o.targets, static_cast<uint64_t>(o.seed), 0, o.radius, &g_scene);
    if (engine->Step(g_scene, result) != sharp::Status::kOk || RowsStatus(*result) != sharp::Status::kOk) return 1;
  }
  WorstStepScene(o.targets, static_cast<uint64_t>(o.seed), o.streaming ? 1 : 0, o.radius, &g_scene);
  CALLGRIND_START_INSTRUMENTATION;
  CALLGRIND_TOGGLE_COLLECT;
  const sharp::Status s = engine->Step(g_scene, result);
  CALLGRIND_TOGGLE_COLLECT;
  CALLGRIND_STOP_INSTRUMENTATION;
  if (s != sharp::Status::kOk || RowsStatus(*result) != sharp::Status::kOk) {
    std::fprintf(stderr, "sharp_world_once: step: %s\n", sharp::StatusName(RowsStatus(*result)));
    return 1;
  }
  // Every row's stored tokens (agents + lanes) after the step.
  std::string tokens;
  for (int t = 0; t < o.targets; ++t) {
    const auto* st = engine->slot_state(engine->FindSlot(g_scene.target_ids[t]));
    tokens += (t ? ", " : "") + std::to_string(st != nullptr ? st->num_tokens : -1);
  }
  std::printf("{\"tool\": \"sharp_world_once\", \"isa\": \"%s\", \"engine\": \"%s\", \"targets\": %d, "
              "\"streaming\": %s, \"seed\": %d, \"radius_m\": %.1f, \"tracks\": %d, \"lanes\": %d, "
              "\"full_target_sets\": %s, \"row_tokens\": [%s]}\n",
              BuildIsa(), o.engine.c_str(), o.targets, o.streaming ? "true" : "false", o.seed, o.radius,
              g_scene.num_tracks, g_scene.num_lanes, engine->profile_full_target_sets() ? "true" : "false",
              tokens.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (!sharp::platform::UseKernelSetFromEnvironment()) {
    std::fprintf(stderr, "sharp_world_once: SHARP_KERNELS=%s: not a kernel set this build and CPU run\n",
                 std::getenv("SHARP_KERNELS"));
    return 1;
  }
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    const bool has_value = i + 1 < argc;
    if (a == "--streaming") o.streaming = true;
    else if (a == "--engine" && has_value) o.engine = argv[++i];
    else if (a == "--weights" && has_value) o.weights = argv[++i];
    else if (a == "--targets" && has_value) o.targets = std::atoi(argv[++i]);
    else if (a == "--seed" && has_value) o.seed = std::atoi(argv[++i]);
    else if (a == "--radius" && has_value) o.radius = std::atof(argv[++i]);
    else return Usage(("bad argument " + a).c_str());
  }
  if (o.engine == "world") {
    return Run<World, WorldResult, WorldCfg>(o, &g_world, &g_world_result, sharp::engine::WorstWorldTargets<WorldCfg>());
  }
  if (o.engine == "ma") {
    return Run<MaWorld, MaResult, MaCfg>(o, &g_ma, &g_ma_result, sharp::engine::WorstMultiAgentRows<MaCfg>());
  }
  return Usage("--engine must be world or ma");
}
