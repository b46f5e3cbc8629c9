// Register kernel for short sequences with an additive bias
// (sharp/ops/attention.h, AttendShortSequences): head_dim 16, at most 16 keys
// per sequence. Attend tries the key-major kernel first
// (attention_key_major_kernels.inc), which takes every call without a bias,
// the agent encoder's history steps included; this kernel gets the biased
// ones it declines: the context streamer's agent queries with the
// same-instance bias, when the memory holds at most 16 tokens. Longer biased
// sequences take the general path (attention_kernels.inc), where each
// (sequence, head) pair is three tiny GEMM calls plus a softmax row per
// query; here one pair is one pass in zmm registers.
//
// Same bits as the general path of Attend: per element the same operations in
// the same order (the FMA chains of the two products in ascending order from
// +0, the additions of bias then padding, MaxFixed's value (MaxOf below 16
// keys; rows of NaN logits give NaN either way, which NaN may differ),
// vec::ExpF, SumFixed's order, the same scaling).
//
// Part of a kernel set: the register kernel exists in the AVX-512 set only.

namespace {
// The padding term of each of n keys, 0 or -inf (torch's masked_fill of
// padding keys): shared by this set's attention paths (short, key-major,
// general).
inline void KeyPaddingTerms(const uint8_t* pad, int n, float* terms) {
  for (int j = 0; j < n; ++j) terms[j] = pad[j] ? -std::numeric_limits<float>::infinity() : 0.0f;
}
}  // namespace

#if defined(SHARP_KSET_AVX512)
namespace {

constexpr int kHeadDim = 16;

// G queries (rows q, q + ldq, ...) of one sequence and one head over nk <= 16
// keys whose K^T is in ktv. The G queries' chains are independent and
// interleaved (p outer, query inner), which is what makes this fast: one
// query alone is a chain of 16 dependent FMAs, then 10.
template <int G>
void AttendQueryGroup(int nk, const __m512* ktv, __m512 key_bias, bool has_pad, const float* q, int ldq,
                      const float* v, int ldv, const float* bias, int ld_bias, float* out, int ldo) {
  const __mmask16 valid = static_cast<__mmask16>((1u << nk) - 1u);
  __m512 acc[size_t{G}];
  for (int i = 0; i < G; ++i) acc[i] = _mm512_setzero_ps();
  for (int p = 0; p < kHeadDim; ++p) {
    for (int i = 0; i < G; ++i) {
      acc[i] = _mm512_fmadd_ps(_mm512_set1_ps(q[static_cast<long>(i) * ldq + p]), ktv[p], acc[i]);
    }
  }
  alignas(64) float pr[size_t{G}][16];
  for (int i = 0; i < G; ++i) {
    __m512 x = acc[i];
    if (bias != nullptr) x = _mm512_add_ps(x, _mm512_maskz_loadu_ps(valid, bias + static_cast<long>(i) * ld_bias));
    if (has_pad) x = _mm512_add_ps(x, key_bias);
    // MaxFixed's value over the nk keys as a vector reduction (a maximum
    // does not depend on the order; lanes past nk count as -inf).
    const __m512 neg_inf = _mm512_set1_ps(-std::numeric_limits<float>::infinity());
    const float m = _mm512_reduce_max_ps(_mm512_mask_mov_ps(neg_inf, valid, x));
    if (m == -std::numeric_limits<float>::infinity()) {  // every key is padding: zero weights (as SoftmaxRow)
      _mm512_store_ps(pr[i], _mm512_setzero_ps());
      continue;
    }
    const vec::F16 d = static_cast<vec::F16>(_mm512_sub_ps(x, _mm512_set1_ps(m)));
    const __m512 e = _mm512_maskz_mov_ps(valid, static_cast<__m512>(vec::ExpNonPositiveF(d)));
    // SumFixed: elements j and j + 8 into partial sum j (+ 0 past nk is exact:
    // e >= 0), then ((0+4)+(2+6))+((1+5)+(3+7)), as vector halves (the same additions).
    const __m256 l8 = _mm256_add_ps(_mm512_castps512_ps256(e), _mm512_extractf32x8_ps(e, 1));
    const __m128 l4 = _mm_add_ps(_mm256_castps256_ps128(l8), _mm256_extractf128_ps(l8, 1));  // l0+l4 .. l3+l7
    const __m128 l2 = _mm_add_ps(l4, _mm_movehl_ps(l4, l4));  // (l0+l4)+(l2+l6), (l1+l5)+(l3+l7)
    const float sum = _mm_cvtss_f32(_mm_add_ss(l2, _mm_shuffle_ps(l2, l2, 1)));
    _mm512_store_ps(pr[i], _mm512_mul_ps(e, _mm512_set1_ps(1.0f / sum)));
  }
  __m512 o[size_t{G}];
  for (int i = 0; i < G; ++i) o[i] = _mm512_setzero_ps();
  for (int j = 0; j < nk; ++j) {
    const __m512 vj = _mm512_loadu_ps(v + static_cast<long>(j) * ldv);
    for (int i = 0; i < G; ++i) o[i] = _mm512_fmadd_ps(_mm512_set1_ps(pr[i][j]), vj, o[i]);
  }
  for (int i = 0; i < G; ++i) _mm512_storeu_ps(out + static_cast<long>(i) * ldo, o[i]);
}

// r[j] (row j of a 16 x 16 block) -> r[p] (column p: lane j = old r[j][p]).
// Element moves only (4 stages of shuffles instead of 256 scalar stores
// that a vector load would then wait for).
inline void Transpose16(__m512 r[16]) {
  __m512 t[16];
  for (int i = 0; i < 8; ++i) {
    t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
    t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
  }
  __m512 u[16];
  for (int i = 0; i < 4; ++i) {
    const __m512d a = _mm512_castps_pd(t[4 * i]), b = _mm512_castps_pd(t[4 * i + 2]);
    const __m512d c = _mm512_castps_pd(t[4 * i + 1]), d = _mm512_castps_pd(t[4 * i + 3]);
    u[4 * i + 0] = _mm512_castpd_ps(_mm512_unpacklo_pd(a, b));
    u[4 * i + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(a, b));
    u[4 * i + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(c, d));
    u[4 * i + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(c, d));
  }
  // u[4i + q], 128-bit lane L: rows 4i..4i+3 of column 4L + q.
  __m512 v[16];
  for (int i = 0; i < 2; ++i) {
    for (int q = 0; q < 4; ++q) {
      v[8 * i + q] = _mm512_shuffle_f32x4(u[8 * i + q], u[8 * i + 4 + q], 0x88);
      v[8 * i + 4 + q] = _mm512_shuffle_f32x4(u[8 * i + q], u[8 * i + 4 + q], 0xdd);
    }
  }
  for (int q = 0; q < 4; ++q) {
    r[q] = _mm512_shuffle_f32x4(v[q], v[8 + q], 0x88);
    r[8 + q] = _mm512_shuffle_f32x4(v[q], v[8 + q], 0xdd);
    r[4 + q] = _mm512_shuffle_f32x4(v[4 + q], v[12 + q], 0x88);
    r[12 + q] = _mm512_shuffle_f32x4(v[4 + q], v[12 + q], 0xdd);
  }
}

// One sequence, one head: nq queries over nk <= 16 keys.
void AttendShortHead(int nq, int nk, const float* q, int ldq, const float* k, int ldk, const float* v, int ldv,
                     const uint8_t* pad, const float* bias, int ld_bias, float* out, int ldo) {
  // K^T in registers: the key rows (zero past nk), transposed in place.
  __m512 ktv[kHeadDim];
  for (int j = 0; j < 16; ++j) ktv[j] = j < nk ? _mm512_loadu_ps(k + static_cast<long>(j) * ldk) : _mm512_setzero_ps();
  Transpose16(ktv);
  alignas(64) float kb[16] = {};
  if (pad != nullptr) {
    KeyPaddingTerms(pad, nk, kb);
  }
  const __m512 key_bias = _mm512_load_ps(kb);
  const bool has_pad = pad != nullptr;
  for (int i0 = 0; i0 < nq;) {
    const float* qi = q + static_cast<long>(i0) * ldq;
    const float* bi = bias != nullptr ? bias + static_cast<long>(i0) * ld_bias : nullptr;
    float* oi = out + static_cast<long>(i0) * ldo;
    const int g = nq - i0 < 8 ? nq - i0 : 8;
    switch (g) {
      case 8: AttendQueryGroup<8>(nk, ktv, key_bias, has_pad, qi, ldq, v, ldv, bi, ld_bias, oi, ldo); break;
      case 7: AttendQueryGroup<7>(nk, ktv, key_bias, has_pad, qi, ldq, v, ldv, bi, ld_bias, oi, ldo); break;
      case 6: AttendQueryGroup<6>(nk, ktv, key_bias, has_pad, qi, ldq, v, ldv, bi, ld_bias, oi, ldo); break;
      case 5: AttendQueryGroup<5>(nk, ktv, key_bias, has_pad, qi, ldq, v, ldv, bi, ld_bias, oi, ldo); break;
      case 4: AttendQueryGroup<4>(nk, ktv, key_bias, has_pad, qi, ldq, v, ldv, bi, ld_bias, oi, ldo); break;
      case 3: AttendQueryGroup<3>(nk, ktv, key_bias, has_pad, qi, ldq, v, ldv, bi, ld_bias, oi, ldo); break;
      case 2: AttendQueryGroup<2>(nk, ktv, key_bias, has_pad, qi, ldq, v, ldv, bi, ld_bias, oi, ldo); break;
      default: AttendQueryGroup<1>(nk, ktv, key_bias, has_pad, qi, ldq, v, ldv, bi, ld_bias, oi, ldo); break;
    }
    i0 += g;
  }
}

}  // namespace

bool AttendShortSequences(const AttendArgs& a) {
  const int nk = a.keys_per_seq;
  if (a.head_dim != kHeadDim || nk < 1 || nk > 16) return false;
  const int h_end = a.head_count < 0 ? a.heads : a.head_begin + a.head_count;
  for (int b = 0; b < a.batch; ++b) {
    const long q0 = static_cast<long>(b) * a.queries_per_seq, k0 = static_cast<long>(b) * nk;
    for (int h = a.head_begin; h < h_end; ++h) {
      const int col = h * a.head_dim;
      AttendShortHead(a.queries_per_seq, nk, a.q + q0 * a.ldq + col, a.ldq, a.k + k0 * a.ldk + col, a.ldk,
                      a.v + k0 * a.ldv + col, a.ldv, a.key_padding_mask != nullptr ? a.key_padding_mask + k0 : nullptr,
                      a.bias != nullptr ? a.bias + q0 * a.ld_bias : nullptr, a.ld_bias, a.out + q0 * a.ldo + col,
                      a.ldo);
    }
  }
  return true;
}

#else

bool AttendShortSequences(const AttendArgs&) { return false; }  // no register kernel for this target

#endif

