#include "sharp/ops/activations.h"

namespace sharp::ops {

// GeluInPlace is per kernel set (kernels/activation_kernels.inc).

void ReluInPlace(float* x, int n) {
  for (int i = 0; i < n; ++i) x[i] = x[i] < 0.0f ? 0.0f : x[i];
}

}  // namespace sharp::ops
