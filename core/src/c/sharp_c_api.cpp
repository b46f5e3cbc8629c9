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

namespace {

using sharp::Status;
namespace scene = sharp::scene;
namespace engine = sharp::engine;

// The C engines' configurations (their capacities are sharp.h's macros).
using CWorldCfg = sharp::Av2WorldDefault;
using CMaCfg = sharp::Av2MaDefault;

// Every C status is the C++ one, one for one (and tests/cpp/test_c_api.cpp
// checks that no C++ status lacks a C name).
#define SHARP_C_STATUSES(X) \
  X(SHARP_STATUS_OK, kOk) \
  X(SHARP_STATUS_INVALID_ARGUMENT, kInvalidArgument) \
  X(SHARP_STATUS_BLOB_MISALIGNED, kBlobMisaligned) \
  X(SHARP_STATUS_BLOB_TRUNCATED, kBlobTruncated) \
  X(SHARP_STATUS_BLOB_BAD_MAGIC, kBlobBadMagic) \
  X(SHARP_STATUS_BLOB_WRONG_ENDIANNESS, kBlobWrongEndianness) \
  X(SHARP_STATUS_BLOB_BAD_HEADER, kBlobBadHeader) \
  X(SHARP_STATUS_BLOB_UNSUPPORTED_VERSION, kBlobUnsupportedVersion) \
  X(SHARP_STATUS_BLOB_CRC_MISMATCH, kBlobCrcMismatch) \
  X(SHARP_STATUS_BLOB_CONFIG_MISMATCH, kBlobConfigMismatch) \
  X(SHARP_STATUS_BLOB_BAD_TENSOR_ENTRY, kBlobBadTensorEntry) \
  X(SHARP_STATUS_BLOB_MISALIGNED_OFFSET, kBlobMisalignedOffset) \
  X(SHARP_STATUS_BLOB_OFFSET_OUT_OF_BOUNDS, kBlobOffsetOutOfBounds) \
  X(SHARP_STATUS_BLOB_OFFSET_OVERLAP, kBlobOffsetOverlap) \
  X(SHARP_STATUS_BLOB_UNEXPECTED_TENSOR, kBlobUnexpectedTensor) \
  X(SHARP_STATUS_BLOB_DUPLICATE_TENSOR, kBlobDuplicateTensor) \
  X(SHARP_STATUS_BLOB_TENSOR_DTYPE_MISMATCH, kBlobTensorDtypeMismatch) \
  X(SHARP_STATUS_BLOB_TENSOR_SHAPE_MISMATCH, kBlobTensorShapeMismatch) \
  X(SHARP_STATUS_BLOB_TENSOR_MISSING, kBlobTensorMissing) \
  X(SHARP_STATUS_BLOB_LAYOUT_MISMATCH, kBlobLayoutMismatch) \
  X(SHARP_STATUS_BLOB_VARIANT_MISMATCH, kBlobVariantMismatch) \
  X(SHARP_STATUS_BLOB_TRAILING_BYTES, kBlobTrailingBytes) \
  X(SHARP_STATUS_BLOB_SIZE_MISMATCH, kBlobSizeMismatch) \
  X(SHARP_STATUS_STEP_NOT_INITIALIZED, kStepNotInitialized) \
  X(SHARP_STATUS_STEP_BAD_STREAM, kStepBadStream) \
  X(SHARP_STATUS_STEP_BAD_AGENT_COUNT, kStepBadAgentCount) \
  X(SHARP_STATUS_STEP_BAD_LANE_COUNT, kStepBadLaneCount) \
  X(SHARP_STATUS_STEP_FOCAL_AGENT_INVALID, kStepFocalAgentInvalid) \
  X(SHARP_STATUS_STEP_NO_VALID_LANE, kStepNoValidLane) \
  X(SHARP_STATUS_STEP_AGENT_WITHOUT_VALID_STEP, kStepAgentWithoutValidStep) \
  X(SHARP_STATUS_STEP_BAD_AGENT_TYPE, kStepBadAgentType) \
  X(SHARP_STATUS_STEP_NON_FINITE_INPUT, kStepNonFiniteInput) \
  X(SHARP_STATUS_STEP_TIMESTAMP_NOT_INCREASING, kStepTimestampNotIncreasing) \
  X(SHARP_STATUS_STEP_TIMESTAMP_GAP_TOO_LARGE, kStepTimestampGapTooLarge) \
  X(SHARP_STATUS_STEP_BAD_ROW_COUNT, kStepBadRowCount) \
  X(SHARP_STATUS_STEP_NON_FINITE_OUTPUT, kStepNonFiniteOutput) \
  X(SHARP_STATUS_SCENE_TOO_MANY_TRACKS, kSceneTooManyTracks) \
  X(SHARP_STATUS_SCENE_TOO_MANY_LANES, kSceneTooManyLanes) \
  X(SHARP_STATUS_SCENE_TOO_MANY_TARGETS, kSceneTooManyTargets) \
  X(SHARP_STATUS_SCENE_NON_FINITE, kSceneNonFinite) \
  X(SHARP_STATUS_SCENE_BAD_OBJECT_TYPE, kSceneBadObjectType) \
  X(SHARP_STATUS_SCENE_DUPLICATE_TRACK_ID, kSceneDuplicateTrackId) \
  X(SHARP_STATUS_SCENE_DEGENERATE_LANE, kSceneDegenerateLane) \
  X(SHARP_STATUS_SCENE_NO_LANES, kSceneNoLanes) \
  X(SHARP_STATUS_SCENE_TARGET_NOT_FOUND, kSceneTargetNotFound) \
  X(SHARP_STATUS_SCENE_TARGET_NOT_OBSERVED, kSceneTargetNotObserved) \
  X(SHARP_STATUS_SCENE_HEADING_OUT_OF_RANGE, kSceneHeadingOutOfRange) \
  X(SHARP_STATUS_SCENE_NOT_PREPARED, kSceneNotPrepared) \
  X(SHARP_STATUS_SCENE_TIME_OUT_OF_RANGE, kSceneTimeOutOfRange) \
  X(SHARP_STATUS_SCENE_BAD_TRACK, kSceneBadTrack) \
  X(SHARP_STATUS_SCENE_LANE_OUT_OF_RANGE, kSceneLaneOutOfRange) \
  X(SHARP_STATUS_ENGINE_DUPLICATE_TARGET_ID, kEngineDuplicateTargetId) \
  X(SHARP_STATUS_ENGINE_SLOTS_FULL, kEngineSlotsFull) \
  X(SHARP_STATUS_ENGINE_BAD_OPTIONS, kEngineBadOptions) \
  X(SHARP_STATUS_ENGINE_RESULT_TOO_SMALL, kEngineResultTooSmall) \
  X(SHARP_STATUS_ENGINE_CLOCK_JUMP, kEngineClockJump) \
  X(SHARP_STATUS_BUILD_CONFIG_MISMATCH, kBuildConfigMismatch) \
  X(SHARP_STATUS_PACK_MISALIGNED, kPackMisaligned) \
  X(SHARP_STATUS_PACK_TRUNCATED, kPackTruncated) \
  X(SHARP_STATUS_PACK_BAD_MAGIC, kPackBadMagic) \
  X(SHARP_STATUS_PACK_WRONG_ENDIANNESS, kPackWrongEndianness) \
  X(SHARP_STATUS_PACK_BAD_HEADER, kPackBadHeader) \
  X(SHARP_STATUS_PACK_UNSUPPORTED_VERSION, kPackUnsupportedVersion) \
  X(SHARP_STATUS_PACK_CRC_MISMATCH, kPackCrcMismatch) \
  X(SHARP_STATUS_PACK_BLOB_MISMATCH, kPackBlobMismatch) \
  X(SHARP_STATUS_PACK_PANEL_MISMATCH, kPackPanelMismatch) \
  X(SHARP_STATUS_PACK_BAD_ENTRY, kPackBadEntry) \
  X(SHARP_STATUS_PACK_TENSOR_MISSING, kPackTensorMissing) \
  X(SHARP_STATUS_PACK_BUFFER_TOO_SMALL, kPackBufferTooSmall) \
  X(SHARP_STATUS_KERNEL_SET_UNSUPPORTED, kKernelSetUnsupported)

#define SHARP_C_SAME(c, cpp) static_assert(c == static_cast<int32_t>(Status::cpp), #c " != sharp::Status::" #cpp);
SHARP_C_STATUSES(SHARP_C_SAME)
#undef SHARP_C_SAME

static_assert(SHARP_HISTORY_FRAMES == scene::kHistoryFrames && SHARP_LANE_POINTS == scene::kLanePoints &&
                  SHARP_MAX_TRACKS == scene::kMaxTracks && SHARP_MAX_LANES == scene::kMaxLanes &&
                  SHARP_MAX_TARGETS == scene::kMaxTargets,
              "sharp.h scene capacities");
static_assert(SHARP_NUM_MODES == CWorldCfg::kNumModes && SHARP_FUTURE_STEPS == CWorldCfg::kFutureSteps &&
                  SHARP_MAX_AGENTS == CWorldCfg::kMaxAgents && SHARP_NUM_MODES == CMaCfg::kNumModes &&
                  SHARP_FUTURE_STEPS == CMaCfg::kFutureSteps && SHARP_MA_MAX_ROWS == CMaCfg::kMaxRows,
              "sharp.h model sizes");
static_assert(SHARP_WORLD_SLOTS == CWorldCfg::kMaxStreams && SHARP_WORLD_MAX_TARGETS <= scene::kMaxTargets,
              "sharp.h world engine capacities");
static_assert(SHARP_OBJECT_VEHICLE == static_cast<int>(scene::ObjectType::kVehicle) &&
                  SHARP_OBJECT_UNKNOWN == static_cast<int>(scene::ObjectType::kUnknown) &&
                  SHARP_OBJECT_UNKNOWN + 1 == scene::kNumObjectTypes,
              "sharp_object_type is sharp::scene::ObjectType");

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

bool MemoryFits(const void* memory, size_t size, size_t need, size_t align) {
  return memory != nullptr && size >= need && reinterpret_cast<uintptr_t>(memory) % align == 0;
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
  b->origin[0] = a.origin[0];
  b->origin[1] = a.origin[1];
  b->theta = a.theta;
  std::memcpy(b->trajectories, a.trajectories, sizeof b->trajectories);
  std::memcpy(b->probabilities, a.probabilities, sizeof b->probabilities);
}

template <int N>
void CopyDropped(int32_t num, const int64_t (&ids)[N], int32_t* out_num, int64_t* out_ids) {
  *out_num = num;
  for (int i = 0; i < num && i < N; ++i) out_ids[i] = ids[i];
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
struct sharp_world_engine {
  engine::WorldEngine<CWorldCfg> engine;
  sharp::WeightBlob blob;
  sharp::PackedWeights pack;
  scene::SceneInput scene;
  engine::WorldStepResult<CWorldCfg, SHARP_WORLD_MAX_TARGETS> result;
};

struct sharp_ma_engine {
  engine::MultiAgentWorldEngine<CMaCfg> engine;
  sharp::WeightBlob blob;
  sharp::PackedWeights pack;
  scene::SceneInput scene;
  engine::MultiAgentStepResult<CMaCfg> result;
};

namespace {

// pack null: no companion, the GEMMs pack their panels on the fly (the public
// *_init_packed refuse a null pack before they get here).
template <class E, class Options>
sharp_status Init(void* memory, size_t memory_size, const void* blob, size_t blob_size, const void* pack,
                  size_t pack_size, const sharp_engine_options* options, E** out, const sharp::ModelConfig& config) {
  if (out == nullptr) return SHARP_STATUS_INVALID_ARGUMENT;
  *out = nullptr;
  if (!MemoryFits(memory, memory_size, sizeof(E), alignof(E))) return SHARP_STATUS_INVALID_ARGUMENT;
  E* e = new (memory) E;  // placement: the caller's memory, no heap
  *out = e;
  Status s = sharp::LoadWeightBlob(blob, blob_size, config, &e->blob);
  if (s != Status::kOk) return static_cast<sharp_status>(s);
  sharp::model::WeightPanels panels;
  if (pack != nullptr) {
    s = sharp::LoadPackedWeights(pack, pack_size, e->blob, &e->pack);
    if (s != Status::kOk) return static_cast<sharp_status>(s);
    panels.companion = &e->pack;
  }
  Options o;
  if (options != nullptr) {
    o.slot_retention_s = options->slot_retention_s;
    o.max_time_jump_s = options->max_time_jump_s;
  }
  s = e->engine.Init(e->blob, panels, o);
  return static_cast<sharp_status>(s);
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

// Converts the scene, steps, and copies the step-level fields; copy_rows
// copies the engine's own part of the result.
template <class E, class CResult, class CopyRows>
sharp_status Step(E* e, const sharp_scene_input* scene, CResult* result, CopyRows copy_rows) {
  if (e == nullptr || scene == nullptr || result == nullptr) return SHARP_STATUS_INVALID_ARGUMENT;
  ToScene(*scene, &e->scene);
  const Status s = e->engine.Step(e->scene, &e->result);
  CopyStepHeader(e->result, result);
  copy_rows(e->result, result);
  return static_cast<sharp_status>(s);
}

}  // namespace

extern "C" {

const char* sharp_status_name(sharp_status status) {
  switch (status) {
#define SHARP_C_NAME(c, cpp) \
  case c:                    \
    return #c;
    SHARP_C_STATUSES(SHARP_C_NAME)
#undef SHARP_C_NAME
    default:
      return "SHARP_STATUS_UNKNOWN";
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

void sharp_world_engine_reset(sharp_world_engine* e) {
  if (e != nullptr) e->engine.Reset();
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

void sharp_ma_engine_reset(sharp_ma_engine* e) {
  if (e != nullptr) e->engine.Reset();
}

}  // extern "C"
