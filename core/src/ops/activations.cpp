#include "sharp/ops/activations.h"

#include <cstring>

#include "sharp/ops/float_math.h"

// 16-float vector values (sharp/ops/float_math.h vec::) in inline code only:
// GCC's note that their ABI depends on AVX-512 concerns no call here.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

namespace sharp::ops {

// 16 lanes at a time (vec::GeluF: the same bits as GeluF per element).
void GeluInPlace(float* x, int n) {
  int i = 0;
  for (; i + 16 <= n; i += 16) {
    vec::F16 v;
    std::memcpy(&v, x + i, sizeof v);
    v = vec::GeluF(v);
    std::memcpy(x + i, &v, sizeof v);
  }
  for (; i < n; ++i) x[i] = GeluF(x[i]);
}

void ReluInPlace(float* x, int n) {
  for (int i = 0; i < n; ++i) x[i] = x[i] < 0.0f ? 0.0f : x[i];
}

}  // namespace sharp::ops
