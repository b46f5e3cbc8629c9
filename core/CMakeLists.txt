# sharp_core: the library. No OS, no filesystem, no exceptions, no RTTI.
file(GLOB_RECURSE SHARP_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
add_library(sharp_core STATIC ${SHARP_CORE_SOURCES})
add_library(sharp::sharp ALIAS sharp_core)
set_target_properties(sharp_core PROPERTIES EXPORT_NAME sharp)  # installed as sharp::sharp too
target_include_directories(sharp_core PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}>
                                             $<INSTALL_INTERFACE:include>)
# The library's own internal headers (status_table.h), never installed.
target_include_directories(sharp_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src)
# The public headers are C++17 (the C API, sharp/c/sharp.h, is C99).
target_compile_features(sharp_core PUBLIC cxx_std_17)
target_compile_options(sharp_core PRIVATE -Wall -Wextra -Wpedantic -fno-exceptions -fno-rtti)
if(SHARP_STRICT_WARNINGS)
  target_compile_options(sharp_core PRIVATE ${SHARP_STRICT_WARNING_FLAGS} -Werror)
endif()
# The math library (sqrtf, fmaf, fmodf, ...) is part of the link interface, so
# a C-only application links the static library without naming it (the C++
# driver adds it implicitly, the C driver does not).
if(UNIX)
  target_link_libraries(sharp_core PUBLIC m)
endif()
# Determinism: no value-changing floating-point rewrites, no FMA contraction
# (so results do not depend on whether the compiler fused a multiply-add).
# PUBLIC: the model templates are compiled in the application's translation
# units too, which must not contract either (sharp/build_fingerprint.h checks it at Init).
target_compile_options(sharp_core PUBLIC -ffp-contract=off -fno-fast-math)
# Kernel sets: core/src/ops/kernels/kernels_<set>.cpp each enable their own
# instructions with a target pragma, for their functions only; no other file
# is compiled with AVX flags (unless SHARP_NATIVE).
set(_sharp_x86 OFF)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(_sharp_x86 ON)
endif()
# AArch64: Advanced SIMD (with its fused multiply-add) is part of the base
# architecture, so the NEON set needs no flags and runs on every such CPU.
set(_sharp_aarch64 OFF)
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(aarch64|arm64|ARM64)$" AND CMAKE_CXX_COMPILER_ID MATCHES "GNU|Clang")
  set(_sharp_aarch64 ON)
endif()
if(SHARP_KERNELS STREQUAL "auto")
  target_compile_definitions(sharp_core PRIVATE SHARP_KERNELS_HAVE_SSE2)
  if(_sharp_x86)
    target_compile_definitions(sharp_core PRIVATE SHARP_KERNELS_HAVE_AVX2 SHARP_KERNELS_HAVE_AVX512)
  endif()
  if(_sharp_aarch64)
    target_compile_definitions(sharp_core PRIVATE SHARP_KERNELS_HAVE_NEON)
  endif()
elseif(SHARP_KERNELS STREQUAL "sse2")
  target_compile_definitions(sharp_core PRIVATE SHARP_KERNELS_HAVE_SSE2)
elseif(SHARP_KERNELS STREQUAL "avx2" OR SHARP_KERNELS STREQUAL "avx512")
  if(NOT _sharp_x86)
    message(FATAL_ERROR "SHARP_KERNELS=${SHARP_KERNELS} needs x86-64 with GCC or Clang")
  endif()
  string(TOUPPER "${SHARP_KERNELS}" _sharp_set)
  target_compile_definitions(sharp_core PRIVATE SHARP_KERNELS_HAVE_${_sharp_set})
elseif(SHARP_KERNELS STREQUAL "neon")
  if(NOT _sharp_aarch64)
    message(FATAL_ERROR "SHARP_KERNELS=neon needs AArch64 with GCC or Clang (armhf builds the portable set only)")
  endif()
  target_compile_definitions(sharp_core PRIVATE SHARP_KERNELS_HAVE_NEON)
else()
  message(FATAL_ERROR "SHARP_KERNELS must be auto, sse2, avx2, avx512 or neon (is '${SHARP_KERNELS}')")
endif()
# GCC 12's AArch64 vectorizer crashes (internal compiler error in
# vect_transform_reduction) on the scene metrics' counting loops; they are not
# hot, so that file is compiled without the loop vectorizer there (no change
# to any value: FP reductions are never reassociated without -ffast-math).
if(_sharp_aarch64 AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU" AND CMAKE_CXX_COMPILER_VERSION VERSION_LESS 13)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/src/metrics/ma_metrics.cpp PROPERTIES
                              COMPILE_OPTIONS -fno-tree-vectorize)
endif()
if(SHARP_NATIVE)
  target_compile_options(sharp_core PUBLIC -march=native)
endif()
