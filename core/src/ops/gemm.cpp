// Weight packing (sharp/ops/gemm.h): the same layout for every kernel set.
// The products themselves are in kernels/gemm_kernels.inc, one copy per set.
#include "sharp/ops/gemm.h"

namespace sharp::ops {

void PackWeights(int n, int k, const float* w, int ldw, float* packed) {
  for (int j0 = 0; j0 < n; j0 += kGemmPanel) {
    float* panel = packed + static_cast<size_t>(j0) * k;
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

}  // namespace sharp::ops
