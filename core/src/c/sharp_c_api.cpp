// The C API (sharp/c/sharp.h) over the C++ world-frame engines.
//
// Each C engine is a C++ engine plus the C++ scene and result it converts
// from and to and the views of the caller's blob and (optional) companion
// file of packed panels, placed in the caller's memory. Conversions copy field by
// field (no layout punning), so the C structs need not match the C++ ones;
// they cost ~0.3 MB of copies per step, nothing beside a step's compute.
#include "sharp/c/sharp.h"

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <new>

#include "sharp/blob/blob_loader.h"
#include "sharp/blob/packed_weights.h"
#include "sharp/engine/multi_agent_engine.h"
#include "sharp/engine/world_engine.h"
#include "sharp/engine_config.h"
#include "sharp/model/weights.h"
#include "sharp/scene/scene_input.h"
#include "sharp/status.h"
#include "sharp/timing_hook.h"
#include "status_table.h"

namespace {

using sharp::Status;
namespace scene = sharp::scene;
namespace engine = sharp::engine;

// The C engines' configurations (their capacities are sharp.h's macros).
using CWorldCfg = sharp::Av2WorldDefault;
using CMaCfg = sharp::Av2MaDefault;

// Every C status is the C++ one, one for one (status_table.h lists both
// names; tests/cpp/test_c_api.cpp checks that no C++ status lacks a C name).
#define SHARP_C_SAME(cpp, c, description) \
  static_assert((c) == static_cast<int32_t>(Status::cpp), #c " != sharp::Status::" #cpp);
SHARP_STATUS_TABLE(SHARP_C_SAME)
#undef SHARP_C_SAME

static_assert(SHARP_HISTORY_FRAMES == scene::kHistoryFrames && SHARP_LANE_POINTS == scene::kLanePoints &&
                  SHARP_MAX_TRACKS == scene::kMaxTracks && SHARP_MAX_LANES == scene::kMaxLanes &&
                  SHARP_MAX_TARGETS == scene::kMaxTargets,
              "sharp.h scene capacities");
static_assert(SHARP_NUM_MODES == CWorldCfg::kNumModes && SHARP_FUTURE_STEPS == CWorldCfg::kFutureSteps &&
                  SHARP_MAX_AGENTS == CWorldCfg::kMaxAgents && SHARP_NUM_MODES == CMaCfg::kNumModes &&
                  // NOLINTNEXTLINE(misc-redundant-expression): sharp.h's sizes are checked against each configuration
                  SHARP_FUTURE_STEPS == CMaCfg::kFutureSteps && SHARP_MA_MAX_ROWS == CMaCfg::kMaxRows,
              "sharp.h model sizes");
static_assert(SHARP_WORLD_SLOTS == CWorldCfg::kMaxStreams && SHARP_WORLD_MAX_TARGETS <= scene::kMaxTargets,
              "sharp.h world engine capacities");
static_assert(SHARP_OBJECT_VEHICLE == static_cast<int>(scene::ObjectType::kVehicle) &&
                  SHARP_OBJECT_UNKNOWN == static_cast<int>(scene::ObjectType::kUnknown) &&
                  SHARP_OBJECT_UNKNOWN + 1 == scene::kNumObjectTypes,
              "sharp_object_type is sharp::scene::ObjectType");

// Every C block id is the C++ one, one for one.
#define SHARP_C_BLOCKS(X)                                                                                 \
  X(kWorldStep, SHARP_BLOCK_WORLD_STEP)                                                                   \
  X(kPrepareScene, SHARP_BLOCK_PREPARE_SCENE)                                                             \
  X(kPreprocessTarget, SHARP_BLOCK_PREPROCESS_TARGET)                                                     \
  X(kTargetBatch, SHARP_BLOCK_TARGET_BATCH)                                                               \
  X(kWorldFrame, SHARP_BLOCK_WORLD_FRAME)                                                                 \
  X(kModelStep, SHARP_BLOCK_MODEL_STEP)                                                                   \
  X(kEncoders, SHARP_BLOCK_ENCODERS)                                                                      \
  X(kTargetCentricEncoder, SHARP_BLOCK_TARGET_CENTRIC_ENCODER)                                            \
  X(kContextStreamer, SHARP_BLOCK_CONTEXT_STREAMER)                                                       \
  X(kSceneEncoder, SHARP_BLOCK_SCENE_ENCODER)                                                             \
  X(kMultimodalDecoder, SHARP_BLOCK_MULTIMODAL_DECODER)                                                   \
  X(kAuxiliaryPredictor, SHARP_BLOCK_AUXILIARY_PREDICTOR)                                                 \
  X(kTrajectoryRelay, SHARP_BLOCK_TRAJECTORY_RELAY)                                                       \
  X(kOutputs, SHARP_BLOCK_OUTPUTS)                                                                        \
  X(kConsistencyModule, SHARP_BLOCK_CONSISTENCY_MODULE)
#define SHARP_C_SAME_BLOCK(cpp, c) \
  static_assert((c) == static_cast<int32_t>(sharp::TimedBlock::cpp), #c " != sharp::TimedBlock::" #cpp);
SHARP_C_BLOCKS(SHARP_C_SAME_BLOCK)
#undef SHARP_C_SAME_BLOCK

// A C engine's timing callback. The C++ hook points at it and calls the C
// function with the mark converted field by field (no layout punning).
struct CTimingHook {
  sharp_timing_fn fn = nullptr;
  void* ctx = nullptr;
};

void CallCTimingHook(void* ctx, const sharp::TimingMark& m) {
  const CTimingHook* h = static_cast<const CTimingHook*>(ctx);
  sharp_timing_mark c;
  c.block = static_cast<int32_t>(m.block);
  c.end = m.end ? 1 : 0;
  c.row = m.row;
  c.stream = m.stream;
  c.worker = m.worker;
  h->fn(h->ctx, &c);
}

int Clamp(int32_t n, int cap) { return n < 0 ? 0 : (n > cap ? cap : n); }

// Copies the capacity's worth of entries but keeps the caller's counts, so
// PrepareScene refuses an out-of-range count as it does in C++.
void ToScene(const sharp_scene_input& in, scene::SceneInput* out) {
  out->time_s = in.time_s;
  out->num_tracks = in.num_tracks;
  for (int i = 0, n = Clamp(in.num_tracks, scene::kMaxTracks); i < n; ++i) {
    const sharp_track& a = in.tracks[i];
    scene::Track& b = out->tracks[i];
    b.id = a.id;
    // A value outside the enum stays outside it (kSceneBadObjectType), not wrapped into uint8_t.
    b.type = a.type >= 0 && a.type < scene::kNumObjectTypes ? static_cast<scene::ObjectType>(a.type)
                                                             : static_cast<scene::ObjectType>(0xFF);
    for (int k = 0; k < scene::kHistoryFrames; ++k) {
      const sharp_track_frame& fa = a.frames[k];
      scene::TrackFrame& fb = b.frames[k];
      fb.x = fa.x;
      fb.y = fa.y;
      fb.heading = fa.heading;
      fb.vx = fa.vx;
      fb.vy = fa.vy;
      fb.valid = fa.valid != 0;
    }
  }
  out->num_lanes = in.num_lanes;
  for (int i = 0, n = Clamp(in.num_lanes, scene::kMaxLanes); i < n; ++i) {
    out->lanes[i].id = in.lanes[i].id;
    std::memcpy(out->lanes[i].centerline, in.lanes[i].centerline, sizeof out->lanes[i].centerline);
  }
  out->num_targets = in.num_targets;
  for (int i = 0, n = Clamp(in.num_targets, scene::kMaxTargets); i < n; ++i) out->target_ids[i] = in.target_ids[i];
}

// Where the engine memory fails init, before anything is placed in it.
Status CheckMemory(const void* memory, size_t size, size_t need, size_t align) {
  if (memory == nullptr) return Status::kInvalidArgument;
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): the address's alignment is the check
  if (reinterpret_cast<uintptr_t>(memory) % align != 0) return Status::kEngineMemoryMisaligned;
  if (size < need) return Status::kEngineMemoryTooSmall;
  return Status::kOk;
}

// An engine handle's first bytes. Init clears them before anything else and
// writes them after everything succeeded, so memory that no successful init
// wrote here (zeros, 0xA5 fill, another engine type, a copy moved elsewhere,
// a failed init) never reaches the engine: the step checks all three.
struct HandleTag {
  uint64_t magic = 0;        // the engine type
  uint64_t fingerprint = 0;  // its configuration and this build's layout of it
  const void* self = nullptr;  // where init placed it
};

// FNV-1a over the numbers that fix an engine's layout.
constexpr uint64_t Fnv1a(const uint64_t* v, int n) {
  uint64_t h = 1469598103934665603ull;
  for (int i = 0; i < n; ++i) {
    for (int b = 0; b < 8; ++b) h = (h ^ ((v[i] >> (8 * b)) & 0xFF)) * 1099511628211ull;
  }
  return h;
}

template <class Cfg, class E>
constexpr uint64_t ConfigFingerprint() {
  const uint64_t v[] = {sizeof(E),          alignof(E),           Cfg::kMaxAgents, Cfg::kMaxLanes,
                        Cfg::kMaxStreams,   Cfg::kNumModes,       Cfg::kFutureSteps,
                        Cfg::kModel.embed_dim, sharp::kAbiVersion};
  return Fnv1a(v, static_cast<int>(sizeof v / sizeof v[0]));
}

// The fields a world target row and a multi-agent row share (the C++ rows and
// the C rows use the same names, so one copy serves both engines).
template <class CppRow, class CRow>
void CopyRow(const CppRow& a, CRow* b) {
  b->track_id = a.track_id;
  b->status = static_cast<int32_t>(a.status);
  b->slot = a.slot;
  b->new_stream = a.new_stream ? 1 : 0;
  b->evicted = a.evicted ? 1 : 0;
  b->evicted_track_id = a.evicted_track_id;
  b->truncated = a.truncated ? 1 : 0;
  b->num_outliers = a.num_outliers;
  b->origin[0] = a.origin[0];
  b->origin[1] = a.origin[1];
  b->theta = a.theta;
  std::memcpy(b->trajectories, a.trajectories, sizeof b->trajectories);
  std::memcpy(b->probabilities, a.probabilities, sizeof b->probabilities);
}

template <size_t N>
void CopyDropped(int32_t num, const int64_t (&ids)[N], int32_t* out_num, int64_t* out_ids) {
  *out_num = num;
  for (int i = 0; i < num && i < static_cast<int>(N); ++i) out_ids[i] = ids[i];
}

// The step-level fields every result has; the rows are CopyRow's.
template <class CppResult, class CResult>
void CopyStepHeader(const CppResult& r, CResult* out) {
  out->status = static_cast<int32_t>(r.status);
  out->time_s = r.time_s;
  CopyDropped(r.num_dropped, r.dropped_track_ids, &out->num_dropped, out->dropped_track_ids);
}

}  // namespace

// The PackedWeights view lives beside the blob's: the engine's panels point
// into the caller's companion bytes through it (unused without a companion).
// NOLINTNEXTLINE(cppcoreguidelines-pro-type-member-init): the step result is written by every step before it is read
struct sharp_world_engine {
  static constexpr uint64_t kMagic = 0x31474E4557524853ull;  // "SHRWENG1"
  HandleTag tag;
  CTimingHook hook;  // in the tag's padding before the 64-byte aligned engine: no size change
  engine::WorldEngine<CWorldCfg> engine;
  sharp::WeightBlob blob;
  sharp::PackedWeights pack;
  scene::SceneInput scene;
  engine::WorldStepResult<CWorldCfg, SHARP_WORLD_MAX_TARGETS> result;
};

// NOLINTNEXTLINE(cppcoreguidelines-pro-type-member-init): the step result is written by every step before it is read
struct sharp_ma_engine {
  static constexpr uint64_t kMagic = 0x31474E45414D4853ull;  // "SHMAENG1"
  HandleTag tag;
  CTimingHook hook;
  engine::MultiAgentWorldEngine<CMaCfg> engine;
  sharp::WeightBlob blob;
  sharp::PackedWeights pack;
  scene::SceneInput scene;
  engine::MultiAgentStepResult<CMaCfg> result;
};

// sharp.h's compile-time sizes are these (a header of another build fails here).
#if !defined(SHARP_WORLD_ENGINE_SIZE) || !defined(SHARP_MA_ENGINE_SIZE)
#error "sharp.h has no engine sizes for this data model: add them beside the LP64 and ILP32 ones"
#endif
static_assert(SHARP_WORLD_ENGINE_SIZE == sizeof(sharp_world_engine),
              "sharp.h: SHARP_WORLD_ENGINE_SIZE is not this library's sizeof(sharp_world_engine)");
static_assert(SHARP_WORLD_ENGINE_ALIGN == alignof(sharp_world_engine),
              "sharp.h: SHARP_WORLD_ENGINE_ALIGN is not this library's alignof(sharp_world_engine)");
static_assert(SHARP_MA_ENGINE_SIZE == sizeof(sharp_ma_engine),
              "sharp.h: SHARP_MA_ENGINE_SIZE is not this library's sizeof(sharp_ma_engine)");
static_assert(SHARP_MA_ENGINE_ALIGN == alignof(sharp_ma_engine),
              "sharp.h: SHARP_MA_ENGINE_ALIGN is not this library's alignof(sharp_ma_engine)");

namespace {

template <class E>
constexpr uint64_t Fingerprint();
template <>
constexpr uint64_t Fingerprint<sharp_world_engine>() {
  return ConfigFingerprint<CWorldCfg, sharp_world_engine>();
}
template <>
constexpr uint64_t Fingerprint<sharp_ma_engine>() {
  return ConfigFingerprint<CMaCfg, sharp_ma_engine>();
}

template <class E>
bool Trusted(const E* e) {
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): the address's alignment is the check
  return reinterpret_cast<uintptr_t>(e) % alignof(E) == 0 && e->tag.magic == E::kMagic &&
         e->tag.fingerprint == Fingerprint<E>() && e->tag.self == e;
}

// Loads the blob (and companion) into the views inside *e and initialises
// its engine from them.
template <class E, class Options>
Status Load(E* e, const void* blob, size_t blob_size, const void* pack, size_t pack_size,
            const sharp_engine_options* options, const sharp::ModelConfig& config) {
  Status s = sharp::LoadWeightBlob(blob, blob_size, config, &e->blob);
  if (s != Status::kOk) return s;
  sharp::model::WeightPanels panels;
  if (pack != nullptr) {
    s = sharp::LoadPackedWeights(pack, pack_size, e->blob, &e->pack);
    if (s != Status::kOk) return s;
    panels.companion = &e->pack;
  }
  Options o;
  if (options != nullptr) {
    o.slot_retention_s = options->slot_retention_s;
    o.max_time_jump_s = options->max_time_jump_s;
  }
  return e->engine.Init(e->blob, panels, o);
}

// pack null: no companion, the GEMMs pack their panels on the fly (the public
// *_init_packed refuse a null pack before they get here). *out is the engine
// only when every check passed, else null.
template <class E, class Options>
sharp_status Init(void* memory, size_t memory_size, const void* blob, size_t blob_size, const void* pack,
                  size_t pack_size, const sharp_engine_options* options, E** out, const sharp::ModelConfig& config) {
  if (out == nullptr) return SHARP_STATUS_INVALID_ARGUMENT;
  *out = nullptr;
  Status s = CheckMemory(memory, memory_size, sizeof(E), alignof(E));
  if (s != Status::kOk) return static_cast<sharp_status>(s);
  E* e = new (memory) E;  // placement: the caller's memory, no heap; the tag is cleared
  s = Load<E, Options>(e, blob, blob_size, pack, pack_size, options, config);
  if (s != Status::kOk) return static_cast<sharp_status>(s);
  e->tag.magic = E::kMagic;
  e->tag.fingerprint = Fingerprint<E>();
  e->tag.self = e;
  *out = e;
  return SHARP_STATUS_OK;
}

// A null pack is the caller's mistake here (a file that failed to load), not
// "no companion": refused like bad memory, before any engine is placed.
template <class E, class Options>
sharp_status InitPacked(void* memory, size_t memory_size, const void* blob, size_t blob_size, const void* pack,
                        size_t pack_size, const sharp_engine_options* options, E** out,
                        const sharp::ModelConfig& config) {
  if (pack == nullptr) {
    if (out != nullptr) *out = nullptr;
    return SHARP_STATUS_INVALID_ARGUMENT;
  }
  return Init<E, Options>(memory, memory_size, blob, blob_size, pack, pack_size, options, out, config);
}

void ClearRows(sharp_world_step_result* r) { r->num_targets = 0; }
void ClearRows(sharp_ma_step_result* r) {
  r->num_rows = 0;
  r->bad_row = -1;
}

// Converts the scene, steps, and copies the step-level fields; copy_rows
// copies the engine's own part of the result. An untrusted handle is refused
// before its memory is read beyond the tag.
template <class E, class CResult, class CopyRows>
sharp_status Step(E* e, const sharp_scene_input* scene, CResult* result, CopyRows copy_rows) {
  if (e == nullptr || scene == nullptr || result == nullptr) return SHARP_STATUS_INVALID_ARGUMENT;
  if (!Trusted(e)) {
    result->status = SHARP_STATUS_ENGINE_BAD_HANDLE;
    result->time_s = scene->time_s;
    result->num_dropped = 0;
    ClearRows(result);
    return SHARP_STATUS_ENGINE_BAD_HANDLE;
  }
  ToScene(*scene, &e->scene);
  const Status s = e->engine.Step(e->scene, &e->result);
  CopyStepHeader(e->result, result);
  copy_rows(e->result, result);
  return static_cast<sharp_status>(s);
}

template <class E>
sharp_status Reset(E* e) {
  if (e == nullptr) return SHARP_STATUS_INVALID_ARGUMENT;
  if (!Trusted(e)) return SHARP_STATUS_ENGINE_BAD_HANDLE;
  e->engine.Reset();
  return SHARP_STATUS_OK;
}

// fn null: the C++ hook off too (no call per mark).
template <class E>
sharp_status SetTimingHook(E* e, sharp_timing_fn fn, void* ctx) {
  if (e == nullptr) return SHARP_STATUS_INVALID_ARGUMENT;
  if (!Trusted(e)) return SHARP_STATUS_ENGINE_BAD_HANDLE;
  e->hook.fn = fn;
  e->hook.ctx = ctx;
  sharp::TimingHook h;
  if (fn != nullptr) {
    h.mark = &CallCTimingHook;
    h.ctx = &e->hook;
  }
  e->engine.SetTimingHook(h);
  return SHARP_STATUS_OK;
}

}  // namespace

extern "C" {

const char* sharp_status_name(sharp_status status) {
  switch (status) {
#define SHARP_C_NAME(cpp, c, description) \
  case c:                                 \
    return #c;
    SHARP_STATUS_TABLE(SHARP_C_NAME)
#undef SHARP_C_NAME
    default:
      return "SHARP_STATUS_UNKNOWN";
  }
}

const char* sharp_status_description(sharp_status status) {
  return sharp::StatusDescription(static_cast<Status>(status));
}

const char* sharp_timed_block_name(sharp_timed_block block) {
  switch (block) {
#define SHARP_C_BLOCK_NAME(cpp, c) \
  case c:                          \
    return #c;
    SHARP_C_BLOCKS(SHARP_C_BLOCK_NAME)
#undef SHARP_C_BLOCK_NAME
    default:
      return "SHARP_BLOCK_UNKNOWN";
  }
}

sharp_engine_options sharp_engine_default_options(void) {
  const engine::WorldEngineOptions d;
  sharp_engine_options o;
  o.slot_retention_s = d.slot_retention_s;
  o.max_time_jump_s = d.max_time_jump_s;
  return o;
}

// ---------------------------------------------------------------- single-agent

size_t sharp_world_engine_size(void) { return sizeof(sharp_world_engine); }
size_t sharp_world_engine_alignment(void) { return alignof(sharp_world_engine); }

sharp_status sharp_world_engine_init(void* memory, size_t memory_size, const void* blob, size_t blob_size,
                                     const sharp_engine_options* options, sharp_world_engine** engine) {
  return Init<sharp_world_engine, engine::WorldEngineOptions>(memory, memory_size, blob, blob_size, nullptr, 0, options,
                                                              engine, CWorldCfg::kModel);
}

sharp_status sharp_world_engine_init_packed(void* memory, size_t memory_size, const void* blob, size_t blob_size,
                                            const void* pack, size_t pack_size, const sharp_engine_options* options,
                                            sharp_world_engine** engine) {
  return InitPacked<sharp_world_engine, engine::WorldEngineOptions>(memory, memory_size, blob, blob_size, pack,
                                                                    pack_size, options, engine, CWorldCfg::kModel);
}

sharp_status sharp_world_engine_step(sharp_world_engine* e, const sharp_scene_input* scene,
                                     sharp_world_step_result* result) {
  return Step(e, scene, result, [](const auto& r, sharp_world_step_result* out) {
    out->num_targets = r.num_targets;
    for (int t = 0; t < r.num_targets; ++t) {
      const auto& a = r.targets[t];
      sharp_world_target_result& b = out->targets[t];
      CopyRow(a, &b);
      b.num_others = a.num_others;
      for (int j = 0; j < a.num_others; ++j) {
        b.other_track_ids[j] = a.other_track_ids[j];
        std::memcpy(b.others[j], a.others[j], sizeof b.others[j]);
      }
    }
  });
}

sharp_status sharp_world_engine_reset(sharp_world_engine* e) { return Reset(e); }

sharp_status sharp_world_engine_set_timing_hook(sharp_world_engine* e, sharp_timing_fn fn, void* ctx) {
  return SetTimingHook(e, fn, ctx);
}

// ---------------------------------------------------------------- multi-agent

size_t sharp_ma_engine_size(void) { return sizeof(sharp_ma_engine); }
size_t sharp_ma_engine_alignment(void) { return alignof(sharp_ma_engine); }

sharp_status sharp_ma_engine_init(void* memory, size_t memory_size, const void* blob, size_t blob_size,
                                  const sharp_engine_options* options, sharp_ma_engine** engine) {
  return Init<sharp_ma_engine, engine::MultiAgentEngineOptions>(memory, memory_size, blob, blob_size, nullptr, 0,
                                                                options, engine, CMaCfg::kModel);
}

sharp_status sharp_ma_engine_init_packed(void* memory, size_t memory_size, const void* blob, size_t blob_size,
                                         const void* pack, size_t pack_size, const sharp_engine_options* options,
                                         sharp_ma_engine** engine) {
  return InitPacked<sharp_ma_engine, engine::MultiAgentEngineOptions>(memory, memory_size, blob, blob_size, pack,
                                                                      pack_size, options, engine, CMaCfg::kModel);
}

sharp_status sharp_ma_engine_step(sharp_ma_engine* e, const sharp_scene_input* scene, sharp_ma_step_result* result) {
  return Step(e, scene, result, [](const auto& r, sharp_ma_step_result* out) {
    out->num_rows = r.num_rows;
    out->bad_row = r.bad_row;
    for (int i = 0; i < r.num_rows; ++i) CopyRow(r.rows[i], &out->rows[i]);
    for (int k = 0; k < SHARP_NUM_MODES; ++k) {
      out->worlds[k].probability = r.worlds[k].probability;
      out->worlds[k].logit = r.worlds[k].logit;
      std::memcpy(out->worlds[k].trajectories, r.worlds[k].trajectories, sizeof out->worlds[k].trajectories);
    }
  });
}

sharp_status sharp_ma_engine_reset(sharp_ma_engine* e) { return Reset(e); }

sharp_status sharp_ma_engine_set_timing_hook(sharp_ma_engine* e, sharp_timing_fn fn, void* ctx) {
  return SetTimingHook(e, fn, ctx);
}

}  // extern "C"
