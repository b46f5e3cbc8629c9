// Status codes of every fallible call in sharp-embedded.
//
// Nothing in core/ throws or aborts on bad input: each call returns one of
// these (TfLiteStatus style, but specific enough that a log line names the
// defect). What each means, which calls return it, what the caller should do
// and the order of every call's checks: docs/robustness.md (its status table
// is checked against this enum by tests/python/test_status_table.py). Values
// are stable: new codes are appended within their group. C programs use
// sharp/c/sharp.h, whose sharp_status holds the same values (static_asserts
// in core/src/c/sharp_c_api.cpp); add a code in both, in the description
// table core/src/status_table.h and in docs/robustness.md's table.
#pragma once

#include <cstdint>

namespace sharp {

enum class Status : int32_t {
  kOk = 0,
  kInvalidArgument = 1,  // null pointer or impossible argument

  // Weight blob (see docs/blob_format.md for the order of the checks).
  kBlobMisaligned = 100,        // blob base address not 64-byte aligned
  kBlobTruncated = 101,         // fewer bytes than the header or file_size says
  kBlobBadMagic = 102,
  kBlobWrongEndianness = 103,   // written on a machine of the other byte order
  kBlobBadHeader = 104,         // inconsistent sizes, counts, offsets or hashes
  kBlobUnsupportedVersion = 105,
  kBlobCrcMismatch = 106,
  kBlobConfigMismatch = 107,    // blob is for another model configuration
  kBlobBadTensorEntry = 108,    // malformed tensor-table entry
  kBlobMisalignedOffset = 109,  // tensor data not 64-byte aligned
  kBlobOffsetOutOfBounds = 110,
  kBlobOffsetOverlap = 111,
  kBlobUnexpectedTensor = 112,  // tensor the compiled model does not have
  kBlobDuplicateTensor = 113,
  kBlobTensorDtypeMismatch = 114,
  kBlobTensorShapeMismatch = 115,
  kBlobTensorMissing = 116,
  kBlobLayoutMismatch = 117,    // layout hash differs although every entry matched
  kBlobVariantMismatch = 118,   // single-agent blob for a multi-agent engine or vice versa
  kBlobTrailingBytes = 119,     // more bytes than file_size says (pass the blob's exact size)
  kBlobSizeMismatch = 120,      // blob's model sizes (D, heads, K, T_f, T_h, depths, ... a size
                                // key) differ from the engine's: a blob of another preset or size set
  kBlobPanelForm = 121,         // the single-file panel form where the plain blob is needed: given
                                // with a companion file or a panel buffer (it holds its own panels)

  // Model step (SharpModel::Step, sharp/model/sharp_model.h). A step that
  // returns any of these changed nothing: outputs and stream state untouched.
  kStepNotInitialized = 200,          // Step before a successful Init
  kStepBadStream = 201,               // stream index outside [0, kMaxStreams)
  kStepBadAgentCount = 202,           // num_agents outside [1, kMaxAgents]
  kStepBadLaneCount = 203,            // num_lanes outside [1, kMaxLanes]
  kStepFocalAgentInvalid = 204,       // agent row 0 is not key-valid
  kStepNoValidLane = 205,             // no key-valid lane (the official model yields NaN)
  kStepAgentWithoutValidStep = 206,   // a key-valid agent has no valid history step
  kStepBadAgentType = 207,            // a key-valid agent's type outside [0, actor_types)
  kStepNonFiniteInput = 208,          // NaN or infinity in a value the model reads
  kStepTimestampNotIncreasing = 209,  // timestamp not after the stream's previous step
  kStepTimestampGapTooLarge = 210,    // previous step too old: relay index past the horizon
                                      // (ResetStream, then step again)
  kStepBadRowCount = 211,             // multi-agent step: num_rows outside [1, kMaxRows]
  kStepNonFiniteOutput = 212,         // the network overflowed (NaN/Inf in an output or the new
                                      // memory): nothing returned, the memory not written
                                      // (multi-agent: the rows' streams are reset)

  // Scene input and preprocessing (sharp/scene/preprocess.h).
  kSceneTooManyTracks = 300,      // num_tracks outside 0..kMaxTracks
  kSceneTooManyLanes = 301,       // num_lanes outside 0..kMaxLanes
  kSceneTooManyTargets = 302,     // num_targets outside 0..kMaxTargets
  kSceneNonFinite = 303,          // NaN/Inf (or beyond float32 range) in a value that is read
  kSceneBadObjectType = 304,      // object type outside the AV2 enum
  kSceneDuplicateTrackId = 305,
  kSceneDegenerateLane = 306,     // centerline points 9 and 10 coincide: lane direction undefined
  kSceneNoLanes = 307,            // no lane segment at all, or none inside the target's box
  kSceneTargetNotFound = 308,     // target id is not among the tracks
  kSceneTargetNotObserved = 309,  // target not valid in the window's last frame
  kSceneHeadingOutOfRange = 310,  // target heading |theta| >= 125 rad
  kSceneNotPrepared = 311,        // PreprocessTarget on a PreparedScene that PrepareScene did not fill
  kSceneTimeOutOfRange = 312,     // |time_s| > scene::kMaxTimeS: the float32 clock no longer resolves a frame
  kSceneBadTrack = 313,           // target-level: the target's track has a non-finite or implausible
                                  // value in a valid frame (scene_input.h limits); it was dropped
  kSceneLaneOutOfRange = 314,     // a lane point beyond scene::kMaxWorldCoordinateM

  // World-frame engine (sharp/engine/world_engine.h). Step-level codes reject
  // the whole step and change nothing; target-level codes (in a target's row of
  // the result) leave that target's stream and slot untouched.
  kEngineDuplicateTargetId = 400,  // step-level: a track id twice in SceneInput::target_ids
  kEngineSlotsFull = 401,          // target-level: new track id, no free slot, and every slot
                                   // holds a track that is a target of this step (none evicted)
  kEngineBadOptions = 402,         // Init: engine options out of range (retention or max clock jump;
                                   // docs/robustness.md)
  kEngineResultTooSmall = 403,     // step-level: more targets than the WorldStepResult has rows
  kEngineClockJump = 404,          // step-level: time_s more than max_time_jump_s after the previous
                                   // accepted step (after a real discontinuity: Reset(), then step)
  // The C API's engine memory and handles (sharp/c/sharp.h).
  kEngineMemoryMisaligned = 405,   // init: memory not aligned to the engine's alignment
  kEngineMemoryTooSmall = 406,     // init: memory smaller than the engine
  kEngineBadHandle = 407,          // step/reset: not the handle of a successful init at this address

  // Build configuration (sharp/build_fingerprint.h), at Init.
  kBuildConfigMismatch = 500,  // the application was compiled with value-changing float flags
                               // (-ffast-math, FMA contraction), another data model or the
                               // headers of another release than the library it links

  // Packed weight panels, the blob's companion file (sharp/blob/packed_weights.h,
  // docs/packed_weights.md), and the integrator's packing buffer (Init).
  kPackMisaligned = 600,          // base address not 64-byte aligned
  kPackTruncated = 601,           // fewer bytes than the header or file_size says
  kPackBadMagic = 602,
  kPackWrongEndianness = 603,     // written on a machine of the other byte order
  kPackBadHeader = 604,           // inconsistent sizes, counts or offsets, or trailing bytes
  kPackUnsupportedVersion = 605,
  kPackCrcMismatch = 606,
  kPackBlobMismatch = 607,        // made from another blob (CRC, size or layout hash differ)
  kPackPanelMismatch = 608,       // packed for another panel width than this build's kGemmPanel
  kPackBadEntry = 609,            // malformed table entry (name, size, offset, overlap)
  kPackTensorMissing = 610,       // a weight matrix the model multiplies with is absent or of another shape
  kPackBufferTooSmall = 611,      // Init: the integrator's packing buffer is null or too small

  // The CPU (sharp/ops/kernel_set.h), at Init.
  kKernelSetUnsupported = 700,  // no kernel set compiled into this library runs on this CPU
                                // (a fixed-set build, -DSHARP_KERNELS=avx2|avx512, on a CPU without it)
};

// Stable, human-readable name ("kBlobCrcMismatch"); never null.
const char* StatusName(Status status);

// One or two sentences: what happened and what the caller should do. Never
// null; a value that is no status gets a sentence saying so.
const char* StatusDescription(Status status);

inline bool Ok(Status s) { return s == Status::kOk; }

}  // namespace sharp
