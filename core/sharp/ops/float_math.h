// Elementary functions in float32 that do not depend on the C library.
//
// Why our own: the engine's outputs must be bit-identical on every target,
// and libm implementations differ in the last bit between toolchains. Each
// function below is a fixed sequence of IEEE-754 operations (the core is
// built with -ffp-contract=off), so the same input gives the same bits on any
// conforming compiler and CPU. ExpF, ErfF and GeluF are branch-free so that
// loops over them vectorize; SinF, CosF and Atan2F reduce and evaluate in
// double (they run a few hundred times per step) and round once to float.
//
// Accuracy against the correctly rounded value (tests/cpp/test_ops_math.cpp):
//   ExpF  <= 2 ulp on [-87.3, 88.7] (subnormal results: <= 2^-149 absolute)
//   ErfF  <= 2 ulp, absolute <= 1.2e-7
//   GeluF absolute <= 2e-7 * max(1, |x|)
//   SinF, CosF, Atan2F <= 1 ulp (SinF/CosF for every finite float; NaN, Inf give NaN)
#pragma once

#include <cstdint>
#include <cstring>
#include <limits>

namespace sharp::ops {

namespace detail {

inline float BitsToFloat(uint32_t u) {
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

inline uint32_t FloatToBits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, sizeof u);
  return u;
}

// c ? a : b as a bit blend of two computed values. Plain ternaries whose arms
// are floating-point expressions are not if-converted under GCC's default
// -ftrapping-math, which would keep the loops below from vectorizing.
inline float Select(bool c, float a, float b) {
  const uint32_t m = 0u - static_cast<uint32_t>(c);
  return BitsToFloat((FloatToBits(a) & m) | (FloatToBits(b) & ~m));
}

inline float Abs(float x) { return BitsToFloat(FloatToBits(x) & 0x7fffffffu); }

// 2^n for n in [-126, 127], exactly.
inline float Pow2I(int32_t n) { return BitsToFloat(static_cast<uint32_t>(n + 127) << 23); }

// e^r for |r| <= ln(2)/2: Taylor polynomial to r^7 (truncation < 6e-9 relative).
inline float ExpReduced(float r) {
  float p = 1.0f / 5040.0f;
  p = p * r + 1.0f / 720.0f;
  p = p * r + 1.0f / 120.0f;
  p = p * r + 1.0f / 24.0f;
  p = p * r + 1.0f / 6.0f;
  p = p * r + 0.5f;
  p = p * r + 1.0f;
  p = p * r + 1.0f;
  return p;
}

// erf(a) / a - 1 = (2/sqrt(pi) - 1) + a^2 R(a^2) on [0, 1] (least-squares fit).
inline float ErfSmallTail(float z) {  // z = a * a
  float r = 7.923307567e-05f;
  r = r * z + -8.030983736e-04f;
  r = r * z + 5.190676078e-03f;
  r = r * z + -2.685504965e-02f;
  r = r * z + 1.128361523e-01f;
  r = r * z + -3.761262894e-01f;
  return 1.283791661e-01f + z * r;
}

// erfcx(a) = exp(a^2) erfc(a) as a polynomial in u = 1/a on a in [1, 4].
inline float ErfcxLarge(float u) {
  float q = -3.880796582e-02f;
  q = q * u + 2.680993974e-01f;
  q = q * u + -8.193753362e-01f;
  q = q * u + 1.436904311e+00f;
  q = q * u + -1.536136627e+00f;
  q = q * u + 9.070028067e-01f;
  q = q * u + -7.240765542e-02f;
  q = q * u + -2.843190730e-01f;
  q = q * u + 2.864077687e-03f;
  q = q * u + 5.637342930e-01f;
  q = q * u + 2.531619793e-05f;
  return q;
}

}  // namespace detail

// e^x. 0 for x < -104, +inf for x > 88.72, NaN for NaN.
inline float ExpF(float x) {
  const float kLog2e = 1.44269504089f;
  const float kLn2Hi = 0.693145751953125f;       // 15 significant bits: n * kLn2Hi is exact
  const float kLn2Lo = 1.42860682030941723e-6f;  // ln 2 - kLn2Hi
  const float kRound = 12582912.0f;              // 1.5 * 2^23: adding it rounds to an integer
  float xc = detail::Select(x > -104.0f, x, -104.0f);  // NaN gives -104: keeps the int conversion defined
  xc = detail::Select(xc < 88.75f, xc, 88.75f);
  float kf = xc * kLog2e + kRound;
  kf = kf - kRound;
  float r = xc - kf * kLn2Hi;
  r = r - kf * kLn2Lo;
  const int32_t n = static_cast<int32_t>(kf);  // [-150, 128]
  const int32_t n1 = n / 2;                    // two factors keep each power of two normal
  float y = detail::ExpReduced(r) * detail::Pow2I(n1);
  y = y * detail::Pow2I(n - n1);
  y = detail::Select(x > 88.7228394f, std::numeric_limits<float>::infinity(), y);
  return detail::Select(x != x, x, y);
}

// Error function.
inline float ErfF(float x) {
  const float a = detail::Abs(x);
  const float z = a * a;
  const float small = a + a * detail::ErfSmallTail(z);
  const float u = 1.0f / detail::Select(a > 1.0f, a, 1.0f);
  const float erfc = ExpF(-z) * detail::ErfcxLarge(u);
  float r = detail::Select(a < 1.0f, small, 1.0f - erfc);
  r = detail::Select(a < 4.0f, r, 1.0f);
  r = detail::Select(x < 0.0f, -r, r);
  return detail::Select(x != x, x, r);
}

// torch.nn.functional.gelu (approximate='none'): x/2 * (1 + erf(x / sqrt 2)).
// For x / sqrt 2 < -1 the factor 1 + erf is evaluated as erfc(|.|) directly,
// without the cancellation of 1 + (-0.99...).
inline float GeluF(float x) {
  const float zs = x * 0.707106781186547524f;
  const float a = detail::Abs(zs);
  const float z = a * a;
  const float small = a + a * detail::ErfSmallTail(z);  // erf(a), a < 1
  const float u = 1.0f / detail::Select(a > 1.0f, a, 1.0f);
  float erfc = ExpF(-z) * detail::ErfcxLarge(u);         // erfc(a), 1 <= a < 4
  erfc = detail::Select(a < 4.0f, erfc, 0.0f);
  const bool is_small = a < 1.0f;
  const float pos = detail::Select(is_small, 1.0f + small, 2.0f - erfc);
  const float neg = detail::Select(is_small, 1.0f - small, erfc);
  return (x * 0.5f) * detail::Select(zs >= 0.0f, pos, neg);
}

inline float SigmoidF(float x) { return 1.0f / (1.0f + ExpF(-x)); }

// e^x of n floats in place, the same bits as ExpF per element (16 lanes at
// a time in the active kernel set: core/src/ops/kernels/vec_math.inc).
void ExpInPlace(float* x, int n);

// sin, cos and atan2 in float32 (core/src/ops/float_math.cpp).
float SinF(float x);
float CosF(float x);
void SinCosF(float x, float* s, float* c);
// sin and cos of a float argument in double, before SinCosF's rounding to
// float (SinCosF is exactly this rounded); NaN gives NaN, +-Inf NaN.
void SinCosD(float x, double* s, double* c);
float Atan2F(float y, float x);

}  // namespace sharp::ops
