// Register-blocked GEMM kernels (see sharp/ops/gemm.h for the contract).
//
// Micro-tile: MR rows x NV vectors of C held in registers. For each p the tile
// does acc[i][v] = step(A[i,p], B[p, v-th vector], acc[i][v]) where step is
// one FMA (FMA sets) or one multiply then one add (the SSE2 set), in
// ascending p. Every tile shape runs the same per-element sequence, so the
// shape (and the row range a caller asks for) never changes a result.
//
// B is read as rows of NV vectors, `ldb` floats apart: a packed panel
// (ldb = kGemmPanel), a panel GemmNT packed into the scratch, or B itself
// (GemmNN). Sets whose tile is narrower than kGemmPanel walk a panel in
// slices of their tile width (same per-element sequence, so the same bits).
//
// The last vector of a slice may be partial: it is read and written with
// masks (AVX2/AVX-512) or through a small buffer (SSE2), so nothing past
// column n is read or written.
//
// Part of a kernel set: kernels_<set>.cpp includes it inside the set's
// namespace; SHARP_KSET_AVX512 / SHARP_KSET_AVX2 / SHARP_KSET_NEON say which
// instructions.
namespace {

#if defined(SHARP_KSET_AVX512)
struct Isa {
  using V = __m512;
  static constexpr int kW = 16;
  static constexpr int kMaxNv = 4;
  static V Zero() { return _mm512_setzero_ps(); }
  static V Load(const float* p) { return _mm512_loadu_ps(p); }
  static V LoadN(const float* p, int n) { return _mm512_maskz_loadu_ps(Mask(n), p); }
  static V Bcast(const float* p) { return _mm512_set1_ps(*p); }
  static V Step(V a, V b, V acc) { return _mm512_fmadd_ps(a, b, acc); }
  static V Add(V a, V b) { return _mm512_add_ps(a, b); }
  // t < 0 ? 0 : t (keeps -0 and NaN, as ReluInPlace).
  static V Relu(V t) { return _mm512_mask_blend_ps(_mm512_cmp_ps_mask(t, Zero(), _CMP_LT_OQ), t, Zero()); }
  static void Store(float* p, V v) { _mm512_storeu_ps(p, v); }
  static void StoreN(float* p, V v, int n) { _mm512_mask_storeu_ps(p, Mask(n), v); }
  static __mmask16 Mask(int n) { return static_cast<__mmask16>((1u << n) - 1u); }
};
// Rows per tile for NV vectors: <= 24 accumulators of the 32 zmm registers,
// at most 8 row pointers (general registers).
constexpr int MaxRows(int nv) { return nv == 4 ? 6 : 8; }
#elif defined(SHARP_KSET_AVX2)
struct Isa {
  using V = __m256;
  static constexpr int kW = 8;
  static constexpr int kMaxNv = 2;
  static V Zero() { return _mm256_setzero_ps(); }
  static V Load(const float* p) { return _mm256_loadu_ps(p); }
  static V LoadN(const float* p, int n) { return _mm256_maskload_ps(p, Mask(n)); }
  static V Bcast(const float* p) { return _mm256_broadcast_ss(p); }
  static V Step(V a, V b, V acc) { return _mm256_fmadd_ps(a, b, acc); }
  static V Add(V a, V b) { return _mm256_add_ps(a, b); }
  static V Relu(V t) { return _mm256_blendv_ps(t, Zero(), _mm256_cmp_ps(t, Zero(), _CMP_LT_OQ)); }
  static void Store(float* p, V v) { _mm256_storeu_ps(p, v); }
  static void StoreN(float* p, V v, int n) { _mm256_maskstore_ps(p, Mask(n), v); }
  static __m256i Mask(int n) {
    return _mm256_cmpgt_epi32(_mm256_set1_epi32(n), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7));
  }
};
constexpr int MaxRows(int nv) { return nv == 2 ? 6 : 8; }
#elif defined(SHARP_KSET_NEON)
// AArch64 NEON: 4 lanes, 32 vector registers, FMLA (one rounding: the step
// of the x86 FMA sets, so the same bits). GCC turns Bcast + Step into a
// scalar load of A and an FMLA by element, so a tile holds MR x NV
// accumulators, NV B vectors and MR A values: 5 x 4 (29 registers), 6 x 3
// (27), 8 x 2 (26), 8 x 1; one row more spills accumulators to the stack.
// (A k loop unrolled by four with 4-float A loads and FMLA by lane needs a
// quarter of the A loads, but GCC 12's scheduler then spills; not kept.)
struct Isa {
  using V = float32x4_t;
  static constexpr int kW = 4;
  static constexpr int kMaxNv = 4;
  static V Zero() { return vdupq_n_f32(0.0f); }
  static V Load(const float* p) { return vld1q_f32(p); }
  // Lane loads and stores for a partial vector (1..3 floats): nothing past
  // p[n - 1] is touched, and no stack buffer (which made GCC spill the tile).
  static V LoadN(const float* p, int n) {
    V v = vld1q_lane_f32(p, vdupq_n_f32(0.0f), 0);
    if (n > 1) v = vld1q_lane_f32(p + 1, v, 1);
    if (n > 2) v = vld1q_lane_f32(p + 2, v, 2);
    return v;
  }
  static V Bcast(const float* p) { return vld1q_dup_f32(p); }
  static V Step(V a, V b, V acc) { return vfmaq_f32(acc, a, b); }
  static V Add(V a, V b) { return vaddq_f32(a, b); }
  // t < 0 ? 0 : t (keeps -0 and NaN, as ReluInPlace): clear the lanes below zero.
  static V Relu(V t) {
    return vreinterpretq_f32_u32(vbicq_u32(vreinterpretq_u32_f32(t), vcltzq_f32(t)));
  }
  static void Store(float* p, V v) { vst1q_f32(p, v); }
  static void StoreN(float* p, V v, int n) {
    vst1q_lane_f32(p, v, 0);
    if (n > 1) vst1q_lane_f32(p + 1, v, 1);
    if (n > 2) vst1q_lane_f32(p + 2, v, 2);
  }
};
constexpr int MaxRows(int nv) { return nv == 4 ? 5 : nv == 3 ? 6 : 8; }
#elif defined(__SSE2__)
// The x86-64 baseline. Intrinsics rather than vector extensions: with the
// latter GCC 12 kept this tile's accumulators on the stack (a store and a
// reload per multiply-add). Multiply then add, two roundings per term.
struct Isa {
  using V = __m128;
  static constexpr int kW = 4;
  static constexpr int kMaxNv = 2;
  static V Zero() { return _mm_setzero_ps(); }
  static V Load(const float* p) { return _mm_loadu_ps(p); }
  static V LoadN(const float* p, int n) {
    float t[kW] = {0.0f, 0.0f, 0.0f, 0.0f};
    for (int i = 0; i < n; ++i) t[i] = p[i];
    return _mm_loadu_ps(t);
  }
  static V Bcast(const float* p) { return _mm_set1_ps(*p); }
  static V Step(V a, V b, V acc) { return _mm_add_ps(acc, _mm_mul_ps(a, b)); }
  static V Add(V a, V b) { return _mm_add_ps(a, b); }
  // t < 0 ? 0 : t (keeps -0 and NaN, as ReluInPlace), without a branch.
  static V Relu(V t) { return _mm_andnot_ps(_mm_cmplt_ps(t, _mm_setzero_ps()), t); }
  static void Store(float* p, V v) { _mm_storeu_ps(p, v); }
  static void StoreN(float* p, V v, int n) {
    float t[kW];
    _mm_storeu_ps(t, v);
    for (int i = 0; i < n; ++i) p[i] = t[i];
  }
};
constexpr int MaxRows(int nv) { return nv == 2 ? 6 : 8; }
#else
// GCC/Clang vector extension for targets without SSE2 intrinsics; multiply
// and add stay separate (-ffp-contract=off).
struct Isa {
  typedef float V __attribute__((vector_size(16)));
  static constexpr int kW = 4;
  static constexpr int kMaxNv = 2;
  static V Zero() { return V{0.0f, 0.0f, 0.0f, 0.0f}; }
  static V Load(const float* p) {
    V v;
    std::memcpy(&v, p, sizeof v);
    return v;
  }
  static V LoadN(const float* p, int n) {
    float t[kW] = {0.0f, 0.0f, 0.0f, 0.0f};
    for (int i = 0; i < n; ++i) t[i] = p[i];
    return Load(t);
  }
  static V Bcast(const float* p) {
    const float s = *p;
    return V{s, s, s, s};
  }
  static V Step(V a, V b, V acc) { return acc + a * b; }
  static V Add(V a, V b) { return a + b; }
  static V Relu(V t) {
    float x[kW];
    std::memcpy(x, &t, sizeof x);
    for (float& e : x) e = e < 0.0f ? 0.0f : e;
    return Load(x);
  }
  static void Store(float* p, V v) { std::memcpy(p, &v, sizeof v); }
  static void StoreN(float* p, V v, int n) {
    float t[kW];
    std::memcpy(t, &v, sizeof t);
    for (int i = 0; i < n; ++i) p[i] = t[i];
  }
};
constexpr int MaxRows(int nv) { return nv == 2 ? 6 : 8; }
#endif

using V = Isa::V;
constexpr int kW = Isa::kW;
constexpr int kSlice = kW * Isa::kMaxNv;  // widest tile: columns per slice of a panel
static_assert(kGemmPanel % kSlice == 0, "a panel is a whole number of slices");

struct TileArgs {
  int k;
  const float* a;
  int lda;
  const float* b;
  int ldb;
  int tail;  // valid floats of the last vector (1..kW)
  float* c;
  int ldc;
  const float* bias;  // at the tile's first column, or null
  bool accumulate;
  Activation act;
  const float* row_add;  // Epilogue::row_add at the tile's first column, or null
  int row_add_ld;
  int row_add_every;
  int row0;  // the tile's first row within C (selects the row_add rows)
};

// One MR x NV tile; the last vector has t.tail valid columns when kTail.
template <int MR, int NV, bool kTail>
void Tile(const TileArgs& t) {
  V acc[size_t{MR}][size_t{NV}];
#pragma GCC unroll 8
  for (int r = 0; r < MR; ++r) {
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) acc[r][v] = Isa::Zero();
  }
  const float* ar[size_t{MR}];
#pragma GCC unroll 8
  for (int r = 0; r < MR; ++r) ar[r] = t.a + static_cast<long>(r) * t.lda;
  const float* bp = t.b;
  for (int p = 0; p < t.k; ++p, bp += t.ldb) {
    V bv[size_t{NV}];
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) {
      bv[v] = (kTail && v == NV - 1) ? Isa::LoadN(bp + v * kW, t.tail) : Isa::Load(bp + v * kW);
    }
#pragma GCC unroll 8
    for (int r = 0; r < MR; ++r) {
      const V av = Isa::Bcast(ar[r] + p);
#pragma GCC unroll 4
      for (int v = 0; v < NV; ++v) acc[r][v] = Isa::Step(av, bv[v], acc[r][v]);
    }
  }
  V bias[size_t{NV}];
#pragma GCC unroll 4
  for (int v = 0; v < NV; ++v) bias[v] = Isa::Zero();
  if (t.bias != nullptr) {
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) {
      bias[v] = (kTail && v == NV - 1) ? Isa::LoadN(t.bias + v * kW, t.tail) : Isa::Load(t.bias + v * kW);
    }
  }
  const int width = (NV - 1) * kW + (kTail ? t.tail : kW);
#pragma GCC unroll 8
  for (int r = 0; r < MR; ++r) {
    float* cr = t.c + static_cast<long>(r) * t.ldc;
    // The row added after the bias: C's own (accumulate) or a shared one (row_add).
    const float* add = t.accumulate ? cr
                       : t.row_add != nullptr
                           ? t.row_add + static_cast<long>((t.row0 + r) / t.row_add_every) * t.row_add_ld
                           : nullptr;
#pragma GCC unroll 4
    for (int v = 0; v < NV; ++v) {
      const bool part = kTail && v == NV - 1;
      V x = acc[r][v];
      if (t.bias != nullptr) x = Isa::Add(x, bias[v]);
      if (add != nullptr) x = Isa::Add(part ? Isa::LoadN(add + v * kW, t.tail) : Isa::Load(add + v * kW), x);
      if (t.act == Activation::kRelu) x = Isa::Relu(x);
      if (part) {
        Isa::StoreN(cr + v * kW, x, t.tail);
      } else {
        Isa::Store(cr + v * kW, x);
      }
    }
    if (t.act == Activation::kGelu) GeluInPlace(cr, width);
  }
}

using TileFn = void (*)(const TileArgs&);

// The tile of exactly `rows` rows (remainders use exact-height tiles).
template <int NV, bool kTail, int MR>
TileFn TileFor(int rows) {
  if constexpr (MR == 1) {
    return &Tile<1, NV, kTail>;
  } else {
    return rows == MR ? &Tile<MR, NV, kTail> : TileFor<NV, kTail, MR - 1>(rows);
  }
}

template <int NV, bool kTail>
void RunPanelNv(int m, TileArgs t) {
  constexpr int kMr = MaxRows(NV);
  const float* a = t.a;
  float* c = t.c;
  int i0 = 0;
  for (; i0 + kMr <= m; i0 += kMr) {
    t.a = a + static_cast<long>(i0) * t.lda;
    t.c = c + static_cast<long>(i0) * t.ldc;
    t.row0 = i0;
    Tile<kMr, NV, kTail>(t);
  }
  if (i0 < m) {
    t.a = a + static_cast<long>(i0) * t.lda;
    t.c = c + static_cast<long>(i0) * t.ldc;
    t.row0 = i0;
    TileFor<NV, kTail, kMr - 1>(m - i0)(t);
  }
}

// All rows of one slice of `cols` columns (1..kSlice) of C.
void RunSlice(int m, int cols, const TileArgs& base) {
  const int nv = (cols + kW - 1) / kW;
  TileArgs t = base;
  t.tail = cols - (nv - 1) * kW;
  const bool tail = t.tail != kW;
  switch (nv * 2 + (tail ? 1 : 0)) {
    case 2: RunPanelNv<1, false>(m, t); break;
    case 3: RunPanelNv<1, true>(m, t); break;
    case 4: RunPanelNv<2, false>(m, t); break;
    case 5: RunPanelNv<2, true>(m, t); break;
#if defined(SHARP_KSET_AVX512) || defined(SHARP_KSET_NEON)
    case 6: RunPanelNv<3, false>(m, t); break;
    case 7: RunPanelNv<3, true>(m, t); break;
    case 8: RunPanelNv<4, false>(m, t); break;
    case 9: RunPanelNv<4, true>(m, t); break;
#endif
    default: __builtin_trap();  // GCOVR_EXCL_LINE capacity-trap
  }
}

// All rows of one panel of `cols` columns (1..kGemmPanel) of C, slice by slice.
void RunPanel(int m, int cols, const TileArgs& base) {
  if (cols <= kSlice) {
    RunSlice(m, cols, base);
    return;
  }
  for (int s = 0; s < cols; s += kSlice) {
    TileArgs t = base;
    t.b += s;
    t.c += s;
    if (t.bias != nullptr) t.bias += s;
    if (t.row_add != nullptr) t.row_add += s;
    RunSlice(m, cols - s < kSlice ? cols - s : kSlice, t);
  }
}

}  // namespace

void GemmPacked(int m, int n, int k, const float* a, int lda, const PackedView& w, float* c, int ldc,
                const Epilogue& ep) {
  if (m <= 0 || n <= 0) return;
  TileArgs t{k, a, lda, nullptr, kGemmPanel, kW, nullptr, ldc, nullptr, ep.accumulate, ep.act,
              nullptr, ep.row_add_ld, ep.row_add_every, 0};
  for (int j0 = 0; j0 < n; j0 += kGemmPanel) {
    const int cols = n - j0 < kGemmPanel ? n - j0 : kGemmPanel;
    t.b = w.data + static_cast<size_t>(j0) * static_cast<size_t>(w.k_stride);
    t.c = c + j0;
    t.bias = ep.bias != nullptr ? ep.bias + j0 : nullptr;
    t.row_add = ep.row_add != nullptr ? ep.row_add + j0 : nullptr;
    RunPanel(m, cols, t);
  }
}

void GemmNT(int m, int n, int k, const float* a, int lda, const float* w, int ldw, float* c, int ldc,
            const Epilogue& ep, GemmScratch* scratch) {
  if (m <= 0 || n <= 0) return;
  if (k > kGemmMaxK) __builtin_trap();
  float* pack = scratch->pack;
  TileArgs t{k, a, lda, pack, kGemmPanel, kW, nullptr, ldc, nullptr, ep.accumulate, ep.act,
              nullptr, ep.row_add_ld, ep.row_add_every, 0};
  for (int j0 = 0; j0 < n; j0 += kGemmPanel) {
    const int cols = n - j0 < kGemmPanel ? n - j0 : kGemmPanel;
    // pack[p][j] = W[j0 + j][p] (the tiles read no column past `cols`).
    for (int j = 0; j < cols; ++j) {
      const float* wj = w + static_cast<long>(j0 + j) * ldw;
      for (int p = 0; p < k; ++p) pack[p * kGemmPanel + j] = wj[p];
    }
    t.c = c + j0;
    t.bias = ep.bias != nullptr ? ep.bias + j0 : nullptr;
    t.row_add = ep.row_add != nullptr ? ep.row_add + j0 : nullptr;
    RunPanel(m, cols, t);
  }
}

void GemmNN(int m, int n, int k, const float* a, int lda, const float* b, int ldb, float* c, int ldc,
            const Epilogue& ep, GemmScratch* scratch) {
  (void)scratch;
  if (m <= 0 || n <= 0) return;
  TileArgs t{k, a, lda, nullptr, ldb, kW, nullptr, ldc, nullptr, ep.accumulate, ep.act,
              nullptr, ep.row_add_ld, ep.row_add_every, 0};
  for (int j0 = 0; j0 < n; j0 += kGemmPanel) {
    const int cols = n - j0 < kGemmPanel ? n - j0 : kGemmPanel;
    t.b = b + j0;
    t.c = c + j0;
    t.bias = ep.bias != nullptr ? ep.bias + j0 : nullptr;
    t.row_add = ep.row_add != nullptr ? ep.row_add + j0 : nullptr;
    RunPanel(m, cols, t);
  }
}
