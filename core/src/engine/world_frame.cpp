// Focal frame -> world frame: see sharp/engine/world_frame.h.
#include "sharp/engine/world_frame.h"

#include "sharp/ops/float_math.h"

namespace sharp::engine {

void FocalToWorld(const float* xy, int n, const float origin[2], float theta, double* out, const float* base) {
  double s, c;
  ops::SinCosD(theta, &s, &c);  // our own fixed sequence, not libm: the same bits everywhere
  const double ox = static_cast<double>(origin[0]);
  const double oy = static_cast<double>(origin[1]);
  const double bx = base != nullptr ? static_cast<double>(base[0]) : 0.0;
  const double by = base != nullptr ? static_cast<double>(base[1]) : 0.0;
  for (int i = 0; i < n; ++i) {
    const double u = bx + static_cast<double>(xy[2 * i]);
    const double v = by + static_cast<double>(xy[2 * i + 1]);
    out[2 * i] = ox + (c * u - s * v);
    out[2 * i + 1] = oy + (s * u + c * v);
  }
}

}  // namespace sharp::engine
