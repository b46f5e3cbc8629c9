// Scalar twins of the kernel sets' 16-lane exp and GELU, for tests that
// write an op out element by element and compare bits.
//
// The FMA sets' vector forms fuse every multiply-add of ExpF's polynomial
// (core/src/ops/kernels/vec_math.inc, MulAdd) and compute GELU with a
// one-exp erfc; ExpFusedRef and GeluFusedRef do exactly that with std::fmaf
// (correctly rounded, as the hardware FMA), everything else as float_math.h.
// The SSE2 set's forms are float_math.h's ExpF / GeluF bit for bit.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
#include <initializer_list>
#include <limits>

#include "sharp/ops/float_math.h"
#include "sharp/ops/gemm.h"

namespace sharp::ops {

inline float Pow2Ref(int32_t n) {
  const uint32_t u = static_cast<uint32_t>(n + 127) << 23;
  float f;
  std::memcpy(&f, &u, 4);
  return f;
}

inline float ExpFusedRef(float x) {
  float xc = x > -104.0f ? x : -104.0f;
  xc = xc < 88.75f ? xc : 88.75f;
  float kf = std::fmaf(xc, 1.44269504089f, 12582912.0f);
  kf = kf - 12582912.0f;
  float r = std::fmaf(-kf, 0.693145751953125f, xc);
  r = std::fmaf(-kf, 1.42860682030941723e-6f, r);
  const int32_t n = static_cast<int32_t>(kf), n1 = n / 2;
  float p = 1.0f / 5040.0f;
  for (float c : {1.0f / 720.0f, 1.0f / 120.0f, 1.0f / 24.0f, 1.0f / 6.0f, 0.5f, 1.0f, 1.0f}) p = std::fmaf(p, r, c);
  float y = p * Pow2Ref(n1);
  y = y * Pow2Ref(n - n1);
  if (x > 88.7228394f) y = std::numeric_limits<float>::infinity();
  return x != x ? x : y;
}

// The FMA sets' GELU is a different formula from float_math.h's GeluF (one
// exp instead of two polynomials: Abramowitz & Stegun 7.1.26, see vec_math.inc).
inline float GeluFusedRef(float x) {
  const float zs = x * 0.707106781186547524f;
  const float a = std::fabs(zs);
  const float mz = -(a * a);
  const float e = mz != mz ? mz : ExpFusedRef(mz);
  const float t = 1.0f / std::fmaf(a, 0.3275911f, 1.0f);
  float p = 1.061405429f;
  for (float c : {-1.453152027f, 1.421413741f, -0.284496736f, 0.254829592f}) p = std::fmaf(p, t, c);
  const float erfc = (t * p) * e;
  return x != x ? x : (x * 0.5f) * (zs >= 0.0f ? 2.0f - erfc : erfc);
}

// What the active kernel set's ExpInPlace / GeluInPlace give for one element.
inline float ActiveExpRef(float x) { return GemmFusedMultiplyAdd() ? ExpFusedRef(x) : ExpF(x); }
inline float ActiveGeluRef(float x) { return GemmFusedMultiplyAdd() ? GeluFusedRef(x) : GeluF(x); }

}  // namespace sharp::ops
