// Linear layers over row-major token matrices: y = x W^T + b, with W in
// torch's [out x in] layout read in place from the weight blob, or from its
// panels packed once at Init (`packed`, sharp/ops/gemm.h PackWeights): the
// same arithmetic either way.
#pragma once

#include "sharp/ops/gemm.h"

namespace sharp::ops {

struct LinearWeights {
  const float* weight = nullptr;  // [out x in]
  const float* bias = nullptr;    // [out] or null
  int out = 0;
  int in = 0;
  const float* packed = nullptr;  // PackedWeightFloats(out, in) floats, or null
};

// y[rows x out] (+)= act(x[rows x in] W^T + b).
inline void Linear(const LinearWeights& l, const float* x, int ldx, int rows, float* y, int ldy,
                   GemmScratch* gs, Activation act = Activation::kNone, bool accumulate = false) {
  Epilogue ep;
  ep.bias = l.bias;
  ep.act = act;
  ep.accumulate = accumulate;
  if (l.packed != nullptr) {
    GemmPacked(rows, l.out, l.in, x, ldx, PackedRows(l.packed, l.in, 0), y, ldy, ep);
  } else {
    GemmNT(rows, l.out, l.in, x, ldx, l.weight, l.in, y, ldy, ep, gs);
  }
}

}  // namespace sharp::ops
