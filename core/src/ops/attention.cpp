#include "sharp/ops/attention.h"

#include <cmath>
#include <limits>

#include "sharp/ops/float_math.h"
#include "sharp/ops/reduce.h"

namespace sharp::ops {
namespace {

void ScaleColumns(float* x, int ldx, int rows, int cols, float divisor) {
  for (int r = 0; r < rows; ++r) {
    float* xr = x + static_cast<long>(r) * ldx;
    for (int i = 0; i < cols; ++i) xr[i] = xr[i] / divisor;
  }
}

float HeadDivisor(int dim, int heads) { return std::sqrt(static_cast<float>(dim / heads)); }

// Softmax of one logits row; padding keys hold -inf (their weight is 0). A row
// whose keys are all padding becomes zeros.
void SoftmaxRow(float* row, int n) {
  const float m = MaxOf(row, n);
  if (m == -std::numeric_limits<float>::infinity()) {
    for (int j = 0; j < n; ++j) row[j] = 0.0f;
    return;
  }
  for (int j = 0; j < n; ++j) row[j] = ExpF(row[j] - m);
  const float inv = 1.0f / SumFixed(row, n);
  for (int j = 0; j < n; ++j) row[j] = row[j] * inv;
}

}  // namespace

void ProjectQueries(const MhaWeights& w, int dim, int heads, const float* x, int ldx, int rows, float* q,
                    int ldq, GemmScratch* gs) {
  Epilogue ep;
  ep.bias = w.in_proj_bias;
  GemmNT(rows, dim, dim, x, ldx, w.in_proj_weight, dim, q, ldq, ep, gs);
  ScaleColumns(q, ldq, rows, dim, HeadDivisor(dim, heads));
}

void ProjectKeysValues(const MhaWeights& w, int dim, const float* x, int ldx, int rows, float* kv, int ldkv,
                       GemmScratch* gs) {
  Epilogue ep;
  ep.bias = w.in_proj_bias + dim;
  GemmNT(rows, 2 * dim, dim, x, ldx, w.in_proj_weight + static_cast<long>(dim) * dim, dim, kv, ldkv, ep, gs);
}

void ProjectKeysOrValues(const MhaWeights& w, int dim, int which, const float* x, int ldx, int rows, float* out,
                         int ldo, GemmScratch* gs) {
  Epilogue ep;
  ep.bias = w.in_proj_bias + which * dim;
  GemmNT(rows, dim, dim, x, ldx, w.in_proj_weight + static_cast<long>(which) * dim * dim, dim, out, ldo, ep, gs);
}

void ProjectQkv(const MhaWeights& w, int dim, int heads, const float* x, int ldx, int rows, float* qkv, int ldqkv,
                GemmScratch* gs) {
  Epilogue ep;
  ep.bias = w.in_proj_bias;
  GemmNT(rows, 3 * dim, dim, x, ldx, w.in_proj_weight, dim, qkv, ldqkv, ep, gs);
  ScaleColumns(qkv, ldqkv, rows, dim, HeadDivisor(dim, heads));
}

void Attend(const AttendArgs& a, float* scratch, GemmScratch* gs) {
  const int nk = a.keys_per_seq;
  const int ld_logits = (nk + 15) / 16 * 16;
  float* key_bias = scratch;  // 0 or -inf per key (torch's masked_fill of padding keys)
  float* logits = scratch + ld_logits;
  const Epilogue plain;
  for (int b = 0; b < a.batch; ++b) {
    const long q_row0 = static_cast<long>(b) * a.queries_per_seq;
    const long k_row0 = static_cast<long>(b) * nk;
    const uint8_t* pad = a.key_padding_mask != nullptr ? a.key_padding_mask + k_row0 : nullptr;
    if (pad != nullptr) {
      for (int j = 0; j < nk; ++j) key_bias[j] = pad[j] ? -std::numeric_limits<float>::infinity() : 0.0f;
    }
    for (int i0 = 0; i0 < a.queries_per_seq; i0 += kAttentionQueryBlock) {
      const int nq = a.queries_per_seq - i0 < kAttentionQueryBlock ? a.queries_per_seq - i0 : kAttentionQueryBlock;
      const long qi = q_row0 + i0;
      for (int h = 0; h < a.heads; ++h) {
        const int col = h * a.head_dim;
        // logits[i][j] = q_i . k_j
        GemmNT(nq, nk, a.head_dim, a.q + qi * a.ldq + col, a.ldq, a.k + k_row0 * a.ldk + col, a.ldk, logits,
               ld_logits, plain, gs);
        for (int i = 0; i < nq; ++i) {
          float* row = logits + static_cast<long>(i) * ld_logits;
          if (a.bias != nullptr) {
            const float* br = a.bias + (qi + i) * a.ld_bias;
            for (int j = 0; j < nk; ++j) row[j] = row[j] + br[j];
          }
          if (pad != nullptr) {
            for (int j = 0; j < nk; ++j) row[j] = row[j] + key_bias[j];
          }
          SoftmaxRow(row, nk);
        }
        // out_h = P V_h
        GemmNN(nq, a.head_dim, nk, logits, ld_logits, a.v + k_row0 * a.ldv + col, a.ldv,
               a.out + qi * a.ldo + col, a.ldo, plain, gs);
      }
    }
  }
}

void ProjectOutput(const MhaWeights& w, int dim, const float* attn, int lda, int rows, float* out, int ldo,
                   bool accumulate, GemmScratch* gs) {
  Epilogue ep;
  ep.bias = w.out_proj_bias;
  ep.accumulate = accumulate;
  GemmNT(rows, dim, dim, attn, lda, w.out_proj_weight, dim, out, ldo, ep, gs);
}

void MultiHeadAttention(const MhaWeights& w, const MhaShape& s, const float* query, int ldq, const float* key,
                        int ldk, const float* value, int ldv, const uint8_t* key_padding_mask, const float* bias,
                        int ld_bias, float* out, int ldo, bool accumulate, float* scratch, GemmScratch* gs) {
  const int d = s.dim;
  const int nq = s.batch * s.queries_per_seq;
  const int nk = s.batch * s.keys_per_seq;
  // Layout: [q | k | v] projections (sized for the general case), attention output, softmax scratch.
  float* proj = scratch;
  float* attn = proj + static_cast<size_t>(nq) * d + static_cast<size_t>(nk) * 2 * d;
  float* soft = attn + static_cast<size_t>(nq) * d;
  AttendArgs a;
  a.batch = s.batch;
  a.queries_per_seq = s.queries_per_seq;
  a.keys_per_seq = s.keys_per_seq;
  a.heads = s.heads;
  a.head_dim = d / s.heads;
  a.key_padding_mask = key_padding_mask;
  a.bias = bias;
  a.ld_bias = ld_bias;
  a.out = attn;
  a.ldo = d;
  if (query == key && key == value && ldq == ldk && ldk == ldv && nq == nk) {
    ProjectQkv(w, d, s.heads, query, ldq, nq, proj, 3 * d, gs);
    a.q = proj;
    a.k = proj + d;
    a.v = proj + 2 * d;
    a.ldq = a.ldk = a.ldv = 3 * d;
  } else {
    float* q = proj;
    float* kv = proj + static_cast<size_t>(nq) * d;
    ProjectQueries(w, d, s.heads, query, ldq, nq, q, d, gs);
    if (key == value && ldk == ldv) {
      ProjectKeysValues(w, d, key, ldk, nk, kv, 2 * d, gs);
    } else {
      ProjectKeysOrValues(w, d, 1, key, ldk, nk, kv, 2 * d, gs);
      ProjectKeysOrValues(w, d, 2, value, ldv, nk, kv + d, 2 * d, gs);
    }
    a.q = q;
    a.ldq = d;
    a.k = kv;
    a.v = kv + d;
    a.ldk = a.ldv = 2 * d;
  }
  Attend(a, soft, gs);
  ProjectOutput(w, d, attn, d, nq, out, ldo, accumulate, gs);
}

}  // namespace sharp::ops
