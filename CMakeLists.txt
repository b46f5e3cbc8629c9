cmake_minimum_required(VERSION 3.21)  # PROJECT_IS_TOP_LEVEL
# No VERSION in project(): CMake would cache CMAKE_PROJECT_VERSION (CPack's
# default package version) for a parent project that has none.
project(sharp_embedded LANGUAGES CXX)
set(SHARP_VERSION 0.1.0)  # the package version (sharpConfigVersion.cmake); bump with releases

# As a subproject (add_subdirectory, FetchContent) this file sets nothing in
# the parent's scope or cache except SHARP_* options: no global flags, no
# build type, tests/examples/benchmarks/install rules off unless asked for
# (docs/packaging.md; tests/consumer/ checks it).

# Tests, examples and benchmarks are on by default only when this is the top-level project.
option(SHARP_BUILD_TESTS "Build the test suite" ${PROJECT_IS_TOP_LEVEL})
option(SHARP_BUILD_EXAMPLES "Build the examples and tools" ${PROJECT_IS_TOP_LEVEL})
option(SHARP_BUILD_BENCHMARKS "Build the Google Benchmark binaries" ${PROJECT_IS_TOP_LEVEL})
# On-target tools (platform/tools/: sharp_wcet): need only the library and the
# POSIX layer, so the library-only and cross presets build them too.
option(SHARP_BUILD_TOOLS "Build the on-target measurement tools (sharp_wcet)" ${PROJECT_IS_TOP_LEVEL})
option(SHARP_INSTALL "Generate the install rules and the exported CMake package (sharp::sharp)" ${PROJECT_IS_TOP_LEVEL})
# Kernel sets (sharp/ops/kernel_set.h): "auto" compiles SSE2, AVX2+FMA and
# AVX-512 into one library and picks the best the CPU offers at run time;
# sse2 / avx2 / avx512 compile only that set (certification builds: one set,
# one set of bits; the library traps on a CPU without it). On AArch64 "auto"
# is the portable set plus NEON+FMA, "neon" that one only (docs/cross_builds.md).
set(SHARP_KERNELS auto CACHE STRING "Kernel sets: auto (all, chosen at run time) | sse2 | avx2 | avx512 | neon")
set_property(CACHE SHARP_KERNELS PROPERTY STRINGS auto sse2 avx2 avx512 neon)
# Legacy: -march=native for the whole library and everything that links it (not
# portable). Not needed for the fast kernels any more (SHARP_KERNELS=auto has
# them); kept to measure what compiling the rest of the library for the host adds.
option(SHARP_NATIVE "Compile everything for the host's instruction set (-march=native); default is any x86-64" OFF)
# libFuzzer targets (tests/fuzz/): clang only; instruments the whole build with
# ASan + UBSan (float-cast-overflow included). Used by .ci/fuzz.sh in its own build dir.
# Strict warnings (.ci/strict_warnings.sh): sharp_core, sharp_platform and the
# tools compile with SHARP_STRICT_WARNING_FLAGS and -Werror (PRIVATE: nothing
# reaches an application). The public headers are checked with the same flags
# in a consumer translation unit whatever this says (ctest public_headers_strict).
option(SHARP_STRICT_WARNINGS "Compile the library, the platform layer and the tools with strict warnings as errors" OFF)
set(SHARP_STRICT_WARNING_FLAGS -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Wdouble-promotion
    -Wcast-align -Wold-style-cast -Wnull-dereference)
# The subset that applies to C (the C99 API, sharp/c/sharp.h).
set(SHARP_STRICT_C_WARNING_FLAGS -Wall -Wextra -Wpedantic -Wconversion -Wsign-conversion -Wshadow -Wdouble-promotion
    -Wcast-align -Wnull-dereference)
option(SHARP_FUZZ "Build the libFuzzer targets of tests/fuzz/ (clang; ASan+UBSan everywhere)" OFF)
if(SHARP_FUZZ)
  include(tests/fuzz/sanitizer_flags.cmake)
endif()

# Directory-scoped: our own targets only (consumers get C++17 from sharp::sharp's
# compile feature).
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(PROJECT_IS_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Python tools (codegen/) always run with Debian's interpreter: it is the one with python3-torch.
set(SHARP_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with torch and numpy for codegen/")

add_subdirectory(platform)
add_subdirectory(core)

if(SHARP_BUILD_EXAMPLES)
  enable_language(C)  # examples/minimal/minimal.c is a C99 program
  add_subdirectory(examples)
endif()

if(SHARP_INSTALL)
  include(core/cmake/install.cmake)
endif()

if(SHARP_BUILD_TESTS)
  enable_language(C)  # the C API test (tests/c_api/) is a C99 program
  enable_testing()
  add_subdirectory(tests)
endif()

if(SHARP_BUILD_BENCHMARKS)
  add_subdirectory(tests/bench)
endif()

if(SHARP_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
