// Scalar re-implementation of SLEEF 3.5.1's 1.0-ULP single-precision sinf,
// cosf and atan2f, FMA variant (what PyTorch's vectorised CPU kernels call).
// Algorithms: SLEEF, (C) Naoki Shibata and contributors 2010-2020, Boost
// Software License 1.0. See sharp/scene/torch_math.h.
//
// Numbers are carried as unevaluated sums hi + lo of two floats ("double-float")
// where SLEEF does so; every operation below is one IEEE float operation or one
// std::fma, in SLEEF's order. Do not "simplify" any expression here.
#include "sharp/scene/torch_math.h"

#include <cmath>
#include <cstdint>
#include <limits>

#include "sharp/ops/float_math.h"

namespace sharp {
namespace scene {
namespace torch_math {
namespace {

struct F2 {
  float hi;
  float lo;
};

using ops::detail::BitsToFloat;
using ops::detail::FloatToBits;

// x with its sign flipped where y is negative (SLEEF's mulsign).
inline float MulSign(float x, float y) { return BitsToFloat(FloatToBits(x) ^ (FloatToBits(y) & 0x80000000u)); }

// Round to nearest, ties to even (the default rounding mode; vroundps / cvtps2dq).
inline float RoundEven(float x) { return std::nearbyint(x); }

// s = x + y exactly as hi + lo, |x| >= |y| not required (two-sum).
inline F2 TwoSum(float x, float y) {
  const float s = x + y;
  const float v = s - x;
  return {s, (x - (s - v)) + (y - v)};
}

// hi + lo of x + y, assuming |x| >= |y| (fast two-sum).
inline F2 FastSum(float x, float y) {
  const float s = x + y;
  return {s, (x - s) + y};
}

// (hi + lo) + y, robust to the magnitudes (SLEEF dfadd2 df + f).
inline F2 TwoSum(F2 x, float y) {
  const float s = x.hi + y;
  const float v = s - x.hi;
  const float t = (x.hi - (s - v)) + (y - v);
  return {s, t + x.lo};
}

// (hi + lo) + y, assuming |x| >= |y| (SLEEF dfadd df + f).
inline F2 FastSum(F2 x, float y) {
  const float s = x.hi + y;
  return {s, ((x.hi - s) + y) + x.lo};
}

// x + (hi + lo), assuming |x| >= |y| (SLEEF dfadd f + df).
inline F2 FastSum(float x, F2 y) {
  const float s = x + y.hi;
  return {s, ((x - s) + y.hi) + y.lo};
}

// (hi + lo) + (hi + lo), assuming |x| >= |y| (SLEEF dfadd df + df).
inline F2 FastSum(F2 x, F2 y) {
  const float s = x.hi + y.hi;
  return {s, (((x.hi - s) + y.hi) + x.lo) + y.lo};
}

inline F2 Normalize(F2 t) {
  const float s = t.hi + t.lo;
  return {s, (t.hi - s) + t.lo};
}

inline F2 Square(F2 x) {
  const float s = x.hi * x.hi;
  return {s, std::fma(x.hi + x.hi, x.lo, std::fma(x.hi, x.hi, -s))};
}

inline F2 Mul(F2 x, F2 y) {
  const float s = x.hi * y.hi;
  return {s, std::fma(x.hi, y.lo, std::fma(x.lo, y.hi, std::fma(x.hi, y.hi, -s)))};
}

inline F2 Mul(F2 x, float y) {
  const float s = x.hi * y;
  return {s, std::fma(x.lo, y, std::fma(x.hi, y, -s))};
}

// Product rounded to one float.
inline float MulToFloat(F2 x, F2 y) { return std::fma(x.hi, y.hi, std::fma(x.lo, y.hi, x.hi * y.lo)); }

inline F2 Div(F2 n, F2 d) {
  const float t = 1.0f / d.hi;
  const float s = n.hi * t;
  const float u = std::fma(t, n.hi, -s);
  const float v = std::fma(-d.lo, t, std::fma(-d.hi, t, 1.0f));
  return {s, std::fma(s, v, std::fma(n.lo, t, u))};
}

// Cody-Waite split of pi (SLEEF's PI_A2f, PI_B2f, PI_C2f) and 1/pi.
constexpr float kPiA2 = 3.1414794921875f;
constexpr float kPiB2 = 0.00011315941810607910156f;
constexpr float kPiC2 = 1.9841872589410058936e-09f;
constexpr float kInvPi = static_cast<float>(0.318309886183790671537767526745028724);

// sin(r) for the reduced argument r = hi + lo, |r| <= pi/2, rounded to float.
inline float SinKernel(F2 r) {
  const F2 t = r;
  const F2 s = Square(r);
  float u = 2.6083159809786593541503e-06f;
  u = std::fma(u, s.hi, -0.0001981069071916863322258f);
  u = std::fma(u, s.hi, 0.00833307858556509017944336f);
  const F2 x = FastSum(1.0f, Mul(FastSum(-0.166666597127914428710938f, u * s.hi), s));
  return MulToFloat(t, x);
}

}  // namespace

float Sin(float d) {
  if (!(std::fabs(d) < kTrigArgLimit)) return std::numeric_limits<float>::quiet_NaN();
  const float q_f = RoundEven(d * kInvPi);
  const int32_t q = static_cast<int32_t>(q_f);
  const float v = std::fma(q_f, -kPiA2, d);
  F2 s = TwoSum(v, q_f * -kPiB2);
  s = FastSum(s, q_f * -kPiC2);
  float u = SinKernel(s);
  if ((q & 1) != 0) u = BitsToFloat(FloatToBits(u) ^ 0x80000000u);
  if (FloatToBits(d) == 0x80000000u) u = d;  // sin(-0) = -0
  return u;
}

float Cos(float d) {
  if (!(std::fabs(d) < kTrigArgLimit)) return std::numeric_limits<float>::quiet_NaN();
  const float dq = std::fma(RoundEven(std::fma(d, kInvPi, -0.5f)), 2.0f, 1.0f);
  const int32_t q = static_cast<int32_t>(RoundEven(dq));
  F2 s = TwoSum(d, dq * (-kPiA2 * 0.5f));
  s = TwoSum(s, dq * (-kPiB2 * 0.5f));
  s = TwoSum(s, dq * (-kPiC2 * 0.5f));
  float u = SinKernel(s);
  if ((q & 2) == 0) u = BitsToFloat(FloatToBits(u) ^ 0x80000000u);
  return u;
}

namespace {

// atan2 of two double-floats, y >= 0 (SLEEF atan2kf_u1); result hi + lo.
F2 Atan2Kernel(F2 y, F2 x) {
  int32_t q = x.hi < 0.0f ? -2 : 0;
  if (x.hi < 0.0f) {
    x.hi = BitsToFloat(FloatToBits(x.hi) ^ 0x80000000u);
    x.lo = BitsToFloat(FloatToBits(x.lo) ^ 0x80000000u);
  }
  const bool swap = x.hi < y.hi;
  if (swap) q += 1;
  F2 s = swap ? F2{-x.hi, -x.lo} : y;
  F2 t = swap ? y : x;

  s = Div(s, t);
  t = Normalize(Square(s));

  float u = -0.00176397908944636583328247f;
  u = std::fma(u, t.hi, 0.0107900900766253471374512f);
  u = std::fma(u, t.hi, -0.0309564601629972457885742f);
  u = std::fma(u, t.hi, 0.0577365085482597351074219f);
  u = std::fma(u, t.hi, -0.0838950723409652709960938f);
  u = std::fma(u, t.hi, 0.109463557600975036621094f);
  u = std::fma(u, t.hi, -0.142626821994781494140625f);
  u = std::fma(u, t.hi, 0.199983194470405578613281f);

  t = Mul(t, FastSum(-0.333332866430282592773438f, u * t.hi));
  t = Mul(s, FastSum(1.0f, t));
  return FastSum(Mul(F2{1.5707963705062866211f, -4.3711388286737928865e-08f}, static_cast<float>(q)), t);
}

// SLEEF's visinf2(d, m): (sign of d) | m where d is infinite, else +0.
inline float IsInf2(float d, float m) {
  return std::isinf(d) ? BitsToFloat((FloatToBits(d) & 0x80000000u) | FloatToBits(m)) : 0.0f;
}

}  // namespace

float Atan2(float y, float x) {
  if (std::fabs(x) < 2.9387372783541830947e-39f) {  // tiny x: scale both by 2^24
    x *= 16777216.0f;
    y *= 16777216.0f;
  }
  const F2 d = Atan2Kernel(F2{std::fabs(y), 0.0f}, F2{x, 0.0f});
  float r = d.hi + d.lo;
  r = MulSign(r, x);
  constexpr float kHalfPi = static_cast<float>(3.141592653589793238462643383279502884 / 2);
  constexpr float kQuarterPi = static_cast<float>(3.141592653589793238462643383279502884 / 4);
  constexpr float kPi = static_cast<float>(3.141592653589793238462643383279502884);
  if (std::isinf(x) || x == 0.0f) r = kHalfPi - IsInf2(x, MulSign(kHalfPi, x));
  if (std::isinf(y)) r = kHalfPi - IsInf2(x, MulSign(kQuarterPi, x));
  if (y == 0.0f) r = (FloatToBits(x) & 0x80000000u) != 0 ? kPi : 0.0f;
  if (std::isnan(x) || std::isnan(y)) return std::numeric_limits<float>::quiet_NaN();
  return MulSign(r, y);
}

}  // namespace torch_math
}  // namespace scene
}  // namespace sharp
