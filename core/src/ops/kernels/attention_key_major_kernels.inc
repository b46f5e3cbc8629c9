// Key-major register kernel for attention without an additive bias
// (sharp/ops/attention.h, AttendKeyMajor), head_dim 16, any number of keys
// (padding allowed): the agent encoder's 10 history steps, the scene
// encoder's 320 tokens, the streamer's lanes over the memory lanes, the
// target sets, the decoder's modes over the scene. (Biased attention, the
// streamer's agents, stays with the short-sequence kernel or the general
// path.)
//
// The general path computes a block of 16 queries as three calls: Q K^T as a
// GEMM into a logits block, the softmax passes along its rows (bias and
// maximum, exp and sum, the scaling), then P V as a GEMM whose 16 output
// columns fill one vector, so each of its FMAs broadcasts one element of P.
// Here the block is held transposed, key-major: one vector is one key for
// the 16 queries. Then the maximum and the partial sums are vertical (no
// reductions across lanes), the scaling happens as each key's vector is
// loaded for P V, and P V accumulates 16 vectors (one per output column)
// from one load of P per key.
//
// For the agent encoder's short sequences it replaces a query-by-query
// register kernel whose softmax was one serial chain per query (horizontal
// maximum, exp, horizontal sum, division) by one pass over vectors that
// hold all queries; lanes past the sequence's queries compute zeros that
// are never stored.
//
// Same bits as the general path: per element the same operations in the same
// order. Q K^T: the ascending FMA chain over the 16 dimensions from +0
// (fma(k, q, acc) is fma(q, k, acc): the product is exact before the one
// rounding); + padding (0 or -inf); the row maximum (a maximum does not depend
// on the order; a -0 / +0 tie gives the same x - m for every x); exp(x - m);
// SumFixed's order (key j into partial sum j % 8, ascending, then
// ((0+4)+(2+6))+((1+5)+(3+7))); * (1 / sum); P V: the ascending FMA chain
// over the keys from +0. A query whose keys are all padding gets weights 0.
// Rows of NaN logits give NaN either way; which NaN may differ.
//
// Part of a kernel set: the register kernel exists in the AVX-512 set only.

#if defined(SHARP_KSET_AVX512)
namespace {

constexpr int kKeyMajorHeadDim = 16;

// Logits of G keys (rows kr, kr + ldk, ...) for the 16 queries of qt: key g
// into lt[g * 16], with its padding term kb[g] (if kb), and into the running
// maximum. The G chains are independent and interleaved (dimension outer,
// key inner): one key alone would be a chain of 16 dependent FMAs.
template <int G>
inline void LogitsGroup(const __m512* qt, const float* kr, int ldk, const float* kb, float* lt, __m512* mx) {
  __m512 acc[size_t{G}];
#pragma GCC unroll 12
  for (int g = 0; g < G; ++g) acc[g] = _mm512_setzero_ps();
  for (int p = 0; p < kKeyMajorHeadDim; ++p) {  // not unrolled: 128 distinct addresses would spill
#pragma GCC unroll 12
    for (int g = 0; g < G; ++g) {
      acc[g] = _mm512_fmadd_ps(_mm512_set1_ps(kr[static_cast<long>(g) * ldk + p]), qt[p], acc[g]);
    }
  }
  for (int g = 0; g < G; ++g) {
    __m512 x = acc[g];
    if (kb != nullptr) x = _mm512_add_ps(x, _mm512_set1_ps(kb[g]));
    _mm512_storeu_ps(lt + g * 16, x);
    *mx = _mm512_max_ps(*mx, x);
  }
}

// One sequence, one head, nq <= 16 queries (rows q, q + ldq, ...) over nk keys.
// lt: nk x 16 floats of scratch; kb: the keys' padding terms or null.
void AttendKeyMajorBlock(int nq, int nk, const float* q, int ldq, const float* k, int ldk, const float* v,
                         int ldv, const float* kb, float* lt, float* out, int ldo) {
  // Q^T: vector p holds dimension p of the 16 queries (0 past nq).
  __m512 qt[kKeyMajorHeadDim];
  for (int i = 0; i < 16; ++i) qt[i] = i < nq ? _mm512_loadu_ps(q + static_cast<long>(i) * ldq) : _mm512_setzero_ps();
  Transpose16(qt);
  const __m512 neg_inf = _mm512_set1_ps(-std::numeric_limits<float>::infinity());
  __m512 mx = neg_inf;
  // Groups of 8 keys; the last group takes 1 to 12 (a short group alone
  // would be a latency-bound chain).
  int j = 0;
  for (; nk - j > 12; j += 8) {
    LogitsGroup<8>(qt, k + static_cast<long>(j) * ldk, ldk, kb != nullptr ? kb + j : nullptr, lt + j * 16, &mx);
  }
  const float* kr = k + static_cast<long>(j) * ldk;
  const float* kbr = kb != nullptr ? kb + j : nullptr;
  float* ltr = lt + j * 16;
  switch (nk - j) {
    case 12: LogitsGroup<12>(qt, kr, ldk, kbr, ltr, &mx); break;
    case 11: LogitsGroup<11>(qt, kr, ldk, kbr, ltr, &mx); break;
    case 10: LogitsGroup<10>(qt, kr, ldk, kbr, ltr, &mx); break;
    case 9: LogitsGroup<9>(qt, kr, ldk, kbr, ltr, &mx); break;
    case 8: LogitsGroup<8>(qt, kr, ldk, kbr, ltr, &mx); break;
    case 7: LogitsGroup<7>(qt, kr, ldk, kbr, ltr, &mx); break;
    case 6: LogitsGroup<6>(qt, kr, ldk, kbr, ltr, &mx); break;
    case 5: LogitsGroup<5>(qt, kr, ldk, kbr, ltr, &mx); break;
    case 4: LogitsGroup<4>(qt, kr, ldk, kbr, ltr, &mx); break;
    case 3: LogitsGroup<3>(qt, kr, ldk, kbr, ltr, &mx); break;
    case 2: LogitsGroup<2>(qt, kr, ldk, kbr, ltr, &mx); break;
    case 1: LogitsGroup<1>(qt, kr, ldk, kbr, ltr, &mx); break;
    default: break;
  }
  // Queries with a key that is not padding (the others get weights 0).
  const __mmask16 live = _mm512_cmp_ps_mask(mx, neg_inf, _CMP_NEQ_OQ);
  // exp(x - max) in place; key j into partial sum j % 8 (the loops unrolled by
  // 8 so that the partial sums stay in registers).
  const auto exp_key = [&](float* x) {
    const vec::F16 d = static_cast<vec::F16>(_mm512_sub_ps(_mm512_loadu_ps(x), mx));
    const __m512 e = _mm512_maskz_mov_ps(live, static_cast<__m512>(vec::ExpNonPositiveF(d)));  // x <= max
    _mm512_storeu_ps(x, e);
    return e;
  };
  __m512 part[8];
#pragma GCC unroll 8
  for (int r = 0; r < 8; ++r) part[r] = _mm512_setzero_ps();
  for (j = 0; j + 8 <= nk; j += 8) {
#pragma GCC unroll 8
    for (int g = 0; g < 8; ++g) part[g] = _mm512_add_ps(part[g], exp_key(lt + (j + g) * 16));
  }
#pragma GCC unroll 8
  for (int g = 0; g < 8; ++g) {
    if (j + g < nk) part[g] = _mm512_add_ps(part[g], exp_key(lt + (j + g) * 16));
  }
  const __m512 sum = _mm512_add_ps(_mm512_add_ps(_mm512_add_ps(part[0], part[4]), _mm512_add_ps(part[2], part[6])),
                                   _mm512_add_ps(_mm512_add_ps(part[1], part[5]), _mm512_add_ps(part[3], part[7])));
  const __m512 inv = _mm512_maskz_div_ps(live, _mm512_set1_ps(1.0f), sum);
  // P V: column c of the head in o[c], lane i = query i.
  __m512 o[kKeyMajorHeadDim];
  for (int c = 0; c < kKeyMajorHeadDim; ++c) o[c] = _mm512_setzero_ps();
  for (j = 0; j < nk; ++j) {
    const __m512 p = _mm512_mul_ps(_mm512_loadu_ps(lt + j * 16), inv);
    const float* vr = v + static_cast<long>(j) * ldv;
    for (int c = 0; c < kKeyMajorHeadDim; ++c) o[c] = _mm512_fmadd_ps(p, _mm512_set1_ps(vr[c]), o[c]);
  }
  Transpose16(o);  // o[i]: the head's 16 columns of query i
  for (int i = 0; i < nq; ++i) _mm512_storeu_ps(out + static_cast<long>(i) * ldo, o[i]);
}

}  // namespace

bool AttendKeyMajor(const AttendArgs& a, float* scratch) {
  const int nk = a.keys_per_seq;
  if (a.head_dim != kKeyMajorHeadDim || nk < 1 || a.bias != nullptr) return false;
  // scratch (AttendScratchFloats(nk)): the padding terms, then the nk x 16 logits.
  const int ld = (nk + 15) / 16 * 16;
  float* kb = scratch;
  float* lt = scratch + ld;
  const int h_end = a.head_count < 0 ? a.heads : a.head_begin + a.head_count;
  for (int b = 0; b < a.batch; ++b) {
    const long q0 = static_cast<long>(b) * a.queries_per_seq, k0 = static_cast<long>(b) * nk;
    const uint8_t* pad = a.key_padding_mask != nullptr ? a.key_padding_mask + k0 : nullptr;
    if (pad != nullptr) KeyPaddingTerms(pad, nk, kb);
    for (int h = a.head_begin; h < h_end; ++h) {
      const int col = h * a.head_dim;
      for (int i0 = 0; i0 < a.queries_per_seq; i0 += 16) {
        const int nq = a.queries_per_seq - i0 < 16 ? a.queries_per_seq - i0 : 16;
        const long qi = q0 + i0;
        AttendKeyMajorBlock(nq, nk, a.q + qi * a.ldq + col, a.ldq, a.k + k0 * a.ldk + col, a.ldk,
                            a.v + k0 * a.ldv + col, a.ldv, pad != nullptr ? kb : nullptr, lt, a.out + qi * a.ldo + col,
                            a.ldo);
      }
    }
  }
  return true;
}

#else

bool AttendKeyMajor(const AttendArgs&, float*) { return false; }  // no register kernel for this target

#endif
