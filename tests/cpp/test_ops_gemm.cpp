// GEMM kernels (sharp/ops/gemm.h): bit-identical to the naive ascending-k
// float loop (the determinism contract), and close to double precision.
#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "sharp/ops/float_math.h"
#include "sharp/ops/gemm.h"
#include "sharp/ops/linear.h"
#include "vec_math_ref.h"

namespace sharp::ops {
namespace {

std::vector<float> Random(size_t n, uint32_t seed, float scale = 1.0f) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> d(0.0f, scale);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

// One term of the chain: fma in FMA builds, multiply then add otherwise.
float Step(float a, float b, float acc) { return GemmFusedMultiplyAdd() ? std::fma(a, b, acc) : acc + a * b; }

// The contract: acc = 0; acc = step(a, b, acc) in ascending k; + bias; C_old + t; act.
float NaiveElement(int k, const float* a, int a_step, const float* b, int b_step, const float* bias, int j,
                   bool accumulate, float c_old, Activation act) {
  float acc = 0.0f;
  for (int p = 0; p < k; ++p) acc = Step(a[p * a_step], b[p * b_step], acc);
  float t = acc;
  if (bias != nullptr) t = t + bias[j];
  if (accumulate) t = c_old + t;
  if (act == Activation::kRelu) t = t < 0.0f ? 0.0f : t;
  if (act == Activation::kGelu) t = ActiveGeluRef(t);
  return t;
}

struct Case {
  int m, n, k;
};

class GemmNtTest : public ::testing::TestWithParam<Case> {};
class GemmNnTest : public ::testing::TestWithParam<Case> {};

std::string CaseName(const ::testing::TestParamInfo<Case>& i) {
  return "m" + std::to_string(i.param.m) + "_n" + std::to_string(i.param.n) + "_k" + std::to_string(i.param.k);
}

TEST_P(GemmNtTest, EqualsNaiveLoopBitForBit) {
  const Case c = GetParam();
  const int lda = c.k + 3, ldw = c.k + 5, ldc = c.n + 7;
  auto a = Random(static_cast<size_t>(c.m) * lda, 1);
  auto w = Random(static_cast<size_t>(c.n) * ldw, 2);
  auto bias = Random(c.n, 3);
  // Variant 4: rows shared by 3 consecutive rows of C added in the epilogue
  // (Epilogue::row_add), as accumulate would add them from C.
  const int ld_add = c.n + 4, every = 3;
  auto row_add = Random(static_cast<size_t>((c.m + every - 1) / every) * ld_add, 8);
  auto gs = std::make_unique<GemmScratch>();
  for (int variant = 0; variant < 5; ++variant) {
    Epilogue ep;
    ep.bias = variant & 1 || variant == 4 ? bias.data() : nullptr;
    ep.accumulate = variant & 2;
    ep.act = variant == 3 ? Activation::kGelu : variant == 1 || variant == 4 ? Activation::kRelu : Activation::kNone;
    if (variant == 4) {
      ep.row_add = row_add.data();
      ep.row_add_ld = ld_add;
      ep.row_add_every = every;
    }
    auto cbuf = Random(static_cast<size_t>(c.m) * ldc, 4);
    const auto old = cbuf;
    GemmNT(c.m, c.n, c.k, a.data(), lda, w.data(), ldw, cbuf.data(), ldc, ep, gs.get());
    double worst_vs_double = 0.0;
    for (int i = 0; i < c.m; ++i) {
      for (int j = 0; j < c.n; ++j) {
        const bool adds = ep.accumulate || ep.row_add != nullptr;
        const float added = ep.row_add != nullptr ? row_add[(i / every) * ld_add + j] : old[i * ldc + j];
        const float want = NaiveElement(c.k, &a[i * lda], 1, &w[j * ldw], 1, ep.bias, j, adds, added, ep.act);
        ASSERT_EQ(cbuf[i * ldc + j], want) << "variant " << variant << " at " << i << "," << j;
        if (ep.act == Activation::kNone && !adds) {
          double ref = 0.0, mag = 0.0;
          for (int p = 0; p < c.k; ++p) {
            ref += double{a[i * lda + p]} * w[j * ldw + p];
            mag += std::fabs(double{a[i * lda + p]} * w[j * ldw + p]);
          }
          if (ep.bias) ref += bias[j];
          worst_vs_double = std::max(worst_vs_double, std::fabs(cbuf[i * ldc + j] - ref) / (mag + 1e-30));
        }
      }
      // Padding columns of C are untouched.
      for (int j = c.n; j < ldc; ++j) ASSERT_EQ(cbuf[i * ldc + j], old[i * ldc + j]);
    }
    // Float accumulation over k terms: relative to the sum of magnitudes, <= k * 2^-24.
    EXPECT_LE(worst_vs_double, c.k * 6e-8 + 1e-7);
  }
}

TEST_P(GemmNnTest, EqualsNaiveLoopBitForBit) {
  const Case c = GetParam();
  const int lda = c.k + 1, ldb = c.n + 16, ldc = c.n + 2;
  auto a = Random(static_cast<size_t>(c.m) * lda, 5);
  auto b = Random(static_cast<size_t>(c.k) * ldb, 6);
  auto cbuf = Random(static_cast<size_t>(c.m) * ldc, 7);
  auto gs = std::make_unique<GemmScratch>();
  GemmNN(c.m, c.n, c.k, a.data(), lda, b.data(), ldb, cbuf.data(), ldc, Epilogue{}, gs.get());
  for (int i = 0; i < c.m; ++i) {
    for (int j = 0; j < c.n; ++j) {
      ASSERT_EQ(cbuf[i * ldc + j], NaiveElement(c.k, &a[i * lda], 1, &b[j], ldb, nullptr, j, false, 0.0f,
                                                Activation::kNone))
          << i << "," << j;
    }
  }
}

// NT packs W panels: k <= kGemmMaxK (every Linear of the model has k <= 512).
INSTANTIATE_TEST_SUITE_P(Shapes, GemmNtTest,
                         ::testing::Values(Case{1, 1, 1}, Case{1, 200, 128}, Case{3, 5, 7}, Case{6, 16, 16},
                                           Case{13, 33, 65}, Case{64, 384, 128}, Case{37, 128, 512},
                                           Case{320, 16, 320}),
                         CaseName);
// NN reads B in place for full 16-column panels (any k: attention over many keys).
INSTANTIATE_TEST_SUITE_P(Shapes, GemmNnTest,
                         ::testing::Values(Case{1, 1, 1}, Case{1, 200, 128}, Case{3, 5, 7}, Case{6, 16, 16},
                                           Case{13, 33, 65}, Case{64, 384, 128}, Case{37, 128, 512},
                                           Case{320, 16, 320}, Case{9, 16, 600}, Case{5, 48, 1000}),
                         CaseName);

TEST(GemmTest, LinearUsesTorchLayout) {
  // y = x W^T + b with W [out x in].
  const float w[2 * 3] = {1, 2, 3, -1, 0.5f, 4};
  const float b[2] = {0.25f, -1};
  const float x[2 * 3] = {1, 0, -1, 2, 2, 2};
  float y[2 * 2];
  LinearWeights l{w, b, 2, 3};
  GemmScratch gs;
  Linear(l, x, 3, 2, y, 2, &gs);
  EXPECT_EQ(y[0], (1 * 1 + 0 * 2 + -1 * 3) + 0.25f);
  EXPECT_EQ(y[1], (1 * -1 + 0 * 0.5f + -1 * 4) - 1);
  EXPECT_EQ(y[2], (2 * 1 + 2 * 2 + 2 * 3) + 0.25f);
  EXPECT_EQ(y[3], (2 * -1 + 2 * 0.5f + 2 * 4) - 1);
}

}  // namespace
}  // namespace sharp::ops
