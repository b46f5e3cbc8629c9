// Kernel set kNeonFma: AArch64 Advanced SIMD (NEON) with fused multiply-add
// (FMLA) in the GEMM step. NEON is part of the AArch64 base architecture, so
// no target switch is needed and every AArch64 CPU runs it
// (kernel_dispatch.cpp). The GEMM step is one rounding per term, as in the
// x86 FMA sets, and the rest of the body is the same IEEE operation sequence
// (AArch64 NEON keeps subnormals and rounds to nearest like SSE/AVX), so the
// set gives the x86 FMA sets' bits (docs/determinism.md, the GoldenBits tests).
#include "kernels_prologue.h"

#if defined(SHARP_KERNELS_HAVE_NEON)

#if !defined(__aarch64__)
#error "SHARP_KERNELS_HAVE_NEON is for AArch64 (armhf builds the portable set only)"
#endif

#define SHARP_KSET_NEON 1
#define SHARP_KSET_ID KernelSet::kNeonFma
#define SHARP_KSET_NAME "neon-fma"
#define SHARP_KSET_FMA true

// Calls between the set's ops are qualified with self:: (ADL would also find the public ops).
namespace sharp::ops::kset_neon {
namespace self = ::sharp::ops::kset_neon;
#include "kernel_set_body.inc"
}  // namespace sharp::ops::kset_neon

#endif
