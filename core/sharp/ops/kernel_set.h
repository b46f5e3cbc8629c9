// Kernel sets: the instruction sets the heavy ops (GEMM, attention, softmax,
// GELU, LayerNorm) are compiled for, all in one library, chosen at run time
// (or fixed at configure time: -DSHARP_KERNELS=sse2|avx2|avx512|neon).
//
// Contract: nothing in a public header depends on the set (packed weights and
// scratch have one layout); each set is deterministic on its own at any
// thread count. kPortable multiplies then adds (two roundings per GEMM term);
// the FMA sets fuse them and give the same bits as each other on x86-64 and
// AArch64. Which set gives which golden hashes: docs/determinism.md.
#pragma once

#include <cstdint>

namespace sharp::ops {

enum class KernelSet : uint8_t {
  kPortable = 0,   // portable vector-extension code: SSE2 on x86-64, NEON on AArch64, VFP on armhf
  kAvx2Fma = 1,    // AVX2 + FMA
  kAvx512Fma = 2,  // AVX-512 F/DQ/BW/VL + FMA
  kNeonFma = 3,    // AArch64 Advanced SIMD with FMLA (armhf: not built, docs/cross_builds.md)
};
inline constexpr int kKernelSetCount = 4;

// "sse2", "avx2-fma", "avx512-fma", "neon-fma" ("generic" for kPortable off x86-64).
const char* KernelSetName(KernelSet set);

// Whether the set's GEMM step is one fused multiply-add.
bool KernelSetFusesMultiplyAdd(KernelSet set);

// Compiled into this library (SHARP_KERNELS picks which).
bool KernelSetCompiled(KernelSet set);

// Compiled in and the CPU (and OS) offers its instructions.
bool KernelSetSupported(KernelSet set);

// The widest supported set: what the library uses unless told otherwise.
// With no supported set (a fixed-set build on a CPU without it) this is the
// compiled set, and the ops trap at their first call instead of executing
// instructions the CPU does not have.
KernelSet BestKernelSet();

// Whether the ops can run on this CPU: the set they use (before the first op:
// the one BestKernelSet picks) is supported. False only when no compiled set
// runs here (a fixed-set certification build on a CPU without its
// instructions): every model's Init then refuses with
// Status::kKernelSetUnsupported, so no op ever reaches the trap.
bool KernelSetRunnable();

// For tests of that refusal on a CPU that has every set: the sets whose bit
// (1 << set) is in `mask` count as not offered by the CPU; 0 (the default)
// restores the CPU's own answer. Not for use while steps run.
void HideKernelSetsForTesting(uint32_t mask);

// The set the ops use now (BestKernelSet() until UseKernelSet).
KernelSet ActiveKernelSet();

// Makes `set` the one the ops use, for tests and for integrators who want the
// bits of one set on every machine. Returns false (and changes nothing) when
// the set is not supported. Call it before Init and while no step runs: a
// switch in the middle of a step would mix two sets' bits.
bool UseKernelSet(KernelSet set);

}  // namespace sharp::ops
