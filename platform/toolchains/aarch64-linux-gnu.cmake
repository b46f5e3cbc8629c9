# Cross toolchain: 64-bit ARM Linux (Cortex-A53/A72/A78AE class ECUs) with
# Debian's g++-aarch64-linux-gnu. Usage (docs/cross_builds.md):
#   cmake -S . -B build-aarch64 -DCMAKE_TOOLCHAIN_FILE=platform/toolchains/aarch64-linux-gnu.cmake
# The kernel sets are then the portable one ("generic") and NEON with fused
# multiply-add ("neon-fma", chosen at run time; SHARP_KERNELS=neon fixes it).
# With qemu-user installed, tests and tools run through qemu-aarch64
# (CMAKE_CROSSCOMPILING_EMULATOR: ctest and gtest_discover_tests use it).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR aarch64)
set(SHARP_CROSS_TRIPLE aarch64-linux-gnu)
include(${CMAKE_CURRENT_LIST_DIR}/debian_cross.cmake)
