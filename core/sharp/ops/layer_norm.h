// LayerNorm over the last dimension of a row-major [rows x dim] matrix, as
// torch.nn.LayerNorm / F.layer_norm: biased variance, eps inside the sqrt:
//   y = (x - mean) * (1 / sqrt(var + eps)) * weight + bias
// weight and bias may both be null (elementwise_affine=False, used by MLN).
// x and y may be the same buffer. Sums use the fixed order of sharp/ops/reduce.h.
#pragma once

namespace sharp::ops {

inline constexpr float kLayerNormEps = 1e-5f;

void LayerNorm(const float* x, int ldx, int rows, int dim, const float* weight, const float* bias, float* y,
               int ldy, float eps = kLayerNormEps);

}  // namespace sharp::ops
