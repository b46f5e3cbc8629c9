// Motion-aware LayerNorm (MLN, mln.py) of the interaction modules:
//   c = ReLU(reduce(nerf(pose))),  y = gamma(c) * LN(x) + beta(c)
// with LN without affine parameters and nerf the 6-frequency NeRF encoding of
// the 4-value pose [dt, dtheta, dx, dy]. One pose per call, shared by all rows,
// so gamma and beta are computed once (MlnCode) and applied per token.
#pragma once

#include "sharp/model/scratch.h"
#include "sharp/model/weights.h"
#include "sharp/ops/gemm.h"

namespace sharp::model {

inline constexpr int kPoseValues = 4;

// gamma[dim], beta[dim] for `pose`. Scratch: MlnCodeScratchFloats(dim).
constexpr size_t MlnCodeScratchFloats(int dim) { return Pad16(64) + Pad16(static_cast<size_t>(dim)); }
void MlnCode(const MlnWeights& w, int dim, const float pose[kPoseValues], float* gamma, float* beta, Scratch scratch,
             ops::GemmScratch* gs);

// y[rows x dim] = gamma * LN(x) + beta; x and y may alias.
void MlnApply(const float* gamma, const float* beta, int dim, const float* x, int rows, float* y);

}  // namespace sharp::model
