// Element-wise activations over contiguous float arrays (in place).
//
// GELU is torch's default exact form x/2 (1 + erf(x / sqrt 2)) through our
// own ErfF (sharp/ops/float_math.h); ReLU is max(x, 0) with -0 and NaN kept
// as torch keeps them (NaN stays NaN, -0 stays -0).
#pragma once

namespace sharp::ops {

void GeluInPlace(float* x, int n);
void ReluInPlace(float* x, int n);

}  // namespace sharp::ops
