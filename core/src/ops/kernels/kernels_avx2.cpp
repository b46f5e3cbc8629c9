// Kernel set kAvx2Fma: AVX2 + FMA, enabled for this file's functions only
// (the target pragma below; the rest of the library stays baseline). Used
// when the CPU reports avx2 and fma (kernel_dispatch.cpp).
#include "kernels_prologue.h"

#if defined(SHARP_KERNELS_HAVE_AVX2)

#define SHARP_KSET_AVX2 1
#define SHARP_KSET_ID KernelSet::kAvx2Fma
#define SHARP_KSET_NAME "avx2-fma"
#define SHARP_KSET_FMA true

#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx2,fma"))), apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx2,fma")
#endif

// Calls between the set's ops are qualified with self:: (ADL would also find the public ops).
namespace sharp::ops::kset_avx2 {
namespace self = ::sharp::ops::kset_avx2;
#include "kernel_set_body.inc"
}  // namespace sharp::ops::kset_avx2

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

#endif
