// Multimodal decoder: K learned mode queries (mode_embed) read the encoded
// scene. Each of the 3 rounds: cross-attention of the queries to all scene
// tokens (lane_blks[r]); then, when target-centric sets exist, each mode's
// query attends to its own set (target_blks[r]). Both use the decoder's custom
// block (residual from the normalized query, separate normk / normkv). Heads:
// loc (D -> 2D -> ReLU -> 2 T_f) gives y_hat, pi (D -> 2D -> ReLU -> 1) the
// logits.
#pragma once

#include <cstring>

#include "sharp/model/scratch.h"
#include "sharp/model/target_centric_encoder.h"
#include "sharp/model/transformer_blocks.h"
#include "sharp/model/weights.h"
#include "sharp/ops/linear.h"

namespace sharp::model {

template <class Cfg>
class MultimodalDecoder {
 public:
  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kS = Cfg::kMaxTokens;
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;
  static constexpr BlockDims kDims{Cfg::kEmbedDim, Cfg::kNumHeads, Cfg::kMlpHidden};
  static constexpr size_t ScratchFloats(int workers) {
    return MaxOf(MaxOf(CrossAttentionBlockScratchFloats(kK, kS, kDims),
                       CrossAttentionSetsScratchFloats(kK, kS, kDims, workers)),
                 Pad16(static_cast<size_t>(kK) * 2 * kD));
  }

  // modes [K x D], y_hat [K x 2 T_f] (x0, y0, x1, ...), pi [K]. sets may be null.
  // queries: the initial mode queries [K x D]; null = mode_embed (the
  // multi-agent model starts its non-reference rows from new_mode_embed).
  static void Forward(const SharpWeights& w, const float* scene, int n, const TargetSets<Cfg>* sets, float* modes,
                      float* y_hat, float* pi, Scratch scratch, const Exec& ex, const float* queries = nullptr) {
    ops::GemmScratch* gs = ex.gemm;
    const DecoderWeights& dw = w.decoder;
    std::memcpy(modes, queries != nullptr ? queries : dw.mode_embed, sizeof(float) * kK * kD);
    for (int r = 0; r < Cfg::kDecoderDepth; ++r) {
      CrossAttentionBlock(dw.lane_blks[r], kDims, modes, kK, scene, n, scratch, ex);
      if (sets != nullptr) {
        // Each mode's query attends its own set (one task per mode).
        const float* contexts[size_t{kK}];
        for (int k = 0; k < kK; ++k) contexts[k] = &sets->feat[k][0][0];
        CrossAttentionSets(dw.target_blks[r], kDims, modes, kK, contexts, sets->count, kS, scratch, ex);
      }
    }
    Scratch s = scratch;
    float* hidden = s.Take(static_cast<size_t>(kK) * 2 * kD);
    ops::Linear(dw.loc.l0, modes, kD, kK, hidden, 2 * kD, gs, ops::Activation::kRelu);
    ops::Linear(dw.loc.l2, hidden, 2 * kD, kK, y_hat, 2 * kTf, gs);
    ops::Linear(dw.pi.l0, modes, kD, kK, hidden, 2 * kD, gs, ops::Activation::kRelu);
    ops::Linear(dw.pi.l2, hidden, 2 * kD, kK, pi, 1, gs);
  }
};

}  // namespace sharp::model
