// Kernel set kAvx512Fma: AVX-512 (F, DQ, BW, VL) + FMA, enabled for this
// file's functions only (the target pragma below; the rest of the library
// stays baseline). Used when the CPU reports all of them (kernel_dispatch.cpp).
#include "kernels_prologue.h"

#if defined(SHARP_KERNELS_HAVE_AVX512)

#define SHARP_KSET_AVX512 1
#define SHARP_KSET_ID KernelSet::kAvx512Fma
#define SHARP_KSET_NAME "avx512-fma"
#define SHARP_KSET_FMA true

#if defined(__clang__)
#pragma clang attribute push(__attribute__((target("avx512f,avx512dq,avx512bw,avx512vl,avx2,fma"))), \
                             apply_to = function)
#else
#pragma GCC push_options
#pragma GCC target("avx512f,avx512dq,avx512bw,avx512vl,avx2,fma,prefer-vector-width=512")
#endif

// Calls between the set's ops are qualified with self:: (ADL would also find the public ops).
namespace sharp::ops::kset_avx512 {
namespace self = ::sharp::ops::kset_avx512;
#include "kernel_set_body.inc"
}  // namespace sharp::ops::kset_avx512

#if defined(__clang__)
#pragma clang attribute pop
#else
#pragma GCC pop_options
#endif

#endif
