#include "sharp/model/transformer_blocks.h"

#include <cstring>

#include "sharp/ops/layer_norm.h"
#include "sharp/ops/linear.h"

namespace sharp::model {
namespace {

// Below this many query-key products per head a block's attention runs on the caller.
constexpr long kParallelAttentionWork = 2048;

// Attend over a's sequences and heads, split into tasks: sequence ranges when
// there are many sequences, else (sequence, head) pairs. soft: per-worker
// slices of `soft_stride` floats.
void AttendTasks(const ops::AttendArgs& a, float* soft, size_t soft_stride, const Exec& ex) {
  const long work = static_cast<long>(a.batch) * a.queries_per_seq * a.keys_per_seq;
  if (!ex.parallel() || work < kParallelAttentionWork) {
    ops::Attend(a, soft, ex.gemm);
    return;
  }
  const bool by_sequence = a.batch >= 4 * ex.workers;
  const int tasks = by_sequence ? 4 * ex.workers : a.batch * a.heads;
  auto run = [&](int t, int w) {
    ops::AttendArgs s = a;
    int b0, b1;
    if (by_sequence) {
      b0 = static_cast<int>(static_cast<long>(a.batch) * t / tasks);
      b1 = static_cast<int>(static_cast<long>(a.batch) * (t + 1) / tasks);
      if (b0 == b1) return;
    } else {
      b0 = t / a.heads;
      b1 = b0 + 1;
      s.head_begin = t % a.heads;
      s.head_count = 1;
    }
    const long q0 = static_cast<long>(b0) * a.queries_per_seq, k0 = static_cast<long>(b0) * a.keys_per_seq;
    s.batch = b1 - b0;
    s.q = a.q + q0 * a.ldq;
    s.k = a.k + k0 * a.ldk;
    s.v = a.v + k0 * a.ldv;
    if (a.key_padding_mask != nullptr) s.key_padding_mask = a.key_padding_mask + k0;
    if (a.bias != nullptr) s.bias = a.bias + q0 * a.ld_bias;
    s.out = a.out + q0 * a.ldo;
    ops::Attend(s, soft + static_cast<size_t>(w) * soft_stride, ex.gemm + w);
  };
  ex.For(tasks, run);
}

// Rows [r0, r1) of x += fc2(GELU(fc1(LN2(x)))), h and hidden full-size buffers.
void FeedForwardRows(const LayerNormWeights& norm2, const FeedForwardWeights& mlp, const BlockDims& d, float* x,
                     int r0, int r1, float* h, float* hidden, ops::GemmScratch* gs) {
  const int rows = r1 - r0;
  float* xr = x + static_cast<size_t>(r0) * static_cast<size_t>(d.dim);
  float* hr = h + static_cast<size_t>(r0) * static_cast<size_t>(d.dim);
  float* hid = hidden + static_cast<size_t>(r0) * static_cast<size_t>(d.hidden);
  ops::LayerNorm(xr, d.dim, rows, d.dim, norm2.weight, norm2.bias, hr, d.dim);
  ops::Linear(mlp.fc1, hr, d.dim, rows, hid, d.hidden, gs, ops::Activation::kGelu);
  ops::Linear(mlp.fc2, hid, d.hidden, rows, xr, d.dim, gs, ops::Activation::kNone, /*accumulate=*/true);
}

// Rows [r0, r1): x += attn Wo^T + bo, then the feed-forward residual.
void OutputAndFeedForwardRows(const TransformerBlockWeights& w, const BlockDims& d, float* x, const float* attn,
                              int r0, int r1, float* h, float* hidden, ops::GemmScratch* gs) {
  ops::ProjectOutput(w.attn, d.dim, attn + static_cast<size_t>(r0) * static_cast<size_t>(d.dim), d.dim, r1 - r0,
                     x + static_cast<size_t>(r0) * static_cast<size_t>(d.dim), d.dim, /*accumulate=*/true, gs);
  FeedForwardRows(w.norm2, w.mlp, d, x, r0, r1, h, hidden, gs);
}

}  // namespace

void FeedForwardResidual(const LayerNormWeights& norm2, const FeedForwardWeights& mlp, const BlockDims& d, float* x,
                         int rows, Scratch s, const Exec& ex) {
  float* h = s.Take(static_cast<size_t>(rows) * static_cast<size_t>(d.dim));
  float* hidden = s.Take(static_cast<size_t>(rows) * static_cast<size_t>(d.hidden));
  auto rows_task = [&](int r0, int r1, int w) { FeedForwardRows(norm2, mlp, d, x, r0, r1, h, hidden, ex.gemm + w); };
  ex.ForRows(rows, kRowGrain, rows_task);
}

void SelfAttentionBlock(const TransformerBlockWeights& w, const BlockDims& d, float* x, int batch, int seq_len,
                        const uint8_t* key_padding_mask, Scratch scratch, const Exec& ex) {
  const int rows = batch * seq_len;
  Scratch s = scratch;
  float* h = s.Take(static_cast<size_t>(rows) * static_cast<size_t>(d.dim));
  float* qkv = s.Take(static_cast<size_t>(rows) * 3 * static_cast<size_t>(d.dim));
  float* attn = s.Take(static_cast<size_t>(rows) * static_cast<size_t>(d.dim));
  float* hidden = s.Take(static_cast<size_t>(rows) * static_cast<size_t>(d.hidden));
  const size_t soft_stride = Pad16(ops::AttendScratchFloats(seq_len));
  float* soft = s.Take(static_cast<size_t>(ex.workers) * soft_stride);
  auto project = [&](int r0, int r1, int wk) {
    ops::LayerNorm(x + static_cast<size_t>(r0) * static_cast<size_t>(d.dim), d.dim, r1 - r0, d.dim, w.norm1.weight,
                   w.norm1.bias, h + static_cast<size_t>(r0) * static_cast<size_t>(d.dim), d.dim);
    ops::ProjectQkv(w.attn, d.dim, d.heads, h + static_cast<size_t>(r0) * static_cast<size_t>(d.dim), d.dim, r1 - r0,
                    qkv + static_cast<size_t>(r0) * 3 * static_cast<size_t>(d.dim), 3 * d.dim, ex.gemm + wk);
  };
  ex.ForRows(rows, kRowGrain, project);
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
  AttendTasks(a, soft, soft_stride, ex);
  auto finish = [&](int r0, int r1, int wk) { OutputAndFeedForwardRows(w, d, x, attn, r0, r1, h, hidden, ex.gemm + wk); };
  ex.ForRows(rows, kRowGrain, finish);
}

void CrossAttentionBlock(const CrossBlockWeights& w, const BlockDims& d, float* query, int nq, const float* context,
                         int nk, Scratch scratch, const Exec& ex) {
  {
    Scratch s = scratch;
    float* qn = s.Take(static_cast<size_t>(nq) * static_cast<size_t>(d.dim));
    float* q = s.Take(static_cast<size_t>(nq) * static_cast<size_t>(d.dim));
    float* attn = s.Take(static_cast<size_t>(nq) * static_cast<size_t>(d.dim));
    float* kn = s.Take(static_cast<size_t>(nk) * static_cast<size_t>(d.dim));
    float* vn = s.Take(static_cast<size_t>(nk) * static_cast<size_t>(d.dim));
    float* kv = s.Take(static_cast<size_t>(nk) * 2 * static_cast<size_t>(d.dim));
    float* soft = s.Take(ops::AttendScratchFloats(nk));
    ops::GemmScratch* gs = ex.gemm;
    ops::LayerNorm(query, d.dim, nq, d.dim, w.norm1.weight, w.norm1.bias, qn, d.dim);
    // The context's keys and values: rows split between the workers.
    auto context_rows = [&](int r0, int r1, int wk) {
      const size_t o = static_cast<size_t>(r0) * static_cast<size_t>(d.dim);
      ops::LayerNorm(context + o, d.dim, r1 - r0, d.dim, w.normk.weight, w.normk.bias, kn + o, d.dim);
      ops::LayerNorm(context + o, d.dim, r1 - r0, d.dim, w.normkv.weight, w.normkv.bias, vn + o, d.dim);
      ops::ProjectKeysOrValues(w.attn, d.dim, 1, kn + o, d.dim, r1 - r0, kv + 2 * o, 2 * d.dim, ex.gemm + wk);
      ops::ProjectKeysOrValues(w.attn, d.dim, 2, vn + o, d.dim, r1 - r0, kv + 2 * o + d.dim, 2 * d.dim,
                               ex.gemm + wk);
    };
    ex.ForRows(nk, kRowGrain, context_rows);
    ops::ProjectQueries(w.attn, d.dim, d.heads, qn, d.dim, nq, q, d.dim, gs);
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
    std::memcpy(query, qn, sizeof(float) * static_cast<size_t>(nq) * static_cast<size_t>(d.dim));
    ops::ProjectOutput(w.attn, d.dim, attn, d.dim, nq, query, d.dim, /*accumulate=*/true, gs);
  }
  FeedForwardResidual(w.norm2, w.mlp, d, query, nq, scratch, ex.Serial(0));
}

void CrossAttentionSets(const CrossBlockWeights& w, const BlockDims& d, float* query, int nq,
                        const float* const* contexts, const int* counts, int max_keys, Scratch scratch,
                        const Exec& ex) {
  {
    Scratch s = scratch;
    float* qn = s.Take(static_cast<size_t>(nq) * static_cast<size_t>(d.dim));
    float* q = s.Take(static_cast<size_t>(nq) * static_cast<size_t>(d.dim));
    float* attn = s.Take(static_cast<size_t>(nq) * static_cast<size_t>(d.dim));
    const size_t keys = static_cast<size_t>(max_keys) * static_cast<size_t>(d.dim);
    const size_t per_worker = 2 * Pad16(keys) + Pad16(2 * keys) + Pad16(ops::AttendScratchFloats(max_keys));
    float* slices = s.Take(static_cast<size_t>(ex.workers) * per_worker);
    ops::LayerNorm(query, d.dim, nq, d.dim, w.norm1.weight, w.norm1.bias, qn, d.dim);
    ops::ProjectQueries(w.attn, d.dim, d.heads, qn, d.dim, nq, q, d.dim, ex.gemm);
    // One task per query: its context's keys and values, then its attention.
    auto one = [&](int i, int wk) {
      const int nk = counts[i];
      float* kn = slices + static_cast<size_t>(wk) * per_worker;
      float* vn = kn + Pad16(keys);
      float* kv = vn + Pad16(keys);
      float* soft = kv + Pad16(2 * keys);
      ops::GemmScratch* gs = ex.gemm + wk;
      ops::LayerNorm(contexts[i], d.dim, nk, d.dim, w.normk.weight, w.normk.bias, kn, d.dim);
      ops::LayerNorm(contexts[i], d.dim, nk, d.dim, w.normkv.weight, w.normkv.bias, vn, d.dim);
      ops::ProjectKeysOrValues(w.attn, d.dim, 1, kn, d.dim, nk, kv, 2 * d.dim, gs);
      ops::ProjectKeysOrValues(w.attn, d.dim, 2, vn, d.dim, nk, kv + d.dim, 2 * d.dim, gs);
      ops::AttendArgs a;
      a.queries_per_seq = 1;
      a.keys_per_seq = nk;
      a.heads = d.heads;
      a.head_dim = d.dim / d.heads;
      a.q = q + static_cast<size_t>(i) * static_cast<size_t>(d.dim);
      a.ldq = d.dim;
      a.k = kv;
      a.v = kv + d.dim;
      a.ldk = a.ldv = 2 * d.dim;
      a.out = attn + static_cast<size_t>(i) * static_cast<size_t>(d.dim);
      a.ldo = d.dim;
      ops::Attend(a, soft, gs);
    };
    ex.For(nq, one);
    std::memcpy(query, qn, sizeof(float) * static_cast<size_t>(nq) * static_cast<size_t>(d.dim));
    ops::ProjectOutput(w.attn, d.dim, attn, d.dim, nq, query, d.dim, /*accumulate=*/true, ex.gemm);
  }
  FeedForwardResidual(w.norm2, w.mlp, d, query, nq, scratch, ex.Serial(0));
}

void InterBlock(const TransformerBlockWeights& w, const BlockDims& d, float* x, int nq, const float* memory, int nk,
                const AttentionSegment* segments, int num_segments, Scratch scratch, const Exec& ex) {
  Scratch s = scratch;
  float* hq = s.Take(static_cast<size_t>(nq) * static_cast<size_t>(d.dim));
  float* q = s.Take(static_cast<size_t>(nq) * static_cast<size_t>(d.dim));
  float* attn = s.Take(static_cast<size_t>(nq) * static_cast<size_t>(d.dim));
  float* hk = s.Take(static_cast<size_t>(nk) * static_cast<size_t>(d.dim));
  float* kv = s.Take(static_cast<size_t>(nk) * 2 * static_cast<size_t>(d.dim));
  float* hidden = s.Take(static_cast<size_t>(nq) * static_cast<size_t>(d.hidden));
  const size_t soft_stride = Pad16(ops::AttendScratchFloats(nk));
  float* soft = s.Take(static_cast<size_t>(ex.workers) * soft_stride);
  auto query_rows = [&](int r0, int r1, int wk) {
    const size_t o = static_cast<size_t>(r0) * static_cast<size_t>(d.dim);
    ops::LayerNorm(x + o, d.dim, r1 - r0, d.dim, w.norm1.weight, w.norm1.bias, hq + o, d.dim);
    ops::ProjectQueries(w.attn, d.dim, d.heads, hq + o, d.dim, r1 - r0, q + o, d.dim, ex.gemm + wk);
  };
  ex.ForRows(nq, kRowGrain, query_rows);
  auto memory_rows = [&](int r0, int r1, int wk) {
    const size_t o = static_cast<size_t>(r0) * static_cast<size_t>(d.dim);
    ops::LayerNorm(memory + o, d.dim, r1 - r0, d.dim, w.norm1.weight, w.norm1.bias, hk + o, d.dim);  // norm1 shared
    ops::ProjectKeysValues(w.attn, d.dim, hk + o, d.dim, r1 - r0, kv + 2 * o, 2 * d.dim, ex.gemm + wk);
  };
  ex.ForRows(nk, kRowGrain, memory_rows);
  for (int i = 0; i < num_segments; ++i) {
    const AttentionSegment& g = segments[i];
    if (g.q_count <= 0) continue;
    ops::AttendArgs a;
    a.queries_per_seq = g.q_count;
    a.keys_per_seq = g.k_count;
    a.heads = d.heads;
    a.head_dim = d.dim / d.heads;
    a.q = q + static_cast<size_t>(g.q_begin) * static_cast<size_t>(d.dim);
    a.ldq = d.dim;
    a.k = kv + static_cast<size_t>(g.k_begin) * 2 * static_cast<size_t>(d.dim);
    a.v = a.k + d.dim;
    a.ldk = a.ldv = 2 * d.dim;
    a.bias = g.bias;
    a.ld_bias = g.ld_bias;
    a.out = attn + static_cast<size_t>(g.q_begin) * static_cast<size_t>(d.dim);
    a.ldo = d.dim;
    AttendTasks(a, soft, soft_stride, ex);
  }
  auto finish = [&](int r0, int r1, int wk) { OutputAndFeedForwardRows(w, d, x, attn, r0, r1, hq, hidden, ex.gemm + wk); };
  ex.ForRows(nq, kRowGrain, finish);
}

}  // namespace sharp::model
