// Register kernel for attention over short sequences (sharp/ops/attention.h,
// AttendShortSequences): the agent encoder's 10 history steps, 8 heads of 16
// per agent, 2048 (sequence, head) pairs per full step. Through the general
// path each pair is three tiny GEMM calls plus a softmax row per query; here
// one pair is one pass in zmm registers.
//
// Same bits as the general path of Attend: per element the same operations in
// the same order (the FMA chains of the two products in ascending order from
// +0, the additions of bias then padding, MaxFixed's value (MaxOf below 16
// keys), vec::ExpF, SumFixed's order, the same scaling).
//
// Part of a kernel set: the register kernel exists in the AVX-512 set only.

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
  __m512 acc[G];
  for (int i = 0; i < G; ++i) acc[i] = _mm512_setzero_ps();
  for (int p = 0; p < kHeadDim; ++p) {
    for (int i = 0; i < G; ++i) {
      acc[i] = _mm512_fmadd_ps(_mm512_set1_ps(q[static_cast<long>(i) * ldq + p]), ktv[p], acc[i]);
    }
  }
  alignas(64) float pr[G][16];
  for (int i = 0; i < G; ++i) {
    __m512 x = acc[i];
    if (bias != nullptr) x = _mm512_add_ps(x, _mm512_maskz_loadu_ps(valid, bias + static_cast<long>(i) * ld_bias));
    if (has_pad) x = _mm512_add_ps(x, key_bias);
    alignas(64) float lv[16];
    _mm512_store_ps(lv, x);
    const float m = nk < 16 ? MaxOf(lv, nk) : MaxFixed(lv, 16);
    if (m == -std::numeric_limits<float>::infinity()) {  // every key is padding: zero weights (as SoftmaxRow)
      _mm512_store_ps(pr[i], _mm512_setzero_ps());
      continue;
    }
    const vec::F16 d = static_cast<vec::F16>(_mm512_sub_ps(x, _mm512_set1_ps(m)));
    const __m512 e = _mm512_maskz_mov_ps(valid, static_cast<__m512>(vec::ExpNonPositiveF(d)));
    // SumFixed: elements j and j + 8 into partial sum j, then ((0+4)+(2+6))+((1+5)+(3+7)).
    alignas(64) float ev[16];
    _mm512_store_ps(ev, e);
    float l[8];
    for (int j = 0; j < 8; ++j) l[j] = ev[j] + ev[j + 8];  // + 0 past nk is exact (e >= 0)
    const float sum = ((l[0] + l[4]) + (l[2] + l[6])) + ((l[1] + l[5]) + (l[3] + l[7]));
    _mm512_store_ps(pr[i], _mm512_mul_ps(e, _mm512_set1_ps(1.0f / sum)));
  }
  __m512 o[G];
  for (int i = 0; i < G; ++i) o[i] = _mm512_setzero_ps();
  for (int j = 0; j < nk; ++j) {
    const __m512 vj = _mm512_loadu_ps(v + static_cast<long>(j) * ldv);
    for (int i = 0; i < G; ++i) o[i] = _mm512_fmadd_ps(_mm512_set1_ps(pr[i][j]), vj, o[i]);
  }
  for (int i = 0; i < G; ++i) _mm512_storeu_ps(out + static_cast<long>(i) * ldo, o[i]);
}

// One sequence, one head: nq queries over nk <= 16 keys.
void AttendShortHead(int nq, int nk, const float* q, int ldq, const float* k, int ldk, const float* v, int ldv,
                     const uint8_t* pad, const float* bias, int ld_bias, float* out, int ldo) {
  alignas(64) float kt[kHeadDim][16];
  for (int j = 0; j < 16; ++j) {
    for (int p = 0; p < kHeadDim; ++p) kt[p][j] = j < nk ? k[static_cast<long>(j) * ldk + p] : 0.0f;
  }
  __m512 ktv[kHeadDim];
  for (int p = 0; p < kHeadDim; ++p) ktv[p] = _mm512_load_ps(kt[p]);
  alignas(64) float kb[16] = {};
  if (pad != nullptr) {
    for (int j = 0; j < nk; ++j) kb[j] = pad[j] ? -std::numeric_limits<float>::infinity() : 0.0f;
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

