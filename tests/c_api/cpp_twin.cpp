// The C++ twin of c_api_test.c: the same probe script (probe_scene.c) through
// the C++ engines at the C API's configurations, hashed over the same fields
// in the same order. Its own scene conversion, so a C API conversion bug shows.
// Also the ABI probe: built with other compiler flags than the library
// (tests/c_api/CMakeLists.txt), it must print the same hashes or stop at Init
// with kBuildConfigMismatch (exit 3).
// Usage: sharp_cpp_twin SA_BLOB MA_BLOB
#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include "probe_scene.h"
#include "sharp/blob/blob_loader.h"
#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"
#include "sharp/ops/kernel_set.h"

namespace {

using sharp::Status;
using SaCfg = sharp::Av2EngineConfig<64, 256, true, SHARP_WORLD_SLOTS>;
using MaCfg = sharp::Av2MaDefault;

struct Blob {
  std::vector<unsigned char> bytes;
  unsigned char* data = nullptr;
  size_t size = 0;
};

bool ReadBlob(const char* path, Blob* b) {
  FILE* f = std::fopen(path, "rb");
  if (f == nullptr) return false;
  std::fseek(f, 0, SEEK_END);
  b->size = static_cast<size_t>(std::ftell(f));
  std::fseek(f, 0, SEEK_SET);
  b->bytes.resize(b->size + 64);
  b->data = b->bytes.data() + (64 - reinterpret_cast<uintptr_t>(b->bytes.data()) % 64) % 64;
  const bool ok = std::fread(b->data, 1, b->size, f) == b->size;
  std::fclose(f);
  return ok;
}

void ToScene(const sharp_scene_input& in, sharp::scene::SceneInput* out) {
  out->time_s = in.time_s;
  out->num_tracks = in.num_tracks;
  for (int i = 0; i < in.num_tracks; ++i) {
    out->tracks[i].id = in.tracks[i].id;
    out->tracks[i].type = static_cast<sharp::scene::ObjectType>(in.tracks[i].type);
    for (int k = 0; k < SHARP_HISTORY_FRAMES; ++k) {
      const sharp_track_frame& f = in.tracks[i].frames[k];
      out->tracks[i].frames[k] = {f.x, f.y, f.heading, f.vx, f.vy, f.valid != 0};
    }
  }
  out->num_lanes = in.num_lanes;
  for (int i = 0; i < in.num_lanes; ++i) {
    out->lanes[i].id = in.lanes[i].id;
    for (int p = 0; p < SHARP_LANE_POINTS; ++p) {
      out->lanes[i].centerline[p][0] = in.lanes[i].centerline[p][0];
      out->lanes[i].centerline[p][1] = in.lanes[i].centerline[p][1];
    }
  }
  out->num_targets = in.num_targets;
  for (int i = 0; i < in.num_targets; ++i) out->target_ids[i] = in.target_ids[i];
}

void H(uint64_t* h, const void* p, size_t n) { probe_hash_bytes(h, p, n); }
void H32(uint64_t* h, int32_t v) { H(h, &v, sizeof v); }
void H64(uint64_t* h, int64_t v) { H(h, &v, sizeof v); }

// The tracks dropped from a step (both results have them).
template <class R>
void HashDropped(uint64_t* h, const R& r) {
  H32(h, r.num_dropped);
  for (int j = 0; j < r.num_dropped; ++j) H64(h, r.dropped_track_ids[j]);
}

// The fields a world target row and a multi-agent row share, in sharp.h's order.
template <class Row>
void HashRow(uint64_t* h, const Row& x) {
  H64(h, x.track_id);
  H32(h, static_cast<int32_t>(x.status));
  H32(h, x.slot);
  H32(h, x.new_stream);
  H32(h, x.evicted);
  H64(h, x.evicted_track_id);
  H32(h, x.truncated);
  H(h, x.origin, sizeof x.origin);
  H(h, &x.theta, sizeof x.theta);
  H(h, x.trajectories, sizeof x.trajectories);
  H(h, x.probabilities, sizeof x.probabilities);
}

template <class R>
void HashWorld(uint64_t* h, const R& r) {
  H32(h, static_cast<int32_t>(r.status));
  H(h, &r.time_s, sizeof r.time_s);
  H32(h, r.num_targets);
  HashDropped(h, r);
  for (int t = 0; t < r.num_targets; ++t) {
    const auto& x = r.targets[t];
    HashRow(h, x);
    H32(h, x.num_others);
    for (int j = 0; j < x.num_others; ++j) {
      H64(h, x.other_track_ids[j]);
      H(h, x.others[j], sizeof x.others[j]);
    }
  }
}

template <class R>
void HashMa(uint64_t* h, const R& r) {
  H32(h, static_cast<int32_t>(r.status));
  H(h, &r.time_s, sizeof r.time_s);
  H32(h, r.num_rows);
  H32(h, r.bad_row);
  HashDropped(h, r);
  for (int i = 0; i < r.num_rows; ++i) HashRow(h, r.rows[i]);
  if (r.status == Status::kOk) {
    for (int k = 0; k < SHARP_NUM_MODES; ++k) {
      H(h, &r.worlds[k].probability, sizeof r.worlds[k].probability);
      H(h, &r.worlds[k].logit, sizeof r.worlds[k].logit);
      for (int i = 0; i < r.num_rows; ++i) H(h, r.worlds[k].trajectories[i], sizeof r.worlds[k].trajectories[i]);
    }
  }
}

sharp_scene_input g_c_scene;
sharp::scene::SceneInput g_scene;

template <class Engine, class Result, class HashFn>
int Run(const char* name, const Blob& blob, const sharp::ModelConfig& config, bool multi_agent, HashFn hash_fn) {
  auto engine = std::make_unique<Engine>();
  auto result = std::make_unique<Result>();
  sharp::WeightBlob weights;
  Status s = sharp::LoadWeightBlob(blob.data, blob.size, config, &weights);
  if (s == Status::kOk) s = engine->Init(weights);
  if (s != Status::kOk) {
    std::printf("%s init: %s\n", name, sharp::StatusName(s));
    return s == Status::kBuildConfigMismatch ? 3 : 1;
  }
  uint64_t h = probe_hash_init();
  for (int i = 0; i < PROBE_STEPS; ++i) {
    probe_script_step(i, multi_agent ? 1 : 0, &g_c_scene);
    ToScene(g_c_scene, &g_scene);
    engine->Step(g_scene, result.get());
    hash_fn(&h, *result);
  }
  std::printf("%s_hash: %016" PRIx64 "\n", name, h);
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc != 3) {
    std::fprintf(stderr, "usage: %s SA_BLOB MA_BLOB\n", argv[0]);
    return 2;
  }
  Blob sa, ma;
  if (!ReadBlob(argv[1], &sa) || !ReadBlob(argv[2], &ma)) {
    std::fprintf(stderr, "cannot read the blobs\n");
    return 2;
  }
  std::printf("kernel set: %s\n", sharp::ops::KernelSetName(sharp::ops::ActiveKernelSet()));
  const int a = Run<sharp::engine::WorldEngine<SaCfg>, sharp::engine::WorldStepResult<SaCfg, SHARP_WORLD_MAX_TARGETS>>(
      "sa", sa, SaCfg::kModel, false, [](uint64_t* h, const auto& r) { HashWorld(h, r); });
  if (a != 0) return a;
  return Run<sharp::engine::MultiAgentWorldEngine<MaCfg>, sharp::engine::MultiAgentStepResult<MaCfg>>(
      "ma", ma, MaCfg::kModel, true, [](uint64_t* h, const auto& r) { HashMa(h, r); });
}
