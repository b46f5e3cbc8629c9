#include "sharp/model/transformer_blocks.h"

#include <cstring>

#include "sharp/ops/layer_norm.h"
#include "sharp/ops/linear.h"

namespace sharp::model {

void FeedForwardResidual(const LayerNormWeights& norm2, const FeedForwardWeights& mlp, const BlockDims& d, float* x,
                         int rows, Scratch s, ops::GemmScratch* gs) {
  float* h = s.Take(static_cast<size_t>(rows) * d.dim);
  float* hidden = s.Take(static_cast<size_t>(rows) * d.hidden);
  ops::LayerNorm(x, d.dim, rows, d.dim, norm2.weight, norm2.bias, h, d.dim);
  ops::Linear(mlp.fc1, h, d.dim, rows, hidden, d.hidden, gs, ops::Activation::kGelu);
  ops::Linear(mlp.fc2, hidden, d.hidden, rows, x, d.dim, gs, ops::Activation::kNone, /*accumulate=*/true);
}

void SelfAttentionBlock(const TransformerBlockWeights& w, const BlockDims& d, float* x, int batch, int seq_len,
                        const uint8_t* key_padding_mask, Scratch scratch, ops::GemmScratch* gs) {
  const int rows = batch * seq_len;
  {
    Scratch s = scratch;
    float* h = s.Take(static_cast<size_t>(rows) * d.dim);
    float* qkv = s.Take(static_cast<size_t>(rows) * 3 * d.dim);
    float* attn = s.Take(static_cast<size_t>(rows) * d.dim);
    float* soft = s.Take(ops::AttendScratchFloats(seq_len));
    ops::LayerNorm(x, d.dim, rows, d.dim, w.norm1.weight, w.norm1.bias, h, d.dim);
    ops::ProjectQkv(w.attn, d.dim, d.heads, h, d.dim, rows, qkv, 3 * d.dim, gs);
    ops::AttendArgs a;
    a.batch = batch;
    a.queries_per_seq = seq_len;
    a.keys_per_seq = seq_len;
    a.heads = d.heads;
    a.head_dim = d.dim / d.heads;
    a.q = qkv;
    a.k = qkv + d.dim;
    a.v = qkv + 2 * d.dim;
    a.ldq = a.ldk = a.ldv = 3 * d.dim;
    a.key_padding_mask = key_padding_mask;
    a.out = attn;
    a.ldo = d.dim;
    ops::Attend(a, soft, gs);
    ops::ProjectOutput(w.attn, d.dim, attn, d.dim, rows, x, d.dim, /*accumulate=*/true, gs);
  }
  FeedForwardResidual(w.norm2, w.mlp, d, x, rows, scratch, gs);
}

void CrossAttentionBlock(const CrossBlockWeights& w, const BlockDims& d, float* query, int nq, const float* context,
                         int nk, Scratch scratch, ops::GemmScratch* gs) {
  {
    Scratch s = scratch;
    float* qn = s.Take(static_cast<size_t>(nq) * d.dim);
    float* q = s.Take(static_cast<size_t>(nq) * d.dim);
    float* attn = s.Take(static_cast<size_t>(nq) * d.dim);
    float* kn = s.Take(static_cast<size_t>(nk) * d.dim);
    float* vn = s.Take(static_cast<size_t>(nk) * d.dim);
    float* kv = s.Take(static_cast<size_t>(nk) * 2 * d.dim);
    float* soft = s.Take(ops::AttendScratchFloats(nk));
    ops::LayerNorm(query, d.dim, nq, d.dim, w.norm1.weight, w.norm1.bias, qn, d.dim);
    ops::LayerNorm(context, d.dim, nk, d.dim, w.normk.weight, w.normk.bias, kn, d.dim);
    ops::LayerNorm(context, d.dim, nk, d.dim, w.normkv.weight, w.normkv.bias, vn, d.dim);
    ops::ProjectQueries(w.attn, d.dim, d.heads, qn, d.dim, nq, q, d.dim, gs);
    ops::ProjectKeysOrValues(w.attn, d.dim, 1, kn, d.dim, nk, kv, 2 * d.dim, gs);
    ops::ProjectKeysOrValues(w.attn, d.dim, 2, vn, d.dim, nk, kv + d.dim, 2 * d.dim, gs);
    ops::AttendArgs a;
    a.queries_per_seq = nq;
    a.keys_per_seq = nk;
    a.heads = d.heads;
    a.head_dim = d.dim / d.heads;
    a.q = q;
    a.ldq = d.dim;
    a.k = kv;
    a.v = kv + d.dim;
    a.ldk = a.ldv = 2 * d.dim;
    a.out = attn;
    a.ldo = d.dim;
    ops::Attend(a, soft, gs);
    // The residual starts from the normalized query.
    std::memcpy(query, qn, sizeof(float) * static_cast<size_t>(nq) * d.dim);
    ops::ProjectOutput(w.attn, d.dim, attn, d.dim, nq, query, d.dim, /*accumulate=*/true, gs);
  }
  FeedForwardResidual(w.norm2, w.mlp, d, query, nq, scratch, gs);
}

void InterBlock(const TransformerBlockWeights& w, const BlockDims& d, float* x, int nq, const float* memory, int nk,
                const AttentionSegment* segments, int num_segments, Scratch scratch, ops::GemmScratch* gs) {
  {
    Scratch s = scratch;
    float* hq = s.Take(static_cast<size_t>(nq) * d.dim);
    float* q = s.Take(static_cast<size_t>(nq) * d.dim);
    float* attn = s.Take(static_cast<size_t>(nq) * d.dim);
    float* hk = s.Take(static_cast<size_t>(nk) * d.dim);
    float* kv = s.Take(static_cast<size_t>(nk) * 2 * d.dim);
    float* soft = s.Take(ops::AttendScratchFloats(nk));
    ops::LayerNorm(x, d.dim, nq, d.dim, w.norm1.weight, w.norm1.bias, hq, d.dim);
    ops::LayerNorm(memory, d.dim, nk, d.dim, w.norm1.weight, w.norm1.bias, hk, d.dim);  // norm1 shared
    ops::ProjectQueries(w.attn, d.dim, d.heads, hq, d.dim, nq, q, d.dim, gs);
    ops::ProjectKeysValues(w.attn, d.dim, hk, d.dim, nk, kv, 2 * d.dim, gs);
    for (int i = 0; i < num_segments; ++i) {
      const AttentionSegment& g = segments[i];
      if (g.q_count <= 0) continue;
      ops::AttendArgs a;
      a.queries_per_seq = g.q_count;
      a.keys_per_seq = g.k_count;
      a.heads = d.heads;
      a.head_dim = d.dim / d.heads;
      a.q = q + static_cast<size_t>(g.q_begin) * d.dim;
      a.ldq = d.dim;
      a.k = kv + static_cast<size_t>(g.k_begin) * 2 * d.dim;
      a.v = a.k + d.dim;
      a.ldk = a.ldv = 2 * d.dim;
      a.bias = g.bias;
      a.ld_bias = g.ld_bias;
      a.out = attn + static_cast<size_t>(g.q_begin) * d.dim;
      a.ldo = d.dim;
      ops::Attend(a, soft, gs);
    }
    ops::ProjectOutput(w.attn, d.dim, attn, d.dim, nq, x, d.dim, /*accumulate=*/true, gs);
  }
  FeedForwardResidual(w.norm2, w.mlp, d, x, nq, scratch, gs);
}

}  // namespace sharp::model
