// Positional embedding of the scene tokens: pos_embed([x, y, cos a, sin a])
// with pos_embed = Linear(4, D) -> GELU -> Linear(D, D). Agent angle = heading
// at the last history step; lane angle = lane_angles. Added to the tokens only
// after the target-centric sets were built (those use the tokens without it).
// The same two-layer form serves target_pos_embed, target_center_embed and
// traj_embed (TwoLayerGelu).
#pragma once

#include "sharp/model/scratch.h"
#include "sharp/model/weights.h"
#include "sharp/ops/float_math.h"
#include "sharp/ops/linear.h"

namespace sharp::model {

// out[rows x l2.out] = l2(GELU(l0(in[rows x l0.in]))). Scratch: rows * l0.out.
inline void TwoLayerGelu(const TwoLayerWeights& w, const float* in, int rows, float* out, int ldo, float* hidden,
                         ops::GemmScratch* gs) {
  ops::Linear(w.l0, in, w.l0.in, rows, hidden, w.l0.out, gs, ops::Activation::kGelu);
  ops::Linear(w.l2, hidden, w.l2.in, rows, out, ldo, gs);
}

// Geometry input of pos_embed for one token.
inline void PoseFeatures(float x, float y, float angle, float out[4]) {
  out[0] = x;
  out[1] = y;
  ops::SinCosF(angle, &out[3], &out[2]);
}

template <class Cfg>
class PositionalEmbedding {
 public:
  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kS = Cfg::kMaxTokens;
  static constexpr size_t kScratchFloats =
      Pad16(static_cast<size_t>(kS) * 4) + Pad16(static_cast<size_t>(kS) * kD);
  static constexpr size_t ScratchFloats(int /*workers*/) { return kScratchFloats; }

  // out[i] = pos_embed of (center[i], angle[i]), i < n.
  static void Forward(const TwoLayerWeights& w, const float (*center)[2], const float* angle, int n, float* out,
                      Scratch s, ops::GemmScratch* gs) {
    float* in = s.Take(static_cast<size_t>(kS) * 4);
    float* hidden = s.Take(static_cast<size_t>(kS) * kD);
    for (int i = 0; i < n; ++i) PoseFeatures(center[i][0], center[i][1], angle[i], in + 4 * i);
    TwoLayerGelu(w, in, n, out, kD, hidden, gs);
  }
};

}  // namespace sharp::model
