// Multi-head attention equal to torch.nn.MultiheadAttention(dim, heads,
// batch_first=True) in eval mode (no dropout, no bias_k/bias_v tokens):
//
//   Q = query Wq^T + bq,  K = key Wk^T + bk,  V = value Wv^T + bv
//       (Wq, Wk, Wv = rows [0,D), [D,2D), [2D,3D) of in_proj_weight)
//   per head h: A_h = softmax(Q_h / sqrt(hd) K_h^T + bias) over the keys that
//       are not padding, O_h = A_h V_h
//   out = concat_h(O_h) Wo^T + bo
//
// `bias`, `key_padding_mask` and the batch layout: above AttendArgs below.
// The pieces are exposed so that blocks can share a key/value projection
// between several query sets (the context streamer does). Every product is a
// sharp/ops/gemm.h GEMM, so results are bit-reproducible. No heap: buffers
// come from the caller, sized by the *Floats() helpers.
#pragma once

#include <cstddef>
#include <cstdint>

#include "sharp/ops/gemm.h"

namespace sharp::ops {

struct MhaWeights {
  const float* in_proj_weight = nullptr;   // [3D x D]
  const float* in_proj_bias = nullptr;     // [3D]
  const float* out_proj_weight = nullptr;  // [D x D]
  const float* out_proj_bias = nullptr;    // [D]
  // Panels of in_proj_weight / out_proj_weight packed at Init (PackWeights),
  // or null (then the GEMMs pack on the fly). Same arithmetic either way.
  const float* in_proj_packed = nullptr;   // PackedWeightFloats(3D, D)
  const float* out_proj_packed = nullptr;  // PackedWeightFloats(D, D)
};

// Queries per block of the softmax scratch.
inline constexpr int kAttentionQueryBlock = 16;

// Scratch of Attend for sequences of up to `keys_per_sequence` keys.
constexpr size_t AttendScratchFloats(int keys_per_sequence) {
  return static_cast<size_t>(kAttentionQueryBlock + 1) * static_cast<size_t>((keys_per_sequence + 15) / 16 * 16);
}

// Q = x Wq^T + bq, scaled by 1/sqrt(head_dim) as torch does: q [rows x D].
void ProjectQueries(const MhaWeights& w, int dim, int heads, const float* x, int ldx, int rows, float* q,
                    int ldq, GemmScratch* gs);
// [K | V] = x [Wk; Wv]^T + [bk; bv] for key == value inputs: kv [rows x 2D].
void ProjectKeysValues(const MhaWeights& w, int dim, const float* x, int ldx, int rows, float* kv, int ldkv,
                       GemmScratch* gs);
// K or V alone (separate key and value inputs): out [rows x D]; which = 1 keys, 2 values.
void ProjectKeysOrValues(const MhaWeights& w, int dim, int which, const float* x, int ldx, int rows, float* out,
                         int ldo, GemmScratch* gs);
// [Q | K | V] of self-attention in one GEMM (Q scaled): qkv [rows x 3D].
void ProjectQkv(const MhaWeights& w, int dim, int heads, const float* x, int ldx, int rows, float* qkv, int ldqkv,
                GemmScratch* gs);

// `bias` is torch's float attn_mask shared by all heads, indexed
// [query row][key within its sequence]; `key_padding_mask` is torch's
// (nonzero = ignore that key). Rows are `batch` sequences of equal length
// laid out one after another (torch's batch dimension): query i of sequence b
// sees only the keys of sequence b. A query whose keys are all padding gets
// zeros (torch would give NaN; the engine never produces that case).
struct AttendArgs {
  int batch = 1;              // sequences
  int queries_per_seq = 0;
  int keys_per_seq = 0;
  int heads = 0;
  int head_dim = 0;
  const float* q = nullptr;   // [batch * queries_per_seq] rows, scaled
  int ldq = 0;
  const float* k = nullptr;   // [batch * keys_per_seq] rows
  int ldk = 0;
  const float* v = nullptr;
  int ldv = 0;
  const uint8_t* key_padding_mask = nullptr;  // [batch * keys_per_seq], nonzero = ignore
  const float* bias = nullptr;                // [batch * queries_per_seq] x ld_bias
  int ld_bias = 0;
  float* out = nullptr;       // [batch * queries_per_seq] x D (heads concatenated)
  int ldo = 0;
  int head_begin = 0;         // heads [head_begin, head_begin + head_count) only
  int head_count = -1;        // -1: all heads
};

// softmax(Q K^T + bias) V for every head; `scratch` holds AttendScratchFloats(keys_per_seq).
// Each head and each query is computed independently of the others (the
// same per-element sequence whichever subset of heads or queries a call
// covers), so callers may split heads or query rows between threads.
void Attend(const AttendArgs& args, float* scratch, GemmScratch* gs);

// The register kernel Attend uses next (with a bias) for head_dim 16 and at most 16 keys per
// sequence (AVX-512 FMA builds; kernels/attention_short_kernels.inc): computes
// `args` and returns true, or returns false (other shapes and targets) and
// leaves Attend's general path to do it. Same bits either way. Its own entry
// point so that tests/bench/flop_model_check can count its products.
bool AttendShortSequences(const AttendArgs& args);

// The register kernel Attend uses first: head_dim 16, any number of keys, no
// additive bias (AVX-512 FMA builds; kernels/attention_key_major_kernels.inc):
// a block of 16 queries held key-major, so that the softmax runs down vectors
// and P V needs one load per key. Returns false for other shapes and targets.
// Same bits as the general path; its own entry point for the FLOP check, as
// above. `scratch` as Attend's.
bool AttendKeyMajor(const AttendArgs& args, float* scratch);

// out (+)= attn Wo^T + bo.
void ProjectOutput(const MhaWeights& w, int dim, const float* attn, int lda, int rows, float* out, int ldo,
                   bool accumulate, GemmScratch* gs);

// The whole module. query [batch*lq x D], key/value [batch*lk x D]; pointers
// may alias (self-attention projects Q, K, V in one GEMM, key == value in
// one). out (+)= result [batch*lq x D]. `scratch` holds
// MultiHeadAttentionScratchFloats(batch*lq, batch*lk, lk, dim).
struct MhaShape {
  int dim = 0;
  int heads = 0;
  int batch = 1;
  int queries_per_seq = 0;
  int keys_per_seq = 0;
};

constexpr size_t MultiHeadAttentionScratchFloats(int total_queries, int total_keys, int keys_per_seq, int dim) {
  return static_cast<size_t>(total_queries) * static_cast<size_t>(dim) * 2 +
         static_cast<size_t>(total_keys) * static_cast<size_t>(dim) * 2 + AttendScratchFloats(keys_per_seq);
}

void MultiHeadAttention(const MhaWeights& w, const MhaShape& shape, const float* query, int ldq, const float* key,
                        int ldk, const float* value, int ldv, const uint8_t* key_padding_mask, const float* bias,
                        int ld_bias, float* out, int ldo, bool accumulate, float* scratch, GemmScratch* gs);

}  // namespace sharp::ops
