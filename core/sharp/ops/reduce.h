// Fixed-order float reductions.
//
// Sums use 8 interleaved partial sums (element i goes to lane i % 8), combined
// as ((l0+l4)+(l2+l6)) + ((l1+l5)+(l3+l7)): a fixed order that compilers can
// vectorize without reassociating, so the result is the same on every target.
#pragma once

#include <cstdint>

namespace sharp::ops {

inline float SumFixed(const float* x, int n) {
  float l[8] = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    for (int j = 0; j < 8; ++j) l[j] += x[i + j];
  }
  for (int j = 0; i < n; ++i, ++j) l[j] += x[i];
  return ((l[0] + l[4]) + (l[2] + l[6])) + ((l[1] + l[5]) + (l[3] + l[7]));
}

// sum (x[i] - c)^2 in the same order.
inline float SumSquaredDeviation(const float* x, int n, float c) {
  float l[8] = {0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f, 0.0f};
  int i = 0;
  for (; i + 8 <= n; i += 8) {
    for (int j = 0; j < 8; ++j) {
      const float d = x[i + j] - c;
      l[j] += d * d;
    }
  }
  for (int j = 0; i < n; ++i, ++j) {
    const float d = x[i] - c;
    l[j] += d * d;
  }
  return ((l[0] + l[4]) + (l[2] + l[6])) + ((l[1] + l[5]) + (l[3] + l[7]));
}

inline float MaxOf(const float* x, int n) {
  float m = x[0];
  for (int i = 1; i < n; ++i) m = x[i] > m ? x[i] : m;
  return m;
}

// max over x[0..n) in 16 interleaved lanes (element i to lane i % 16; lane
// maxima combined pairwise in a fixed order), in vector registers. Equal to
// MaxOf for inputs without NaN (up to the sign of a zero maximum).
inline float MaxFixed(const float* x, int n) {
  if (n < 16) return MaxOf(x, n);
  typedef float F16 __attribute__((vector_size(64)));
  typedef int32_t I16 __attribute__((vector_size(64)));
  F16 l;
  __builtin_memcpy(&l, x, sizeof l);
  int i = 16;
  for (; i + 16 <= n; i += 16) {
    F16 v;
    __builtin_memcpy(&v, x + i, sizeof v);
    const I16 gt = v > l;
    // NOLINTNEXTLINE(cppcoreguidelines-pro-type-reinterpret-cast): vector casts reinterpret the bits
    l = reinterpret_cast<F16>((reinterpret_cast<I16>(v) & gt) | (reinterpret_cast<I16>(l) & ~gt));
  }
  float t[16];
  __builtin_memcpy(t, &l, sizeof t);
  for (int j = 0; i < n; ++i, ++j) t[j] = x[i] > t[j] ? x[i] : t[j];
  for (int w = 8; w >= 1; w /= 2) {
    for (int j = 0; j < w; ++j) t[j] = t[j + w] > t[j] ? t[j + w] : t[j];
  }
  return t[0];
}

}  // namespace sharp::ops
