# libFuzzer targets (docs/hardening.md), built when SHARP_FUZZ is on (clang;
# sanitizer_flags.cmake instruments the whole build). Run by .ci/fuzz.sh.
set(SHARP_FUZZ_SUPPORT ${CMAKE_SOURCE_DIR}/tests/cpp/support/blob_builder.cpp)

function(sharp_fuzz_target name)
  add_executable(${name} ${ARGN})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/tests/cpp
                                             ${CMAKE_SOURCE_DIR}/examples)
  target_link_libraries(${name} PRIVATE sharp::sharp sharp::platform)
  target_compile_options(${name} PRIVATE -Wall -Wextra)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endfunction()

sharp_fuzz_target(fuzz_blob_loader fuzz_blob_loader.cpp ${SHARP_FUZZ_SUPPORT})
sharp_fuzz_target(fuzz_blob_edits fuzz_blob_edits.cpp ${SHARP_FUZZ_SUPPORT})
sharp_fuzz_target(fuzz_scenario_file fuzz_scenario_file.cpp ${CMAKE_SOURCE_DIR}/examples/common/scenario_file.cpp)
sharp_fuzz_target(fuzz_world_step fuzz_world_step.cpp)
sharp_fuzz_target(fuzz_ma_step fuzz_ma_step.cpp)
sharp_fuzz_target(fuzz_c_handle fuzz_c_handle.cpp)
add_custom_target(sharp_fuzz_targets DEPENDS fuzz_blob_loader fuzz_blob_edits fuzz_scenario_file fuzz_world_step
                                             fuzz_ma_step fuzz_c_handle)
# The kernel sets (GEMM, GELU, attention, LayerNorm: core/src/ops/kernels/)
# run without ASan in the fuzz build (their loops make a sanitized model step
# several times slower, and their memory accesses depend only on the compiled
# shapes, not on the fuzzed values; the sanitizer stage .ci/sanitize.sh runs
# them under ASan with the whole test suite). They keep UBSan
# (float-cast-overflow of ExpF's exponent conversion on fuzzed magnitudes).
foreach(_set sse2 avx2 avx512)
  set_source_files_properties(${CMAKE_SOURCE_DIR}/core/src/ops/kernels/kernels_${_set}.cpp
                              DIRECTORY ${CMAKE_SOURCE_DIR}/core PROPERTIES COMPILE_OPTIONS "-fno-sanitize=address")
endforeach()
# Everything recompiles when the coverage ignore list changes.
set_property(SOURCE fuzz_blob_loader.cpp fuzz_blob_edits.cpp fuzz_scenario_file.cpp fuzz_world_step.cpp fuzz_ma_step.cpp
                    fuzz_c_handle.cpp
             APPEND PROPERTY OBJECT_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/coverage_ignore.txt)
file(GLOB_RECURSE SHARP_FUZZ_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/core/src/*.cpp)
set_property(SOURCE ${SHARP_FUZZ_CORE_SOURCES} DIRECTORY ${CMAKE_SOURCE_DIR}/core
             APPEND PROPERTY OBJECT_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/coverage_ignore.txt)
