// The three transformer block variants of SHARP, over row-major token
// matrices (eval mode: dropout and DropPath are identities).
//
//   SelfAttentionBlock  transformer_blocks.Block / custom Block without
//                       cross-attention (agent encoder, scene encoder,
//                       target-centric encoder): x += attn(n1(x)); x += mlp(n2(x)).
//   CrossAttentionBlock custom Block.forward_custom (decoder): q = n1(query),
//                       keys normk(ctx), values normkv(ctx), and the residual
//                       starts from the NORMALIZED query: x = q + attn; x += mlp(n2(x)).
//   InterBlock          context streamer / trajectory relay: queries and memory
//                       share norm1; several query segments may attend to
//                       different key ranges of the same memory, each with an
//                       optional additive bias.
// Sizes are run-time (the shared kernels of the templated blocks); every
// buffer comes from the caller's Scratch, sized by *ScratchFloats.
#pragma once

#include <cstddef>
#include <cstdint>

#include "sharp/model/exec.h"
#include "sharp/model/scratch.h"
#include "sharp/model/weights.h"
#include "sharp/ops/attention.h"

namespace sharp::model {

struct BlockDims {
  int dim;
  int heads;
  int hidden;
};

// Threads: every block splits its rows (LayerNorms, projections, MLP) and its
// attention heads into tasks of `ex` (sharp/model/exec.h); results are the
// same for any worker count. `workers` in the *ScratchFloats functions is the
// largest ex.workers the scratch must serve.

// x[rows x D] += fc2(GELU(fc1(LN2(x)))). Scratch: rows * (D + hidden).
constexpr size_t FeedForwardScratchFloats(int rows, const BlockDims& d) {
  return Pad16(static_cast<size_t>(rows) * static_cast<size_t>(d.dim)) +
         Pad16(static_cast<size_t>(rows) * static_cast<size_t>(d.hidden));
}
void FeedForwardResidual(const LayerNormWeights& norm2, const FeedForwardWeights& mlp, const BlockDims& d, float* x,
                         int rows, Scratch scratch, const Exec& ex);

// Self-attention block over `batch` sequences of `seq_len` tokens each
// (x is [batch*seq_len x D]); key_padding_mask [batch*seq_len] or null.
constexpr size_t SelfAttentionBlockScratchFloats(int rows, int seq_len, const BlockDims& d, int workers) {
  return Pad16(static_cast<size_t>(rows) * static_cast<size_t>(d.dim)) +
         Pad16(static_cast<size_t>(rows) * 3 * static_cast<size_t>(d.dim)) +
         Pad16(static_cast<size_t>(rows) * static_cast<size_t>(d.dim)) +
         Pad16(static_cast<size_t>(rows) * static_cast<size_t>(d.hidden)) +
         static_cast<size_t>(workers) * Pad16(ops::AttendScratchFloats(seq_len));
}
void SelfAttentionBlock(const TransformerBlockWeights& w, const BlockDims& d, float* x, int batch, int seq_len,
                        const uint8_t* key_padding_mask, Scratch scratch, const Exec& ex);

// Decoder cross-attention block: query [nq x D] in/out, context [nk x D].
constexpr size_t CrossAttentionBlockScratchFloats(int nq, int nk, const BlockDims& d) {
  return MaxOf(3 * Pad16(static_cast<size_t>(nq) * static_cast<size_t>(d.dim)) +
                   2 * Pad16(static_cast<size_t>(nk) * static_cast<size_t>(d.dim)) +
                   Pad16(static_cast<size_t>(nk) * 2 * static_cast<size_t>(d.dim)) +
                   Pad16(ops::AttendScratchFloats(nk)),
               FeedForwardScratchFloats(nq, d));
}
void CrossAttentionBlock(const CrossBlockWeights& w, const BlockDims& d, float* query, int nq, const float* context,
                         int nk, Scratch scratch, const Exec& ex);

// The same block for nq queries that each read their own context: query i
// attends contexts[i] (counts[i] rows, at most max_keys). Equal, row for
// row, to nq calls of CrossAttentionBlock with one query each.
constexpr size_t CrossAttentionSetsScratchFloats(int nq, int max_keys, const BlockDims& d, int workers) {
  return MaxOf(
      3 * Pad16(static_cast<size_t>(nq) * static_cast<size_t>(d.dim)) +
          static_cast<size_t>(workers) * (2 * Pad16(static_cast<size_t>(max_keys) * static_cast<size_t>(d.dim)) +
                                          Pad16(static_cast<size_t>(max_keys) * 2 * static_cast<size_t>(d.dim)) +
                                          Pad16(ops::AttendScratchFloats(max_keys))),
      FeedForwardScratchFloats(nq, d));
}
void CrossAttentionSets(const CrossBlockWeights& w, const BlockDims& d, float* query, int nq,
                        const float* const* contexts, const int* counts, int max_keys, Scratch scratch,
                        const Exec& ex);

// One query range of an InterBlock: queries [q_begin, q_begin+q_count) attend
// memory rows [k_begin, k_begin+k_count); bias (optional) is
// [q_count x ld_bias], column 0 = memory row k_begin.
struct AttentionSegment {
  int q_begin = 0;
  int q_count = 0;
  int k_begin = 0;
  int k_count = 0;
  const float* bias = nullptr;
  int ld_bias = 0;
};

constexpr size_t InterBlockScratchFloats(int nq, int nk, const BlockDims& d, int workers) {
  return 3 * Pad16(static_cast<size_t>(nq) * static_cast<size_t>(d.dim)) +
         Pad16(static_cast<size_t>(nk) * static_cast<size_t>(d.dim)) +
         Pad16(static_cast<size_t>(nk) * 2 * static_cast<size_t>(d.dim)) +
         Pad16(static_cast<size_t>(nq) * static_cast<size_t>(d.hidden)) +
         static_cast<size_t>(workers) * Pad16(ops::AttendScratchFloats(nk));
}
void InterBlock(const TransformerBlockWeights& w, const BlockDims& d, float* x, int nq, const float* memory, int nk,
                const AttentionSegment* segments, int num_segments, Scratch scratch, const Exec& ex);

}  // namespace sharp::model
