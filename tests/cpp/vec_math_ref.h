// Scalar twins of the kernel sets' 16-lane exp and GELU, for tests that
// write an op out element by element and compare bits.
//
// The FMA sets' vector forms fuse every multiply-add of ExpF's and GeluF's
// polynomials (core/src/ops/kernels/vec_math.inc, MulAdd); ExpFusedRef and
// GeluFusedRef do exactly that with std::fmaf (correctly rounded, as the
// hardware FMA), everything else as float_math.h. The SSE2 set's forms are
// float_math.h's ExpF / GeluF bit for bit.
#pragma once

#include <cmath>
#include <cstdint>
#include <cstring>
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

inline float GeluFusedRef(float x) {
  const float zs = x * 0.707106781186547524f;
  const float a = std::fabs(zs);
  const float z = a * a;
  float r = 7.923307567e-05f;
  for (float c : {-8.030983736e-04f, 5.190676078e-03f, -2.685504965e-02f, 1.128361523e-01f, -3.761262894e-01f}) {
    r = std::fmaf(r, z, c);
  }
  r = std::fmaf(z, r, 1.283791661e-01f);
  const float small = std::fmaf(a, r, a);
  const float u = 1.0f / (a > 1.0f ? a : 1.0f);
  float q = -3.880796582e-02f;
  for (float c : {2.680993974e-01f, -8.193753362e-01f, 1.436904311e+00f, -1.536136627e+00f, 9.070028067e-01f,
                  -7.240765542e-02f, -2.843190730e-01f, 2.864077687e-03f, 5.637342930e-01f, 2.531619793e-05f}) {
    q = std::fmaf(q, u, c);
  }
  const float mz = -z;
  float erfc = (mz != mz ? mz : ExpFusedRef(mz)) * q;
  erfc = a < 4.0f ? erfc : 0.0f;
  const bool is_small = a < 1.0f;
  const float pos = is_small ? 1.0f + small : 2.0f - erfc;
  const float neg = is_small ? 1.0f - small : erfc;
  return (x * 0.5f) * (zs >= 0.0f ? pos : neg);
}

// What the active kernel set's ExpInPlace / GeluInPlace give for one element.
inline float ActiveExpRef(float x) { return GemmFusedMultiplyAdd() ? ExpFusedRef(x) : ExpF(x); }
inline float ActiveGeluRef(float x) { return GemmFusedMultiplyAdd() ? GeluFusedRef(x) : GeluF(x); }

}  // namespace sharp::ops
