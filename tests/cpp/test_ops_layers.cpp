// LayerNorm, activations, NeRF encoding and multi-head attention against
// straightforward double-precision loops (torch.nn semantics).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include "sharp/ops/activations.h"
#include "sharp/ops/attention.h"
#include "sharp/ops/float_math.h"
#include "sharp/ops/layer_norm.h"
#include "sharp/ops/gemm.h"
#include "sharp/ops/nerf.h"
#include "sharp/ops/reduce.h"
#include "vec_math_ref.h"

namespace sharp::ops {
namespace {

std::vector<float> Random(size_t n, uint32_t seed, float scale = 1.0f, float shift = 0.0f) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> d(shift, scale);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

TEST(OpsLayersTest, LayerNormMatchesDouble) {
  const int rows = 7, dim = 128, ld = 130;
  auto x = Random(rows * ld, 1, 3.0f, 5.0f);
  auto w = Random(dim, 2);
  auto b = Random(dim, 3);
  std::vector<float> y(rows * ld), y_plain(rows * ld), y_inplace = x;
  LayerNorm(x.data(), ld, rows, dim, w.data(), b.data(), y.data(), ld);
  LayerNorm(x.data(), ld, rows, dim, nullptr, nullptr, y_plain.data(), ld);
  LayerNorm(y_inplace.data(), ld, rows, dim, w.data(), b.data(), y_inplace.data(), ld);
  for (int r = 0; r < rows; ++r) {
    double mean = 0, var = 0;
    for (int i = 0; i < dim; ++i) mean += x[r * ld + i];
    mean /= dim;
    for (int i = 0; i < dim; ++i) var += (x[r * ld + i] - mean) * (x[r * ld + i] - mean);
    var /= dim;  // biased, as torch
    const double rstd = 1.0 / std::sqrt(var + 1e-5);
    for (int i = 0; i < dim; ++i) {
      const double n = (x[r * ld + i] - mean) * rstd;
      EXPECT_NEAR(y_plain[r * ld + i], n, 2e-6);
      EXPECT_NEAR(y[r * ld + i], n * w[i] + b[i], 2e-6 * (1 + std::fabs(w[i])));
      EXPECT_EQ(y_inplace[r * ld + i], y[r * ld + i]);
    }
  }
}

// Rows are normalised 8 and 4 at a time (interleaved sums); each row must
// still get exactly the bits of a one-row call.
TEST(OpsLayersTest, LayerNormRowGroupsEqualOneRowAtATime) {
  const int rows = 29, dim = 128, ld = 136;  // 3 groups of 8, one of 4, one single row
  auto x = Random(rows * ld, 4, 2.0f, -1.0f);
  auto w = Random(dim, 5);
  auto b = Random(dim, 6);
  for (bool affine : {true, false}) {
    std::vector<float> all(rows * ld, 0.0f), one(rows * ld, 0.0f);
    LayerNorm(x.data(), ld, rows, dim, affine ? w.data() : nullptr, affine ? b.data() : nullptr, all.data(), ld);
    for (int r = 0; r < rows; ++r) {
      LayerNorm(x.data() + r * ld, ld, 1, dim, affine ? w.data() : nullptr, affine ? b.data() : nullptr,
                one.data() + r * ld, ld);
    }
    EXPECT_EQ(std::memcmp(all.data(), one.data(), sizeof(float) * all.size()), 0) << "affine " << affine;
  }
}

TEST(OpsLayersTest, ReluAndGeluArrays) {
  std::vector<float> v = {-2.0f, -0.0f, 0.0f, 1.5f, -1e-30f, 3.0f};
  auto r = v;
  ReluInPlace(r.data(), static_cast<int>(r.size()));
  EXPECT_EQ(r, (std::vector<float>{0.0f, -0.0f, 0.0f, 1.5f, 0.0f, 3.0f}));
  auto g = v;
  GeluInPlace(g.data(), static_cast<int>(g.size()));
  for (size_t i = 0; i < v.size(); ++i) EXPECT_EQ(g[i], ActiveGeluRef(v[i]));
}

TEST(OpsLayersTest, NerfLayout) {
  const float p[4] = {0.3f, -1.25f, 7.0f, 0.0f};
  float out[NerfWidth(4)];
  NerfEncode(p, 4, out);
  for (int f = 0; f < kNerfFrequencies; ++f) {
    const double freq = std::ldexp(1.0, f);
    for (int i = 0; i < 4; ++i) {
      EXPECT_NEAR(out[8 * f + i], std::sin(p[i] * freq), 2e-7) << f << "," << i;
      EXPECT_NEAR(out[8 * f + 4 + i], std::cos(p[i] * freq), 2e-7) << f << "," << i;
    }
  }
  float zero[4] = {0, 0, 0, 0}, z[NerfWidth(4)];
  NerfEncode(zero, 4, z);
  EXPECT_EQ(z[4], 1.0f);  // nerf(0) is not zero
}

// Double-precision torch.nn.MultiheadAttention (eval) with key padding mask
// and a float attn_mask shared by all heads, one sequence.
void ReferenceMha(const MhaWeights& w, int d, int h, const float* q, int nq, const float* k, const float* v, int nk,
                  const uint8_t* pad, const float* bias, int ld_bias, std::vector<double>* out) {
  const int hd = d / h;
  auto proj = [&](const float* x, int n, int which, std::vector<double>* y) {
    y->assign(static_cast<size_t>(n) * d, 0.0);
    for (int r = 0; r < n; ++r) {
      for (int o = 0; o < d; ++o) {
        double s = w.in_proj_bias[which * d + o];
        for (int i = 0; i < d; ++i) s += double{x[r * d + i]} * w.in_proj_weight[(which * d + o) * d + i];
        (*y)[r * d + o] = s;
      }
    }
  };
  std::vector<double> Q, K, V;
  proj(q, nq, 0, &Q);
  proj(k, nk, 1, &K);
  proj(v, nk, 2, &V);
  std::vector<double> attn(static_cast<size_t>(nq) * d, 0.0);
  for (int hh = 0; hh < h; ++hh) {
    for (int i = 0; i < nq; ++i) {
      std::vector<double> l(nk);
      double m = -1e300;
      for (int j = 0; j < nk; ++j) {
        double s = 0;
        for (int c = 0; c < hd; ++c) s += Q[i * d + hh * hd + c] / std::sqrt(double(hd)) * K[j * d + hh * hd + c];
        if (bias) s += bias[i * ld_bias + j];
        l[j] = s;
        if (!(pad && pad[j])) m = std::max(m, s);
      }
      double sum = 0;
      for (int j = 0; j < nk; ++j) sum += (pad && pad[j]) ? 0.0 : std::exp(l[j] - m);
      for (int j = 0; j < nk; ++j) {
        const double p = (pad && pad[j]) ? 0.0 : std::exp(l[j] - m) / sum;
        for (int c = 0; c < hd; ++c) attn[i * d + hh * hd + c] += p * V[j * d + hh * hd + c];
      }
    }
  }
  out->assign(static_cast<size_t>(nq) * d, 0.0);
  for (int i = 0; i < nq; ++i) {
    for (int o = 0; o < d; ++o) {
      double s = w.out_proj_bias[o];
      for (int c = 0; c < d; ++c) s += attn[i * d + c] * w.out_proj_weight[o * d + c];
      (*out)[i * d + o] = s;
    }
  }
}

struct MhaFixture {
  static constexpr int kD = 128, kH = 8;
  std::vector<float> in_w = Random(3 * kD * kD, 11, 0.09f), in_b = Random(3 * kD, 12, 0.1f);
  std::vector<float> out_w = Random(kD * kD, 13, 0.09f), out_b = Random(kD, 14, 0.1f);
  MhaWeights w{in_w.data(), in_b.data(), out_w.data(), out_b.data()};
  std::unique_ptr<GemmScratch> gs = std::make_unique<GemmScratch>();
};

double MaxAbsDiff(const std::vector<float>& a, const std::vector<double>& b, size_t offset = 0) {
  double m = 0;
  for (size_t i = 0; i < b.size(); ++i) m = std::max(m, std::fabs(a[offset + i] - b[i]));
  return m;
}

TEST(OpsLayersTest, SelfAttentionWithPaddingMatchesTorchSemantics) {
  MhaFixture f;
  const int batch = 3, len = 10, n = batch * len, d = MhaFixture::kD;
  auto x = Random(n * d, 21);
  std::vector<uint8_t> pad(n, 0);
  for (int b = 0; b < batch; ++b) {
    for (int t = 0; t < b * 3; ++t) pad[b * len + t] = 1;  // sequence b: first 3b steps are padding
  }
  std::vector<float> scratch(MultiHeadAttentionScratchFloats(n, n, len, d));
  std::vector<float> out(n * d, 0.0f);
  MhaShape shape{d, MhaFixture::kH, batch, len, len};
  MultiHeadAttention(f.w, shape, x.data(), d, x.data(), d, x.data(), d, pad.data(), nullptr, 0, out.data(), d, false,
                     scratch.data(), f.gs.get());
  for (int b = 0; b < batch; ++b) {
    std::vector<double> ref;
    const float* xb = x.data() + b * len * d;
    ReferenceMha(f.w, d, MhaFixture::kH, xb, len, xb, xb, len, pad.data() + b * len, nullptr, 0, &ref);
    EXPECT_LE(MaxAbsDiff(out, ref, static_cast<size_t>(b) * len * d), 2e-5) << "sequence " << b;
  }
}

TEST(OpsLayersTest, CrossAttentionWithBiasAndSeparateKeyValue) {
  MhaFixture f;
  const int nq = 37, nk = 45, d = MhaFixture::kD;
  auto q = Random(nq * d, 31), k = Random(nk * d, 32), v = Random(nk * d, 33);
  auto bias = Random(nq * (nk + 3), 34, 2.0f);
  std::vector<uint8_t> pad(nk, 0);
  pad[3] = pad[44] = pad[20] = 1;
  std::vector<float> scratch(MultiHeadAttentionScratchFloats(nq, nk, nk, d));
  std::vector<float> out(nq * d, 0.5f);
  const std::vector<float> before = out;
  MhaShape shape{d, MhaFixture::kH, 1, nq, nk};
  MultiHeadAttention(f.w, shape, q.data(), d, k.data(), d, v.data(), d, pad.data(), bias.data(), nk + 3, out.data(),
                     d, /*accumulate=*/true, scratch.data(), f.gs.get());
  std::vector<double> ref;
  ReferenceMha(f.w, d, MhaFixture::kH, q.data(), nq, k.data(), v.data(), nk, pad.data(), bias.data(), nk + 3, &ref);
  for (size_t i = 0; i < ref.size(); ++i) ref[i] += before[i];
  EXPECT_LE(MaxAbsDiff(out, ref), 2e-5);

  // key == value takes the fused K|V projection: same result to rounding.
  std::vector<float> out_kv(nq * d, 0.0f);
  MultiHeadAttention(f.w, shape, q.data(), d, k.data(), d, k.data(), d, nullptr, nullptr, 0, out_kv.data(), d, false,
                     scratch.data(), f.gs.get());
  ReferenceMha(f.w, d, MhaFixture::kH, q.data(), nq, k.data(), k.data(), nk, nullptr, nullptr, 0, &ref);
  EXPECT_LE(MaxAbsDiff(out_kv, ref), 2e-5);
}

// Attend's contract, element by element: the products are ascending chains
// from +0 (fused multiply-add in FMA builds, multiply then add otherwise), then
// + bias, + padding (0 or -inf), MaxFixed, exp(x - max) (ActiveExpRef), SumFixed, * (1 / sum)
// (all weights 0 when every key is padding).
// Written out in scalar code, it must give Attend's bits exactly, for the
// short-sequence register kernel (<= 16 keys with bias on AVX-512 builds),
// the key-major one (any number of keys without bias, AVX-512) and the
// general path with its fused softmax passes (row tails included).
float MulAddStep(float a, float b, float acc) { return GemmFusedMultiplyAdd() ? std::fma(a, b, acc) : acc + a * b; }

TEST(OpsLayersTest, AttendEqualsItsOperationSequenceBitForBit) {
  const int heads = 8, hd = 16, d = heads * hd, batch = 2;
  for (const bool with_bias : {true, false})
  for (int nk : {1, 7, 10, 16, 17, 40, 333}) {
    const int nq = nk == 333 ? 37 : nk;  // self-attention-like, and one long cross case
    const int ld_bias = nk + 5;
    auto q = Random(static_cast<size_t>(batch) * nq * d, 61, 0.5f);
    auto k = Random(static_cast<size_t>(batch) * nk * d, 62, 0.5f);
    auto v = Random(static_cast<size_t>(batch) * nk * d, 63);
    auto bias = Random(static_cast<size_t>(batch) * nq * ld_bias, 64, 2.0f);
    std::vector<uint8_t> pad(static_cast<size_t>(batch) * nk, 0);
    for (int j = 0; j < nk; j += 3) pad[j] = 1;                 // sequence 0: every third key
    for (int j = 0; j < nk; ++j) pad[nk + j] = j + 1 < nk ? 1 : 0;  // sequence 1: all but the last
    std::vector<float> out(static_cast<size_t>(batch) * nq * d, -7.0f);
    std::vector<float> soft(AttendScratchFloats(nk));
    auto gs = std::make_unique<GemmScratch>();
    AttendArgs a;
    a.batch = batch;
    a.queries_per_seq = nq;
    a.keys_per_seq = nk;
    a.heads = heads;
    a.head_dim = hd;
    a.q = q.data();
    a.ldq = d;
    a.k = k.data();
    a.ldk = d;
    a.v = v.data();
    a.ldv = d;
    a.key_padding_mask = pad.data();
    a.bias = with_bias ? bias.data() : nullptr;
    a.ld_bias = ld_bias;
    a.out = out.data();
    a.ldo = d;
    Attend(a, soft.data(), gs.get());
    std::vector<float> x(nk), e(nk);
    long mismatches = 0;
    for (int b = 0; b < batch; ++b) {
      for (int h = 0; h < heads; ++h) {
        for (int i = 0; i < nq; ++i) {
          const float* qi = q.data() + (static_cast<size_t>(b) * nq + i) * d + h * hd;
          for (int j = 0; j < nk; ++j) {
            const float* kj = k.data() + (static_cast<size_t>(b) * nk + j) * d + h * hd;
            float acc = 0.0f;
            for (int p = 0; p < hd; ++p) acc = MulAddStep(qi[p], kj[p], acc);
            if (with_bias) acc = acc + bias[(static_cast<size_t>(b) * nq + i) * ld_bias + j];
            acc = acc + (pad[static_cast<size_t>(b) * nk + j] ? -std::numeric_limits<float>::infinity() : 0.0f);
            x[j] = acc;
          }
          const float m = MaxFixed(x.data(), nk);
          const bool no_keys = m == -std::numeric_limits<float>::infinity();  // weights 0, not NaN
          for (int j = 0; j < nk; ++j) e[j] = no_keys ? 0.0f : ActiveExpRef(x[j] - m);
          const float inv = no_keys ? 0.0f : 1.0f / SumFixed(e.data(), nk);
          for (int c = 0; c < hd; ++c) {
            float acc = 0.0f;
            for (int j = 0; j < nk; ++j) {
              acc = MulAddStep(e[j] * inv, v[(static_cast<size_t>(b) * nk + j) * d + h * hd + c], acc);
            }
            const float got = out[(static_cast<size_t>(b) * nq + i) * d + h * hd + c];
            if (std::memcmp(&got, &acc, sizeof acc) != 0) ++mismatches;
          }
        }
      }
    }
    EXPECT_EQ(mismatches, 0) << "keys per sequence " << nk << (with_bias ? ", bias" : ", no bias") << " ("
                             << GemmIsaName() << ")";
  }
}

TEST(OpsLayersTest, AllKeysPaddedGivesZerosNotNaN) {
  MhaFixture f;
  const int n = 4, d = MhaFixture::kD;
  auto x = Random(n * d, 41);
  std::vector<uint8_t> pad(n, 1);
  std::vector<float> scratch(MultiHeadAttentionScratchFloats(n, n, n, d)), out(n * d);
  MultiHeadAttention(f.w, MhaShape{d, MhaFixture::kH, 1, n, n}, x.data(), d, x.data(), d, x.data(), d, pad.data(),
                     nullptr, 0, out.data(), d, false, scratch.data(), f.gs.get());
  for (int i = 0; i < n * d; ++i) EXPECT_EQ(out[i], f.out_b[i % d]);  // attention 0, then out_proj bias
}

TEST(OpsLayersTest, AttentionIsDeterministic) {
  MhaFixture f;
  const int n = 70, d = MhaFixture::kD;
  auto x = Random(n * d, 51);
  std::vector<float> scratch(MultiHeadAttentionScratchFloats(n, n, n, d)), a(n * d), b(n * d);
  const MhaShape shape{d, MhaFixture::kH, 1, n, n};
  MultiHeadAttention(f.w, shape, x.data(), d, x.data(), d, x.data(), d, nullptr, nullptr, 0, a.data(), d, false,
                     scratch.data(), f.gs.get());
  std::fill(scratch.begin(), scratch.end(), 123.0f);  // stale scratch must not matter
  MultiHeadAttention(f.w, shape, x.data(), d, x.data(), d, x.data(), d, nullptr, nullptr, 0, b.data(), d, false,
                     scratch.data(), f.gs.get());
  EXPECT_EQ(a, b);
}

}  // namespace
}  // namespace sharp::ops
