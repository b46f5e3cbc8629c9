// Weight packing and unpacking (sharp/ops/gemm.h): the same layout for every
// kernel set. The products themselves are in kernels/gemm_kernels.inc, one
// copy per set; GemmPackedRowsAt only gathers panels for GemmPacked.
#include "sharp/ops/gemm.h"

namespace sharp::ops {

void PackWeights(int n, int k, const float* w, int ldw, float* packed) {
  for (int j0 = 0; j0 < n; j0 += kGemmPanel) {
    float* panel = packed + static_cast<size_t>(j0) * static_cast<size_t>(k);
    for (int j = 0; j < kGemmPanel; ++j) {
      if (j0 + j < n) {
        const float* wj = w + static_cast<long>(j0 + j) * ldw;
        for (int p = 0; p < k; ++p) panel[p * kGemmPanel + j] = wj[p];
      } else {
        for (int p = 0; p < k; ++p) panel[p * kGemmPanel + j] = 0.0f;
      }
    }
  }
}

void GemmPackedRowsAt(int m, int n, int k, const float* a, int lda, const float* packed, int n0, float* c, int ldc,
                      const Epilogue& ep, GemmScratch* scratch) {
  if (m <= 0 || n <= 0) return;
  if (k > kGemmMaxK) __builtin_trap();
  const PackedView whole = PackedRows(packed, k, 0);
  for (int j0 = 0; j0 < n; j0 += kGemmPanel) {
    const int cols = n - j0 < kGemmPanel ? n - j0 : kGemmPanel;
    for (int p = 0; p < k; ++p) {
      float* row = scratch->pack + static_cast<size_t>(p) * kGemmPanel;
      for (int j = 0; j < kGemmPanel; ++j) {
        const int r = n0 + j0 + j;
        // cppcheck-suppress knownConditionTrueFalse ; a false positive: cols < kGemmPanel on the last panel
        row[j] = j < cols ? whole.data[static_cast<size_t>(r / kGemmPanel) * kGemmPanel * static_cast<size_t>(k) +
                                       static_cast<size_t>(p) * kGemmPanel + static_cast<size_t>(r % kGemmPanel)]
                          : 0.0f;
      }
    }
    Epilogue e = ep;
    if (ep.bias != nullptr) e.bias = ep.bias + j0;
    if (ep.row_add != nullptr) e.row_add = ep.row_add + j0;
    GemmPacked(m, cols, k, a, lda, PackedRows(scratch->pack, k, 0), c + j0, ldc, e);
  }
}

void UnpackWeights(int n, int k, const PackedView& w, float* out, int ldo) {
  for (int j = 0; j < n; ++j) {
    const float* panel =
        w.data + static_cast<size_t>(j / kGemmPanel) * kGemmPanel * static_cast<size_t>(w.k_stride) + j % kGemmPanel;
    float* oj = out + static_cast<long>(j) * ldo;
    for (int p = 0; p < k; ++p) oj[p] = panel[static_cast<size_t>(p) * kGemmPanel];
  }
}

}  // namespace sharp::ops
