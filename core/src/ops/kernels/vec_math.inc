// 16-float vector forms of ExpF and GeluF for the kernel sets (float_math.h's
// functions, except the FMA sets' GeluF: a formula of its own, below).
// Included inside each set's namespace (kernels_<set>.cpp), so every set has
// its own copy compiled for its instructions and no inline function is shared
// between sets (a shared one could be emitted with AVX-512 instructions and
// picked by the linker for the SSE2 set).
//
// ExpF on 16 floats at once: the same operations lane by lane (in the SSE2
// set the same bits as ExpF per element; the FMA sets fuse its multiply-adds,
// see MulAdd), written with GCC/Clang vector extensions so the
// compiler keeps it in vector registers (SSE2: 4 x 4 lanes, AVX-512: 1 zmm).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wpsabi"  // inline-only functions: no ABI crosses a call
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"  // GCC 12's AVX-512 headers (_mm512_undefined_ps)
#endif
namespace vec {
typedef float F16 __attribute__((vector_size(64)));
typedef int32_t I16 __attribute__((vector_size(64)));
typedef uint32_t U16 __attribute__((vector_size(64)));

inline F16 Splat(float v) { return F16{v, v, v, v, v, v, v, v, v, v, v, v, v, v, v, v}; }

// Casts between vector types of one size reinterpret the bits (GCC/Clang).
// mask ? a : b for a comparison mask (all ones / all zeros per lane).
inline F16 Select(I16 mask, F16 a, F16 b) {
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): a vector cast reinterprets the lanes' bits (same size), as the kernels need
  const U16 m = reinterpret_cast<U16>(mask);
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): a vector cast reinterprets the lanes' bits (same size), as the kernels need
  return reinterpret_cast<F16>((reinterpret_cast<U16>(a) & m) | (reinterpret_cast<U16>(b) & ~m));
}

// a > b ? a : b per lane (b when either is NaN, b for +0 vs -0): what
// x86's max instructions compute, one instruction instead of compare+blend.
inline F16 MaxKeepSecond(F16 a, F16 b) {
#if defined(SHARP_KSET_AVX512)
  return static_cast<F16>(_mm512_max_ps(static_cast<__m512>(a), static_cast<__m512>(b)));
#else
  return Select(a > b, a, b);
#endif
}

// a * b + c: one rounding (fused) in the FMA sets (AVX2, AVX-512, NEON), a
// rounded product and a rounded sum in the SSE2 / generic set. The polynomials below are written with it:
// in the SSE2 set they are the same operations as float_math.h's scalar
// forms, in the FMA sets each Horner step is one instruction instead of two.
inline F16 MulAdd(F16 a, F16 b, F16 c) {
#if defined(SHARP_KSET_AVX512)
  return static_cast<F16>(_mm512_fmadd_ps(static_cast<__m512>(a), static_cast<__m512>(b), static_cast<__m512>(c)));
#elif defined(SHARP_KSET_AVX2)
  __m256 a2[2], b2[2], c2[2];
  __builtin_memcpy(a2, &a, sizeof a);
  __builtin_memcpy(b2, &b, sizeof b);
  __builtin_memcpy(c2, &c, sizeof c);
  a2[0] = _mm256_fmadd_ps(a2[0], b2[0], c2[0]);
  a2[1] = _mm256_fmadd_ps(a2[1], b2[1], c2[1]);
  F16 r;
  __builtin_memcpy(&r, a2, sizeof r);
  return r;
#elif defined(SHARP_KSET_NEON)
  float32x4_t a4[4], b4[4], c4[4];
  __builtin_memcpy(a4, &a, sizeof a);
  __builtin_memcpy(b4, &b, sizeof b);
  __builtin_memcpy(c4, &c, sizeof c);
  for (int i = 0; i < 4; ++i) a4[i] = vfmaq_f32(c4[i], a4[i], b4[i]);  // c + a * b, one rounding
  F16 r;
  __builtin_memcpy(&r, a4, sizeof r);
  return r;
#else
  return a * b + c;
#endif
}

// NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): a vector cast reinterprets the lanes' bits (same size), as the kernels need
inline F16 Pow2I(I16 n) { return reinterpret_cast<F16>(reinterpret_cast<U16>(n + 127) << 23); }

// kNonPositive: the caller guarantees x <= 0 or NaN (softmax's x - max, GELU's
// -a^2). The upper clamp and the overflow select are then identities, and
// leaving them out gives the same bits for every such x. kNaNIsX = false:
// the caller replaces the lanes whose x is NaN itself (GELU), so the NaN
// select is left out (those lanes then hold exp(-104)).
template <bool kNonPositive, bool kNaNIsX = true>
inline F16 ExpImpl(F16 x) {
#if defined(SHARP_KSET_AVX512)
  // The same values with AVX-512 instructions: max/min are the clamps'
  // selects (NaN gives the second operand, like Select), and scalef rounds
  // p * 2^n once, as the two exact-then-rounding multiplications do.
  const __m512 xv = static_cast<__m512>(x);
  __m512 xc = _mm512_max_ps(xv, _mm512_set1_ps(-104.0f));
  if (!kNonPositive) xc = _mm512_min_ps(xc, _mm512_set1_ps(88.75f));
  const __m512 round = _mm512_set1_ps(12582912.0f);
  // The multiply-adds fused (MulAdd; fnmadd is c - a * b with one rounding).
  __m512 kf = _mm512_fmadd_ps(xc, _mm512_set1_ps(1.44269504089f), round);
  kf = _mm512_sub_ps(kf, round);
  __m512 r = _mm512_fnmadd_ps(kf, _mm512_set1_ps(0.693145751953125f), xc);
  r = _mm512_fnmadd_ps(kf, _mm512_set1_ps(1.42860682030941723e-6f), r);
  __m512 p = _mm512_set1_ps(1.0f / 5040.0f);
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 720.0f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 120.0f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 24.0f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f / 6.0f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(0.5f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f));
  p = _mm512_fmadd_ps(p, r, _mm512_set1_ps(1.0f));
  __m512 y = _mm512_scalef_ps(p, kf);
  if (!kNonPositive) {
    y = _mm512_mask_mov_ps(y, _mm512_cmp_ps_mask(xv, _mm512_set1_ps(88.7228394f), _CMP_GT_OQ),
                           _mm512_set1_ps(__builtin_inff()));
  }
  if (kNaNIsX) y = _mm512_mask_mov_ps(y, _mm512_cmp_ps_mask(xv, xv, _CMP_UNORD_Q), xv);
  return static_cast<F16>(y);
#else
  const F16 kLog2e = Splat(1.44269504089f);
  const F16 kLn2Hi = Splat(0.693145751953125f);
  const F16 kLn2Lo = Splat(1.42860682030941723e-6f);
  const F16 kRound = Splat(12582912.0f);
  const F16 lo = Splat(-104.0f), hi = Splat(88.75f);
  F16 xc = Select(x > lo, x, lo);
  if (!kNonPositive) xc = Select(xc < hi, xc, hi);
  // (-kf) * c + x is x - kf * c exactly when not fused (negation and the
  // order of an addition's operands change no bits).
  F16 kf = MulAdd(xc, kLog2e, kRound);
  kf = kf - kRound;
  F16 r = MulAdd(-kf, kLn2Hi, xc);
  r = MulAdd(-kf, kLn2Lo, r);
  const I16 n = __builtin_convertvector(kf, I16);
  const I16 n1 = n / 2;
  F16 p = Splat(1.0f / 5040.0f);
  p = MulAdd(p, r, Splat(1.0f / 720.0f));
  p = MulAdd(p, r, Splat(1.0f / 120.0f));
  p = MulAdd(p, r, Splat(1.0f / 24.0f));
  p = MulAdd(p, r, Splat(1.0f / 6.0f));
  p = MulAdd(p, r, Splat(0.5f));
  p = MulAdd(p, r, Splat(1.0f));
  p = MulAdd(p, r, Splat(1.0f));
  F16 y = p * Pow2I(n1);
  y = y * Pow2I(n - n1);
  if (!kNonPositive) y = Select(x > Splat(88.7228394f), Splat(__builtin_inff()), y);
  // NOLINTNEXTLINE(misc-redundant-expression): x != x is the NaN test of a vector
  return kNaNIsX ? Select(x != x, x, y) : y;
#endif
}

inline F16 ExpF(F16 x) { return ExpImpl<false>(x); }
// e^x for x <= 0 or NaN (anything else is a caller error): the same bits as vec::ExpF.
inline F16 ExpNonPositiveF(F16 x) { return ExpImpl<true>(x); }

#if SHARP_KSET_FMA
// GeluF on 16 floats in the FMA sets: one exp, one division and a degree-5
// polynomial per element instead of two polynomials (7 and 11 steps), a
// division and an exp. With a = |x| / sqrt(2): erfc(a) = t P(t) exp(-a^2),
// t = 1 / (1 + p a) (Abramowitz & Stegun 7.1.26, |error| <= 1.5e-7), and
// 2 Phi(x) = 2 - erfc(a) for x >= 0, erfc(a) below. exp(-a^2) does not wait
// for the division and the polynomial, which keeps the chain short (GELU runs
// in the GEMM epilogue, 4 vectors per tile row). Error against double:
// 1.70e-7 max(1, |x|) (OpsMathTest; float_math.h's bound for GeluF is 2e-7).
// The constants of A&S 7.1.26: p, then a1..a5 (erfc(a) = t (a1 + t (a2 + ...)) exp(-a^2)).
constexpr float kGeluP = 0.3275911f;
constexpr float kGeluA[5] = {0.254829592f, -0.284496736f, 1.421413741f, -1.453152027f, 1.061405429f};
#if defined(SHARP_KSET_AVX512)
// The same operations with AVX-512 instructions (the same bits): -(a a) as
// one fnmadd (-0 for +0 changes nothing: exp gives 1 for both), the selects
// as blends on compare masks (the vector-extension select is two
// instructions here), exp without its NaN select (the last select returns x
// for those lanes).
inline F16 GeluF(F16 xf) {
  const __m512 x = static_cast<__m512>(xf);
  const __m512 zero = _mm512_setzero_ps();
  const __m512 zs = _mm512_mul_ps(x, _mm512_set1_ps(0.707106781186547524f));
  const __m512 a = _mm512_abs_ps(zs);
  const __m512 e = static_cast<__m512>(ExpImpl<true, false>(static_cast<F16>(_mm512_fnmadd_ps(a, a, zero))));
  const __m512 one = _mm512_set1_ps(1.0f);
  const __m512 t = _mm512_div_ps(one, _mm512_fmadd_ps(a, _mm512_set1_ps(kGeluP), one));
  __m512 p = _mm512_set1_ps(kGeluA[4]);
#pragma GCC unroll 4
  for (int i = 3; i >= 0; --i) p = _mm512_fmadd_ps(p, t, _mm512_set1_ps(kGeluA[i]));
  const __m512 erfc = _mm512_mul_ps(_mm512_mul_ps(t, p), e);
  const __m512 phi2 = _mm512_mask_blend_ps(_mm512_cmp_ps_mask(zs, zero, _CMP_GE_OQ), erfc,
                                           _mm512_sub_ps(_mm512_set1_ps(2.0f), erfc));
  const __m512 y = _mm512_mul_ps(_mm512_mul_ps(x, _mm512_set1_ps(0.5f)), phi2);
  return static_cast<F16>(_mm512_mask_mov_ps(y, _mm512_cmp_ps_mask(x, x, _CMP_UNORD_Q), x));  // NaN: x itself
}
#else
inline F16 GeluF(F16 x) {
  const F16 zs = x * Splat(0.707106781186547524f);
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): a vector cast reinterprets the lanes' bits (same size), as the kernels need
  const F16 a = reinterpret_cast<F16>(reinterpret_cast<U16>(zs) & 0x7fffffffu);
  const F16 e = ExpImpl<true, false>(-(a * a));  // -a^2 <= 0 or NaN (NaN lanes: x below)
  const F16 t = Splat(1.0f) / MulAdd(a, Splat(kGeluP), Splat(1.0f));
  F16 p = Splat(kGeluA[4]);
#pragma GCC unroll 4
  for (int i = 3; i >= 0; --i) p = MulAdd(p, t, Splat(kGeluA[i]));
  const F16 erfc = (t * p) * e;
  const F16 phi2 = Select(zs >= Splat(0.0f), Splat(2.0f) - erfc, erfc);
  // NOLINTNEXTLINE(misc-redundant-expression): x != x is the NaN test of a vector
  return Select(x != x, x, (x * Splat(0.5f)) * phi2);  // NaN: x itself (its bits on every ISA)
}
#endif
#else
// GeluF on 16 floats: in the SSE2 / generic set the same operations lane by
// lane as float_math.h's GeluF (the same bits).
inline F16 GeluF(F16 x) {
  const F16 one = Splat(1.0f);
  const F16 zs = x * Splat(0.707106781186547524f);
  // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): a vector cast reinterprets the lanes' bits (same size), as the kernels need
  const F16 a = reinterpret_cast<F16>(reinterpret_cast<U16>(zs) & 0x7fffffffu);
  const F16 z = a * a;
  F16 r = Splat(7.923307567e-05f);  // ErfSmallTail
  r = MulAdd(r, z, Splat(-8.030983736e-04f));
  r = MulAdd(r, z, Splat(5.190676078e-03f));
  r = MulAdd(r, z, Splat(-2.685504965e-02f));
  r = MulAdd(r, z, Splat(1.128361523e-01f));
  r = MulAdd(r, z, Splat(-3.761262894e-01f));
  r = MulAdd(z, r, Splat(1.283791661e-01f));
  const F16 small = MulAdd(a, r, a);
  const F16 u = one / Select(a > one, a, one);
  F16 q = Splat(-3.880796582e-02f);  // ErfcxLarge
  q = MulAdd(q, u, Splat(2.680993974e-01f));
  q = MulAdd(q, u, Splat(-8.193753362e-01f));
  q = MulAdd(q, u, Splat(1.436904311e+00f));
  q = MulAdd(q, u, Splat(-1.536136627e+00f));
  q = MulAdd(q, u, Splat(9.070028067e-01f));
  q = MulAdd(q, u, Splat(-7.240765542e-02f));
  q = MulAdd(q, u, Splat(-2.843190730e-01f));
  q = MulAdd(q, u, Splat(2.864077687e-03f));
  q = MulAdd(q, u, Splat(5.637342930e-01f));
  q = MulAdd(q, u, Splat(2.531619793e-05f));
  F16 erfc = ExpNonPositiveF(-z) * q;  // -z <= 0 or NaN
  erfc = Select(a < Splat(4.0f), erfc, Splat(0.0f));
  const I16 is_small = a < one;
  const F16 pos = Select(is_small, one + small, Splat(2.0f) - erfc);
  const F16 neg = Select(is_small, one - small, erfc);
  return (x * Splat(0.5f)) * Select(zs >= Splat(0.0f), pos, neg);
}
#endif
}  // namespace vec
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic pop
#endif

