// Multi-head attention (sharp/ops/attention.h). Part of a kernel set.
namespace {

void ScaleColumns(float* x, int ldx, int rows, int cols, float divisor) {
  for (int r = 0; r < rows; ++r) {
    float* xr = x + static_cast<long>(r) * ldx;
    for (int i = 0; i < cols; ++i) xr[i] = xr[i] / divisor;
  }
}

// NOLINTNEXTLINE(bugprone-integer-division): head_dim = dim // heads as in the reference, then its sqrt
float HeadDivisor(int dim, int heads) { return std::sqrt(static_cast<float>(dim / heads)); }

// Softmax of one logits row of n < 16 keys (BiasedSoftmaxRows' short rows);
// padding keys hold -inf (their weight is 0). A row whose keys are all padding
// becomes zeros. exp runs on 16 lanes at once (vec::ExpF: the same bits as
// ExpF per element).
void SoftmaxRow(float* row, int n) {
  const float m = MaxFixed(row, n);
  if (m == -std::numeric_limits<float>::infinity()) {
    for (int j = 0; j < n; ++j) row[j] = 0.0f;
    return;
  }
  const vec::F16 mv = vec::Splat(m);
  float t[16] = {};
  std::memcpy(t, row, sizeof(float) * static_cast<size_t>(n));
  vec::F16 v;
  std::memcpy(&v, t, sizeof v);
  v = vec::ExpNonPositiveF(v - mv);  // v <= max
  std::memcpy(t, &v, sizeof v);
  std::memcpy(row, t, sizeof(float) * static_cast<size_t>(n));
  const float inv = 1.0f / SumFixed(row, n);
  for (int i = 0; i < n; ++i) row[i] = row[i] * inv;
}

// BiasedSoftmaxRows: each row r of `rows` gets row[j] + bias_r[j] (if bias),
// then + key_bias[j] (if key_bias), then SoftmaxRow: the same operations in
// the same order, in fewer passes (the additions share MaxFixed's pass, exp
// shares SumFixed's) and with the exp/sum pass of 4 rows interleaved (one
// row's partial sums are a serial chain of additions).

typedef float F8 __attribute__((vector_size(32)));

// Bias, padding and MaxFixed of one row of n >= 16 logits; returns the maximum.
float BiasAndMax(float* row, int n, const float* bias, const float* key_bias) {
  using vec::F16;
  // MaxFixed: lane j % 16 maxima from the first 16 elements on, tail elements
  // into lanes 0.., lanes folded pairwise.
  F16 lanes;
  int j = 0;
  for (; j + 16 <= n; j += 16) {
    F16 v;
    std::memcpy(&v, row + j, sizeof v);
    if (bias != nullptr) {
      F16 b;
      std::memcpy(&b, bias + j, sizeof b);
      v = v + b;
    }
    if (key_bias != nullptr) {
      F16 b;
      std::memcpy(&b, key_bias + j, sizeof b);
      v = v + b;
    }
    if (bias != nullptr || key_bias != nullptr) std::memcpy(row + j, &v, sizeof v);  // else unchanged
    // cppcheck-suppress legacyUninitvar ; lanes is read only after j == 0 set it
    lanes = j == 0 ? v : vec::MaxKeepSecond(v, lanes);
  }
  float t[16];
  // cppcheck-suppress uninitvar ; n >= 16 (the contract above): the loop set every lane
  std::memcpy(t, &lanes, sizeof t);
  for (int q = 0; j < n; ++j, ++q) {
    float x = row[j];
    if (bias != nullptr) x = x + bias[j];
    if (key_bias != nullptr) x = x + key_bias[j];
    row[j] = x;
    t[q] = x > t[q] ? x : t[q];
  }
  for (int w = 8; w >= 1; w /= 2) {
    for (int q = 0; q < w; ++q) t[q] = t[q + w] > t[q] ? t[q + w] : t[q];
  }
  return t[0];
}

// exp(x - m) and the normalisation of kRows rows of n >= 16 biased logits
// with finite maxima m[r]. SumFixed per row: element i into partial sum i % 8,
// in ascending i.
template <int kRows>
void ExpAndNormalize(float* const* rows, const float* m, int n) {
  using vec::F16;
  const int full = n / 16 * 16;
  F8 sum8[size_t{kRows}];
  F16 mv[size_t{kRows}];
  for (int r = 0; r < kRows; ++r) {
    sum8[r] = F8{0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
    mv[r] = vec::Splat(m[r]);
  }
  for (int j = 0; j < full; j += 16) {
    for (int r = 0; r < kRows; ++r) {
      F16 v;
      std::memcpy(&v, rows[r] + j, sizeof v);
      v = vec::ExpNonPositiveF(v - mv[r]);  // v <= max
      std::memcpy(rows[r] + j, &v, sizeof v);
      sum8[r] += __builtin_shufflevector(v, v, 0, 1, 2, 3, 4, 5, 6, 7);
      sum8[r] += __builtin_shufflevector(v, v, 8, 9, 10, 11, 12, 13, 14, 15);
    }
  }
  for (int r = 0; r < kRows; ++r) {
    float* row = rows[r];
    float l[8];
    std::memcpy(l, &sum8[r], sizeof l);
    if (full < n) {
      float e[16] = {};
      std::memcpy(e, row + full, sizeof(float) * static_cast<size_t>(n - full));
      F16 v;
      std::memcpy(&v, e, sizeof v);
      v = vec::ExpNonPositiveF(v - mv[r]);  // v <= max
      std::memcpy(e, &v, sizeof v);
      std::memcpy(row + full, e, sizeof(float) * static_cast<size_t>(n - full));
      for (int q = 0; q < n - full; ++q) l[q % 8] += e[q];
    }
    const float inv = 1.0f / (((l[0] + l[4]) + (l[2] + l[6])) + ((l[1] + l[5]) + (l[3] + l[7])));
    for (int i = 0; i < n; ++i) row[i] = row[i] * inv;
  }
}

// Rows logits + i * ld (i < nrows) of n logits; bias row i at bias + i * ld_bias.
void BiasedSoftmaxRows(float* logits, int ld, int nrows, int n, const float* bias, long ld_bias,
                       const float* key_bias) {
  if (n < 16) {
    for (int i = 0; i < nrows; ++i) {
      float* row = logits + static_cast<long>(i) * ld;
      const float* br = bias != nullptr ? bias + i * ld_bias : nullptr;
      for (int j = 0; j < n; ++j) {
        float x = row[j];
        if (br != nullptr) x = x + br[j];
        if (key_bias != nullptr) x = x + key_bias[j];
        row[j] = x;
      }
      SoftmaxRow(row, n);
    }
    return;
  }
  constexpr float kNoKeys = -std::numeric_limits<float>::infinity();
  for (int i0 = 0; i0 < nrows; i0 += 4) {
    const int g = nrows - i0 < 4 ? nrows - i0 : 4;
    float* rows[4];
    float m[4];
    bool all_finite = true;
    for (int r = 0; r < g; ++r) {
      rows[r] = logits + static_cast<long>(i0 + r) * ld;
      m[r] = BiasAndMax(rows[r], n, bias != nullptr ? bias + (i0 + r) * ld_bias : nullptr, key_bias);
      all_finite = all_finite && m[r] != kNoKeys;
    }
    // cppcheck-suppress knownConditionTrueFalse ; a false positive: g is 4 except on the last group of rows
    if (g == 4 && all_finite) {
      ExpAndNormalize<4>(rows, m, n);
      continue;
    }
    for (int r = 0; r < g; ++r) {
      if (m[r] == kNoKeys) {
        for (int j = 0; j < n; ++j) rows[r][j] = 0.0f;  // every key is padding
      } else {
        ExpAndNormalize<1>(&rows[r], &m[r], n);
      }
    }
  }
}

// PackWeights for the columns the GEMM reads (no zero padding past n).
void PackKeys(int n, int k, const float* w, int ldw, float* packed) {
  for (int j0 = 0; j0 < n; j0 += kGemmPanel) {
    float* panel = packed + static_cast<size_t>(j0) * static_cast<size_t>(k);
    const int cols = n - j0 < kGemmPanel ? n - j0 : kGemmPanel;
    for (int j = 0; j < cols; ++j) {
      const float* wj = w + static_cast<long>(j0 + j) * ldw;
      for (int p = 0; p < k; ++p) panel[p * kGemmPanel + j] = wj[p];
    }
  }
}

// GEMMs and the short-sequence kernel are called through the public entry
// points (the active set, i.e. this one): one indirect call each, and the
// FLOP check (tests/bench/flop_model_check.cpp) counts them at link time.
// out = x W[rows [n0, n0 + n)]^T + b[n0..]: packed panels when the weight has them.
void ProjectRows(const float* weight, const float* packed, const float* bias, int dim, int n0, int n, const float* x,
                 int ldx, int rows, float* out, int ldo, bool accumulate, GemmScratch* gs) {
  Epilogue ep;
  ep.bias = bias + n0;
  ep.accumulate = accumulate;
  if (packed != nullptr && PackedRowsViewable(n0)) {
    ::sharp::ops::GemmPacked(rows, n, dim, x, ldx, PackedRows(packed, dim, n0), out, ldo, ep);
  } else if (packed != nullptr) {  // D not a multiple of the panel: gather (the panel form has no torch copy)
    ::sharp::ops::GemmPackedRowsAt(rows, n, dim, x, ldx, packed, n0, out, ldo, ep, gs);
  } else {
    ::sharp::ops::GemmNT(rows, n, dim, x, ldx, weight + static_cast<long>(n0) * dim, dim, out, ldo, ep, gs);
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
  if (::sharp::ops::AttendKeyMajor(a, scratch)) return;
  if (::sharp::ops::AttendShortSequences(a)) return;
  // K_h of one sequence packed once for all its query blocks (when it fits the GEMM scratch).
  const bool pack_keys = PackedWeightFloats(nk, a.head_dim) <= sizeof(gs->pack) / sizeof(float);
  for (int b = 0; b < a.batch; ++b) {
    const long q_row0 = static_cast<long>(b) * a.queries_per_seq;
    const long k_row0 = static_cast<long>(b) * nk;
    const uint8_t* pad = a.key_padding_mask != nullptr ? a.key_padding_mask + k_row0 : nullptr;
    if (pad != nullptr) KeyPaddingTerms(pad, nk, key_bias);
    for (int h = h_begin; h < h_end; ++h) {
      const int col = h * a.head_dim;
      const float* kh = a.k + k_row0 * a.ldk + col;
      if (pack_keys) PackKeys(nk, a.head_dim, kh, a.ldk, gs->pack);
      for (int i0 = 0; i0 < a.queries_per_seq; i0 += kAttentionQueryBlock) {
        const int nq = a.queries_per_seq - i0 < kAttentionQueryBlock ? a.queries_per_seq - i0 : kAttentionQueryBlock;
        const long qi = q_row0 + i0;
        // logits[i][j] = q_i . k_j
        if (pack_keys) {
          ::sharp::ops::GemmPacked(nq, nk, a.head_dim, a.q + qi * a.ldq + col, a.ldq, PackedRows(gs->pack, a.head_dim, 0), logits,
                     ld_logits, plain);
        } else {
          ::sharp::ops::GemmNT(nq, nk, a.head_dim, a.q + qi * a.ldq + col, a.ldq, kh, a.ldk, logits, ld_logits, plain, gs);
        }
        BiasedSoftmaxRows(logits, ld_logits, nq, nk, a.bias != nullptr ? a.bias + qi * a.ld_bias : nullptr, a.ld_bias,
                          pad != nullptr ? key_bias : nullptr);
        // out_h = P V_h (V read in place)
        ::sharp::ops::GemmNN(nq, a.head_dim, nk, logits, ld_logits, a.v + k_row0 * a.ldv + col, a.ldv, a.out + qi * a.ldo + col,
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
  float* attn =
      proj + static_cast<size_t>(nq) * static_cast<size_t>(d) + static_cast<size_t>(nk) * 2 * static_cast<size_t>(d);
  float* soft = attn + static_cast<size_t>(nq) * static_cast<size_t>(d);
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
    self::ProjectQkv(w, d, s.heads, query, ldq, nq, proj, 3 * d, gs);
    a.q = proj;
    a.k = proj + d;
    a.v = proj + 2 * d;
    a.ldq = a.ldk = a.ldv = 3 * d;
  } else {
    float* q = proj;
    float* kv = proj + static_cast<size_t>(nq) * static_cast<size_t>(d);
    self::ProjectQueries(w, d, s.heads, query, ldq, nq, q, d, gs);
    if (key == value && ldk == ldv) {
      self::ProjectKeysValues(w, d, key, ldk, nk, kv, 2 * d, gs);
    } else {
      self::ProjectKeysOrValues(w, d, 1, key, ldk, nk, kv, 2 * d, gs);
      self::ProjectKeysOrValues(w, d, 2, value, ldv, nk, kv + d, 2 * d, gs);
    }
    a.q = q;
    a.ldq = d;
    a.k = kv;
    a.v = kv + d;
    a.ldk = a.ldv = 2 * d;
  }
  self::Attend(a, soft, gs);
  self::ProjectOutput(w, d, attn, d, nq, out, ldo, accumulate, gs);
}

