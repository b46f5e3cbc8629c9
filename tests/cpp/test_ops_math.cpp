// Float32 elementary functions (sharp/ops/float_math.h) against double
// precision references. Tolerances are stated per function, in units in the
// last place of the float result (ulp) or absolute where the result is near 0.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <initializer_list>
#include <limits>
#include <random>
#include <vector>

#include "sharp/ops/activations.h"
#include "sharp/ops/float_math.h"
#include "sharp/ops/gemm.h"
#include "sharp/ops/kernel_set.h"
#include "vec_math_ref.h"


namespace sharp::ops {
namespace {

uint32_t FloatBits(float f) { return detail::FloatToBits(f); }

// Distance in ulps of float `got` from the exact value `ref`.
double UlpError(float got, double ref) {
  const float r = static_cast<float>(ref);
  double ulp = std::nextafter(std::fabs(r), std::numeric_limits<float>::infinity()) - std::fabs(r);
  if (ulp == 0.0 || !std::isfinite(ulp)) ulp = std::numeric_limits<float>::denorm_min();
  return std::fabs(static_cast<double>(got) - ref) / ulp;
}

std::vector<float> Samples(float lo, float hi, int n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(lo, hi);
  std::vector<float> v(n);
  for (int i = 0; i < n; ++i) v[i] = u(rng);
  // plus an even grid, and the ends
  for (int i = 0; i <= 1000; ++i) v.push_back(lo + (hi - lo) * static_cast<float>(i) / 1000.0f);
  return v;
}

TEST(OpsMathTest, ExpWithinTwoUlp) {
  double worst = 0.0;
  for (float x : Samples(-87.3f, 88.7f, 200000, 1)) worst = std::max(worst, UlpError(ExpF(x), std::exp(double{x})));
  EXPECT_LE(worst, 2.0);
}

TEST(OpsMathTest, ExpSpecialValues) {
  EXPECT_EQ(ExpF(0.0f), 1.0f);
  EXPECT_EQ(ExpF(-std::numeric_limits<float>::infinity()), 0.0f);
  EXPECT_EQ(ExpF(-200.0f), 0.0f);
  EXPECT_EQ(ExpF(89.0f), std::numeric_limits<float>::infinity());
  EXPECT_TRUE(std::isnan(ExpF(std::numeric_limits<float>::quiet_NaN())));
  // Subnormal results: absolute error within one subnormal step.
  for (float x = -103.9f; x < -87.4f; x += 0.37f) {
    EXPECT_LE(std::fabs(double{ExpF(x)} - std::exp(double{x})), 2.0 * std::numeric_limits<float>::denorm_min()) << x;
  }
}

TEST(OpsMathTest, ErfWithinTwoUlp) {
  double worst = 0.0, worst_abs = 0.0;
  for (float x : Samples(-5.0f, 5.0f, 400000, 2)) {
    const double ref = std::erf(double{x});
    const float got = ErfF(x);
    worst_abs = std::max(worst_abs, std::fabs(double{got} - ref));
    if (std::fabs(x) > 1e-30f) worst = std::max(worst, UlpError(got, ref));
  }
  EXPECT_LE(worst, 2.0);
  EXPECT_LE(worst_abs, 1.2e-7);
  EXPECT_EQ(ErfF(0.0f), 0.0f);
  EXPECT_EQ(ErfF(10.0f), 1.0f);
  EXPECT_EQ(ErfF(-10.0f), -1.0f);
  EXPECT_LE(UlpError(ErfF(1e-20f), std::erf(1e-20)), 1.0);
}

TEST(OpsMathTest, GeluMatchesExactErfForm) {
  double worst = 0.0;
  for (float x : Samples(-12.0f, 12.0f, 400000, 3)) {
    const double xd = x;
    const double ref = 0.5 * xd * (1.0 + std::erf(xd / std::sqrt(2.0)));
    worst = std::max(worst, std::fabs(double{GeluF(x)} - ref) / std::max(1.0, std::fabs(xd)));
  }
  EXPECT_LE(worst, 2e-7);
  EXPECT_EQ(GeluF(0.0f), 0.0f);
  EXPECT_EQ(GeluF(20.0f), 20.0f);
  EXPECT_EQ(GeluF(-20.0f), -0.0f);
}

TEST(OpsMathTest, SinCosWithinOneUlp) {
  double worst = 0.0;
  for (float x : Samples(-2000.0f, 2000.0f, 200000, 4)) {
    float s, c;
    SinCosF(x, &s, &c);
    worst = std::max(worst, UlpError(s, std::sin(double{x})));
    worst = std::max(worst, UlpError(c, std::cos(double{x})));
    EXPECT_EQ(s, SinF(x));
    EXPECT_EQ(c, CosF(x));
  }
  EXPECT_LE(worst, 1.0);
  // Large arguments still reduce accurately.
  for (float x : {1e5f, -3.3e5f, 1e6f}) {
    EXPECT_LE(UlpError(SinF(x), std::sin(double{x})), 1.0) << x;
    EXPECT_LE(UlpError(CosF(x), std::cos(double{x})), 1.0) << x;
  }
  EXPECT_EQ(SinF(0.0f), 0.0f);
  EXPECT_EQ(CosF(0.0f), 1.0f);
}

// SinCosF is defined for every float: |x| beyond the two-part reduction
// (1.6e6) is reduced exactly in integer arithmetic, so no value overflows a
// conversion (clang's UBSan float-cast-overflow checks that in .ci/sanitize.sh)
// and sin, cos stay in [-1, 1] and within 1 ulp of libm's double sin/cos
// (glibc reduces every double exactly).
TEST(OpsMathTest, SinCosDefinedForEveryFloat) {
  std::mt19937 rng(14);
  std::vector<float> xs;
  for (uint32_t biased = 0; biased < 255; ++biased) {  // every exponent, subnormals included
    for (int i = 0; i < 2000; ++i) {
      const uint32_t u = (biased << 23) | (rng() & 0x007fffffu) | ((rng() & 1u) << 31);
      float x;
      std::memcpy(&x, &u, sizeof x);
      xs.push_back(x);
    }
  }
  const float fmax = std::numeric_limits<float>::max();
  for (float x : {fmax, -fmax, 1e17f, -1e17f, 1.45e19f, 9.2233715e18f, 9.223373e18f, -9.223373e18f, 1e30f,
                  1e38f, 1.6e6f, std::nextafter(1.6e6f, 0.0f), -1.6e6f, std::nextafter(-1.6e6f, 0.0f),
                  16777216.0f, 8388608.5f, std::numeric_limits<float>::denorm_min()}) {
    xs.push_back(x);
  }
  double worst_ulp = 0.0, worst_norm = 0.0;
  for (float x : xs) {
    float s, c;
    SinCosF(x, &s, &c);
    ASSERT_TRUE(std::fabs(s) <= 1.0f && std::fabs(c) <= 1.0f) << x << " " << s << " " << c;
    worst_norm = std::max(worst_norm, std::fabs(double{s} * s + double{c} * c - 1.0));
    worst_ulp = std::max(worst_ulp, UlpError(s, std::sin(double{x})));
    worst_ulp = std::max(worst_ulp, UlpError(c, std::cos(double{x})));
    ASSERT_EQ(FloatBits(s), FloatBits(SinF(x))) << x;
    ASSERT_EQ(FloatBits(c), FloatBits(CosF(x))) << x;
  }
  EXPECT_LE(worst_ulp, 1.0);
  EXPECT_LE(worst_norm, 2.5e-7);
  // Exact multiples of pi/2 do not exist in float; the reduction sees the sign.
  float s1, c1, s2, c2;
  SinCosF(3.0e30f, &s1, &c1);
  SinCosF(-3.0e30f, &s2, &c2);
  EXPECT_EQ(s1, -s2);
  EXPECT_EQ(c1, c2);
}

TEST(OpsMathTest, SinCosOfNonFiniteIsNaN) {
  const float inf = std::numeric_limits<float>::infinity();
  for (float x : {inf, -inf, std::numeric_limits<float>::quiet_NaN(), -std::numeric_limits<float>::quiet_NaN()}) {
    float s = 0.0f, c = 0.0f;
    SinCosF(x, &s, &c);
    EXPECT_TRUE(std::isnan(s)) << x;
    EXPECT_TRUE(std::isnan(c)) << x;
    EXPECT_TRUE(std::isnan(SinF(x)));
    EXPECT_TRUE(std::isnan(CosF(x)));
  }
}

// The model's golden bits depend on SinCosF for |x| < 1.6e6: a hash of its
// bits over every 997th float of that range, both signs (2,482,522 inputs),
// as the implementation before the large-argument reduction computed them.
TEST(OpsMathTest, SinCosBitsPinnedBelowTheLargeReduction) {
  uint64_t h = 1469598103934665603ull;  // FNV-1a over the bytes of s, c
  auto mix = [&h](float f) {
    const uint32_t u = FloatBits(f);
    for (int i = 0; i < 4; ++i) {
      h ^= (u >> (8 * i)) & 0xffu;
      h *= 1099511628211ull;
    }
  };
  const uint32_t limit = FloatBits(1.6e6f);
  int64_t n = 0;
  for (uint32_t u = 0; u < limit; u += 997) {
    for (uint32_t sign : {0u, 0x80000000u}) {
      const uint32_t v = u | sign;
      float x, s, c;
      std::memcpy(&x, &v, sizeof x);
      SinCosF(x, &s, &c);
      mix(s);
      mix(c);
      ++n;
    }
  }
  EXPECT_EQ(n, 2482522);
  EXPECT_EQ(h, 0xd8771e4727b6ade3ull);
}

TEST(OpsMathTest, Atan2WithinOneUlp) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-100.0f, 100.0f);
  double worst = 0.0;
  for (int i = 0; i < 200000; ++i) {
    const float y = u(rng), x = u(rng);
    worst = std::max(worst, UlpError(Atan2F(y, x), std::atan2(double{y}, double{x})));
  }
  EXPECT_LE(worst, 1.0);
  EXPECT_EQ(Atan2F(0.0f, 0.0f), 0.0f);
  EXPECT_EQ(Atan2F(0.0f, -1.0f), static_cast<float>(M_PI));
  EXPECT_EQ(Atan2F(-0.0f, -1.0f), -static_cast<float>(M_PI));
  EXPECT_EQ(Atan2F(1.0f, 0.0f), static_cast<float>(M_PI / 2));
  EXPECT_EQ(Atan2F(-1.0f, 0.0f), -static_cast<float>(M_PI / 2));
  EXPECT_EQ(Atan2F(1.0f, 1.0f), static_cast<float>(M_PI / 4));
}

TEST(OpsMathTest, Sigmoid) {
  for (float x : Samples(-30.0f, 30.0f, 10000, 6)) {
    const double ref = 1.0 / (1.0 + std::exp(-double{x}));
    EXPECT_LE(std::fabs(double{SigmoidF(x)} - ref), 3e-7 * ref + 1e-30) << x;
  }
}

}  // namespace
}  // namespace sharp::ops

namespace sharp::ops {
namespace {

// The 16-lane forms (ExpInPlace, GeluInPlace) run the same operations as the
// scalar functions (SSE2 set) or as their fused twins (FMA sets), so they must
// agree bit for bit, special values and a tail after the 16-lane blocks
// included, in every kernel set this CPU runs; the fused forms keep the
// scalar functions' error bounds (float_math.h) against double precision.
TEST(OpsMathTest, VectorFormsEqualScalarBitForBit) {
  std::vector<float> x;
  const float specials[] = {0.0f, -0.0f, 1.0f, -1.0f, 4.0f, -4.0f, 88.7228394f, 88.75f, 89.0f, -104.0f, -105.0f,
                            -87.3f, 1e-40f, -1e-40f, std::numeric_limits<float>::infinity(),
                            -std::numeric_limits<float>::infinity(), std::numeric_limits<float>::quiet_NaN(),
                            1.41421356f, -1.41421356f, 5.65685425f, -5.65685425f};
  for (float s : specials) x.push_back(s);
  for (int i = 0; i < 200000; ++i) x.push_back(-110.0f + 220.0f * static_cast<float>(i) / 200000.0f);
  for (int i = 0; i < 20000; ++i) x.push_back(-8.0f + 16.0f * static_cast<float>(i) / 20000.0f);
  x.push_back(0.5f);  // a scalar tail after the 16-lane blocks
  auto bits = [](float f) {
    uint32_t u;
    std::memcpy(&u, &f, 4);
    return u;
  };
  const KernelSet before = ActiveKernelSet();
  int sets = 0;
  for (int s = 0; s < kKernelSetCount; ++s) {
    if (!UseKernelSet(static_cast<KernelSet>(s))) continue;
    ++sets;
    SCOPED_TRACE(GemmIsaName());
    const bool fused = GemmFusedMultiplyAdd();
    std::vector<float> e = x;
    ExpInPlace(e.data(), static_cast<int>(e.size()));
    for (size_t i = 0; i < x.size(); ++i) {
      ASSERT_EQ(bits(e[i]), bits(fused ? ExpFusedRef(x[i]) : ExpF(x[i]))) << "exp(" << x[i] << ")";
    }
    std::vector<float> g = x;
    GeluInPlace(g.data(), static_cast<int>(g.size()));
    for (size_t i = 0; i < x.size(); ++i) {
      ASSERT_EQ(bits(g[i]), bits(fused ? GeluFusedRef(x[i]) : GeluF(x[i]))) << "gelu(" << x[i] << ")";
    }
    if (!fused) continue;
    double worst_exp_ulp = 0.0, worst_gelu = 0.0;
    for (size_t i = 0; i < x.size(); ++i) {
      const double xi = x[i];
      if (!std::isfinite(xi)) continue;
      if (xi >= -87.3 && xi <= 88.7) {
        const double ref = std::exp(xi);
        const double ulp = std::ldexp(1.0, std::ilogb(static_cast<float>(ref)) - 23);
        worst_exp_ulp = std::max(worst_exp_ulp, std::fabs(e[i] - ref) / ulp);
      }
      const double gref = 0.5 * xi * std::erfc(-xi / std::sqrt(2.0));
      worst_gelu = std::max(worst_gelu, std::fabs(g[i] - gref) / std::max(1.0, std::fabs(xi)));
    }
    std::printf("  %s fused: exp worst %.2f ulp, gelu worst %.2e * max(1, |x|)\n", GemmIsaName(), worst_exp_ulp,
                worst_gelu);
    EXPECT_LE(worst_exp_ulp, 2.0);
    EXPECT_LE(worst_gelu, 2e-7);
  }
  ASSERT_TRUE(UseKernelSet(before));
  EXPECT_GE(sets, 1);
}

}  // namespace
}  // namespace sharp::ops
