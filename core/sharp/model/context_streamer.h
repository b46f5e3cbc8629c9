// Instance-aware context streamer (`scene_interact`): the current scene
// tokens attend to the memory scene.
//
//   MLN with the current pose (all zeros; nerf(0) != 0, so it still
//   modulates) on the current tokens, MLN with the memory pose on the memory
//   tokens; the residual stream starts from the MLN output; 2 InterBlocks:
//   * agent tokens attend to ALL memory tokens (agents and lanes), with the
//     additive bias same_id * sigmoid(id_bias_logit) * 5 when the checkpoint
//     has biased interaction (ids compared in float32, agent queries against
//     every memory id, lanes included);
//   * lane tokens attend to the memory lanes only, without bias.
// At a stream's first step the memory is the current scene itself with zero
// pose (official `memory_dict is None`), so its MLN equals the current MLN.
// How the official two passes map onto one residual stream: above the class.
#pragma once

#include <cstring>

#include "sharp/model/motion_aware_layer_norm.h"
#include "sharp/model/scratch.h"
#include "sharp/model/transformer_blocks.h"
#include "sharp/model/weights.h"
#include "sharp/ops/float_math.h"

namespace sharp::model {

struct StreamerMemory {
  const float* tokens = nullptr;  // [count x D]; null = the current tokens (first step)
  const float* ids = nullptr;     // [count]
  int count = 0;
  int num_agents = 0;             // memory rows [0, num_agents) are agents
};

// The official code runs the module twice (agents, lanes) with the same
// weights; both query sets are one residual stream here and share the memory
// key/value projection, which is the same arithmetic. Padding tokens keep
// their pre-stream values in the official code; they are not on the compact
// axis at all here.
template <class Cfg>
class ContextStreamer {
 public:
  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kS = Cfg::kMaxTokens;
  static constexpr int kA = Cfg::kMaxAgents;
  static constexpr BlockDims kDims{Cfg::kEmbedDim, Cfg::kNumHeads, Cfg::kMlpHidden};
  static constexpr size_t ScratchFloats(int workers) {
    return 4 * Pad16(kD) + Pad16(static_cast<size_t>(kS) * kD) + Pad16(static_cast<size_t>(kA) * kS) +
           MaxOf(MlnCodeScratchFloats(kD), InterBlockScratchFloats(kS, kS, kDims, workers));
  }

  // x [na + nl x D]: in, tokens + pos_embed (agents then lanes); out, streamed.
  static void Forward(const SharpWeights& w, float* x, const float* ids, int na, int nl, const StreamerMemory& memory,
                      const float pose[4], Scratch scratch, const Exec& ex) {
    ops::GemmScratch* gs = ex.gemm;
    const InteractionWeights& iw = w.scene_interact;
    const int n = na + nl;
    const bool first = memory.tokens == nullptr;
    const int nm = first ? n : memory.count;
    const int nm_agents = first ? na : memory.num_agents;
    const float* mem_ids = first ? ids : memory.ids;
    Scratch s = scratch;
    float* gamma_cur = s.Take(kD);
    float* beta_cur = s.Take(kD);
    float* gamma_mem = s.Take(kD);
    float* beta_mem = s.Take(kD);
    float* mem = s.Take(static_cast<size_t>(kS) * kD);
    float* bias = s.Take(static_cast<size_t>(kA) * kS);
    const float zero_pose[4] = {0.0f, 0.0f, 0.0f, 0.0f};
    MlnCode(iw.mln, kD, zero_pose, gamma_cur, beta_cur, s.Rest(), gs);
    if (first) {
      MlnApply(gamma_cur, beta_cur, kD, x, n, x);
      std::memcpy(mem, x, sizeof(float) * static_cast<size_t>(n) * kD);
    } else {
      MlnCode(iw.mln, kD, pose, gamma_mem, beta_mem, s.Rest(), gs);
      MlnApply(gamma_mem, beta_mem, kD, memory.tokens, nm, mem);
      MlnApply(gamma_cur, beta_cur, kD, x, n, x);
    }
    for (int i_blk = 0; i_blk < Cfg::kInteractionDepth; ++i_blk) {
      const InterBlockWeights& blk = iw.blocks[i_blk];
      AttentionSegment seg[2];
      seg[0].q_begin = 0;
      seg[0].q_count = na;
      seg[0].k_begin = 0;
      seg[0].k_count = nm;
      if (blk.id_bias_logit != nullptr) {
        const float strength = ops::SigmoidF(*blk.id_bias_logit) * Cfg::kMaxIdBias;
        for (int i = 0; i < na; ++i) {
          float* bi = bias + static_cast<size_t>(i) * static_cast<size_t>(nm);
          for (int j = 0; j < nm; ++j) bi[j] = ids[i] == mem_ids[j] ? strength : 0.0f;
        }
        seg[0].bias = bias;
        seg[0].ld_bias = nm;
      }
      seg[1].q_begin = na;
      seg[1].q_count = nl;
      seg[1].k_begin = nm_agents;
      seg[1].k_count = nm - nm_agents;
      InterBlock(blk.block, kDims, x, n, mem, nm, seg, 2, s.Rest(), ex);
    }
  }
};

}  // namespace sharp::model
