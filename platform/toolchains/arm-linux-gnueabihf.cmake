# Cross toolchain: 32-bit ARM Linux, hard-float ABI (Debian armhf: ARMv7-A,
# VFPv3-D16, Thumb-2) with Debian's g++-arm-linux-gnueabihf. Usage:
#   cmake -S . -B build-armhf -DCMAKE_TOOLCHAIN_FILE=platform/toolchains/arm-linux-gnueabihf.cmake
# Only the portable kernel set is built ("generic": scalar VFP, IEEE-754 with
# subnormals, the same bits as x86-64's SSE2 set). ARMv7 NEON is left out on
# purpose: it flushes subnormals to zero and has no correctly rounded
# division or square root, so it could not keep the portable set's bits
# (docs/cross_builds.md, docs/determinism.md).
set(CMAKE_SYSTEM_NAME Linux)
set(CMAKE_SYSTEM_PROCESSOR armv7l)
set(SHARP_CROSS_TRIPLE arm-linux-gnueabihf)
include(${CMAKE_CURRENT_LIST_DIR}/debian_cross.cmake)
# GCC's notes that the AAPCS passing of some std::vector iterators changed in
# GCC 7.1 concern mixing objects built by GCC < 7 only (none here).
set(CMAKE_CXX_FLAGS_INIT "-Wno-psabi")
