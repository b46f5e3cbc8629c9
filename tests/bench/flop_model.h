// Analytic FLOP model of one SharpModel step, from the token counts alone.
//
// Convention (docs/performance.md, "FLOP model"): a FLOP is one float
// multiply or one float add of a matrix product; a product of [m x k] by
// [k x n] counts 2*m*n*k. Counted: every Linear / GEMM of the step (weights
// times activations) and the two products of every attention (Q K^T and
// softmax(.) V, over all keys including masked ones, as the engine computes
// them). Not counted: LayerNorm, GELU/ReLU, softmax, bias, residual adds,
// NeRF, type embeddings, max-pools, copies: O(rows * D) each; ElementwiseFlops()
// estimates them at ~6 % of a full first step and ~8.5 % of the worst-case
// streaming step (GELU on the MLP hidden layers and the softmax dominate). They
// are never added to the counted FLOPs.
//
// The counts follow the engine's own arithmetic (core/sharp/model/*.h), which
// is the official model's on the compacted token axis:
//   * padding tokens (not key-valid) are not computed at all;
//   * target-centric sets are compacted (the official model pads the sets to
//     the longest one and masks; the reference in codegen/ runs all S tokens
//     of every mode masked, so it does more work than counted here);
//   * mode 0's target set runs its blocks on ONE row (all rows equal, exact);
//   * the lane encoder's second conv computes the global half once per lane,
//     and its point half through conv3 folded in (once per step, 16.9 MFLOP).
// Everything here is constexpr-able plain arithmetic on ints/doubles, so the
// benchmarks, the timing tool and the docs use one model.
#pragma once

#include <cstdint>

namespace sharp::bench {

// What a step's work depends on: its own token counts, the memory's token
// counts (the previous step of the stream) and the target-set sizes.
struct StepCounts {
  int agents = 0;          // key-valid agents of this step (focal included)
  int lanes = 0;           // key-valid lanes of this step
  bool has_previous = false;
  int memory_agents = 0;   // previous step's agents (memory), streaming only
  int memory_lanes = 0;    // previous step's lanes
  int target_count[6] = {0, 0, 0, 0, 0, 0};  // members per mode (focal included), streaming only
  // The PyTorch reference's arithmetic (codegen/sharp_codegen/reference), for
  // its GFLOP/s in compare_pytorch.py: every mode's target blocks and the
  // decoder's target cross-attention over ALL tokens with the out-of-set ones
  // masked, mode 0 included (target_count ignored); the lane encoder's second
  // conv on [global, point] per point; the streamer module run twice (agents,
  // lanes). At full capacity (no padding rows) its token count is agents + lanes.
  bool reference_layout = false;
};

// Per-block GEMM FLOPs of one step (one target / one stream).
struct StepFlops {
  double agent_encoder = 0;
  double lane_encoder = 0;
  double pos_embed = 0;        // positional embedding of all tokens
  double target_centric = 0;   // streaming only
  double streamer = 0;         // instance-aware context streamer (both MLN codes, 2 InterBlocks)
  double scene_encoder = 0;
  double decoder = 0;          // 3 rounds (scene cross-attention + per-mode target cross-attention) + heads
  double auxiliary = 0;        // dense predictor of the other agents
  double relay = 0;            // trajectory relay, streaming only
  double total() const {
    return agent_encoder + lane_encoder + pos_embed + target_centric + streamer + scene_encoder + decoder +
           auxiliary + relay;
  }
};

// Model sizes (AV2): D = 128, 8 heads, MLP 512, K = 6, T_f = 100, T_h = 10,
// P = 20, 5 history features, 48 NeRF pose features; depths 4/3/2/2.
struct ModelSizes {
  int d = 128, hidden = 512, modes = 6, future = 100, history = 10, points = 20, hist_features = 5,
      pose_features = 48, encoder_depth = 4, decoder_depth = 3, target_depth = 2, interaction_depth = 2;
};

inline double Mm(double m, double n, double k) { return 2.0 * m * n * k; }

// Pre-norm self-attention block over `seqs` sequences of `len` tokens.
inline double SelfBlock(const ModelSizes& s, double seqs, double len) {
  const double rows = seqs * len, d = s.d;
  return Mm(rows, 3 * d, d)            // QKV
         + 2 * Mm(seqs * len, len, d)  // Q K^T and P V (all heads together: D columns)
         + Mm(rows, d, d)              // out projection
         + Mm(rows, s.hidden, d) + Mm(rows, d, s.hidden);  // MLP
}

// Decoder block: nq queries, nk keys (separate K and V projections).
inline double CrossBlock(const ModelSizes& s, double nq, double nk) {
  const double d = s.d;
  return Mm(nq, d, d) + 2 * Mm(nk, d, d) + 2 * Mm(nq, nk, d) + Mm(nq, d, d) + Mm(nq, s.hidden, d) +
         Mm(nq, d, s.hidden);
}

// Motion-aware LayerNorm code (gamma, beta) for one pose.
inline double MlnCode(const ModelSizes& s) {
  return Mm(1, s.d, s.pose_features) + 2 * Mm(1, s.d, s.d);
}

// Linear -> act -> Linear over `rows`.
inline double TwoLayer(double rows, double in, double mid, double out) { return Mm(rows, mid, in) + Mm(rows, out, mid); }

inline StepFlops CountStepFlops(const StepCounts& c, const ModelSizes& s = ModelSizes()) {
  StepFlops f;
  const double d = s.d, na = c.agents, nl = c.lanes, n = na + nl;
  // Agent encoder: h_proj on T_h rows per agent, 4 blocks of sequences of T_h.
  f.agent_encoder = Mm(na * s.history, d, s.hist_features) + s.encoder_depth * SelfBlock(s, na, s.history);
  // Lane encoder (PointNet): per point 3->128->256, then [global|point] 512->256 with the global
  // half once per lane, then 256->D.
  const double pts = nl * s.points;
  // The engine folds conv3 into the point half (256 x 128 per point) and computes the fold once per
  // step: the [256 x 256] x [256 x 128] product and the folded bias (a 1 x 256 x 256 product).
  const double fold = nl > 0 ? Mm(256, 128, 256) + Mm(1, 256, 256) : 0.0;
  f.lane_encoder = Mm(pts, 128, 3) + Mm(pts, 256, 128) + Mm(pts, d, 256) +
                   (c.reference_layout ? Mm(pts, 256, 512)                                // [global, point] per point
                                       : fold + Mm(nl, 256, 256) + Mm(pts, 256, 128));  // global half once per lane
  f.pos_embed = TwoLayer(n, 4, d, d);
  // Context streamer: memory = the current scene at a first step.
  const double ma = c.has_previous ? c.memory_agents : na;
  const double ml = c.has_previous ? c.memory_lanes : nl;
  const double nm = ma + ml;
  // The reference runs the module twice (agents, lanes): both MLN codes and the
  // memory lanes' K/V twice.
  f.streamer = (c.reference_layout ? 4 : c.has_previous ? 2 : 1) * MlnCode(s);
  for (int b = 0; b < s.interaction_depth; ++b) {
    f.streamer += Mm(n, d, d)                          // Q of all current tokens
                  + Mm(nm, 2 * d, d)                   // K, V of the memory (shared by both segments)
                  + (c.reference_layout ? Mm(ml, 2 * d, d) : 0.0)
                  + 2 * Mm(na, nm, d)                  // agents attend to all memory tokens
                  + 2 * Mm(nl, ml, d)                  // lanes attend to memory lanes
                  + Mm(n, d, d)                        // out projection
                  + Mm(n, s.hidden, d) + Mm(n, d, s.hidden);
  }
  f.scene_encoder = s.encoder_depth * SelfBlock(s, 1, n);
  // Decoder: 3 rounds of K queries on the scene, plus per mode its target set.
  for (int r = 0; r < s.decoder_depth; ++r) {
    f.decoder += CrossBlock(s, s.modes, n);
    if (c.has_previous) {
      for (int k = 0; k < s.modes; ++k) f.decoder += CrossBlock(s, 1, c.reference_layout ? n : c.target_count[k]);
    }
  }
  f.decoder += TwoLayer(s.modes, d, 2 * d, 2 * s.future) + TwoLayer(s.modes, d, 2 * d, 1);
  f.auxiliary = na > 1 ? TwoLayer(na - 1, d, 256, 2 * s.future) : 0.0;
  if (c.has_previous) {
    for (int k = 0; k < s.modes; ++k) {
      const double cnt = c.reference_layout ? n : c.target_count[k];
      const double rows = k == 0 && !c.reference_layout ? 1 : cnt;  // mode 0: one row (its members are all equal)
      if (k != 0 || c.reference_layout) f.target_centric += TwoLayer(cnt, 4, d, d);  // target_pos_embed
      f.target_centric += s.target_depth * SelfBlock(s, 1, rows);
      f.target_centric += TwoLayer(1, 2, d, d);  // target_center_embed
    }
    const double K = s.modes;
    f.relay = 2 * MlnCode(s) + 2 * TwoLayer(K, 2 * s.future, d, d);
    for (int b = 0; b < s.interaction_depth; ++b) {
      f.relay += Mm(K, d, d) + Mm(K, 2 * d, d) + 2 * Mm(K, K, d) + Mm(K, d, d) + Mm(K, s.hidden, d) +
                 Mm(K, d, s.hidden);
    }
    f.relay += Mm(K, 256, d) + Mm(K, d, 256) + Mm(K, 2 * s.future, d);
  }
  return f;
}

// Rough count of the elementwise work that CountStepFlops leaves out
// (LayerNorms ~8/element, GELU ~30, softmax ~25 per logit, bias/residual 1-2):
// for the docs' claim that it is a few percent. Not a timing input.
inline double ElementwiseFlops(const StepCounts& c, const ModelSizes& s = ModelSizes()) {
  const double d = s.d, na = c.agents, nl = c.lanes, n = na + nl;
  const double ma = c.has_previous ? c.memory_agents : na, ml = c.has_previous ? c.memory_lanes : nl;
  const double heads = 8;
  auto block = [&](double rows, double logits) {  // one transformer block
    return rows * d * (2 * 8 + 3 + 2) + rows * s.hidden * 31 + logits * heads * 26;
  };
  double e = s.encoder_depth * block(na * s.history, na * s.history * s.history);
  e += nl * s.points * (128 + 256 * 3 + 256 * 2 + d);
  e += n * d * 32;
  e += s.interaction_depth * block(n, na * (ma + ml) + nl * ml) + n * d * 10;
  e += s.encoder_depth * block(n, n * n) + n * d * 8;
  e += s.decoder_depth * block(s.modes, s.modes * n);
  if (c.has_previous) {
    for (int k = 1; k < s.modes; ++k) e += s.target_depth * block(c.target_count[k], c.target_count[k] * c.target_count[k]);
  }
  return e;
}

}  // namespace sharp::bench
