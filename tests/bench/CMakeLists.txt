# Google Benchmark binaries (SHARP_BUILD_BENCHMARKS). Run from the build tree:
#   <build>/tests/bench/sharp_bench_step [--sharp_blob=PATH] [--benchmark_filter=...]
find_package(benchmark REQUIRED)

add_executable(sharp_bench_step bench_step.cpp)
target_link_libraries(sharp_bench_step PRIVATE sharp::sharp sharp::platform benchmark::benchmark)
target_compile_options(sharp_bench_step PRIVATE -Wall -Wextra)
target_compile_definitions(sharp_bench_step PRIVATE
  SHARP_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
  SHARP_PYTHON="${SHARP_PYTHON}"
  SHARP_DEFAULT_TESTDATA="${CMAKE_BINARY_DIR}/testdata")
