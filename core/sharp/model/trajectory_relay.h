// Trajectory relay (only when a previous step exists): the current mode
// features attend to the previous step's mode features, and a correction of
// the predicted (x, y) is added.
//
//   cur = MLN(modes, zero pose) + traj_embed(y_hat flattened)
//   mem = MLN(previous modes, memory pose) + traj_embed(previous predictions
//         re-projected into this frame)
//   2 InterBlocks (`traj_interact`, no bias): cur attends to mem
//   y_hat += stream_loc(cur)   (D -> 256 -> ReLU -> D -> ReLU -> 2 T_f)
// pi is not changed. The relayed mode features are what the memory stores.
#pragma once

#include "sharp/model/motion_aware_layer_norm.h"
#include "sharp/model/positional_embedding.h"
#include "sharp/model/scratch.h"
#include "sharp/model/transformer_blocks.h"
#include "sharp/model/weights.h"
#include "sharp/ops/linear.h"

namespace sharp::model {

template <class Cfg>
class TrajectoryRelay {
 public:
  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;
  static constexpr BlockDims kDims{Cfg::kEmbedDim, Cfg::kNumHeads, Cfg::kMlpHidden};
  static constexpr size_t ScratchFloats(int workers) {
    return 4 * Pad16(kD) + 3 * Pad16(static_cast<size_t>(kK) * kD) + Pad16(static_cast<size_t>(kK) * 256) +
           MaxOf(MlnCodeScratchFloats(kD), InterBlockScratchFloats(kK, kK, kDims, workers));
  }

  // modes [K x D] and y_hat [K x 2 T_f] in place; memory_modes [K x D]; previous [K x 2 T_f].
  static void Forward(const SharpWeights& w, float* modes, float* y_hat, const float* memory_modes,
                      const float* previous, const float pose[4], Scratch scratch, const Exec& ex) {
    ops::GemmScratch* gs = ex.gemm;
    const InteractionWeights& iw = w.traj_interact;
    Scratch s = scratch;
    float* gamma_cur = s.Take(kD);
    float* beta_cur = s.Take(kD);
    float* gamma_mem = s.Take(kD);
    float* beta_mem = s.Take(kD);
    float* mem = s.Take(static_cast<size_t>(kK) * kD);
    float* add = s.Take(static_cast<size_t>(kK) * kD);
    float* h = s.Take(static_cast<size_t>(kK) * kD);
    float* hidden = s.Take(static_cast<size_t>(kK) * 256);
    const float zero_pose[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    MlnCode(iw.mln, kD, zero_pose, gamma_cur, beta_cur, s.Rest(), gs);
    MlnCode(iw.mln, kD, pose, gamma_mem, beta_mem, s.Rest(), gs);

    TwoLayerGelu(w.traj_embed, y_hat, kK, add, kD, hidden, gs);
    MlnApply(gamma_cur, beta_cur, kD, modes, kK, modes);
    for (int i = 0; i < kK * kD; ++i) modes[i] = modes[i] + add[i];

    TwoLayerGelu(w.traj_embed, previous, kK, add, kD, hidden, gs);
    MlnApply(gamma_mem, beta_mem, kD, memory_modes, kK, mem);
    for (int i = 0; i < kK * kD; ++i) mem[i] = mem[i] + add[i];

    AttentionSegment seg;
    seg.q_count = kK;
    seg.k_count = kK;
    for (int i = 0; i < Cfg::kInteractionDepth; ++i) {
      InterBlock(iw.blocks[i].block, kDims, modes, kK, mem, kK, &seg, 1, s.Rest(), ex);
    }

    ops::Linear(w.stream_loc[0], modes, kD, kK, hidden, 256, gs, ops::Activation::kRelu);
    ops::Linear(w.stream_loc[1], hidden, 256, kK, h, kD, gs, ops::Activation::kRelu);
    ops::Linear(w.stream_loc[2], h, kD, kK, y_hat, 2 * kTf, gs, ops::Activation::kNone, /*accumulate=*/true);
  }
};

}  // namespace sharp::model
