#include "sharp/model/consistency_module.h"

#include <cmath>

namespace sharp::model {

bool AnyEndpointWithinOneMetre(const float* y, int modes, int stride, int steps) {
  bool any = false;
  for (int k = 0; k < modes; ++k) {
    const float* p = y + static_cast<size_t>(k) * static_cast<size_t>(stride) + 2 * (steps - 1);
    const float x = p[0], yy = p[1];
    // sqrt is correctly rounded: comparing the rounded norm (not its square)
    // keeps torch's result at the 1 m boundary.
    any = any || std::sqrt(x * x + yy * yy) < 1.0f;
  }
  return any;
}

}  // namespace sharp::model
