// Matrix products over row-major token matrices: the engine's only heavy loop.
//
//   GemmNT:     C = epilogue(A * W^T)   A [m x k], W [n x k] (torch Linear weight layout)
//   GemmNN:     C = epilogue(A * B)     A [m x k], B [k x n]
//   GemmPacked: C = epilogue(A * W^T)   W pre-packed once by PackWeights (weights at Init)
//
// Deterministic: each element of C is one fixed chain over k set by the active
// kernel set (sharp/ops/kernel_set.h), whatever the tiling, B layout or thread
// split (the exact sequence and the epilogue's order: above struct Epilogue
// below; docs/determinism.md).
// Memory: no heap. GemmNT packs a panel of W (kGemmPanel columns) into the
// caller's GemmScratch (k <= kGemmMaxK); GemmNN reads B in place (any k);
// GemmPacked reads panels made by PackWeights (any k). Larger k in a packing
// case is a programming error and traps.
#pragma once

#include <cstddef>
#include <cstdint>

#include "sharp/ops/kernel_set.h"

namespace sharp::ops {

enum class Activation : uint8_t { kNone, kRelu, kGelu };

// Determinism: every element of C is a chain over p = 0..k-1 in ascending p,
// started from +0, with one step per term, fixed by the active kernel set
// (sharp/ops/kernel_set.h):
//   * FMA sets (AVX2+FMA, AVX-512; GemmFusedMultiplyAdd() == true):
//       acc = fma(A[i,p], B[p,j], acc)     (one rounding per term)
//   * the SSE2 set (any x86-64):
//       acc = acc + A[i,p] * B[p,j]        (two roundings per term)
// then the epilogue. Within one set that is exactly the naive loop, whatever
// the micro-tile, the tile position of (i, j), the B layout (packed, in place)
// or how a caller splits the rows between threads (each row is computed by
// the same per-element sequence; k is never split), and it never depends on
// the values (no skipping of zeros). Bit-identical run to run and for any
// thread count. Between FMA and non-FMA sets results differ by rounding
// (docs/determinism.md); the AVX2+FMA and AVX-512 sets agree bit for bit.
//
// Epilogue, in this order: t = acc; t = t + bias[j] (if bias); t = C_old + t
// (if accumulate: residual connections; or the row of row_add instead);
// t = act(t).
struct Epilogue {
  const float* bias = nullptr;  // [n] or null
  bool accumulate = false;      // add the result to C's previous contents
  Activation act = Activation::kNone;
  // Instead of C's previous contents (accumulate, which must then be false),
  // add row i / row_add_every of row_add ([.. x row_add_ld]) to row i: the
  // same addition, without first copying a row shared by consecutive rows of
  // C into each of them. Null: off.
  const float* row_add = nullptr;
  int row_add_ld = 0;
  int row_add_every = 1;
};

// Whether the active kernel set's GEMM step is one fused multiply-add.
bool GemmFusedMultiplyAdd();

// Width of a packed panel (columns of C per panel): a layout constant, the
// same for every kernel set, so packed weights and every type that holds them
// have one size whatever the CPU. 64 = the AVX-512 tile (4 zmm); the narrower
// sets walk a panel in slices of their tile width.
inline constexpr int kGemmPanel = 64;
inline constexpr int kGemmMaxNr = kGemmPanel;
inline constexpr int kGemmMaxK = 512;   // deepest panel GemmNT packs on the fly

// The active kernel set's name ("avx512-fma", "avx2-fma", "sse2").
const char* GemmIsaName();

struct alignas(64) GemmScratch {
  float pack[kGemmMaxK * kGemmMaxNr];
};

void GemmNT(int m, int n, int k, const float* a, int lda, const float* w, int ldw, float* c, int ldc,
            const Epilogue& ep, GemmScratch* scratch);

void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
            const Epilogue& ep, GemmScratch* scratch);

// ---------------------------------------------------------------- packed weights
// Panel q of a packed [n x k] weight holds columns j in [q*P, q*P + P) of
// W^T (P = kGemmPanel) as k rows of P floats, zero past n; panels follow each
// other (panel stride P * k floats).
constexpr size_t PackedWeightFloats(int n, int k) {
  return static_cast<size_t>((n + kGemmPanel - 1) / kGemmPanel) * kGemmPanel * static_cast<size_t>(k);
}

// packed[PackedWeightFloats(n, k)] <- W [n x k] (row stride ldw), torch layout.
void PackWeights(int n, int k, const float* w, int ldw, float* packed);

// A view of a packed weight: element (p, j) of W^T (p < k of the view) at
//   data[(j / P) * P * k_stride + p * P + j % P].
// Views of a sub-range of rows of W start at a panel boundary (rows n0 with
// n0 % P == 0: data += n0 * k_stride); views of columns [k0, k0 + k) of W
// add k0 * P.
struct PackedView {
  const float* data = nullptr;
  int k_stride = 0;  // k of the packed matrix
};

// Can rows [n0, ...) of a packed matrix be viewed? (n0 at a panel boundary)
constexpr bool PackedRowsViewable(int n0) { return n0 % kGemmPanel == 0; }

inline PackedView PackedRows(const float* packed, int k, int n0) {
  PackedView v;
  v.data = packed + static_cast<size_t>(n0) * static_cast<size_t>(k);
  v.k_stride = k;
  return v;
}

inline PackedView PackedColumns(PackedView v, int k0) {
  v.data += static_cast<size_t>(k0) * kGemmPanel;
  return v;
}

void GemmPacked(int m, int n, int k, const float* a, int lda, const PackedView& w, float* c, int ldc,
                const Epilogue& ep);

// GemmPacked over rows [n0, n0 + n) of a packed [.. x k] weight at any n0
// (a view needs a panel boundary): each panel of those rows is gathered into
// `scratch` first (k <= kGemmMaxK, else a trap), as GemmNT packs from torch
// layout. The same bits as GemmNT on the unpacked rows.
void GemmPackedRowsAt(int m, int n, int k, const float* a, int lda, const float* packed, int n0, float* c, int ldc,
                      const Epilogue& ep, GemmScratch* scratch);

// PackWeights' inverse: out[j * ldo + p] <- element (p, j) of W^T of the view,
// for j < n, p < k (W [n x k] back in torch layout, bit for bit).
void UnpackWeights(int n, int k, const PackedView& w, float* out, int ldo);

}  // namespace sharp::ops
