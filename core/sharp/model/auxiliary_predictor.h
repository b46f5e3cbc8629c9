// Auxiliary predictor (`dense_predictor`): one trajectory per other agent,
// Linear(D, 256) -> ReLU -> Linear(256, 2 T_f) on the encoded agent tokens
// 1..N-1 after the scene encoder (y_hat_others, in the focal frame).
#pragma once

#include "sharp/model/scratch.h"
#include "sharp/model/weights.h"
#include "sharp/ops/linear.h"

namespace sharp::model {

template <class Cfg>
class AuxiliaryPredictor {
 public:
  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kA = Cfg::kMaxAgents;
  static constexpr int kTf = Cfg::kFutureSteps;
  static constexpr int kHidden = 256;
  static constexpr size_t ScratchFloats(int /*workers*/) { return Pad16(static_cast<size_t>(kA) * kHidden); }

  // tokens [n x D] -> out [n x 2 T_f].
  static void Forward(const SharpWeights& w, const float* tokens, int n, float* out, Scratch s,
                      ops::GemmScratch* gs) {
    float* hidden = s.Take(static_cast<size_t>(kA) * kHidden);
    ops::Linear(w.dense_predictor.l0, tokens, kD, n, hidden, kHidden, gs, ops::Activation::kRelu);
    ops::Linear(w.dense_predictor.l2, hidden, kHidden, n, out, 2 * kTf, gs);
  }
};

}  // namespace sharp::model
