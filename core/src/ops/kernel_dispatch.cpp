// Which kernel set the ops run (sharp/ops/kernel_set.h), and the public ops
// as calls through its table (kernels/kernel_table.h).
//
// The choice is made once, at the first op or kernel-set query (normally in
// Init), from the CPU's feature bits; UseKernelSet overrides it. The active
// table is one atomic pointer: concurrent first calls all store the same
// table, so no lock is needed and no call ever sees a half-made choice.
#include <atomic>

#include "kernels/kernel_table.h"
#include "sharp/ops/activations.h"
#include "sharp/ops/attention.h"
#include "sharp/ops/float_math.h"
#include "sharp/ops/gemm.h"
#include "sharp/ops/kernel_set.h"
#include "sharp/ops/layer_norm.h"

namespace sharp::ops {
namespace {

const KernelTable* TableOf(KernelSet set) {
  switch (set) {
#if defined(SHARP_KERNELS_HAVE_SSE2)
    case KernelSet::kPortable: return &kset_sse2::kTable;
#endif
#if defined(SHARP_KERNELS_HAVE_AVX2)
    case KernelSet::kAvx2Fma: return &kset_avx2::kTable;
#endif
#if defined(SHARP_KERNELS_HAVE_AVX512)
    case KernelSet::kAvx512Fma: return &kset_avx512::kTable;
#endif
#if defined(SHARP_KERNELS_HAVE_NEON)
    case KernelSet::kNeonFma: return &kset_neon::kTable;
#endif
    default: return nullptr;
  }
}

bool CpuHas(KernelSet set) {
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__))
  __builtin_cpu_init();  // the feature bits (also checks that the OS saves the vector state)
  switch (set) {
    case KernelSet::kPortable: return true;  // part of x86-64
    case KernelSet::kAvx2Fma: return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case KernelSet::kAvx512Fma:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512dq") &&
             __builtin_cpu_supports("avx512bw") && __builtin_cpu_supports("avx512vl") &&
             __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
    case KernelSet::kNeonFma: return false;  // GCOVR_EXCL_LINE other-isa
  }
  return false;  // GCOVR_EXCL_LINE enum-exhaustive
#elif defined(__aarch64__)
  // Advanced SIMD and its FMLA are part of the AArch64 base architecture
  // (every Linux AArch64 CPU has them, as every x86-64 has SSE2).
  return set == KernelSet::kPortable || set == KernelSet::kNeonFma;
#else
  return set == KernelSet::kPortable;  // the portable set runs anywhere
#endif
}

// Used when no compiled set runs on this CPU: every op traps (rather than
// executing instructions the CPU does not have).
[[noreturn]] void Unsupported() { __builtin_trap(); }  // GCOVR_EXCL_LINE no-kernel-set

// NOLINTNEXTLINE(cppcoreguidelines-avoid-non-const-global-variables): the one process-wide kernel selection (atomic)
std::atomic<const KernelTable*> g_active{nullptr};
// NOLINTNEXTLINE(cppcoreguidelines-avoid-non-const-global-variables): the test hook hiding kernel sets (atomic)
std::atomic<uint32_t> g_hidden{0};  // HideKernelSetsForTesting

const KernelTable& Active() {
  const KernelTable* t = g_active.load(std::memory_order_acquire);
  if (t == nullptr) {
    const KernelSet best = BestKernelSet();
    if (!KernelSetSupported(best)) Unsupported();
    t = TableOf(best);
    g_active.store(t, std::memory_order_release);
  }
  return *t;
}

}  // namespace

const char* KernelSetName(KernelSet set) {
  switch (set) {
    case KernelSet::kPortable:
#if defined(__SSE2__)
      return "sse2";
#else
      return "generic";
#endif
    case KernelSet::kAvx2Fma: return "avx2-fma";
    case KernelSet::kAvx512Fma: return "avx512-fma";
    case KernelSet::kNeonFma: return "neon-fma";
  }
  return "unknown";
}

bool KernelSetFusesMultiplyAdd(KernelSet set) { return set != KernelSet::kPortable; }

bool KernelSetCompiled(KernelSet set) { return TableOf(set) != nullptr; }

bool KernelSetSupported(KernelSet set) {
  const bool hidden = (g_hidden.load(std::memory_order_relaxed) >> static_cast<unsigned>(set)) & 1u;
  return KernelSetCompiled(set) && CpuHas(set) && !hidden;
}

bool KernelSetRunnable() {
  const KernelTable* t = g_active.load(std::memory_order_acquire);
  return KernelSetSupported(t != nullptr ? t->set : BestKernelSet());
}

void HideKernelSetsForTesting(uint32_t mask) { g_hidden.store(mask, std::memory_order_relaxed); }

KernelSet BestKernelSet() {
  constexpr KernelSet kWidestFirst[] = {KernelSet::kAvx512Fma, KernelSet::kAvx2Fma, KernelSet::kNeonFma,
                                        KernelSet::kPortable};
  for (KernelSet s : kWidestFirst) {
    if (KernelSetSupported(s)) return s;
  }
  for (KernelSet s : kWidestFirst) {
    if (KernelSetCompiled(s)) return s;
  }
  return KernelSet::kPortable;
}

KernelSet ActiveKernelSet() { return Active().set; }

bool UseKernelSet(KernelSet set) {
  if (!KernelSetSupported(set)) return false;
  g_active.store(TableOf(set), std::memory_order_release);
  return true;
}

// ---------------------------------------------------------------- the public ops

bool GemmFusedMultiplyAdd() { return Active().fused_multiply_add; }

const char* GemmIsaName() { return Active().name; }

void GemmNT(int m, int n, int k, const float* a, int lda, const float* w, int ldw, float* c, int ldc,
            const Epilogue& ep, GemmScratch* scratch) {
  Active().gemm_nt(m, n, k, a, lda, w, ldw, c, ldc, ep, scratch);
}

void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
            const Epilogue& ep, GemmScratch* scratch) {
  Active().gemm_nn(m, n, k, a, lda, b, ldb, c, ldc, ep, scratch);
}

void GemmPacked(int m, int n, int k, const float* a, int lda, const PackedView& w, float* c, int ldc,
                const Epilogue& ep) {
  Active().gemm_packed(m, n, k, a, lda, w, c, ldc, ep);
}

void GeluInPlace(float* x, int n) { Active().gelu_in_place(x, n); }

void ExpInPlace(float* x, int n) { Active().exp_in_place(x, n); }

void LayerNorm(const float* x, int ldx, int rows, int dim, const float* weight, const float* bias, float* y,
               int ldy, float eps) {
  Active().layer_norm(x, ldx, rows, dim, weight, bias, y, ldy, eps);
}

void ProjectQueries(const MhaWeights& w, int dim, int heads, const float* x, int ldx, int rows, float* q,
                    int ldq, GemmScratch* gs) {
  Active().project_queries(w, dim, heads, x, ldx, rows, q, ldq, gs);
}

void ProjectKeysValues(const MhaWeights& w, int dim, const float* x, int ldx, int rows, float* kv, int ldkv,
                       GemmScratch* gs) {
  Active().project_keys_values(w, dim, x, ldx, rows, kv, ldkv, gs);
}

void ProjectKeysOrValues(const MhaWeights& w, int dim, int which, const float* x, int ldx, int rows, float* out,
                         int ldo, GemmScratch* gs) {
  Active().project_keys_or_values(w, dim, which, x, ldx, rows, out, ldo, gs);
}

void ProjectQkv(const MhaWeights& w, int dim, int heads, const float* x, int ldx, int rows, float* qkv, int ldqkv,
                GemmScratch* gs) {
  Active().project_qkv(w, dim, heads, x, ldx, rows, qkv, ldqkv, gs);
}

void Attend(const AttendArgs& args, float* scratch, GemmScratch* gs) { Active().attend(args, scratch, gs); }

bool AttendShortSequences(const AttendArgs& args) { return Active().attend_short_sequences(args); }

bool AttendKeyMajor(const AttendArgs& args, float* scratch) {
  return Active().attend_key_major(args, scratch);
}

void ProjectOutput(const MhaWeights& w, int dim, const float* attn, int lda, int rows, float* out, int ldo,
                   bool accumulate, GemmScratch* gs) {
  Active().project_output(w, dim, attn, lda, rows, out, ldo, accumulate, gs);
}

void MultiHeadAttention(const MhaWeights& w, const MhaShape& shape, const float* query, int ldq, const float* key,
                        int ldk, const float* value, int ldv, const uint8_t* key_padding_mask, const float* bias,
                        int ld_bias, float* out, int ldo, bool accumulate, float* scratch, GemmScratch* gs) {
  Active().multi_head_attention(w, shape, query, ldq, key, ldk, value, ldv, key_padding_mask, bias, ld_bias, out,
                                ldo, accumulate, scratch, gs);
}

}  // namespace sharp::ops
