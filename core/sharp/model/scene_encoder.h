// Scene encoder: 4 pre-norm self-attention blocks (`blocks`) over all real
// tokens (no padding on the compact axis, so no mask), then LayerNorm `norm`.
// Its output is both the decoder's context and the next step's memory.
#pragma once

#include "sharp/model/scratch.h"
#include "sharp/model/transformer_blocks.h"
#include "sharp/model/weights.h"
#include "sharp/ops/layer_norm.h"

namespace sharp::model {

template <class Cfg>
class SceneEncoder {
 public:
  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kS = Cfg::kMaxTokens;
  static constexpr BlockDims kDims{Cfg::kEmbedDim, Cfg::kNumHeads, Cfg::kMlpHidden};
  static constexpr size_t ScratchFloats(int workers) { return SelfAttentionBlockScratchFloats(kS, kS, kDims, workers); }

  // x [n x D] in place (rows and heads split between ex's workers).
  static void Forward(const SharpWeights& w, float* x, int n, Scratch scratch, const Exec& ex) {
    for (int i = 0; i < Cfg::kEncoderDepth; ++i) SelfAttentionBlock(w.blocks[i], kDims, x, 1, n, nullptr, scratch, ex);
    ops::LayerNorm(x, kD, n, kD, w.norm.weight, w.norm.bias, x, kD);
  }
};

}  // namespace sharp::model
