/* sharp/c/sharp.h: the C99 API of sharp-embedded over the world-frame engines.
 *
 * For C and AUTOSAR code bases that cannot include the C++ headers. It wraps
 * the two world-frame engines at fixed capacities (below): sharp_world_engine
 * is WorldEngine<Av2WorldDefault> (single-agent AV2, 64 agents / 256 lanes,
 * 16 target streams, up to 16 targets per step), sharp_ma_engine is
 * MultiAgentWorldEngine<Av2MaDefault> (8 rows). Plain C structs with
 * fixed-width fields only (no bool, no enum-typed fields). Memory and the
 * weight file (the single-file panel form, or a blob and its companion file)
 * are the caller's; no call allocates or throws.
 * Not thread-safe per engine; different engines may step concurrently.
 * Every call returns a sharp_status (the values of sharp::Status): what each
 * means, which calls return it and the order of the checks are
 * docs/robustness.md (this API's own: section 7.8). The guide, with the
 * calls in order and the memory they need: docs/c_api.md.
 */
#ifndef SHARP_C_SHARP_H_
#define SHARP_C_SHARP_H_

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* ---------------------------------------------------------------- statuses */

/* A status is an int32_t holding one of the enumerators below (not the enum
 * type itself: -fshort-enums would change its size). */
typedef int32_t sharp_status;

enum sharp_status_code {
  /* generic */
  SHARP_STATUS_OK = 0,
  SHARP_STATUS_INVALID_ARGUMENT = 1,
  /* weight blob */
  SHARP_STATUS_BLOB_MISALIGNED = 100,
  SHARP_STATUS_BLOB_TRUNCATED = 101,
  SHARP_STATUS_BLOB_BAD_MAGIC = 102,
  SHARP_STATUS_BLOB_WRONG_ENDIANNESS = 103,
  SHARP_STATUS_BLOB_BAD_HEADER = 104,
  SHARP_STATUS_BLOB_UNSUPPORTED_VERSION = 105,
  SHARP_STATUS_BLOB_CRC_MISMATCH = 106,
  SHARP_STATUS_BLOB_CONFIG_MISMATCH = 107,
  SHARP_STATUS_BLOB_BAD_TENSOR_ENTRY = 108,
  SHARP_STATUS_BLOB_MISALIGNED_OFFSET = 109,
  SHARP_STATUS_BLOB_OFFSET_OUT_OF_BOUNDS = 110,
  SHARP_STATUS_BLOB_OFFSET_OVERLAP = 111,
  SHARP_STATUS_BLOB_UNEXPECTED_TENSOR = 112,
  SHARP_STATUS_BLOB_DUPLICATE_TENSOR = 113,
  SHARP_STATUS_BLOB_TENSOR_DTYPE_MISMATCH = 114,
  SHARP_STATUS_BLOB_TENSOR_SHAPE_MISMATCH = 115,
  SHARP_STATUS_BLOB_TENSOR_MISSING = 116,
  SHARP_STATUS_BLOB_LAYOUT_MISMATCH = 117,
  SHARP_STATUS_BLOB_VARIANT_MISMATCH = 118,
  SHARP_STATUS_BLOB_TRAILING_BYTES = 119,
  SHARP_STATUS_BLOB_SIZE_MISMATCH = 120,
  SHARP_STATUS_BLOB_PANEL_FORM = 121,
  /* model step */
  SHARP_STATUS_STEP_NOT_INITIALIZED = 200,
  SHARP_STATUS_STEP_BAD_STREAM = 201,
  SHARP_STATUS_STEP_BAD_AGENT_COUNT = 202,
  SHARP_STATUS_STEP_BAD_LANE_COUNT = 203,
  SHARP_STATUS_STEP_FOCAL_AGENT_INVALID = 204,
  SHARP_STATUS_STEP_NO_VALID_LANE = 205,
  SHARP_STATUS_STEP_AGENT_WITHOUT_VALID_STEP = 206,
  SHARP_STATUS_STEP_BAD_AGENT_TYPE = 207,
  SHARP_STATUS_STEP_NON_FINITE_INPUT = 208,
  SHARP_STATUS_STEP_TIMESTAMP_NOT_INCREASING = 209,
  SHARP_STATUS_STEP_TIMESTAMP_GAP_TOO_LARGE = 210,
  SHARP_STATUS_STEP_BAD_ROW_COUNT = 211,
  SHARP_STATUS_STEP_NON_FINITE_OUTPUT = 212,
  /* scene input and preprocessing */
  SHARP_STATUS_SCENE_TOO_MANY_TRACKS = 300,
  SHARP_STATUS_SCENE_TOO_MANY_LANES = 301,
  SHARP_STATUS_SCENE_TOO_MANY_TARGETS = 302,
  SHARP_STATUS_SCENE_NON_FINITE = 303,
  SHARP_STATUS_SCENE_BAD_OBJECT_TYPE = 304,
  SHARP_STATUS_SCENE_DUPLICATE_TRACK_ID = 305,
  SHARP_STATUS_SCENE_DEGENERATE_LANE = 306,
  SHARP_STATUS_SCENE_NO_LANES = 307,
  SHARP_STATUS_SCENE_TARGET_NOT_FOUND = 308,
  SHARP_STATUS_SCENE_TARGET_NOT_OBSERVED = 309,
  SHARP_STATUS_SCENE_HEADING_OUT_OF_RANGE = 310,
  SHARP_STATUS_SCENE_NOT_PREPARED = 311,
  SHARP_STATUS_SCENE_TIME_OUT_OF_RANGE = 312,
  SHARP_STATUS_SCENE_BAD_TRACK = 313,
  SHARP_STATUS_SCENE_LANE_OUT_OF_RANGE = 314,
  /* world-frame engines */
  SHARP_STATUS_ENGINE_DUPLICATE_TARGET_ID = 400,
  SHARP_STATUS_ENGINE_SLOTS_FULL = 401,
  SHARP_STATUS_ENGINE_BAD_OPTIONS = 402,
  SHARP_STATUS_ENGINE_RESULT_TOO_SMALL = 403,
  SHARP_STATUS_ENGINE_CLOCK_JUMP = 404,
  SHARP_STATUS_ENGINE_MEMORY_MISALIGNED = 405, /* init: memory not aligned to SHARP_*_ENGINE_ALIGN */
  SHARP_STATUS_ENGINE_MEMORY_TOO_SMALL = 406,  /* init: memory_size below SHARP_*_ENGINE_SIZE */
  SHARP_STATUS_ENGINE_BAD_HANDLE = 407,        /* step/reset: not what a successful init returned */
  /* build configuration */
  SHARP_STATUS_BUILD_CONFIG_MISMATCH = 500,
  /* packed weight panels (docs/packed_weights.md) */
  SHARP_STATUS_PACK_MISALIGNED = 600,
  SHARP_STATUS_PACK_TRUNCATED = 601,
  SHARP_STATUS_PACK_BAD_MAGIC = 602,
  SHARP_STATUS_PACK_WRONG_ENDIANNESS = 603,
  SHARP_STATUS_PACK_BAD_HEADER = 604,
  SHARP_STATUS_PACK_UNSUPPORTED_VERSION = 605,
  SHARP_STATUS_PACK_CRC_MISMATCH = 606,
  SHARP_STATUS_PACK_BLOB_MISMATCH = 607,
  SHARP_STATUS_PACK_PANEL_MISMATCH = 608,
  SHARP_STATUS_PACK_BAD_ENTRY = 609,
  SHARP_STATUS_PACK_TENSOR_MISSING = 610,
  SHARP_STATUS_PACK_BUFFER_TOO_SMALL = 611, /* the C++ buffer form only, never from this API */
  /* the CPU: no kernel set of this library runs on it */
  SHARP_STATUS_KERNEL_SET_UNSUPPORTED = 700,
};

/* "SHARP_STATUS_BLOB_CRC_MISMATCH" for SHARP_STATUS_BLOB_CRC_MISMATCH, ...;
 * "SHARP_STATUS_UNKNOWN" for a value that is none of them. Never NULL. */
const char* sharp_status_name(sharp_status status);

/* One or two sentences: what happened and what the caller should do (the
 * table of docs/integration.md section 4). Never NULL; a value that is no
 * status gets a sentence saying so. */
const char* sharp_status_description(sharp_status status);

/* ------------------------------------------------------------- capacities */

#define SHARP_HISTORY_FRAMES 10   /* frames of one observation window (1 s at 10 Hz) */
#define SHARP_LANE_POINTS 20      /* centerline points of a lane segment */
#define SHARP_MAX_TRACKS 128      /* tracks per scene */
#define SHARP_MAX_LANES 512       /* lane segments per scene */
#define SHARP_MAX_TARGETS 64      /* target ids per scene */
#define SHARP_NUM_MODES 6         /* K: trajectories per target */
#define SHARP_FUTURE_STEPS 100    /* T_f: points per trajectory (0.1 s apart) */
#define SHARP_MAX_AGENTS 64       /* agent tokens per target, the target included */
#define SHARP_MAX_OTHERS (SHARP_MAX_AGENTS - 1)
#define SHARP_WORLD_SLOTS 16      /* target streams a sharp_world_engine keeps */
#define SHARP_WORLD_MAX_TARGETS 16 /* targets per sharp_world_engine step (result rows) */
#define SHARP_MA_MAX_ROWS 8       /* agents predicted jointly by a sharp_ma_engine */

/* ------------------------------------------- engine memory, at compile time */

/* Bytes and alignment of the memory each engine's init needs, so a static
 * buffer or a linker section can be sized without running the library:
 *
 *   static unsigned char memory[SHARP_WORLD_ENGINE_SIZE]
 *       __attribute__((aligned(SHARP_WORLD_ENGINE_ALIGN)));
 *
 * The library is compiled against these values (static_asserts against its
 * engines' sizeof/alignof), so a library and a header that disagree cannot
 * be built together; sharp_*_engine_size() and _alignment() return the same.
 * The engines hold pointers, so the sizes depend on the data model. */
#if UINTPTR_MAX == 0xFFFFFFFFFFFFFFFFu /* LP64: x86-64, AArch64 */
#define SHARP_WORLD_ENGINE_SIZE 14855936u
#define SHARP_MA_ENGINE_SIZE 14079936u
#elif UINTPTR_MAX == 0xFFFFFFFFu /* ILP32: armhf */
#define SHARP_WORLD_ENGINE_SIZE 14852352u
#define SHARP_MA_ENGINE_SIZE 14075968u
#endif
#define SHARP_WORLD_ENGINE_ALIGN 64u
#define SHARP_MA_ENGINE_ALIGN 64u

/* --------------------------------------------------------------- the scene */

/* AV2 object types (sharp::scene::ObjectType). */
enum sharp_object_type {
  SHARP_OBJECT_VEHICLE = 0,
  SHARP_OBJECT_PEDESTRIAN = 1,
  SHARP_OBJECT_MOTORCYCLIST = 2,
  SHARP_OBJECT_CYCLIST = 3,
  SHARP_OBJECT_BUS = 4,
  SHARP_OBJECT_STATIC = 5,
  SHARP_OBJECT_BACKGROUND = 6,
  SHARP_OBJECT_CONSTRUCTION = 7,
  SHARP_OBJECT_RIDERLESS_BICYCLE = 8,
  SHARP_OBJECT_UNKNOWN = 9
};

/* One frame of one track, world frame (sharp::scene::TrackFrame). Values of
 * a frame with valid == 0 are never read. */
typedef struct sharp_track_frame {
  /* cppcheck-suppress misra-c2012-12.3 ; two declarators, not the comma operator */
  double x, y;      /* metres, box centre */
  double heading;   /* radians, counter-clockwise from world +x */
  /* cppcheck-suppress misra-c2012-12.3 ; two declarators, not the comma operator */
  double vx, vy;    /* m/s */
  int32_t valid;    /* nonzero: observed in this frame */
} sharp_track_frame;

typedef struct sharp_track {
  int64_t id;       /* unique in the scene, stable over time (0 for the ego, as AV2's "AV") */
  int32_t type;     /* a sharp_object_type; another value refuses the step */
  sharp_track_frame frames[SHARP_HISTORY_FRAMES]; /* [0] oldest, [9] current */
} sharp_track;

typedef struct sharp_lane_segment {
  int64_t id;       /* the integrator's bookkeeping only */
  double centerline[SHARP_LANE_POINTS][2]; /* world frame, direction of travel */
} sharp_lane_segment;

/* sharp::scene::SceneInput: about 230 KB, keep it in static storage. */
typedef struct sharp_scene_input {
  double time_s;    /* end of the window on the stream clock (keep it small: float32 inside) */
  int32_t num_tracks;
  sharp_track tracks[SHARP_MAX_TRACKS];
  int32_t num_lanes;
  sharp_lane_segment lanes[SHARP_MAX_LANES];
  int32_t num_targets; /* world engine: targets; MA engine: rows, row 0 the reference agent */
  int64_t target_ids[SHARP_MAX_TARGETS];
} sharp_scene_input;

/* -------------------------------------------------------------- options */

/* sharp::engine::WorldEngineOptions / MultiAgentEngineOptions. */
typedef struct sharp_engine_options {
  double slot_retention_s; /* default 3 s, range [0, 10] */
  double max_time_jump_s;  /* default 60 s, range (0, 262144] */
} sharp_engine_options;

sharp_engine_options sharp_engine_default_options(void);

/* ---------------------------------------------------- per-block timing marks */

/* sharp::TimedBlock: the blocks of a step an engine marks at their start and
 * end (docs/integration.md section 3 lists them). An int32_t holding one of
 * these values, as sharp_status. */
typedef int32_t sharp_timed_block;

enum sharp_timed_block_code {
  /* world-frame engines: the first two in both, the rest the world engine's */
  SHARP_BLOCK_WORLD_STEP = 0,         /* a whole step, validation included */
  SHARP_BLOCK_PREPARE_SCENE = 1,      /* scene checks and the per-step track table */
  SHARP_BLOCK_PREPROCESS_TARGET = 2,  /* one target's model input (row = its result row) */
  SHARP_BLOCK_TARGET_BATCH = 3,       /* the model steps of a batch of targets */
  SHARP_BLOCK_WORLD_FRAME = 4,        /* one target's outputs to the world frame */
  /* one model step of one stream, in order */
  SHARP_BLOCK_MODEL_STEP = 10,
  SHARP_BLOCK_ENCODERS = 11,
  SHARP_BLOCK_TARGET_CENTRIC_ENCODER = 12,
  SHARP_BLOCK_CONTEXT_STREAMER = 13,
  SHARP_BLOCK_SCENE_ENCODER = 14,
  SHARP_BLOCK_MULTIMODAL_DECODER = 15,
  SHARP_BLOCK_AUXILIARY_PREDICTOR = 16,
  SHARP_BLOCK_TRAJECTORY_RELAY = 17,
  SHARP_BLOCK_OUTPUTS = 18,
  /* the multi-agent model */
  SHARP_BLOCK_CONSISTENCY_MODULE = 20
};

/* sharp::TimingMark: one block boundary. */
typedef struct sharp_timing_mark {
  int32_t block;   /* a sharp_timed_block */
  int32_t end;     /* 0: the block starts; 1: it has ended */
  int32_t row;     /* world engines: the target's result row; -1 where none */
  int32_t stream;  /* model blocks: the model stream; -1 where none */
  int32_t worker;  /* the worker running the block: always 0 here (the C API steps on the caller) */
} sharp_timing_mark;

/* Called at the start and the end of every block of a step, on the thread
 * that calls step, with the mark valid for the call only. It runs inside the
 * step: it must not call the engine, should be short and bounded (read a
 * clock, store the mark), and its own time is inside every enclosing block.
 * Marks never change results. */
typedef void (*sharp_timing_fn)(void* ctx, const sharp_timing_mark* mark);

/* "SHARP_BLOCK_SCENE_ENCODER" for SHARP_BLOCK_SCENE_ENCODER, ...;
 * "SHARP_BLOCK_UNKNOWN" for a value that is none of them. Never NULL. */
const char* sharp_timed_block_name(sharp_timed_block block);

/* ------------------------------------------------ single-agent world engine */

/* Per target (sharp::engine::WorldTargetResult at 64 agents). */
typedef struct sharp_world_target_result {
  int64_t track_id;
  int32_t status;          /* sharp_status; SHARP_STATUS_OK: the fields below are valid */
  int32_t slot;            /* its slot after the step, -1 if none */
  int32_t new_stream;      /* this prediction was its stream's first */
  int32_t evicted;         /* it took the slot of evicted_track_id */
  int64_t evicted_track_id;
  int32_t truncated;       /* more agents or lanes passed the official rules than the model holds */
  int32_t num_outliers;    /* other agents left out by the lane-outlier rule (not within 5 m of a lane) */
  double origin[2];        /* the focal frame the model used */
  double theta;
  double trajectories[SHARP_NUM_MODES][SHARP_FUTURE_STEPS][2]; /* world frame, metres */
  float probabilities[SHARP_NUM_MODES];
  int32_t num_others;      /* the other agents the model saw */
  int64_t other_track_ids[SHARP_MAX_OTHERS];
  double others[SHARP_MAX_OTHERS][SHARP_FUTURE_STEPS][2];
} sharp_world_target_result;

/* About 1.7 MB: static storage. */
typedef struct sharp_world_step_result {
  int32_t status;          /* step-level status (also the step call's return value) */
  double time_s;
  int32_t num_targets;     /* rows filled (0 when the step was refused) */
  int32_t num_dropped;     /* tracks dropped as non-finite or implausible */
  int64_t dropped_track_ids[SHARP_MAX_TRACKS];
  sharp_world_target_result targets[SHARP_WORLD_MAX_TARGETS]; /* row i: target_ids[i] */
} sharp_world_step_result;

typedef struct sharp_world_engine sharp_world_engine; /* opaque; lives in the caller's memory */

size_t sharp_world_engine_size(void);      /* SHARP_WORLD_ENGINE_SIZE, at run time */
size_t sharp_world_engine_alignment(void); /* SHARP_WORLD_ENGINE_ALIGN, at run time */

/* Places an engine in `memory` and initialises it from the weight file (a
 * single-agent AV2 model with the same-instance bias): the single-file panel
 * form (`codegen/sharp-pack --single-file blob.bin weights.bin`, the form to
 * deploy: the matrix products read its panels in place, nothing is copied) or
 * a plain blob (the products then pack their panels on every step; same
 * bits). Either may be read-only memory or flash, 64-byte aligned, resident
 * and unchanged while the engine is used; blob_size is its exact length.
 * `options` NULL: the defaults. *engine is the engine when the call returns
 * SHARP_STATUS_OK and NULL after every failure: SHARP_STATUS_INVALID_ARGUMENT
 * (memory or engine NULL), SHARP_STATUS_ENGINE_MEMORY_MISALIGNED (memory not
 * SHARP_WORLD_ENGINE_ALIGN-aligned), SHARP_STATUS_ENGINE_MEMORY_TOO_SMALL
 * (memory_size < SHARP_WORLD_ENGINE_SIZE), then the weight file's and the
 * options' refusals (SHARP_STATUS_BLOB_*, SHARP_STATUS_ENGINE_BAD_OPTIONS).
 * Calling init again on the same memory starts a fresh engine. The handle is
 * only valid at the address init placed it: a copy of the memory elsewhere,
 * or memory no successful init wrote, is refused with
 * SHARP_STATUS_ENGINE_BAD_HANDLE by step and reset. */
sharp_status sharp_world_engine_init(void* memory, size_t memory_size, const void* blob, size_t blob_size,
                                     const sharp_engine_options* options, sharp_world_engine** engine);

/* As sharp_world_engine_init, with the blob's companion file of packed weight
 * panels (`codegen/sharp-pack blob.bin blob.pack`; docs/packed_weights.md):
 * the engine's matrix products read the panels in `pack` instead of packing
 * them on every step (same bits, faster steps; nothing is copied). `pack`
 * (pack_size bytes, the file's exact length) must be 64-byte aligned and,
 * like the blob, stay resident and unchanged while the engine is used; it may
 * be read-only memory or flash. pack NULL: SHARP_STATUS_INVALID_ARGUMENT
 * (without a companion call sharp_world_engine_init). A refused companion
 * is SHARP_STATUS_PACK_* (misaligned, truncated, corrupt, made from another
 * blob, a matrix missing); a single-file panel form as `blob` is
 * SHARP_STATUS_BLOB_PANEL_FORM (it holds its panels: pass it alone to
 * sharp_world_engine_init). *engine is NULL after every failure. */
sharp_status sharp_world_engine_init_packed(void* memory, size_t memory_size, const void* blob, size_t blob_size,
                                            const void* pack, size_t pack_size, const sharp_engine_options* options,
                                            sharp_world_engine** engine);

/* One step: the targets are scene->target_ids (at most SHARP_WORLD_MAX_TARGETS,
 * else SHARP_STATUS_ENGINE_RESULT_TOO_SMALL). Returns result->status. A step
 * can return SHARP_STATUS_OK while a target failed: check every row's status
 * (e.g. SHARP_STATUS_ENGINE_SLOTS_FULL, SHARP_STATUS_SCENE_TARGET_NOT_FOUND).
 * A handle no successful init returned at this address:
 * SHARP_STATUS_ENGINE_BAD_HANDLE, with result->status set and no rows. */
sharp_status sharp_world_engine_step(sharp_world_engine* engine, const sharp_scene_input* scene,
                                     sharp_world_step_result* result);

/* Forgets every stream, slot and the clock (after a real clock discontinuity).
 * SHARP_STATUS_INVALID_ARGUMENT for NULL, SHARP_STATUS_ENGINE_BAD_HANDLE for
 * a handle no successful init returned (nothing is touched then). */
sharp_status sharp_world_engine_reset(sharp_world_engine* engine);

/* Sets the engine's timing hook: fn(ctx, mark) at every block boundary of
 * every later step (fn NULL: off, the default after init; off costs one
 * branch per boundary). The C++ engine's SetTimingHook (sharp/timing_hook.h).
 * SHARP_STATUS_INVALID_ARGUMENT for engine NULL, SHARP_STATUS_ENGINE_BAD_HANDLE
 * for a handle no successful init returned (nothing is touched then). */
sharp_status sharp_world_engine_set_timing_hook(sharp_world_engine* engine, sharp_timing_fn fn, void* ctx);

/* ------------------------------------------------- multi-agent world engine */

typedef struct sharp_ma_row_result {
  int64_t track_id;
  int32_t status;
  int32_t slot;
  int32_t new_stream;
  int32_t evicted;
  int64_t evicted_track_id;
  int32_t truncated;
  int32_t num_outliers;    /* as in sharp_world_target_result */
  double origin[2];
  double theta;
  double trajectories[SHARP_NUM_MODES][SHARP_FUTURE_STEPS][2]; /* its single-agent modes */
  float probabilities[SHARP_NUM_MODES];
} sharp_ma_row_result;

typedef struct sharp_ma_world {
  float probability;       /* softmax over the K worlds */
  float logit;
  double trajectories[SHARP_MA_MAX_ROWS][SHARP_FUTURE_STEPS][2]; /* row r, world frame */
} sharp_ma_world;

typedef struct sharp_ma_step_result {
  int32_t status;
  double time_s;
  int32_t num_rows;
  int32_t bad_row;         /* first refused row, -1 if none */
  int32_t num_dropped;
  int64_t dropped_track_ids[SHARP_MAX_TRACKS];
  sharp_ma_row_result rows[SHARP_MA_MAX_ROWS];
  sharp_ma_world worlds[SHARP_NUM_MODES];
} sharp_ma_step_result;

typedef struct sharp_ma_engine sharp_ma_engine;

size_t sharp_ma_engine_size(void);      /* SHARP_MA_ENGINE_SIZE, at run time */
size_t sharp_ma_engine_alignment(void); /* SHARP_MA_ENGINE_ALIGN, at run time */
/* As sharp_world_engine_init, for a multi-agent model's single file or blob
 * (a single-agent one: SHARP_STATUS_BLOB_VARIANT_MISMATCH). */
sharp_status sharp_ma_engine_init(void* memory, size_t memory_size, const void* blob, size_t blob_size,
                                  const sharp_engine_options* options, sharp_ma_engine** engine);
/* As sharp_world_engine_init_packed, with the multi-agent blob's companion. */
sharp_status sharp_ma_engine_init_packed(void* memory, size_t memory_size, const void* blob, size_t blob_size,
                                         const void* pack, size_t pack_size, const sharp_engine_options* options,
                                         sharp_ma_engine** engine);
/* One step over the rows scene->target_ids[0 .. num_targets) (1..SHARP_MA_MAX_ROWS);
 * a bad row refuses the whole step (result->bad_row names it). */
sharp_status sharp_ma_engine_step(sharp_ma_engine* engine, const sharp_scene_input* scene,
                                  sharp_ma_step_result* result);
sharp_status sharp_ma_engine_reset(sharp_ma_engine* engine);
/* As sharp_world_engine_set_timing_hook (blocks: WORLD_STEP, PREPARE_SCENE,
 * the rows' model steps and CONSISTENCY_MODULE). */
sharp_status sharp_ma_engine_set_timing_hook(sharp_ma_engine* engine, sharp_timing_fn fn, void* ctx);

#ifdef __cplusplus
}
#endif

#endif /* SHARP_C_SHARP_H_ */
