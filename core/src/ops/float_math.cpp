// sin, cos and atan2 for float32 arguments, evaluated in double.
//
// Argument reduction by pi/2 in two parts (the first has 33 significant bits,
// so k * part is exact for |k| < 2^20, i.e. |x| < 1.6e6); Taylor polynomials
// on |r| <= pi/4 whose truncation error is below 1e-18; one rounding to float
// at the end. Every step is a fixed IEEE-754 double operation.
#include "sharp/ops/float_math.h"

#include <cmath>
#include <cstdint>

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

// x = k * pi/2 + r, |r| <= pi/4 (slightly more for huge |x|); returns k mod 4.
int Reduce(float x, double* r) {
  const double xd = x;
  const double k = (xd * kTwoOverPi + kRound) - kRound;
  *r = (xd - k * kPio2Hi) - k * kPio2Lo;
  const int64_t ki = static_cast<int64_t>(k);
  return static_cast<int>(ki & 3);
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

void SinCosF(float x, float* s, float* c) {
  if (!(x == x)) {
    *s = x;
    *c = x;
    return;
  }
  double r;
  const int q = Reduce(x, &r);
  const double sr = SinPoly(r);
  const double cr = CosPoly(r);
  double sv, cv;
  switch (q) {
    case 0: sv = sr; cv = cr; break;
    case 1: sv = cr; cv = -sr; break;
    case 2: sv = -sr; cv = -cr; break;
    default: sv = -cr; cv = sr; break;
  }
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
  const double xd = x, yd = y;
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
