#include "sharp/model/frame_geometry.h"

#include <cmath>

#include "sharp/ops/float_math.h"

namespace sharp::model {

int RelayIndex(float timestamp, float memory_timestamp, float frame_rate) {
  const float q = (timestamp - memory_timestamp) / frame_rate;
  // torch .long() truncates toward zero; callers ensure q is finite and small.
  const int idx = static_cast<int>(q) - 1;
  return idx < 0 ? 0 : idx;
}

float WrapAngle(float a) {
  const float kPi = 3.14159265358979323846f;         // float32(math.pi)
  const float kTwoPi = 6.28318530717958647692f;      // float32(2 * math.pi)
  const float s = a + kPi;
  float m = std::fmod(s, kTwoPi);                     // exact
  if (m != 0.0f && ((kTwoPi < 0.0f) != (m < 0.0f))) m = m + kTwoPi;  // floor modulo, as torch.remainder
  return m - kPi;
}

void MemoryPose(float timestamp, float theta, const float origin[2], float memory_timestamp, float memory_theta,
                const float memory_origin[2], float pose[4]) {
  pose[0] = timestamp - memory_timestamp;
  pose[1] = WrapAngle(theta - memory_theta);
  pose[2] = origin[0] - memory_origin[0];
  pose[3] = origin[1] - memory_origin[1];
}

void ReprojectPrevious(const float* glo, int modes, int steps, int index, float theta, float* out) {
  float s, c;
  ops::SinCosF(theta, &s, &c);
  for (int m = 0; m < modes; ++m) {
    const float* g = glo + static_cast<long>(m) * steps * 2;
    float* o = out + static_cast<long>(m) * steps * 2;
    const float ax = g[2 * index], ay = g[2 * index + 1];
    for (int t = 0; t < steps; ++t) {
      const float px = g[2 * t] - ax;
      const float py = g[2 * t + 1] - ay;
      o[2 * t] = px * c + py * s;        // [px, py] @ [[c, -s], [s, c]]
      o[2 * t + 1] = px * -s + py * c;
    }
  }
}

void WorldOriented(const float* y, int points, float theta, float* out) {
  float s, c;
  ops::SinCosF(theta, &s, &c);
  // R^-1 = adj(R) / det(R), det = c*c + s*s (1 up to rounding).
  const float det = c * c + s * s;
  const float i00 = c / det, i01 = s / det, i10 = -s / det, i11 = c / det;
  for (int p = 0; p < points; ++p) {
    const float x = y[2 * p], yy = y[2 * p + 1];
    out[2 * p] = x * i00 + yy * i10;
    out[2 * p + 1] = x * i01 + yy * i11;
  }
}

}  // namespace sharp::model
