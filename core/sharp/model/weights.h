// Pointers to every tensor the network uses, resolved once from a WeightBlob.
//
// Names follow the official state dict (see tests/data/STATE_DICT_AV2.txt
// and docs/blob_format.md): `h_embed.{i}` agent encoder blocks, `blocks.{i}`
// scene encoder, `scene_interact` context streamer, `traj_interact` trajectory
// relay, `decoder.*` multimodal decoder, ... Tensors stay in the blob (no
// copy); ResolveSharpWeights checks that each exists with the element count
// this code reads, so the run path never meets a missing or short tensor.
#pragma once

#include "sharp/blob/blob_loader.h"
#include "sharp/blob/layout.generated.h"
#include "sharp/blob/packed_weights.h"
#include "sharp/ops/attention.h"
#include "sharp/ops/linear.h"
#include "sharp/status.h"

namespace sharp::model {

struct LayerNormWeights {
  const float* weight = nullptr;
  const float* bias = nullptr;
};

// Mlp of the transformer blocks: fc1 -> GELU -> fc2.
struct FeedForwardWeights {
  ops::LinearWeights fc1;
  ops::LinearWeights fc2;
};

// transformer_blocks.Block (pre-norm self-attention block); also the
// InterBlock's parameters (norm1 shared by queries and memory).
struct TransformerBlockWeights {
  LayerNormWeights norm1;
  ops::MhaWeights attn;
  LayerNormWeights norm2;
  FeedForwardWeights mlp;
};

// custom_transformer_blocks.Block with cross_attn=True (decoder).
struct CrossBlockWeights {
  LayerNormWeights normkv;
  LayerNormWeights normk;
  LayerNormWeights norm1;
  ops::MhaWeights attn;
  LayerNormWeights norm2;
  FeedForwardWeights mlp;
};

struct InterBlockWeights {
  TransformerBlockWeights block;
  const float* id_bias_logit = nullptr;  // scalar; null without biased interaction
};

// Motion-aware LayerNorm: c = ReLU(reduce(nerf(pose))), gamma(c) * LN(x) + beta(c).
struct MlnWeights {
  ops::LinearWeights reduce;
  ops::LinearWeights gamma;
  ops::LinearWeights beta;
};

// Arrays of blocks hold the layout's depth (blob::kArch*Depth); the first
// `depth` entries are resolved, the rest stay null (a custom, shallower net).
struct InteractionWeights {
  MlnWeights mln;
  InterBlockWeights blocks[blob::kArchInteractionDepth];
  int depth = 0;
};

// nn.Sequential(Linear, act, Linear): keys `.0` and `.2`.
struct TwoLayerWeights {
  ops::LinearWeights l0;
  ops::LinearWeights l2;
};

struct LaneEncoderWeights {
  ops::LinearWeights first0;   // BatchNorm folded in; [128 x 3]
  ops::LinearWeights first3;   // [256 x 128]
  ops::LinearWeights second0;  // BatchNorm folded in; [256 x 512]: columns [0,256) global, [256,512) per point
  ops::LinearWeights second3;  // [D x 256]
};

struct DecoderWeights {
  CrossBlockWeights lane_blks[blob::kArchDecoderDepth];
  CrossBlockWeights target_blks[blob::kArchDecoderDepth];
  TwoLayerWeights pi;
  TwoLayerWeights loc;
  const float* mode_embed = nullptr;  // [K x D]
};

struct SharpWeights {
  int encoder_depth = 0;  // resolved h_embed and blocks entries
  int decoder_depth = 0;  // resolved lane_blks and target_blks entries
  int target_depth = 0;   // resolved target_blocks entries
  const float* actor_type_embed = nullptr;  // [actor_types x D]
  const float* lane_type_embed = nullptr;   // [D]
  ops::LinearWeights h_proj;
  TransformerBlockWeights h_embed[blob::kArchEncoderDepth];
  LaneEncoderWeights lane_embed;
  TwoLayerWeights pos_embed;
  TransformerBlockWeights blocks[blob::kArchEncoderDepth];
  LayerNormWeights norm;
  DecoderWeights decoder;
  TwoLayerWeights dense_predictor;
  InteractionWeights scene_interact;
  InteractionWeights traj_interact;
  ops::LinearWeights stream_loc[3];  // .0, .2, .4
  TwoLayerWeights traj_embed;
  TwoLayerWeights target_pos_embed;
  TwoLayerWeights target_center_embed;
  TransformerBlockWeights target_blocks[blob::kArchTargetDepth];
  LayerNormWeights target_norm;
};

// Multi-agent model only (config multi_agent == 1): the global consistency
// module (`consitency_module.*`, the official spelling) and the decoder's
// query table of the non-reference rows.
inline constexpr int kConsistencyDepth = 3;  // blocks1 and blocks2 each

struct ConsistencyWeights {
  const float* actor_type_embed = nullptr;  // [3 x D]: reference, moving, standing
  TwoLayerWeights pos_embed;                // Linear(4, D) -> GELU -> Linear(D, D)
  TransformerBlockWeights blocks1[kConsistencyDepth];
  TransformerBlockWeights blocks2[kConsistencyDepth];
  LayerNormWeights norm;
  ops::LinearWeights loc[3];  // .0 D->256, .2 256->D, .4 D->2 T_f (ReLU between)
  ops::LinearWeights pi[3];   // .0 D->256, .2 256->D, .4 D->1
};

struct MultiAgentWeights {
  const float* new_mode_embed = nullptr;  // decoder.new_mode_embed.weight [K x D]
  ConsistencyWeights consistency;
};

// Sizes the resolver checks tensors against.
struct WeightDims {
  int embed_dim;
  int mlp_hidden;
  int num_modes;
  int future_steps;
  int actor_types;
  int hist_features;
  int pose_features;
  bool biased_interaction;
  int encoder_depth;      // 1 .. blob::kArchEncoderDepth, and so on
  int decoder_depth;
  int target_depth;
  int interaction_depth;
};

// Floats of the packed panels (sharp/ops/gemm.h PackWeights) of every GEMM
// weight of the network: Linear weights, attention in/out projections.
constexpr size_t PackedSharpWeightFloats(const WeightDims& d) {
  using ops::PackedWeightFloats;
  const int dm = d.embed_dim, f = d.mlp_hidden, tf = d.future_steps;
  const size_t block = PackedWeightFloats(3 * dm, dm) + PackedWeightFloats(dm, dm) + PackedWeightFloats(f, dm) +
                       PackedWeightFloats(dm, f);
  const size_t interaction = PackedWeightFloats(dm, d.pose_features) + 2 * PackedWeightFloats(dm, dm) +
                             static_cast<size_t>(d.interaction_depth) * block;
  return PackedWeightFloats(dm, d.hist_features) + static_cast<size_t>(d.encoder_depth) * block +      // agent encoder
         PackedWeightFloats(128, 3) + PackedWeightFloats(256, 128) + PackedWeightFloats(256, 512) +    // lane encoder
         PackedWeightFloats(dm, 256) +                                                                 //
         PackedWeightFloats(dm, 4) + PackedWeightFloats(dm, dm) +                                      // pos_embed
         static_cast<size_t>(d.encoder_depth) * block +                                                // scene encoder
         static_cast<size_t>(2 * d.decoder_depth) * block +                                            // decoder blocks
         PackedWeightFloats(2 * dm, dm) + PackedWeightFloats(1, 2 * dm) +                              // decoder.pi
         PackedWeightFloats(2 * dm, dm) + PackedWeightFloats(2 * tf, 2 * dm) +                         // decoder.loc
         PackedWeightFloats(256, dm) + PackedWeightFloats(2 * tf, 256) +                               // dense_predictor
         2 * interaction +                                                                             // scene/traj_interact
         PackedWeightFloats(256, dm) + PackedWeightFloats(dm, 256) + PackedWeightFloats(2 * tf, dm) +  // stream_loc
         PackedWeightFloats(dm, 2 * tf) + PackedWeightFloats(dm, dm) +                                 // traj_embed
         PackedWeightFloats(dm, 4) + PackedWeightFloats(dm, dm) +                                      // target_pos_embed
         PackedWeightFloats(dm, 2) + PackedWeightFloats(dm, dm) +                                      // target_center_embed
         static_cast<size_t>(d.target_depth) * block;                                                  // target blocks
}

// Where Init finds the GEMMs' packed weight panels (sharp/ops/gemm.h) of a
// plain blob; the single-file panel form holds its own (all three empty), in
// order of preference:
//   * companion: the blob's companion file made at conversion time by
//     codegen/sharp-pack and validated by LoadPackedWeights: Init copies
//     nothing, the engine only points into it (read-only memory or flash);
//   * buffer: Init packs the weights into this integrator-owned buffer of
//     buffer_floats floats (at least the model's kPackedWeightFloats; 64-byte
//     aligned is best for the cache), which must outlive the model;
//   * neither: no panels; each GEMM packs the weight panel it needs on the
//     fly into its scratch. The least memory, the slowest steps.
// The three give bit-identical results (the per-element sums are the same).
struct WeightPanels {
  const PackedWeights* companion = nullptr;
  float* buffer = nullptr;
  size_t buffer_floats = 0;
};

// kBlobPanelForm when `blob` is the single-file panel form and `panels` names
// a companion or a buffer (the blob has its panels; a second source is a
// deployment mistake), else kOk.
Status CheckPanelSource(const WeightBlob& blob, const WeightPanels& panels);

// Static storage for the `buffer` form, sized for Model (a SharpModel,
// MultiAgentModel or engine type with kPackedWeightFloats).
template <class Model>
struct PanelBuffer {
  alignas(64) float floats[Model::kPackedWeightFloats];
  WeightPanels panels() { return WeightPanels{nullptr, floats, Model::kPackedWeightFloats}; }
};

// Packs every GEMM weight of *w into `storage` (capacity floats) and points
// the weights' `packed` fields at the panels. Returns the floats used
// (PackedSharpWeightFloats of the dims *w was resolved with); more than
// `capacity` is a programming error and traps. Results are the same with or
// without packing; the packed GEMMs skip the per-call transposition.
size_t PackSharpWeights(SharpWeights* w, float* storage, size_t capacity);

// Points the `packed` fields of *w (resolved from `blob`) at the panels of
// the blob's companion file `pack` (sharp/blob/packed_weights.h): nothing is
// copied. kInvalidArgument: w null, blob or pack not loaded;
// kPackTensorMissing: a matrix is absent from `pack` or has another shape
// there. On failure *w is unchanged.
Status AttachPackedSharpWeights(const WeightBlob& blob, const PackedWeights& pack, SharpWeights* w);

// In the panel form the GEMM weights get their panels (`packed`, `*_packed`)
// and a null torch-layout pointer (`weight`, `*_weight`).
// kInvalidArgument: `out` null or the blob not loaded; kBlobTensorMissing: a
// tensor this configuration needs is absent; kBlobTensorShapeMismatch: a
// tensor has another element count than `dims` implies. On failure *out is
// left value-initialized.
Status ResolveSharpWeights(const WeightBlob& blob, const WeightDims& dims, SharpWeights* out);

// Floats of the packed panels of the consistency module's GEMM weights.
constexpr size_t PackedConsistencyWeightFloats(const WeightDims& d) {
  using ops::PackedWeightFloats;
  const int dm = d.embed_dim, f = d.mlp_hidden;
  const size_t block = PackedWeightFloats(3 * dm, dm) + PackedWeightFloats(dm, dm) + PackedWeightFloats(f, dm) +
                       PackedWeightFloats(dm, f);
  const size_t head = PackedWeightFloats(256, dm) + PackedWeightFloats(dm, 256);
  return PackedWeightFloats(dm, 4) + PackedWeightFloats(dm, dm) +  // pos_embed
         2 * kConsistencyDepth * block +                           // blocks1, blocks2
         head + PackedWeightFloats(2 * d.future_steps, dm) +       // loc
         head + PackedWeightFloats(1, dm);                         // pi
}

// As PackSharpWeights, for the consistency module.
size_t PackConsistencyWeights(ConsistencyWeights* w, float* storage, size_t capacity);

// As AttachPackedSharpWeights, for the consistency module.
Status AttachPackedConsistencyWeights(const WeightBlob& blob, const PackedWeights& pack, ConsistencyWeights* w);

// True when the blob holds the multi-agent tensors (it was loaded with a
// multi_agent == 1 configuration).
bool HasMultiAgentTensors(const WeightBlob& blob);

// The multi-agent tensors, checked as ResolveSharpWeights checks its own.
Status ResolveMultiAgentWeights(const WeightBlob& blob, const WeightDims& dims, MultiAgentWeights* out);

}  // namespace sharp::model
