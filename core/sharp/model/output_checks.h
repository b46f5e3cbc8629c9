// What a model step checks and derives from the network's outputs before it
// returns them: that every value is finite (kStepNonFiniteOutput otherwise),
// and the mode probabilities (softmax of the K logits, float32, fixed order).
#pragma once

#include <cmath>

#include "sharp/ops/float_math.h"

namespace sharp::model {

inline bool AllFinite(const float* p, int n) {
  for (int i = 0; i < n; ++i) {
    if (!std::isfinite(p[i])) return false;
  }
  return true;
}

// p = softmax(logits) over k modes: max subtracted, ascending sum.
inline void ModeProbabilities(const float* logits, int k, float* p) {
  float m = logits[0];
  for (int i = 1; i < k; ++i) m = logits[i] > m ? logits[i] : m;
  float sum = 0.0f;
  for (int i = 0; i < k; ++i) {
    p[i] = ops::ExpF(logits[i] - m);
    sum = sum + p[i];
  }
  for (int i = 0; i < k; ++i) p[i] = p[i] / sum;
}

}  // namespace sharp::model
