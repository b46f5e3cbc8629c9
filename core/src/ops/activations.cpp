#include "sharp/ops/activations.h"

#include "sharp/ops/float_math.h"

namespace sharp::ops {

void GeluInPlace(float* x, int n) {
  for (int i = 0; i < n; ++i) x[i] = GeluF(x[i]);
}

void ReluInPlace(float* x, int n) {
  for (int i = 0; i < n; ++i) x[i] = x[i] < 0.0f ? 0.0f : x[i];
}

}  // namespace sharp::ops
