// World-frame bits independent of libm: FocalToWorld
// (sharp/engine/world_frame.h) takes cos/sin of theta from ops::SinCosD, the
// library's own fixed sequence, instead of libm's double cos/sin.
//   * SinCosD against libm's double sin/cos (the reference here, and the
//     previous implementation): within 4e-16 over sampled floats of every
//     binade up to 1.6e6, and SinCosF is exactly SinCosD rounded to float;
//   * the world-frame deviation between the two implementations over the
//     engine's range (|theta| < 125 rad, points up to 300 m from a city-frame
//     origin): <= 1e-12 m (printed);
//   * pinned bits: a hash of FocalToWorld outputs that must be the same on
//     every platform and C library (it no longer calls one).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>

#include "sharp/engine/world_frame.h"
#include "sharp/ops/float_math.h"
#include "support/hardening_world.h"

namespace {

using sharp::testing::hardening::Fnv;
using sharp::testing::hardening::kFnvSeed;

float FromBits(uint32_t u) {
  float f;
  std::memcpy(&f, &u, sizeof f);
  return f;
}

TEST(HardeningWorldFrame, SinCosDMatchesLibmAndSinCosFIsItsRounding) {
  double worst = 0.0;
  float worst_x = 0.0f;
  // Every 4099th positive float below 1.6e6 (all binades), both signs.
  for (uint32_t u = 0; FromBits(u) < 1.6e6f; u += 4099) {
    for (float x : {FromBits(u), -FromBits(u)}) {
      double s, c;
      sharp::ops::SinCosD(x, &s, &c);
      const double err = std::fmax(std::fabs(s - std::sin(static_cast<double>(x))),
                                   std::fabs(c - std::cos(static_cast<double>(x))));
      if (err > worst) {
        worst = err;
        worst_x = x;
      }
      float sf, cf;
      sharp::ops::SinCosF(x, &sf, &cf);
      ASSERT_EQ(sf, static_cast<float>(s)) << x;
      ASSERT_EQ(cf, static_cast<float>(c)) << x;
    }
  }
  std::printf("SinCosD vs libm sin/cos(double), sampled floats |x| < 1.6e6: max |diff| %.3g at x = %.9g\n", worst,
              worst_x);
  EXPECT_LE(worst, 4e-16);
  double s, c;
  sharp::ops::SinCosD(INFINITY, &s, &c);
  EXPECT_TRUE(std::isnan(s) && std::isnan(c));
  sharp::ops::SinCosD(NAN, &s, &c);
  EXPECT_TRUE(std::isnan(s) && std::isnan(c));
}

// The previous FocalToWorld (libm's double cos/sin), as the reference.
void LibmFocalToWorld(const float* xy, int n, const float origin[2], float theta, double* out, const float* base) {
  const double c = std::cos(static_cast<double>(theta)), s = std::sin(static_cast<double>(theta));
  const double bx = base ? base[0] : 0.0, by = base ? base[1] : 0.0;
  for (int i = 0; i < n; ++i) {
    const double u = bx + xy[2 * i], v = by + xy[2 * i + 1];
    out[2 * i] = origin[0] + (c * u - s * v);
    out[2 * i + 1] = origin[1] + (s * u + c * v);
  }
}

TEST(HardeningWorldFrame, DeviationFromTheLibmConversionAndPinnedBits) {
  constexpr int kN = 64;
  float xy[kN][2];
  for (int i = 0; i < kN; ++i) {  // up to 300 m in every direction, odd float fractions
    xy[i][0] = -300.0f + 9.37f * static_cast<float>(i) + 0.013f * static_cast<float>(i * i);
    xy[i][1] = 250.0f - 7.91f * static_cast<float>(i);
  }
  const float origin[2] = {4821.37f, -1936.52f};
  const float base[2] = {-12.5f, 3.25f};
  double ours[kN][2], ref[kN][2];
  double worst = 0.0;
  uint64_t h = kFnvSeed;
  int thetas = 0;
  for (float theta = -124.9f; theta < 125.0f; theta += 0.0173f, ++thetas) {
    for (const float* b : {static_cast<const float*>(nullptr), base}) {
      sharp::engine::FocalToWorld(&xy[0][0], kN, origin, theta, &ours[0][0], b);
      LibmFocalToWorld(&xy[0][0], kN, origin, theta, &ref[0][0], b);
      for (int i = 0; i < kN; ++i) {
        worst = std::fmax(worst, std::fmax(std::fabs(ours[i][0] - ref[i][0]), std::fabs(ours[i][1] - ref[i][1])));
      }
      h = Fnv(h, ours, sizeof ours);
    }
  }
  std::printf("FocalToWorld (SinCosD) vs the libm conversion: %d thetas in (-125, 125) rad x %d points <= 300 m: "
              "max deviation %.3g m; bits hash %016llx\n",
              thetas, 2 * kN, worst, static_cast<unsigned long long>(h));
  EXPECT_LE(worst, 1e-12);  // one ulp of a ~5 km coordinate is 9.1e-13 m
  // The same on every platform: only IEEE-754 double operations (no libm,
  // -ffp-contract=off). A change here is a numeric change of the world frame.
  EXPECT_EQ(h, 0x3255ce5e267ec982ull) << "pinned world-frame bits";
}

}  // namespace
