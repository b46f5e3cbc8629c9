#include "sharp/ops/layer_norm.h"

#include <cmath>

#include "sharp/ops/reduce.h"

namespace sharp::ops {

void LayerNorm(const float* x, int ldx, int rows, int dim, const float* weight, const float* bias, float* y,
               int ldy, float eps) {
  const float inv_dim = 1.0f / static_cast<float>(dim);
  for (int r = 0; r < rows; ++r) {
    const float* xr = x + static_cast<long>(r) * ldx;
    float* yr = y + static_cast<long>(r) * ldy;
    const float mean = SumFixed(xr, dim) * inv_dim;
    const float var = SumSquaredDeviation(xr, dim, mean) * inv_dim;
    const float rstd = 1.0f / std::sqrt(var + eps);  // IEEE sqrt: correctly rounded everywhere
    if (weight != nullptr) {
      for (int i = 0; i < dim; ++i) yr[i] = ((xr[i] - mean) * rstd) * weight[i] + bias[i];
    } else {
      for (int i = 0; i < dim; ++i) yr[i] = (xr[i] - mean) * rstd;
    }
  }
}

}  // namespace sharp::ops
