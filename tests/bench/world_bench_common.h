// Shared pieces of the world-level measurement tools (sharp_world_once,
// sharp_bench_world_step): the engine configurations they measure, their
// blobs, and the worst step pair of sharp/engine/worst_scene.h.
//
//   WorldEngine<Av2WorldDefault>           1 .. 16 targets (16 slots)
//   MultiAgentWorldEngine<Av2MaDefault>    1 .. 8 rows
//
// Both with SetProfileFullTargetSets(true) (every target set holds every
// token: the most expensive step of the configuration). Tool code: may use
// the C library; engines live in static storage at the callers.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <string>

#include "bench_common.h"
#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine/worst_scene.h"
#include "sharp/engine_config.h"
#include "sharp/scene/scene_input.h"

namespace sharp::bench {

using WorldCfg = Av2WorldDefault;
using MaCfg = Av2MaDefault;
using World = engine::WorldEngine<WorldCfg>;
using MaWorld = engine::MultiAgentWorldEngine<MaCfg>;
using WorldResult = engine::WorldStepResult<WorldCfg, engine::WorstWorldTargets<WorldCfg>()>;
using MaResult = engine::MultiAgentStepResult<MaCfg>;

// The MA blob: `flag`, else $SHARP_BENCH_MA_BLOB, else $SHARP_TESTDATA/rt_ma_seed4.bin,
// else the build tree's fixture; "" if none.
inline std::string FindMaBlob(const std::string& flag) {
  if (!flag.empty()) return flag;
  if (const char* e = std::getenv("SHARP_BENCH_MA_BLOB")) return e;
  if (const char* d = std::getenv("SHARP_TESTDATA")) {
    const std::string p = std::string(d) + "/rt_ma_seed4.bin";
    if (FileExists(p)) return p;
  }
#ifdef SHARP_DEFAULT_TESTDATA
  const std::string p = std::string(SHARP_DEFAULT_TESTDATA) + "/rt_ma_seed4.bin";
  if (FileExists(p)) return p;
#endif
  return "";
}

// Reads `path` into `file` and loads it for configuration C; false after
// printing why.
template <class C>
bool LoadBlobFor(const std::string& path, const char* tool, platform::AlignedFile* file, WeightBlob* blob) {
  if (path.empty() || !platform::ReadFileAligned(path.c_str(), file)) {
    std::fprintf(stderr, "%s: cannot read the blob '%s'\n", tool, path.c_str());
    return false;
  }
  const Status s = LoadWeightBlob(file->data(), file->size(), C::kModel, blob);
  if (s != Status::kOk) std::fprintf(stderr, "%s: %s: %s\n", tool, path.c_str(), StatusName(s));
  return s == Status::kOk;
}

// The worst scene of step `step` (0: the first, 1: the next, 1 s later) with
// values of `seed`; step 0 of a streaming measurement uses another seed, so the
// memory and the measured scene differ in every value.
inline void WorstStepScene(int targets, uint64_t seed, int step, double radius_m, scene::SceneInput* scene) {
  engine::MakeWorstScene(targets, step == 0 ? seed + 1000 : seed, 1.0 + step, scene, radius_m);
}

// Status of every row of a result: kOk when the step and every row succeeded.
inline Status RowsStatus(const WorldResult& r) {
  if (r.status != Status::kOk) return r.status;
  for (int t = 0; t < r.num_targets; ++t) {
    if (r.targets[t].status != Status::kOk) return r.targets[t].status;
  }
  return Status::kOk;
}
inline Status RowsStatus(const MaResult& r) { return r.status; }

}  // namespace sharp::bench
