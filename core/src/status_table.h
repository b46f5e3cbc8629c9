// The one table of statuses: C++ name, C name and description of each.
//
// StatusName / StatusDescription (status.cpp), sharp_status_name /
// sharp_status_description and the C-equals-C++ static_asserts
// (c/sharp_c_api.cpp) expand it; codegen/tools/gen_status_docs.py reads it to
// write docs/integration.md section 4. A description is one or two
// sentences: what happened, then what the caller should do.
#pragma once

// clang-format off
#define SHARP_STATUS_TABLE(X) \
  X(kOk, SHARP_STATUS_OK, \
    "The call succeeded. After an engine step, still check each row's own status.") \
  X(kInvalidArgument, SHARP_STATUS_INVALID_ARGUMENT, \
    "A null pointer or an impossible argument (a null result or scene, a blob not loaded, one stream twice). " \
    "An integration bug: fix the caller and run the fallback predictor meanwhile.") \
  X(kBlobMisaligned, SHARP_STATUS_BLOB_MISALIGNED, \
    "The weight blob does not start at a 64-byte aligned address. " \
    "Place it at a 64-byte boundary (alignas(64), or the linker script).") \
  X(kBlobTruncated, SHARP_STATUS_BLOB_TRUNCATED, \
    "The weight blob has fewer bytes than its header or file_size says. " \
    "The file is incomplete: copy it again and pass its full size.") \
  X(kBlobBadMagic, SHARP_STATUS_BLOB_BAD_MAGIC, \
    "The bytes are not a SHARP weight blob. Pass the file made by sharp-convert.") \
  X(kBlobWrongEndianness, SHARP_STATUS_BLOB_WRONG_ENDIANNESS, \
    "The weight blob was written for the other byte order. Use a blob written for this machine's byte order.") \
  X(kBlobBadHeader, SHARP_STATUS_BLOB_BAD_HEADER, \
    "The weight blob's header has inconsistent sizes, counts, offsets or hashes. " \
    "The file is corrupt or hand-edited: convert the checkpoint again.") \
  X(kBlobUnsupportedVersion, SHARP_STATUS_BLOB_UNSUPPORTED_VERSION, \
    "The weight blob has a format version this library does not read. Convert with this release's sharp-convert.") \
  X(kBlobCrcMismatch, SHARP_STATUS_BLOB_CRC_MISMATCH, \
    "The weight blob's CRC-32 does not match: it was damaged in storage or transfer. " \
    "Copy the file again and check the flash image.") \
  X(kBlobConfigMismatch, SHARP_STATUS_BLOB_CONFIG_MISMATCH, \
    "The weight blob is for another model configuration (preset, biased interaction, frame rate or radius). " \
    "Use the blob of the engine's configuration.") \
  X(kBlobBadTensorEntry, SHARP_STATUS_BLOB_BAD_TENSOR_ENTRY, \
    "A tensor-table entry of the weight blob is malformed. The file is corrupt: convert it again.") \
  X(kBlobMisalignedOffset, SHARP_STATUS_BLOB_MISALIGNED_OFFSET, \
    "A tensor of the weight blob is not 64-byte aligned in the file. The file is corrupt: convert it again.") \
  X(kBlobOffsetOutOfBounds, SHARP_STATUS_BLOB_OFFSET_OUT_OF_BOUNDS, \
    "A tensor of the weight blob lies outside its data section. The file is corrupt: convert it again.") \
  X(kBlobOffsetOverlap, SHARP_STATUS_BLOB_OFFSET_OVERLAP, \
    "Two tensors of the weight blob overlap. The file is corrupt: convert it again.") \
  X(kBlobUnexpectedTensor, SHARP_STATUS_BLOB_UNEXPECTED_TENSOR, \
    "The weight blob has a tensor the compiled model does not have. It is a blob of another model: use the matching one.") \
  X(kBlobDuplicateTensor, SHARP_STATUS_BLOB_DUPLICATE_TENSOR, \
    "The weight blob names a tensor twice. The file is corrupt: convert it again.") \
  X(kBlobTensorDtypeMismatch, SHARP_STATUS_BLOB_TENSOR_DTYPE_MISMATCH, \
    "A tensor of the weight blob is not float32. Convert with this release's sharp-convert.") \
  X(kBlobTensorShapeMismatch, SHARP_STATUS_BLOB_TENSOR_SHAPE_MISMATCH, \
    "A tensor of the weight blob has another shape than the compiled model's. " \
    "It is a blob of another model: use the matching one.") \
  X(kBlobTensorMissing, SHARP_STATUS_BLOB_TENSOR_MISSING, \
    "A tensor the compiled model needs is absent from the weight blob. " \
    "It is a blob of another model: use the matching one.") \
  X(kBlobLayoutMismatch, SHARP_STATUS_BLOB_LAYOUT_MISMATCH, \
    "The weight blob's layout hash differs although every tensor entry matched. " \
    "The file was tampered with: convert it again.") \
  X(kBlobVariantMismatch, SHARP_STATUS_BLOB_VARIANT_MISMATCH, \
    "A single-agent blob was given to a multi-agent engine or the other way round. Use the blob of the engine's variant.") \
  X(kBlobTrailingBytes, SHARP_STATUS_BLOB_TRAILING_BYTES, \
    "More bytes were passed than the weight blob's file_size (something follows its CRC). Pass the blob's exact size.") \
  X(kBlobSizeMismatch, SHARP_STATUS_BLOB_SIZE_MISMATCH, \
    "The weight blob's model sizes (D, heads, K, horizons, depths) differ from the engine's. " \
    "Use the blob of the engine's preset and sizes.") \
  X(kBlobPanelForm, SHARP_STATUS_BLOB_PANEL_FORM, \
    "The single-file panel form of the weights was given with a companion file or a panel buffer; it holds its own panels. " \
    "Pass the single file alone (plain init), or the plain blob with its companion.") \
  X(kStepNotInitialized, SHARP_STATUS_STEP_NOT_INITIALIZED, \
    "A step came before a successful Init, or after a failed one. Call Init and check its status first.") \
  X(kStepBadStream, SHARP_STATUS_STEP_BAD_STREAM, \
    "The stream index is outside [0, kMaxStreams). An integration bug: fix the caller.") \
  X(kStepBadAgentCount, SHARP_STATUS_STEP_BAD_AGENT_COUNT, \
    "The model input's num_agents is outside [1, kMaxAgents]. An integration bug: fix the model input.") \
  X(kStepBadLaneCount, SHARP_STATUS_STEP_BAD_LANE_COUNT, \
    "The model input's num_lanes is outside [1, kMaxLanes]. An integration bug: fix the model input.") \
  X(kStepFocalAgentInvalid, SHARP_STATUS_STEP_FOCAL_AGENT_INVALID, \
    "Agent row 0 of the model input, the focal agent, is not valid. Fix the model input.") \
  X(kStepNoValidLane, SHARP_STATUS_STEP_NO_VALID_LANE, \
    "The model input has no valid lane (the official model would return NaN). " \
    "No prediction for that input: use the fallback predictor.") \
  X(kStepAgentWithoutValidStep, SHARP_STATUS_STEP_AGENT_WITHOUT_VALID_STEP, \
    "A valid agent of the model input has no valid history step. Fix the model input's masks.") \
  X(kStepBadAgentType, SHARP_STATUS_STEP_BAD_AGENT_TYPE, \
    "A valid agent's type is outside the model's agent types. Fix the model input.") \
  X(kStepNonFiniteInput, SHARP_STATUS_STEP_NON_FINITE_INPUT, \
    "A value the model reads is NaN or infinite (or overflows in the target's frame). " \
    "Use the fallback for that target and log its inputs.") \
  X(kStepTimestampNotIncreasing, SHARP_STATUS_STEP_TIMESTAMP_NOT_INCREASING, \
    "The step's time is not after the previous accepted step's: a repeated or out-of-order cycle. " \
    "Skip it and keep the previous predictions.") \
  X(kStepTimestampGapTooLarge, SHARP_STATUS_STEP_TIMESTAMP_GAP_TOO_LARGE, \
    "The stream's previous step is too old for the trajectory relay (10.1 s or more on AV2). " \
    "Use the fallback for that target; at model level, reset the stream and step again.") \
  X(kStepBadRowCount, SHARP_STATUS_STEP_BAD_ROW_COUNT, \
    "A multi-agent step has a row count outside [1, kMaxRows]. An integration bug: give 1 to kMaxRows rows.") \
  X(kStepNonFiniteOutput, SHARP_STATUS_STEP_NON_FINITE_OUTPUT, \
    "The network overflowed on inputs far outside its training range; nothing was returned or stored. " \
    "Use the fallback for that target or scene; its stream continues from its last finite memory.") \
  X(kSceneTooManyTracks, SHARP_STATUS_SCENE_TOO_MANY_TRACKS, \
    "num_tracks is outside 0..kMaxTracks. No predictions this cycle: keep last cycle's (aged) or use the fallback.") \
  X(kSceneTooManyLanes, SHARP_STATUS_SCENE_TOO_MANY_LANES, \
    "num_lanes is outside 0..kMaxLanes. No predictions this cycle: keep last cycle's (aged) or use the fallback.") \
  X(kSceneTooManyTargets, SHARP_STATUS_SCENE_TOO_MANY_TARGETS, \
    "num_targets is outside 0..kMaxTargets. No predictions this cycle: keep last cycle's (aged) or use the fallback.") \
  X(kSceneNonFinite, SHARP_STATUS_SCENE_NON_FINITE, \
    "time_s, a lane point or a lane id is NaN, infinite or beyond float32. " \
    "This cycle's clock or map input is corrupt: skip the cycle and log which input.") \
  X(kSceneBadObjectType, SHARP_STATUS_SCENE_BAD_OBJECT_TYPE, \
    "A track's object type is outside the dataset's enum. Perception input is corrupt: skip the cycle and log the track.") \
  X(kSceneDuplicateTrackId, SHARP_STATUS_SCENE_DUPLICATE_TRACK_ID, \
    "Two tracks have the same id. Tracker input is corrupt: skip the cycle and fix the track ids.") \
  X(kSceneDegenerateLane, SHARP_STATUS_SCENE_DEGENERATE_LANE, \
    "A lane's direction is undefined (its two middle centerline points coincide). " \
    "A map defect: fix or remove that lane segment.") \
  X(kSceneNoLanes, SHARP_STATUS_SCENE_NO_LANES, \
    "No lane segment at all (step-level), or none within the target's 150 m box (target-level). " \
    "Step: the map input is missing; target: it is off the map, use the fallback for it.") \
  X(kSceneTargetNotFound, SHARP_STATUS_SCENE_TARGET_NOT_FOUND, \
    "A target id is not among the scene's tracks. No prediction for it: use the tracker's own extrapolation.") \
  X(kSceneTargetNotObserved, SHARP_STATUS_SCENE_TARGET_NOT_OBSERVED, \
    "The target is not observed in the window's last frame. No prediction for it: use the tracker's own extrapolation.") \
  X(kSceneHeadingOutOfRange, SHARP_STATUS_SCENE_HEADING_OUT_OF_RANGE, \
    "The target's heading is 125 rad or more in magnitude: garbage. " \
    "Do not trust that object's state: treat it conservatively.") \
  X(kSceneNotPrepared, SHARP_STATUS_SCENE_NOT_PREPARED, \
    "PreprocessTarget got a PreparedScene that PrepareScene did not fill. Call PrepareScene first and check its status.") \
  X(kSceneTimeOutOfRange, SHARP_STATUS_SCENE_TIME_OUT_OF_RANGE, \
    "|time_s| exceeds scene::kMaxTimeS, where the float32 clock no longer resolves a frame. " \
    "A glitch: skip the cycle; a real discontinuity: Reset and keep the stream clock small.") \
  X(kSceneBadTrack, SHARP_STATUS_SCENE_BAD_TRACK, \
    "The target's own track had a non-finite or implausible value and was dropped. " \
    "Do not trust that object's state: treat it conservatively (e.g. an enlarged occupancy).") \
  X(kSceneLaneOutOfRange, SHARP_STATUS_SCENE_LANE_OUT_OF_RANGE, \
    "A lane point lies beyond scene::kMaxWorldCoordinateM. Map input is corrupt: skip the cycle and log the lane.") \
  X(kEngineDuplicateTargetId, SHARP_STATUS_ENGINE_DUPLICATE_TARGET_ID, \
    "A track id appears twice in the step's target list. An integration bug: fix the target list.") \
  X(kEngineSlotsFull, SHARP_STATUS_ENGINE_SLOTS_FULL, \
    "A new target found no free stream slot, and no slot could be evicted. " \
    "Use the fallback for it; give the engine as many slots as targets you predict.") \
  X(kEngineBadOptions, SHARP_STATUS_ENGINE_BAD_OPTIONS, \
    "The engine options are out of range (slot retention or maximum clock jump). Fix the options.") \
  X(kEngineResultTooSmall, SHARP_STATUS_ENGINE_RESULT_TOO_SMALL, \
    "The step has more targets than the result has rows. Size the result to the target list, or give fewer targets.") \
  X(kEngineClockJump, SHARP_STATUS_ENGINE_CLOCK_JUMP, \
    "time_s is more than max_time_jump_s after the previous accepted step. " \
    "A glitch: skip the cycle; if every step is refused (a real discontinuity), Reset, then step.") \
  X(kEngineMemoryMisaligned, SHARP_STATUS_ENGINE_MEMORY_MISALIGNED, \
    "The engine memory given to a C API init is not aligned to the engine's alignment. " \
    "Align it to SHARP_*_ENGINE_ALIGN (64 bytes); malloc's 16 bytes are not enough.") \
  X(kEngineMemoryTooSmall, SHARP_STATUS_ENGINE_MEMORY_TOO_SMALL, \
    "The engine memory given to a C API init is smaller than the engine. Give SHARP_*_ENGINE_SIZE bytes.") \
  X(kEngineBadHandle, SHARP_STATUS_ENGINE_BAD_HANDLE, \
    "The C API engine handle is not one a successful init returned here (never initialised, a failed init, " \
    "another engine type, a copy, or overwritten). Use the handle of a successful init; after a failed init, init again.") \
  X(kBuildConfigMismatch, SHARP_STATUS_BUILD_CONFIG_MISMATCH, \
    "The application was compiled with value-changing float flags, another data model or another release's headers. " \
    "Rebuild it with the flags and headers of the library it links (the sharp::sharp CMake target).") \
  X(kPackMisaligned, SHARP_STATUS_PACK_MISALIGNED, \
    "The packed-weights file does not start at a 64-byte aligned address. Place it at a 64-byte boundary.") \
  X(kPackTruncated, SHARP_STATUS_PACK_TRUNCATED, \
    "The packed-weights file has fewer bytes than its header or file_size says. " \
    "The file is incomplete: copy it again and pass its full size.") \
  X(kPackBadMagic, SHARP_STATUS_PACK_BAD_MAGIC, \
    "The bytes are not a packed-weights file. Pass the file made by sharp-pack.") \
  X(kPackWrongEndianness, SHARP_STATUS_PACK_WRONG_ENDIANNESS, \
    "The packed-weights file was written for the other byte order. Pack again for this machine's byte order.") \
  X(kPackBadHeader, SHARP_STATUS_PACK_BAD_HEADER, \
    "The packed-weights file's header is inconsistent, or bytes follow its end. " \
    "Pass the file's exact size, or pack it again.") \
  X(kPackUnsupportedVersion, SHARP_STATUS_PACK_UNSUPPORTED_VERSION, \
    "The packed-weights file has a format version this library does not read. Pack again with this release's sharp-pack.") \
  X(kPackCrcMismatch, SHARP_STATUS_PACK_CRC_MISMATCH, \
    "The packed-weights file's CRC-32 does not match: it was damaged. Copy it again, or pack it again.") \
  X(kPackBlobMismatch, SHARP_STATUS_PACK_BLOB_MISMATCH, \
    "The packed-weights file was made from another blob than the one loaded. Pack the blob you load.") \
  X(kPackPanelMismatch, SHARP_STATUS_PACK_PANEL_MISMATCH, \
    "The packed weights are for another panel width than this build's GEMM kernels. " \
    "Pack again with this release's sharp-pack.") \
  X(kPackBadEntry, SHARP_STATUS_PACK_BAD_ENTRY, \
    "An entry of the packed-weights table is malformed (name, size, offset or overlap). The file is corrupt: pack it again.") \
  X(kPackTensorMissing, SHARP_STATUS_PACK_TENSOR_MISSING, \
    "A weight matrix the model multiplies with is absent from the packed weights or has another shape. " \
    "Pack the blob you load with this release's sharp-pack.") \
  X(kPackBufferTooSmall, SHARP_STATUS_PACK_BUFFER_TOO_SMALL, \
    "The integrator's packing buffer is null or smaller than kPackedWeightFloats (C++ only). " \
    "Give a buffer of kPackedWeightFloats floats (model::PanelBuffer).") \
  X(kKernelSetUnsupported, SHARP_STATUS_KERNEL_SET_UNSUPPORTED, \
    "No kernel set compiled into this library runs on this CPU. " \
    "Use a library built with run-time kernel selection, or one built for this CPU.")
// clang-format on
