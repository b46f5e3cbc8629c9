// Matrix products over row-major token matrices: the engine's only heavy loop.
//
//   GemmNT: C = epilogue(A * W^T)   A [m x k], W [n x k] (torch Linear weight layout)
//   GemmNN: C = epilogue(A * B)     A [m x k], B [k x n]
//
// Determinism: every element of C is sum_{p = 0..k-1} A[i,p] * B[p,j]
// accumulated in float32 from 0 in ascending p, one multiply and one add per
// term (no FMA: the core builds with -ffp-contract=off), then the epilogue.
// That is exactly the naive triple loop, whatever the blocking, the tile
// position of (i, j) or how a caller splits rows between threads, and it never
// depends on the values (no skipping of zeros). Bit-identical run to run.
//
// Epilogue, in this order: t = acc; t = t + bias[j] (if bias); t = C_old + t
// (if accumulate: residual connections); t = act(t).
//
// Memory: no heap. NT packs a panel of W (8 or 16 columns, by target) into
// the caller's GemmScratch (k <= kGemmMaxK); NN reads B in place when n is a
// multiple of 16 and packs the last panel otherwise (then k <= kGemmMaxK).
// Larger k in a packing case is a programming error and traps.
#pragma once

#include <cstdint>

namespace sharp::ops {

enum class Activation : uint8_t { kNone, kRelu, kGelu };

struct Epilogue {
  const float* bias = nullptr;  // [n] or null
  bool accumulate = false;      // add the result to C's previous contents
  Activation act = Activation::kNone;
};

inline constexpr int kGemmMaxNr = 16;  // widest micro-tile (AVX-512); 8 on SSE2/AVX2
inline constexpr int kGemmMaxK = 512;   // deepest packed panel

struct alignas(64) GemmScratch {
  float pack[kGemmMaxK * kGemmMaxNr];
};

void GemmNT(int m, int n, int k, const float* a, int lda, const float* w, int ldw, float* c, int ldc,
            const Epilogue& ep, GemmScratch* scratch);

void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
            const Epilogue& ep, GemmScratch* scratch);

}  // namespace sharp::ops
