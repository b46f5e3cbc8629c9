// Kernel-set dispatch (sharp/ops/kernel_set.h): the library picks the widest
// set the CPU offers, can be forced to any supported set, and every set keeps
// the GEMM contract (the naive ascending-k loop with its own step) bit for bit.
//
// SHARP_KERNELS=sse2|avx2|avx512|neon in the environment forces that set for the
// whole test binary (so the full suite can run per set); the run fails when
// the CPU does not offer it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "sharp/ops/activations.h"
#include "sharp/ops/attention.h"
#include "sharp/ops/float_math.h"
#include "sharp/ops/gemm.h"
#include "sharp/ops/kernel_set.h"
#include "vec_math_ref.h"

namespace sharp::ops {
namespace {

// Layouts are the same for every set and every compiler flag: nothing public
// is sized by the instruction set.
static_assert(kGemmPanel == 64, "packed panel width is a layout constant");
static_assert(sizeof(GemmScratch) == sizeof(float) * kGemmMaxK * 64, "GemmScratch size independent of the ISA");
static_assert(PackedWeightFloats(65, 3) == 128 * 3, "packed size independent of the ISA");

bool ParseSet(const char* name, KernelSet* set) {
  const std::string s = name;
  if (s == "sse2" || s == "generic") *set = KernelSet::kPortable;
  else if (s == "avx2" || s == "avx2-fma") *set = KernelSet::kAvx2Fma;
  else if (s == "avx512" || s == "avx512-fma") *set = KernelSet::kAvx512Fma;
  else if (s == "neon" || s == "neon-fma") *set = KernelSet::kNeonFma;
  else return false;
  return true;
}

// What the library chose by itself (before any test switched sets), or the
// forced set; taken before main.
struct StartupChoice {
  bool forced = false;
  KernelSet first = KernelSet::kPortable;
  StartupChoice() {
    const char* env = std::getenv("SHARP_KERNELS");
    if (env != nullptr && *env != '\0' && std::string(env) != "auto") {
      KernelSet s;
      if (!ParseSet(env, &s) || !UseKernelSet(s)) {
        std::fprintf(stderr, "SHARP_KERNELS=%s: not a kernel set this build and CPU run\n", env);
        std::abort();
      }
      forced = true;
    }
    first = ActiveKernelSet();
  }
};
const StartupChoice g_startup;

bool CpuOffers(KernelSet set) {
#if defined(__x86_64__)
  __builtin_cpu_init();
  switch (set) {
    case KernelSet::kPortable: return true;
    case KernelSet::kAvx2Fma: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case KernelSet::kAvx512Fma:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
             __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
             __builtin_cpu_supports("fma");
    case KernelSet::kNeonFma: return false;
  }
  return false;
#elif defined(__aarch64__)
  return set == KernelSet::kPortable || set == KernelSet::kNeonFma;  // both in the base architecture
#else
  return set == KernelSet::kPortable;
#endif
}

// Restores the active set when a test ends.
struct KeepActive {
  KernelSet set = ActiveKernelSet();
  ~KeepActive() { UseKernelSet(set); }
};

TEST(KernelDispatchTest, PicksWhatTheCpuOffers) {
  KernelSet widest = KernelSet::kPortable;
  bool any = false;
  for (int i = 0; i < kKernelSetCount; ++i) {
    const auto s = static_cast<KernelSet>(i);
    EXPECT_EQ(KernelSetSupported(s), KernelSetCompiled(s) && CpuOffers(s)) << KernelSetName(s);
    if (KernelSetSupported(s)) {
      widest = s;  // sets are numbered narrowest first
      any = true;
    }
    std::printf("  %-11s compiled %d, cpu %d\n", KernelSetName(s), KernelSetCompiled(s), CpuOffers(s));
  }
  ASSERT_TRUE(any);
  EXPECT_EQ(BestKernelSet(), widest);
  if (!g_startup.forced) EXPECT_EQ(g_startup.first, widest) << "the library's own choice";
  std::printf("  active %s (%s)\n", KernelSetName(ActiveKernelSet()), g_startup.forced ? "forced" : "auto");
#if defined(__x86_64__)
  // The default build of the library has all three sets.
  if (KernelSetCompiled(KernelSet::kPortable) && KernelSetCompiled(KernelSet::kAvx2Fma)) {
    EXPECT_TRUE(KernelSetCompiled(KernelSet::kAvx512Fma));
  }
#elif defined(__aarch64__)
  // The default AArch64 build has the portable set and NEON+FMA; no x86 set anywhere.
  if (KernelSetCompiled(KernelSet::kPortable)) EXPECT_TRUE(KernelSetCompiled(KernelSet::kNeonFma));
  EXPECT_FALSE(KernelSetCompiled(KernelSet::kAvx2Fma));
  EXPECT_FALSE(KernelSetCompiled(KernelSet::kAvx512Fma));
#else
  // 32-bit ARM and other targets: the portable set only (docs/cross_builds.md).
  EXPECT_FALSE(KernelSetCompiled(KernelSet::kNeonFma));
#endif
}

// A value outside the enumeration has a name; with every set hidden the
// pick falls back to a compiled set (which then does not run: the models
// refuse at Init, EngineInitTest.RefusesACpuWithoutTheKernelSet).
TEST(KernelDispatchTest, OutOfRangeNameAndEverySetHidden) {
  EXPECT_STREQ(KernelSetName(static_cast<KernelSet>(kKernelSetCount)), "unknown");
  HideKernelSetsForTesting(~0u);
  const KernelSet fallback = BestKernelSet();
  const bool runnable = KernelSetRunnable();
  HideKernelSetsForTesting(0);
  EXPECT_TRUE(KernelSetCompiled(fallback)) << KernelSetName(fallback);
  EXPECT_FALSE(runnable);
  EXPECT_TRUE(KernelSetRunnable());
}

TEST(KernelDispatchTest, UseKernelSetSwitchesOrRefuses) {
  KeepActive keep;
  for (int i = 0; i < kKernelSetCount; ++i) {
    const auto s = static_cast<KernelSet>(i);
    const KernelSet before = ActiveKernelSet();
    const bool ok = UseKernelSet(s);
    EXPECT_EQ(ok, KernelSetSupported(s));
    EXPECT_EQ(ActiveKernelSet(), ok ? s : before);
    if (ok) {
      EXPECT_STREQ(GemmIsaName(), KernelSetName(s));
      EXPECT_EQ(GemmFusedMultiplyAdd(), KernelSetFusesMultiplyAdd(s));
    }
  }
}

std::vector<float> Random(size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<float> d(0.0f, 1.0f);
  std::vector<float> v(n);
  for (auto& x : v) x = d(rng);
  return v;
}

uint32_t Bits(float f) {
  uint32_t u;
  std::memcpy(&u, &f, 4);
  return u;
}

// The contract of gemm.h with the set's step, element by element.
float Naive(bool fma, int k, const float* a, const float* w, const float* bias, int j, bool accumulate, float c_old,
            Activation act) {
  float acc = 0.0f;
  for (int p = 0; p < k; ++p) acc = fma ? std::fma(a[p], w[p], acc) : acc + a[p] * w[p];
  float t = acc;
  if (bias != nullptr) t = t + bias[j];
  if (accumulate) t = c_old + t;
  if (act == Activation::kRelu) t = t < 0.0f ? 0.0f : t;
  if (act == Activation::kGelu) t = fma ? GeluFusedRef(t) : GeluF(t);
  return t;
}

// C = epilogue(A W^T) three ways (NT, NN on W^T, packed) for one set.
void CheckSet(KernelSet set, std::vector<float>* first_output) {
  ASSERT_TRUE(UseKernelSet(set));
  const bool fma = KernelSetFusesMultiplyAdd(set);
  auto scratch = std::make_unique<GemmScratch>();
  const int shapes[][3] = {{1, 1, 1}, {5, 8, 3}, {7, 15, 64}, {13, 16, 17}, {6, 17, 40}, {9, 63, 5},
                           {8, 64, 33}, {3, 65, 128}, {14, 130, 7}, {2, 200, 300}};
  const Activation acts[] = {Activation::kNone, Activation::kRelu, Activation::kGelu};
  uint32_t seed = 1;
  for (const auto& sh : shapes) {
    const int m = sh[0], n = sh[1], k = sh[2];
    const auto a = Random(static_cast<size_t>(m) * k, seed++);
    const auto w = Random(static_cast<size_t>(n) * k, seed++);
    const auto bias = Random(n, seed++);
    const auto c0 = Random(static_cast<size_t>(m) * n, seed++);
    std::vector<float> wt(static_cast<size_t>(k) * n), packed(PackedWeightFloats(n, k));
    for (int j = 0; j < n; ++j) {
      for (int p = 0; p < k; ++p) wt[static_cast<size_t>(p) * n + j] = w[static_cast<size_t>(j) * k + p];
    }
    PackWeights(n, k, w.data(), k, packed.data());
    for (Activation act : acts) {
      for (int variant = 0; variant < 2; ++variant) {
        Epilogue ep;
        ep.act = act;
        ep.bias = variant ? bias.data() : nullptr;
        ep.accumulate = variant == 1;
        std::vector<float> nt = c0, nn = c0, pk = c0;
        GemmNT(m, n, k, a.data(), k, w.data(), k, nt.data(), n, ep, scratch.get());
        GemmNN(m, n, k, a.data(), k, wt.data(), n, nn.data(), n, ep, scratch.get());
        GemmPacked(m, n, k, a.data(), k, PackedRows(packed.data(), k, 0), pk.data(), n, ep);
        for (int i = 0; i < m; ++i) {
          for (int j = 0; j < n; ++j) {
            const size_t e = static_cast<size_t>(i) * n + j;
            const float want = Naive(fma, k, &a[static_cast<size_t>(i) * k], &w[static_cast<size_t>(j) * k],
                                     ep.bias, j, ep.accumulate, c0[e], act);
            ASSERT_EQ(Bits(nt[e]), Bits(want)) << "NT m" << m << " n" << n << " k" << k << " (" << i << "," << j << ")";
            ASSERT_EQ(Bits(nn[e]), Bits(want)) << "NN m" << m << " n" << n << " k" << k << " (" << i << "," << j << ")";
            ASSERT_EQ(Bits(pk[e]), Bits(want)) << "packed m" << m << " n" << n << " k" << k;
          }
        }
        first_output->insert(first_output->end(), nt.begin(), nt.end());
      }
    }
  }
}

TEST(KernelDispatchTest, EverySetKeepsTheGemmContract) {
  KeepActive keep;
  std::vector<float> out[kKernelSetCount];
  int checked = 0;
  for (int i = 0; i < kKernelSetCount; ++i) {
    const auto s = static_cast<KernelSet>(i);
    if (!KernelSetSupported(s)) continue;
    SCOPED_TRACE(KernelSetName(s));
    CheckSet(s, &out[i]);
    ++checked;
  }
  EXPECT_GE(checked, 1);
  // The FMA sets agree bit for bit; the SSE2 set's two roundings differ from them somewhere.
  const auto& sse = out[static_cast<int>(KernelSet::kPortable)];
  const auto& avx2 = out[static_cast<int>(KernelSet::kAvx2Fma)];
  const auto& avx512 = out[static_cast<int>(KernelSet::kAvx512Fma)];
  if (!avx2.empty() && !avx512.empty()) EXPECT_EQ(0, std::memcmp(avx2.data(), avx512.data(), avx2.size() * 4));
  if (!sse.empty() && !avx512.empty()) EXPECT_NE(0, std::memcmp(sse.data(), avx512.data(), sse.size() * 4));
}

// Rows [n0, n0 + n) of a packed weight at any n0 (the attention projections'
// path when D is not a multiple of the panel and only panels exist) give
// GemmNT's bits on those rows in torch layout; UnpackWeights gives the rows back.
TEST(KernelDispatchTest, PackedRowsAtAnyOffsetKeepTheBits) {
  KeepActive keep;
  auto scratch = std::make_unique<GemmScratch>();
  const int m = 7, rows = 230, k = 96;
  const auto a = Random(static_cast<size_t>(m) * k, 91);
  const auto w = Random(static_cast<size_t>(rows) * k, 92);
  const auto bias = Random(rows, 93);
  std::vector<float> packed(PackedWeightFloats(rows, k));
  PackWeights(rows, k, w.data(), k, packed.data());
  std::vector<float> back(w.size());
  UnpackWeights(rows, k, PackedRows(packed.data(), k, 0), back.data(), k);
  EXPECT_EQ(std::memcmp(back.data(), w.data(), w.size() * sizeof(float)), 0);
  const int ranges[][2] = {{0, 230}, {5, 1}, {32, 64}, {96, 96}, {130, 100}, {63, 2}};
  for (int i = 0; i < kKernelSetCount; ++i) {
    if (!UseKernelSet(static_cast<KernelSet>(i))) continue;
    SCOPED_TRACE(KernelSetName(static_cast<KernelSet>(i)));
    for (const auto& r : ranges) {
      const int n0 = r[0], n = r[1];
      Epilogue ep;
      ep.bias = bias.data() + n0;
      std::vector<float> nt(static_cast<size_t>(m) * n), pk(nt.size(), 1.0f);
      GemmNT(m, n, k, a.data(), k, w.data() + static_cast<size_t>(n0) * k, k, nt.data(), n, ep, scratch.get());
      GemmPackedRowsAt(m, n, k, a.data(), k, packed.data(), n0, pk.data(), n, ep, scratch.get());
      EXPECT_EQ(std::memcmp(nt.data(), pk.data(), nt.size() * sizeof(float)), 0) << "rows " << n0 << "+" << n;
    }
  }
}

// The attention kernels (the short-sequence register kernel of the AVX-512
// set included) give the FMA sets' common bits.
TEST(KernelDispatchTest, FmaSetsAgreeOnAttention) {
  if (!KernelSetSupported(KernelSet::kAvx2Fma) || !KernelSetSupported(KernelSet::kAvx512Fma)) {
    GTEST_SKIP() << "needs both FMA sets";
  }
  KeepActive keep;
  const int d = 128, heads = 8;
  MhaWeights w;
  const auto in_w = Random(3 * d * d, 7), in_b = Random(3 * d, 8), out_w = Random(d * d, 9), out_b = Random(d, 10);
  w.in_proj_weight = in_w.data();
  w.in_proj_bias = in_b.data();
  w.out_proj_weight = out_w.data();
  w.out_proj_bias = out_b.data();
  auto gs = std::make_unique<GemmScratch>();
  for (int keys : {10, 40}) {
    MhaShape s;
    s.dim = d;
    s.heads = heads;
    s.batch = 3;
    s.queries_per_seq = keys;
    s.keys_per_seq = keys;
    const auto x = Random(static_cast<size_t>(s.batch) * keys * d, 11 + keys);
    std::vector<uint8_t> pad(static_cast<size_t>(s.batch) * keys, 0);
    pad[3] = pad[keys + 1] = 1;
    std::vector<float> scratch(MultiHeadAttentionScratchFloats(s.batch * keys, s.batch * keys, keys, d));
    std::vector<float> out[2];
    const KernelSet sets[2] = {KernelSet::kAvx2Fma, KernelSet::kAvx512Fma};
    for (int i = 0; i < 2; ++i) {
      ASSERT_TRUE(UseKernelSet(sets[i]));
      out[i].assign(static_cast<size_t>(s.batch) * keys * d, 0.0f);
      MultiHeadAttention(w, s, x.data(), d, x.data(), d, x.data(), d, pad.data(), nullptr, 0, out[i].data(), d, false,
                         scratch.data(), gs.get());
    }
    EXPECT_EQ(0, std::memcmp(out[0].data(), out[1].data(), out[0].size() * 4)) << keys << " keys";
  }
}

// A sequence whose keys are all padding attends to nothing, in every set
// and on both softmax paths (fewer than 16 keys, and 16 or more): the
// attention is 0, so the output is out_proj's bias.
TEST(KernelDispatchTest, AllKeysPaddedGivesTheOutputBiasInEverySet) {
  KeepActive keep;
  const int d = 128, heads = 8;
  const auto in_w = Random(3 * d * d, 17), in_b = Random(3 * d, 18), out_w = Random(d * d, 19), out_b = Random(d, 20);
  const MhaWeights w{in_w.data(), in_b.data(), out_w.data(), out_b.data()};
  auto gs = std::make_unique<GemmScratch>();
  for (int i = 0; i < kKernelSetCount; ++i) {
    const auto set = static_cast<KernelSet>(i);
    if (!UseKernelSet(set)) continue;
    for (int keys : {4, 20}) {
      SCOPED_TRACE(std::string(KernelSetName(set)) + ", " + std::to_string(keys) + " keys");
      const MhaShape s{d, heads, 1, keys, keys};
      const auto x = Random(static_cast<size_t>(keys) * d, 21 + keys);
      const std::vector<uint8_t> pad(static_cast<size_t>(keys), 1);
      std::vector<float> scratch(MultiHeadAttentionScratchFloats(keys, keys, keys, d));
      std::vector<float> out(static_cast<size_t>(keys) * d, 1.0f);
      MultiHeadAttention(w, s, x.data(), d, x.data(), d, x.data(), d, pad.data(), nullptr, 0, out.data(), d, false,
                         scratch.data(), gs.get());
      for (int j = 0; j < keys * d; ++j) ASSERT_EQ(out[static_cast<size_t>(j)], out_b[static_cast<size_t>(j % d)]) << j;
    }
  }
}

}  // namespace
}  // namespace sharp::ops
