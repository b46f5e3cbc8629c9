// sin, cos and atan2 for float32 arguments, evaluated in double.
//
// Argument reduction by pi/2 in two parts (the first has 33 significant bits,
// so k * part is exact for |k| < 2^20, i.e. |x| < 1.6e6); beyond that, for
// every finite float up to FLT_MAX, an exact reduction in integer arithmetic
// with 2/pi to 288 bits (Payne-Hanek), so no conversion can overflow and the
// results stay in [-1, 1]; NaN and +-Inf give NaN. Taylor polynomials on
// |r| <= pi/4 whose truncation error is below 1e-18; one rounding to float
// at the end. Every step is a fixed IEEE-754 double or integer operation.
#include "sharp/ops/float_math.h"

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

namespace sharp::ops {
namespace {

constexpr double kTwoOverPi = 0.636619772367581343076;
constexpr double kPio2Hi = 1.57079632673412561417e+00;   // pi/2, first 33 bits
constexpr double kPio2Lo = 6.07710050650619224932e-11;   // pi/2 - kPio2Hi
constexpr double kPi = 3.14159265358979311600e+00;
constexpr double kPio2 = 1.57079632679489655800e+00;
constexpr double kPio6 = 5.23598775598298815658e-01;
constexpr double kSqrt3 = 1.73205080756887719318e+00;
constexpr double kTan15 = 2.67949192431122696e-01;
constexpr double kRound = 6755399441055744.0;  // 1.5 * 2^52

// sin(r) and cos(r) for |r| <= pi/4.
double SinPoly(double r) {
  const double z = r * r;
  double p = 1.0 / 355687428096000.0;  // 1/17!
  p = p * z - 1.0 / 1307674368000.0;   // 1/15!
  p = p * z + 1.0 / 6227020800.0;      // 1/13!
  p = p * z - 1.0 / 39916800.0;        // 1/11!
  p = p * z + 1.0 / 362880.0;          // 1/9!
  p = p * z - 1.0 / 5040.0;
  p = p * z + 1.0 / 120.0;
  p = p * z - 1.0 / 6.0;
  return r + (r * z) * p;
}

double CosPoly(double r) {
  const double z = r * r;
  double p = 1.0 / 6402373705728000.0;  // 1/18!
  p = p * z - 1.0 / 20922789888000.0;   // 1/16!
  p = p * z + 1.0 / 87178291200.0;      // 1/14!
  p = p * z - 1.0 / 479001600.0;        // 1/12!
  p = p * z + 1.0 / 3628800.0;          // 1/10!
  p = p * z - 1.0 / 40320.0;
  p = p * z + 1.0 / 720.0;
  p = p * z - 1.0 / 24.0;
  p = p * z + 0.5;
  return 1.0 - z * p;
}

// |x| below this: the two-part reduction is exact (|k| <= 1018592 < 2^20).
constexpr float kSmallReductionLimit = 1.6e6f;

// x = k * pi/2 + r, |r| <= pi/4, for |x| < kSmallReductionLimit; returns k mod 4.
int Reduce(float x, double* r) {
  const double xd = static_cast<double>(x);
  const double k = (xd * kTwoOverPi + kRound) - kRound;
  *r = (xd - k * kPio2Hi) - k * kPio2Lo;
  const int64_t ki = static_cast<int64_t>(k);
  return static_cast<int>(ki & 3);
}

// Bits of 2/pi after the binary point, most significant first (the word
// before them is the zero integer part, so windows may start a little before
// the point).
constexpr uint32_t kTwoOverPiBits[10] = {0x00000000u, 0xA2F9836Eu, 0x4E441529u, 0xFC2757D1u, 0xF534DDC0u,
                                         0xDB629599u, 0x3C439041u, 0xFE5163ABu, 0xDEBBC561u, 0xB7246E3Au};

// 32 bits of 2/pi starting at fractional bit `first` (bit 1 = weight 1/2);
// first >= -31.
uint32_t TwoOverPiWindow(int first) {
  const int pos = first - 1 + 32;  // bit position in kTwoOverPiBits, 0 = MSB of word 0
  const int w = pos / 32, sh = pos % 32;
  const uint64_t pair = (static_cast<uint64_t>(kTwoOverPiBits[w]) << 32) | kTwoOverPiBits[w + 1];
  return static_cast<uint32_t>(pair >> (32 - sh));
}

// As Reduce, for finite |x| >= kSmallReductionLimit: x = m * 2^e exactly
// (m the 24-bit significand), and x * 2/pi mod 4 = (m * W mod 2^96) * 2^-94,
// where W holds the 96 bits of 2/pi from bit e - 1 on: the earlier bits give
// multiples of 4, the later ones less than 2^-70. The top two bits are the
// quadrant, the next 64 the fraction; a fraction >= 1/2 is taken as the
// negative remainder towards the next quadrant, so |r| <= pi/4.
int ReduceLarge(float x, double* r) {
  uint32_t u;
  std::memcpy(&u, &x, sizeof u);
  const uint64_t m = (u & 0x007fffffu) | 0x00800000u;  // |x| >= 1.6e6: normal
  const int e = static_cast<int>((u >> 23) & 0xffu) - 150;
  const uint64_t w2 = TwoOverPiWindow(e - 1), w1 = TwoOverPiWindow(e + 31), w0 = TwoOverPiWindow(e + 63);
  const uint64_t p0 = m * w0;
  const uint64_t p1 = m * w1 + (p0 >> 32);
  const uint64_t p2 = m * w2 + (p1 >> 32);  // only its low 32 bits are kept
  int q = static_cast<int>((p2 >> 30) & 3u);
  const uint64_t frac = ((p2 & 0x3fffffffu) << 34) | ((p1 & 0xffffffffu) << 2) | ((p0 & 0xffffffffu) >> 30);
  double f;  // the fraction of a quadrant in [-1/2, 1/2), in units of 2^-64
  if (frac >> 63) {
    f = -static_cast<double>(~frac) - 1.0;  // frac - 2^64, without a signed conversion
    q = (q + 1) & 3;
  } else {
    f = static_cast<double>(frac);
  }
  *r = (f * 0x1p-64) * kPio2;
  if (u >> 31) {  // x < 0: sin(-y) = -sin y, cos(-y) = cos y; quadrant -q, remainder -r
    *r = -*r;
    q = (4 - q) & 3;
  }
  return q;
}

// atan(t) for 0 <= t <= 1.
double AtanUnit(double t) {
  const bool shift = t > kTan15;
  const double u = shift ? (t * kSqrt3 - 1.0) / (t + kSqrt3) : t;  // |u| <= tan(15 deg)
  const double z = u * u;
  double p = -1.0 / 23.0;
  p = p * z + 1.0 / 21.0;
  p = p * z - 1.0 / 19.0;
  p = p * z + 1.0 / 17.0;
  p = p * z - 1.0 / 15.0;
  p = p * z + 1.0 / 13.0;
  p = p * z - 1.0 / 11.0;
  p = p * z + 1.0 / 9.0;
  p = p * z - 1.0 / 7.0;
  p = p * z + 1.0 / 5.0;
  p = p * z - 1.0 / 3.0;
  const double a = u + (u * z) * p;
  return shift ? kPio6 + a : a;
}

}  // namespace

void SinCosD(float x, double* s, double* c) {
  if (!(x == x)) {
    *s = static_cast<double>(x);
    *c = static_cast<double>(x);
    return;
  }
  const float ax = x < 0.0f ? -x : x;
  if (ax > std::numeric_limits<float>::max()) {  // +-Inf
    *s = *c = std::numeric_limits<double>::quiet_NaN();
    return;
  }
  double r;
  const int q = ax < kSmallReductionLimit ? Reduce(x, &r) : ReduceLarge(x, &r);
  const double sr = SinPoly(r);
  const double cr = CosPoly(r);
  double sv, cv;
  switch (q) {
    case 0: sv = sr; cv = cr; break;
    case 1: sv = cr; cv = -sr; break;
    case 2: sv = -sr; cv = -cr; break;
    default: sv = -cr; cv = sr; break;
  }
  *s = sv;
  *c = cv;
}

void SinCosF(float x, float* s, float* c) {
  if (!(x == x)) {  // the NaN itself, bits unchanged
    *s = x;
    *c = x;
    return;
  }
  double sv, cv;
  SinCosD(x, &sv, &cv);
  *s = static_cast<float>(sv);
  *c = static_cast<float>(cv);
}

float SinF(float x) {
  float s, c;
  SinCosF(x, &s, &c);
  return s;
}

float CosF(float x) {
  float s, c;
  SinCosF(x, &s, &c);
  return c;
}

float Atan2F(float y, float x) {
  if (!(x == x) || !(y == y)) return x + y;
  const double xd = static_cast<double>(x), yd = static_cast<double>(y);
  const double ax = xd < 0.0 ? -xd : xd;
  const double ay = yd < 0.0 ? -yd : yd;
  const bool y_neg = std::signbit(y);
  const bool x_neg = std::signbit(x);
  double a;
  if (ax == 0.0 && ay == 0.0) {
    a = x_neg ? kPi : 0.0;
  } else if (ay > ax) {
    a = kPio2 - AtanUnit(ax / ay);
    if (x_neg) a = kPi - a;
  } else {
    a = AtanUnit(ay / ax);
    if (x_neg) a = kPi - a;
  }
  return static_cast<float>(y_neg ? -a : a);
}

}  // namespace sharp::ops
