#include "sharp/ops/attention.h"

#include <cmath>
#include <cstring>
#include <limits>

#include "sharp/ops/float_math.h"

#if defined(__AVX512F__) && defined(__FMA__)
#include <immintrin.h>
#endif
#include "sharp/ops/reduce.h"

// 16-float vector values (sharp/ops/float_math.h vec::) in inline code only:
// GCC's note that their ABI depends on AVX-512 concerns no call here.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wpsabi"
#endif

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
// whose keys are all padding becomes zeros. exp runs 16 lanes at a time
// (vec::ExpF: the same bits as ExpF per element).
void SoftmaxRow(float* row, int n) {
  const float m = MaxFixed(row, n);
  if (m == -std::numeric_limits<float>::infinity()) {
    for (int j = 0; j < n; ++j) row[j] = 0.0f;
    return;
  }
  const vec::F16 mv = vec::Splat(m);
  int j = 0;
  for (; j + 16 <= n; j += 16) {
    vec::F16 v;
    std::memcpy(&v, row + j, sizeof v);
    v = vec::ExpF(v - mv);
    std::memcpy(row + j, &v, sizeof v);
  }
  if (j < n) {
    float t[16] = {};
    std::memcpy(t, row + j, sizeof(float) * (n - j));
    vec::F16 v;
    std::memcpy(&v, t, sizeof v);
    v = vec::ExpF(v - mv);
    std::memcpy(t, &v, sizeof v);
    std::memcpy(row + j, t, sizeof(float) * (n - j));
  }
  const float inv = 1.0f / SumFixed(row, n);
  for (int i = 0; i < n; ++i) row[i] = row[i] * inv;
}

#if defined(__AVX512F__) && defined(__FMA__)
// Off for now: tests/bench/flop_model_check counts the step's products by
// wrapping the GEMM entry points, and this kernel computes the agent
// encoder's (2048 tiny heads per step, ~13 MFLOP) without them. On, it saves
// about 0.8 ms per full step (same bits: see below) once the check counts it.
constexpr bool kAttendShortSequences = false;

// Attention of one sequence and one head with head_dim 16 and at most 16
// keys (the agent encoder's 10 history steps), in registers: the same
// operations per element as the general path (the FMA chains of the GEMMs in
// ascending order, the same additions of bias and padding, MaxOf's value,
// vec::ExpF, SumFixed's order, the same scaling), so the same bits.
void AttendShortHead(int nq, int nk, const float* q, int ldq, const float* k, int ldk, const float* v, int ldv,
                     const uint8_t* pad, const float* bias, int ld_bias, float* out, int ldo) {
  alignas(64) float kt[16][16];
  for (int j = 0; j < 16; ++j) {
    for (int p = 0; p < 16; ++p) kt[p][j] = j < nk ? k[static_cast<long>(j) * ldk + p] : 0.0f;
  }
  __m512 ktv[16];
  for (int p = 0; p < 16; ++p) ktv[p] = _mm512_load_ps(kt[p]);
  const __mmask16 valid = static_cast<__mmask16>((1u << nk) - 1u);
  alignas(64) float kb[16] = {};
  if (pad != nullptr) {
    for (int j = 0; j < nk; ++j) kb[j] = pad[j] ? -std::numeric_limits<float>::infinity() : 0.0f;
  }
  const __m512 key_bias = _mm512_load_ps(kb);
  for (int i = 0; i < nq; ++i) {
    const float* qi = q + static_cast<long>(i) * ldq;
    __m512 acc = _mm512_setzero_ps();
    for (int p = 0; p < 16; ++p) acc = _mm512_fmadd_ps(_mm512_set1_ps(qi[p]), ktv[p], acc);
    if (bias != nullptr) acc = _mm512_add_ps(acc, _mm512_maskz_loadu_ps(valid, bias + static_cast<long>(i) * ld_bias));
    if (pad != nullptr) acc = _mm512_add_ps(acc, key_bias);
    alignas(64) float lv[16];
    _mm512_store_ps(lv, acc);
    const float m = MaxOf(lv, nk);
    __m512 o = _mm512_setzero_ps();
    if (m != -std::numeric_limits<float>::infinity()) {
      vec::F16 x = static_cast<vec::F16>(_mm512_sub_ps(acc, _mm512_set1_ps(m)));
      __m512 e = _mm512_maskz_mov_ps(valid, static_cast<__m512>(vec::ExpF(x)));
      // SumFixed: lanes j and j + 8 into 8 partial sums, then ((0+4)+(2+6))+((1+5)+(3+7)).
      alignas(64) float ev[16];
      _mm512_store_ps(ev, e);
      float l[8];
      for (int j = 0; j < 8; ++j) l[j] = ev[j] + ev[j + 8];  // + 0 past n is exact (e >= 0)
      const float sum = ((l[0] + l[4]) + (l[2] + l[6])) + ((l[1] + l[5]) + (l[3] + l[7]));
      const __m512 pv = _mm512_mul_ps(e, _mm512_set1_ps(1.0f / sum));
      alignas(64) float pr[16];
      _mm512_store_ps(pr, pv);
      for (int j = 0; j < nk; ++j) {
        o = _mm512_fmadd_ps(_mm512_set1_ps(pr[j]), _mm512_loadu_ps(v + static_cast<long>(j) * ldv), o);
      }
    }  // else all keys padding: zero weights, and the chain over zeros gives +0
    _mm512_storeu_ps(out + static_cast<long>(i) * ldo, o);
  }
}
#endif

// PackWeights for the columns the GEMM reads (no zero padding past n).
void PackKeys(int n, int k, const float* w, int ldw, float* packed) {
  for (int j0 = 0; j0 < n; j0 += kGemmPanel) {
    float* panel = packed + static_cast<size_t>(j0) * k;
    const int cols = n - j0 < kGemmPanel ? n - j0 : kGemmPanel;
    for (int j = 0; j < cols; ++j) {
      const float* wj = w + static_cast<long>(j0 + j) * ldw;
      for (int p = 0; p < k; ++p) panel[p * kGemmPanel + j] = wj[p];
    }
  }
}

// out = x W[rows [n0, n0 + n)]^T + b[n0..]: packed panels when the weight has them.
void ProjectRows(const float* weight, const float* packed, const float* bias, int dim, int n0, int n, const float* x,
                 int ldx, int rows, float* out, int ldo, bool accumulate, GemmScratch* gs) {
  Epilogue ep;
  ep.bias = bias + n0;
  ep.accumulate = accumulate;
  if (packed != nullptr && PackedRowsViewable(n0)) {
    GemmPacked(rows, n, dim, x, ldx, PackedRows(packed, dim, n0), out, ldo, ep);
  } else {
    GemmNT(rows, n, dim, x, ldx, weight + static_cast<long>(n0) * dim, dim, out, ldo, ep, gs);
  }
}

}  // namespace

void ProjectQueries(const MhaWeights& w, int dim, int heads, const float* x, int ldx, int rows, float* q,
                    int ldq, GemmScratch* gs) {
  ProjectRows(w.in_proj_weight, w.in_proj_packed, w.in_proj_bias, dim, 0, dim, x, ldx, rows, q, ldq, false, gs);
  ScaleColumns(q, ldq, rows, dim, HeadDivisor(dim, heads));
}

void ProjectKeysValues(const MhaWeights& w, int dim, const float* x, int ldx, int rows, float* kv, int ldkv,
                       GemmScratch* gs) {
  ProjectRows(w.in_proj_weight, w.in_proj_packed, w.in_proj_bias, dim, dim, 2 * dim, x, ldx, rows, kv, ldkv, false,
              gs);
}

void ProjectKeysOrValues(const MhaWeights& w, int dim, int which, const float* x, int ldx, int rows, float* out,
                         int ldo, GemmScratch* gs) {
  ProjectRows(w.in_proj_weight, w.in_proj_packed, w.in_proj_bias, dim, which * dim, dim, x, ldx, rows, out, ldo,
              false, gs);
}

void ProjectQkv(const MhaWeights& w, int dim, int heads, const float* x, int ldx, int rows, float* qkv, int ldqkv,
                GemmScratch* gs) {
  ProjectRows(w.in_proj_weight, w.in_proj_packed, w.in_proj_bias, dim, 0, 3 * dim, x, ldx, rows, qkv, ldqkv, false,
              gs);
  ScaleColumns(qkv, ldqkv, rows, dim, HeadDivisor(dim, heads));
}

void Attend(const AttendArgs& a, float* scratch, GemmScratch* gs) {
  const int nk = a.keys_per_seq;
  const int ld_logits = (nk + 15) / 16 * 16;
  float* key_bias = scratch;  // 0 or -inf per key (torch's masked_fill of padding keys)
  float* logits = scratch + ld_logits;
  const Epilogue plain;
  const int h_begin = a.head_begin;
  const int h_end = a.head_count < 0 ? a.heads : a.head_begin + a.head_count;
#if defined(__AVX512F__) && defined(__FMA__)
  if (kAttendShortSequences && a.head_dim == 16 && nk <= 16 && nk >= 1) {
    for (int b = 0; b < a.batch; ++b) {
      const long q0 = static_cast<long>(b) * a.queries_per_seq, k0 = static_cast<long>(b) * nk;
      for (int h = h_begin; h < h_end; ++h) {
        const int col = h * a.head_dim;
        AttendShortHead(a.queries_per_seq, nk, a.q + q0 * a.ldq + col, a.ldq, a.k + k0 * a.ldk + col, a.ldk,
                        a.v + k0 * a.ldv + col, a.ldv, a.key_padding_mask != nullptr ? a.key_padding_mask + k0 : nullptr,
                        a.bias != nullptr ? a.bias + q0 * a.ld_bias : nullptr, a.ld_bias, a.out + q0 * a.ldo + col,
                        a.ldo);
      }
    }
    return;
  }
#endif
  // K_h of one sequence packed once for all its query blocks (when it fits the GEMM scratch).
  const bool pack_keys = PackedWeightFloats(nk, a.head_dim) <= sizeof(gs->pack) / sizeof(float);
  for (int b = 0; b < a.batch; ++b) {
    const long q_row0 = static_cast<long>(b) * a.queries_per_seq;
    const long k_row0 = static_cast<long>(b) * nk;
    const uint8_t* pad = a.key_padding_mask != nullptr ? a.key_padding_mask + k_row0 : nullptr;
    if (pad != nullptr) {
      for (int j = 0; j < nk; ++j) key_bias[j] = pad[j] ? -std::numeric_limits<float>::infinity() : 0.0f;
    }
    for (int h = h_begin; h < h_end; ++h) {
      const int col = h * a.head_dim;
      const float* kh = a.k + k_row0 * a.ldk + col;
      if (pack_keys) PackKeys(nk, a.head_dim, kh, a.ldk, gs->pack);
      for (int i0 = 0; i0 < a.queries_per_seq; i0 += kAttentionQueryBlock) {
        const int nq = a.queries_per_seq - i0 < kAttentionQueryBlock ? a.queries_per_seq - i0 : kAttentionQueryBlock;
        const long qi = q_row0 + i0;
        // logits[i][j] = q_i . k_j
        if (pack_keys) {
          GemmPacked(nq, nk, a.head_dim, a.q + qi * a.ldq + col, a.ldq, PackedRows(gs->pack, a.head_dim, 0), logits,
                     ld_logits, plain);
        } else {
          GemmNT(nq, nk, a.head_dim, a.q + qi * a.ldq + col, a.ldq, kh, a.ldk, logits, ld_logits, plain, gs);
        }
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
        // out_h = P V_h (V read in place)
        GemmNN(nq, a.head_dim, nk, logits, ld_logits, a.v + k_row0 * a.ldv + col, a.ldv, a.out + qi * a.ldo + col,
               a.ldo, plain, gs);
      }
    }
  }
}

void ProjectOutput(const MhaWeights& w, int dim, const float* attn, int lda, int rows, float* out, int ldo,
                   bool accumulate, GemmScratch* gs) {
  ProjectRows(w.out_proj_weight, w.out_proj_packed, w.out_proj_bias, dim, 0, dim, attn, lda, rows, out, ldo,
              accumulate, gs);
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
