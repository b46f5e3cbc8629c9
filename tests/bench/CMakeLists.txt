# Google Benchmark binaries (SHARP_BUILD_BENCHMARKS). Run from the build tree:
#   <build>/tests/bench/sharp_bench_step [--sharp_blob=PATH] [--benchmark_filter=...]

# sharp_count_steps: a fixed step sequence for instruction counters
# (count_instructions.sh: qemu-user plugin for AArch64, callgrind for x86-64).
# Needs no Google Benchmark: cross builds (docs/cross_builds.md) set
# SHARP_BENCH_COUNT_ONLY=ON to build only this tool for the target.
add_executable(sharp_count_steps sharp_count_steps.cpp)
target_link_libraries(sharp_count_steps PRIVATE sharp::sharp sharp::platform)
target_compile_options(sharp_count_steps PRIVATE -Wall -Wextra)
if(SHARP_BENCH_COUNT_ONLY)
  return()
endif()

find_package(benchmark REQUIRED)

# sharp_bench_tool(NAME SOURCE [LIB...]): one bench tool, linked with LIB..., the
# engine and the platform, warnings on, and told where the sources, the Python
# and the fixture blobs are (a tool makes its blob with codegen/ when the
# fixture is missing).
function(sharp_bench_tool name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARGN} sharp::sharp sharp::platform)
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  target_compile_definitions(${name} PRIVATE
    SHARP_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
    SHARP_PYTHON="${SHARP_PYTHON}"
    SHARP_DEFAULT_TESTDATA="${CMAKE_BINARY_DIR}/testdata")
endfunction()

sharp_bench_tool(sharp_bench_step bench_step.cpp benchmark::benchmark)

# sharp_bench_ma_step: the multi-agent step (8 rows at 64/256), first and streaming, 1 and 2 threads.
sharp_bench_tool(sharp_bench_ma_step bench_ma_step.cpp benchmark::benchmark)

# sharp_bench_world_step: the worst world-level steps (engine/worst_scene.h, full target sets):
# WorldEngine at 1, 8, 16 targets and the MA engine at 8 rows, first and streaming, 1 and 2 threads.
sharp_bench_tool(sharp_bench_world_step bench_world_step.cpp benchmark::benchmark)

# sharp_bench_subnormal: the worst model step on normal inputs against inputs
# that make intermediates subnormal, with and without FTZ/DAZ (docs/performance.md).
sharp_bench_tool(sharp_bench_subnormal bench_subnormal.cpp benchmark::benchmark)

# sharp_bench_presets: the B = 1 streaming step of AV1, nuScenes and the custom D = 64 set
# at their default capacities, 1 and 2 threads (docs/presets.md).
sharp_bench_tool(sharp_bench_presets bench_presets.cpp benchmark::benchmark)

# ---- measurement side (tests/bench, docs/performance.md): blocks, timing tool, checks ----
# sharp_bench_blocks      Google Benchmark: per block and per step for B = 1..64 targets,
#                         FLOP-model counters (flop_model.h)
# sharp_time_steps        timing tool: .npy step dirs (compare_pytorch.py), latency
#                         distribution, stack high-water, one callgrind step
# sharp_flop_model_check  FLOP model == FLOPs counted at the GEMM entry points (ctest)
# Everything slow is run by tests/bench/run_benchmarks.sh, not by ctest.
sharp_bench_tool(sharp_bench_blocks bench_blocks.cpp benchmark::benchmark)

# The .npy batch reader of examples/common (built here too when examples are off).
if(TARGET sharp_tools_common)
  set(SHARP_BENCH_NPY_LIB sharp_tools_common)
else()
  add_library(sharp_bench_npy STATIC
    ${CMAKE_SOURCE_DIR}/examples/common/npy.cpp
    ${CMAKE_SOURCE_DIR}/examples/common/batch_io.cpp)
  target_include_directories(sharp_bench_npy PUBLIC ${CMAKE_SOURCE_DIR}/examples)
  target_link_libraries(sharp_bench_npy PUBLIC sharp::sharp sharp::platform)
  set(SHARP_BENCH_NPY_LIB sharp_bench_npy)
endif()

sharp_bench_tool(sharp_time_steps sharp_time_steps.cpp ${SHARP_BENCH_NPY_LIB})

# sharp_world_once: one world-engine or MA-engine step at the worst case
# (engine/worst_scene.h, SetProfileFullTargetSets) between callgrind client requests.
sharp_bench_tool(sharp_world_once sharp_world_once.cpp)

# GemmNT / GemmNN / GemmPacked / AttendShortSequences / AttendKeyMajor wrapped at link time to count the FLOPs they perform.
sharp_bench_tool(sharp_flop_model_check flop_model_check.cpp)
target_link_options(sharp_flop_model_check PRIVATE
  "LINKER:--wrap=_ZN5sharp3ops6GemmNTEiiiPKfiS2_iPfiRKNS0_8EpilogueEPNS0_11GemmScratchE"
  "LINKER:--wrap=_ZN5sharp3ops6GemmNNEiiiPKfiS2_iPfiRKNS0_8EpilogueEPNS0_11GemmScratchE"
  "LINKER:--wrap=_ZN5sharp3ops10GemmPackedEiiiPKfiRKNS0_10PackedViewEPfiRKNS0_8EpilogueE"
  "LINKER:--wrap=_ZN5sharp3ops20AttendShortSequencesERKNS0_10AttendArgsE"
  "LINKER:--wrap=_ZN5sharp3ops14AttendKeyMajorERKNS0_10AttendArgsEPf")

# Fast deterministic checks only (no timing assertions): the FLOP model and
# the stack bound. They use the test suite's blob fixture when tests are built.
if(SHARP_BUILD_TESTS)
  add_test(NAME bench_flop_model COMMAND sharp_flop_model_check)
  set_tests_properties(bench_flop_model PROPERTIES FIXTURES_REQUIRED test_blobs SKIP_RETURN_CODE 77
                       ENVIRONMENT "SHARP_TESTDATA=${CMAKE_BINARY_DIR}/testdata" LABELS bench)
  add_test(NAME bench_step_stack_bound COMMAND sharp_time_steps stack --scene worst --limit-kib 64)
  set_tests_properties(bench_step_stack_bound PROPERTIES FIXTURES_REQUIRED test_blobs
                       ENVIRONMENT "SHARP_TESTDATA=${CMAKE_BINARY_DIR}/testdata" LABELS bench)
  # Instruction-count invariance under callgrind (model, world and MA steps):
  # ~3 min of CPU, so labelled
  # "slow" (ctest -LE slow leaves it out); skips (77) in AVX-512 builds, which
  # valgrind 3.19 cannot run.
  find_program(SHARP_VALGRIND valgrind)
  if(SHARP_VALGRIND)
    add_test(NAME bench_instruction_invariance
             COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_instruction_invariance.sh ${CMAKE_BINARY_DIR})
    set_tests_properties(bench_instruction_invariance PROPERTIES FIXTURES_REQUIRED test_blobs SKIP_RETURN_CODE 77
                         TIMEOUT 900 ENVIRONMENT "SHARP_TESTDATA=${CMAKE_BINARY_DIR}/testdata" LABELS "bench;slow")
  endif()
endif()
# ---- end measurement side ----
