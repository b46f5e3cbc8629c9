// Build-configuration fingerprint: what an application must share with the
// library it links for the public headers to mean the same in both.
//
// The model templates are compiled in the application's translation units,
// the kernels in the library's. No public header depends on ISA flags (the
// kernel set is chosen behind the library boundary, sharp/ops/kernel_set.h),
// so an application may use other ISA flags and gets the same bits (ctest
// abi_*). What a header cannot make harmless are value-changing float modes,
// the data model and another release's headers: those make the fingerprint
// (its bits: ThisBuildFingerprint below), computed in every translation unit
// that includes this file; SharpModel::Init compares the application's with
// the library's and refuses with kBuildConfigMismatch.
#pragma once

#include <cstdint>

#include "sharp/status.h"

namespace sharp {

inline constexpr uint32_t kAbiVersion = 2;  // 2: the packed weight panels live outside the engines

// The library's fingerprint (this file compiled with the library's flags).
uint32_t LibraryBuildFingerprint();

// Internal linkage on purpose: every translation unit gets its own copy,
// compiled with its own flags, so the value is the includer's.
// NOLINTNEXTLINE(cert-dcl59-cpp): internal linkage on purpose: each includer gets its own copy (above)
namespace {

// Whether this translation unit fuses a * b + c. With a = b = 1 + 2^-12 the
// product 1 + 2^-11 + 2^-24 rounds to 1 + 2^-11 (a tie, to even), so the
// unfused sum with c = -(1 + 2^-11) is 0 and the fused one 2^-24. Volatile
// loads keep the compiler from folding it at compile time.
inline bool ContractsMultiplyAdd() {
  volatile float va = 1.0f + 0x1p-12f;
  volatile float vc = -(1.0f + 0x1p-11f);
  const float a = va;
  const float c = vc;
  const float r = a * a + c;
  return r != 0.0f;
}

// Bits of the fingerprint:
//    0      -ffast-math (__FAST_MATH__): reassociated sums change every bit
//    1      -ffinite-math-only (__FINITE_MATH_ONLY__): removes the NaN/Inf
//           checks behind kStepNonFinite* / kSceneNonFinite
//    2      a * b + c contracted into one fused multiply-add (-ffp-contract=fast
//           with FMA instructions enabled): measured at run time, since no
//           macro tells. sharp::sharp's CMake usage requirements pass
//           -ffp-contract=off; a build that drops it is caught here.
//    3      big-endian byte order
//    4..7   sizeof(void*)
//    8..11  alignof(double) (-malign-double)
//    16..23 kAbiVersion: bumped whenever a public layout changes
inline uint32_t ThisBuildFingerprint() {
  uint32_t f = 0;
#if defined(__FAST_MATH__)
  f |= 1u << 0;
#endif
#if defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__
  f |= 1u << 1;
#endif
  if (ContractsMultiplyAdd()) f |= 1u << 2;
#if defined(__BYTE_ORDER__) && defined(__ORDER_BIG_ENDIAN__) && __BYTE_ORDER__ == __ORDER_BIG_ENDIAN__
  f |= 1u << 3;
#endif
  f |= static_cast<uint32_t>(sizeof(void*) & 0xF) << 4;
  f |= static_cast<uint32_t>(alignof(double) & 0xF) << 8;
  f |= (kAbiVersion & 0xFF) << 16;
  return f;
}

// kOk when the includer was built like the library, else kBuildConfigMismatch.
inline Status CheckBuildFingerprint() {
  return ThisBuildFingerprint() == LibraryBuildFingerprint() ? Status::kOk : Status::kBuildConfigMismatch;
}

}  // namespace
}  // namespace sharp
