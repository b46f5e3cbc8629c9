// Register-blocked GEMM kernels (see sharp/ops/gemm.h for the contract).
//
// Micro-tile: kMr rows x kNr columns of C held in registers as GCC/Clang
// vector-extension values (lowered to SSE, AVX or AVX-512 by the target
// flags). For each p the tile does acc[i] += A[i,p] * Bpanel[p, 0:kNr]: one
// multiply and one add per element, in ascending p.
#include "sharp/ops/gemm.h"

#include <cstring>

#include "sharp/ops/activations.h"

namespace sharp::ops {
namespace {

// Tile shape by target: the register file decides it, the results do not (the
// per-element arithmetic is the same for every shape, so builds for SSE2, AVX2
// and AVX-512 give bit-identical outputs).
#if defined(__AVX512F__)
typedef float VecF __attribute__((vector_size(64)));
constexpr int kMr = 8;
#elif defined(__AVX__)
typedef float VecF __attribute__((vector_size(32)));
constexpr int kMr = 4;
#else
typedef float VecF __attribute__((vector_size(32)));
constexpr int kMr = 6;
#endif
constexpr int kNr = static_cast<int>(sizeof(VecF) / sizeof(float));
static_assert(kNr <= kGemmMaxNr, "pack buffer too narrow");

// One micro-tile of kMr x kNr. `b` points at row 0 of a panel whose rows are
// `ldb` floats apart and hold kNr readable columns. Rows >= mr of A are
// replaced by row 0 (computed, never stored); columns >= nr are computed,
// never stored.
void MicroTile(int k, const float* a, int lda, int mr, const float* b, int ldb, float* c, int ldc, int nr,
               const float* bias, bool accumulate) {
  const float* ar[kMr];
  for (int i = 0; i < kMr; ++i) ar[i] = i < mr ? a + static_cast<long>(i) * lda : a;
  VecF acc[kMr] = {};
  for (int p = 0; p < k; ++p) {
    VecF bv;
    std::memcpy(&bv, b + static_cast<long>(p) * ldb, sizeof bv);
    for (int i = 0; i < kMr; ++i) acc[i] += ar[i][p] * bv;
  }
  for (int i = 0; i < mr; ++i) {
    alignas(64) float t[kNr];
    std::memcpy(t, &acc[i], sizeof t);
    float* ci = c + static_cast<long>(i) * ldc;
    if (bias != nullptr) {
      for (int j = 0; j < nr; ++j) t[j] = t[j] + bias[j];
    }
    if (accumulate) {
      for (int j = 0; j < nr; ++j) t[j] = ci[j] + t[j];
    }
    for (int j = 0; j < nr; ++j) ci[j] = t[j];
  }
}

void ApplyActivation(int m, int n, float* c, int ldc, Activation act) {
  if (act == Activation::kNone) return;
  for (int i = 0; i < m; ++i) {
    float* ci = c + static_cast<long>(i) * ldc;
    if (act == Activation::kRelu) {
      ReluInPlace(ci, n);
    } else {
      GeluInPlace(ci, n);
    }
  }
}

// Runs all row tiles of one column panel.
void PanelRows(int m, int k, const float* a, int lda, const float* panel, int ldp, float* c, int ldc, int j0,
               int nr, const Epilogue& ep) {
  const float* bias = ep.bias != nullptr ? ep.bias + j0 : nullptr;
  for (int i0 = 0; i0 < m; i0 += kMr) {
    const int mr = m - i0 < kMr ? m - i0 : kMr;
    MicroTile(k, a + static_cast<long>(i0) * lda, lda, mr, panel, ldp, c + static_cast<long>(i0) * ldc + j0, ldc,
              nr, bias, ep.accumulate);
  }
}

}  // namespace

void GemmNT(int m, int n, int k, const float* a, int lda, const float* w, int ldw, float* c, int ldc,
            const Epilogue& ep, GemmScratch* scratch) {
  if (m <= 0 || n <= 0) return;
  if (k > kGemmMaxK) __builtin_trap();
  float* pack = scratch->pack;
  for (int j0 = 0; j0 < n; j0 += kNr) {
    const int nr = n - j0 < kNr ? n - j0 : kNr;
    // pack[p][j] = W[j0 + j][p]; missing columns are zero.
    for (int j = 0; j < kNr; ++j) {
      if (j < nr) {
        const float* wj = w + static_cast<long>(j0 + j) * ldw;
        for (int p = 0; p < k; ++p) pack[p * kNr + j] = wj[p];
      } else {
        for (int p = 0; p < k; ++p) pack[p * kNr + j] = 0.0f;
      }
    }
    PanelRows(m, k, a, lda, pack, kNr, c, ldc, j0, nr, ep);
  }
  ApplyActivation(m, n, c, ldc, ep.act);
}

void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
            const Epilogue& ep, GemmScratch* scratch) {
  if (m <= 0 || n <= 0) return;
  for (int j0 = 0; j0 < n; j0 += kNr) {
    const int nr = n - j0 < kNr ? n - j0 : kNr;
    if (nr == kNr) {
      PanelRows(m, k, a, lda, b + j0, ldb, c, ldc, j0, nr, ep);
    } else {
      if (k > kGemmMaxK) __builtin_trap();
      float* pack = scratch->pack;
      for (int p = 0; p < k; ++p) {
        const float* bp = b + static_cast<long>(p) * ldb + j0;
        for (int j = 0; j < kNr; ++j) pack[p * kNr + j] = j < nr ? bp[j] : 0.0f;
      }
      PanelRows(m, k, a, lda, pack, kNr, c, ldc, j0, nr, ep);
    }
  }
  ApplyActivation(m, n, c, ldc, ep.act);
}

}  // namespace sharp::ops
