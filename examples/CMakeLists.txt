# Host tools and examples. Unlike core/, these may allocate, throw and use the
# filesystem (through sharp_platform and the C++ standard library).

# The first program to read: examples/minimal/ (C++ and C99).
add_subdirectory(minimal)

# sharp_blob_info: validates a weight blob and prints its summary (the demo's last step).
add_executable(sharp_blob_info sharp_blob_info.cpp)
target_link_libraries(sharp_blob_info PRIVATE sharp::sharp sharp::platform)
target_compile_options(sharp_blob_info PRIVATE -Wall -Wextra)

# Shared tool code: .npy reader/writer, batch-directory reader, blob flags and directories.
add_library(sharp_tools_common STATIC
  common/npy.cpp
  common/batch_io.cpp
  common/tool_files.cpp)
target_include_directories(sharp_tools_common PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(sharp_tools_common PUBLIC sharp::sharp sharp::platform)
target_compile_options(sharp_tools_common PRIVATE -Wall -Wextra)

# sharp_npy_tool: prints / rewrites .npy files (round-trip tests of the reader and writer).
add_executable(sharp_npy_tool common/npy_tool.cpp)
target_link_libraries(sharp_npy_tool PRIVATE sharp_tools_common)
target_compile_options(sharp_npy_tool PRIVATE -Wall -Wextra)

# sharp_tensor_replay: runs the engine over recorded batch tensors (.npy per key).
# One engine per preset (the blob's preset picks it), each compiled in
# sharp_tensor_replay_presets.cpp. SHARP_REPLAY_CUSTOM_MODEL: the custom size set
# (a sharp::CustomModel<...> type, docs/presets.md); empty = the tests' D = 64 set.
set(SHARP_REPLAY_CUSTOM_MODEL "" CACHE STRING "sharp::CustomModel<...> that sharp_tensor_replay runs for custom blobs")
add_executable(sharp_tensor_replay sharp_tensor_replay.cpp sharp_tensor_replay_presets.cpp)
target_link_libraries(sharp_tensor_replay PRIVATE sharp_tools_common)
target_compile_options(sharp_tensor_replay PRIVATE -Wall -Wextra)
if(SHARP_REPLAY_CUSTOM_MODEL)
  set_source_files_properties(sharp_tensor_replay_presets.cpp PROPERTIES
    COMPILE_DEFINITIONS "SHARP_REPLAY_CUSTOM_MODEL=${SHARP_REPLAY_CUSTOM_MODEL}")
endif()

# ---- world-frame replay (examples/sharp_replay.cpp, examples/common/scenario_file.*) ----
# sharp_replay: replays a sharp-scenario file through the world-frame step API
# (sharp/engine/world_engine.h): metrics, SVGs, raw dumps, output hash.
add_executable(sharp_replay sharp_replay.cpp sharp_replay_ma.cpp sharp_replay_presets.cpp common/scenario_file.cpp
               common/replay_common.cpp)
target_link_libraries(sharp_replay PRIVATE sharp_tools_common)
target_compile_options(sharp_replay PRIVATE -Wall -Wextra)
# Token capacities of sharp_replay --large-capacity (replay_common.h).
set(SHARP_REPLAY_LARGE_MAX_AGENTS 128 CACHE STRING "agent tokens per target of sharp_replay --large-capacity")
set(SHARP_REPLAY_LARGE_MAX_LANES 256 CACHE STRING "lane tokens per target of sharp_replay --large-capacity")
target_compile_definitions(sharp_replay PRIVATE SHARP_REPLAY_LARGE_MAX_AGENTS=${SHARP_REPLAY_LARGE_MAX_AGENTS}
                                                SHARP_REPLAY_LARGE_MAX_LANES=${SHARP_REPLAY_LARGE_MAX_LANES})
# ---- end world-frame replay ----

# ---- fleet replay (examples/sharp_eval.cpp, examples/common/eval_*; docs/fleet_replay.md) ----
# sharp_eval: many scenarios -> per-scenario records (run, sharded), golden
# manifest and metric tables (merge), comparison with a manifest (check).
add_executable(sharp_eval sharp_eval.cpp common/eval_json.cpp common/eval_record.cpp common/eval_replay.cpp
               common/eval_merge.cpp common/scenario_file.cpp common/replay_common.cpp)
target_link_libraries(sharp_eval PRIVATE sharp_tools_common)
target_compile_options(sharp_eval PRIVATE -Wall -Wextra)
# ---- end fleet replay ----
