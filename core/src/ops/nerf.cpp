#include "sharp/ops/nerf.h"

#include "sharp/ops/float_math.h"

namespace sharp::ops {

void NerfEncode(const float* p, int n, float* out, int frequencies) {
  float freq = 1.0f;  // 2^f exactly, as torch's 2.0 ** linspace(0, F-1, F) in float32
  for (int f = 0; f < frequencies; ++f) {
    float* s = out + 2 * n * f;
    float* c = s + n;
    for (int i = 0; i < n; ++i) SinCosF(p[i] * freq, &s[i], &c[i]);
    freq = freq * 2.0f;
  }
}

}  // namespace sharp::ops
