// Global consistency module (multi-agent SHARP; official
// GlobalConsistencyModule, src/model/ma_consistency_module.py): the rows of
// one scene, each with K single-agent modes, become K jointly consistent
// worlds with one score each (the stages: Forward below).
//
// One scene per call. The official blocks1 treats its 2-D input as one
// unbatched sequence, so scenes batched together attend to each other; here a
// scene is always alone, which equals the official model with one scene per
// batch. Every row is valid (the step refuses a row without a valid focal
// agent), so no key-padding mask exists. No heap; deterministic for every
// worker count (Exec).
#pragma once

#include <cstring>

#include "sharp/model/consistency_trace.h"
#include "sharp/model/exec.h"
#include "sharp/model/frame_geometry.h"
#include "sharp/model/positional_embedding.h"
#include "sharp/model/scratch.h"
#include "sharp/model/transformer_blocks.h"
#include "sharp/model/weights.h"
#include "sharp/ops/layer_norm.h"
#include "sharp/ops/linear.h"

namespace sharp::model {

// True when any of `modes` trajectories (each `stride` floats, (x, y) pairs)
// ends at step `steps - 1` within 1 m of the origin: sqrt(x^2 + y^2) < 1 in
// float32, as torch.norm of the point (extra zero channels change nothing).
bool AnyEndpointWithinOneMetre(const float* y, int modes, int stride, int steps);

template <class Cfg>
class ConsistencyModule {
 public:
  static constexpr int kD = Cfg::kEmbedDim;
  static constexpr int kK = Cfg::kNumModes;
  static constexpr int kTf = Cfg::kFutureSteps;
  static constexpr int kR = Cfg::kMaxRows;
  static constexpr int kH = Cfg::kConsistencyHidden;
  static constexpr int kTokens = kR * kK;
  static constexpr BlockDims kDims{Cfg::kEmbedDim, Cfg::kNumHeads, Cfg::kMlpHidden};

  static constexpr size_t ScratchFloats(int workers) {
    return 2 * Pad16(static_cast<size_t>(kTokens) * kD) +
           MaxOf(MaxOf(SelfAttentionBlockScratchFloats(kTokens, kTokens, kDims, workers),
                       Pad16(static_cast<size_t>(kR) * 4) + 2 * Pad16(static_cast<size_t>(kR) * kD)),
                 Pad16(static_cast<size_t>(kTokens) * kH) + Pad16(static_cast<size_t>(kTokens) * kD) +
                     Pad16(static_cast<size_t>(kTokens) * 2 * kTf) + Pad16(static_cast<size_t>(kK) * kD));
  }

  // The module, stage by stage:
  //   pos   = pos_embed([origin_r - origin_0 (world frame, NOT rotated),
  //                      cos a, sin a]),  a = wrap(theta_r - theta_0)
  //   type  = actor_type_embed[0] for row 0; [2] ("standing") for a row whose
  //           SA endpoints (step T_f, own frame) include one within 1 m; else [1]
  //   x     = x_modes + (pos + type)                       [R x K tokens]
  //   blocks1 (3 Blocks): ONE sequence of all R*K tokens (rows x modes)
  //   blocks2 (3 Blocks): K sequences (world k = mode k of every row) of R tokens
  //   norm -> x_mode; loc (Linear-ReLU-Linear-ReLU-Linear) -> y_hat per world
  //   and row, own frame; it replaces the SA trajectory.
  //   pi: mean of x_mode over the rows that are not standing by the module's own
  //   endpoints (row 0 never standing), divided by max(count, 1), then the pi head.
  //
  // rows in [1, kR]. Inputs per row r: x_modes [rows][K][D] (SA mode features
  // after the relay), origin[r][2], theta[r], sa_y_hat [rows][K][T_f][2] (SA
  // output, own frame). Outputs: y_hat [K][kR][T_f][2] and x_mode [K][kR][D]
  // (row stride kR; rows >= `rows` untouched), pi [K].
  static void Forward(const ConsistencyWeights& w, int rows, const float* x_modes, const float (*origin)[2],
                      const float* theta, const float* sa_y_hat, float* y_hat, float* x_mode, float* pi,
                      Scratch scratch, const Exec& ex, ConsistencyTrace<Cfg>* trace) {
    ops::GemmScratch* gs = ex.gemm;
    const int n = rows, tokens = rows * kK;
    Scratch s = scratch;
    float* x = s.Take(static_cast<size_t>(kTokens) * kD);   // [rows][K][D]
    float* xt = s.Take(static_cast<size_t>(kTokens) * kD);  // [K][rows][D]
    if (trace != nullptr) {
      std::memset(static_cast<void*>(trace), 0, sizeof(*trace));
      trace->num_rows = n;
    }
    EmbedTokens(w, n, x_modes, origin, theta, sa_y_hat, x, s, gs, trace);
    AttendAcrossScene(w, n, x, s, ex, trace);
    AttendWithinWorlds(w, n, x, xt, s, ex, trace);

    Scratch h = s;
    float* hidden = h.Take(static_cast<size_t>(kTokens) * kH);
    float* mid = h.Take(static_cast<size_t>(kTokens) * kD);
    float* traj = h.Take(static_cast<size_t>(kTokens) * 2 * kTf);  // [K][rows][2 T_f]
    float* pooled = h.Take(static_cast<size_t>(kK) * kD);
    DecodeTrajectories(w, tokens, xt, hidden, mid, traj, gs);
    ScoreWorlds(w, n, xt, traj, hidden, mid, pooled, pi, gs, trace);
    WriteOutputs(n, traj, xt, y_hat, x_mode);
    if (trace != nullptr) TraceWorldTrajectories(traj, n, &trace->y_hat[0][0][0][0]);
  }

 private:
  // x = x_modes + (pos + type): positions relative to row 0 and type tokens.
  static void EmbedTokens(const ConsistencyWeights& w, int n, const float* x_modes, const float (*origin)[2],
                          const float* theta, const float* sa_y_hat, float* x, Scratch t, ops::GemmScratch* gs,
                          ConsistencyTrace<Cfg>* trace) {
    float* feat = t.Take(static_cast<size_t>(kR) * 4);
    float* pos = t.Take(static_cast<size_t>(kR) * kD);
    float* hidden = t.Take(static_cast<size_t>(kR) * kD);
    for (int r = 0; r < n; ++r) {
      PoseFeatures(origin[r][0] - origin[0][0], origin[r][1] - origin[0][1], WrapAngle(theta[r] - theta[0]),
                   feat + 4 * r);
    }
    TwoLayerGelu(w.pos_embed, feat, n, pos, kD, hidden, gs);
    for (int r = 0; r < n; ++r) {
      const float* yr = sa_y_hat + static_cast<size_t>(r) * kK * kTf * 2;
      const int type = r == 0 ? 0 : (AnyEndpointWithinOneMetre(yr, kK, kTf * 2, kTf) ? 2 : 1);
      const float* te = w.actor_type_embed + static_cast<size_t>(type) * kD;
      const float* pr = pos + static_cast<size_t>(r) * kD;
      for (int k = 0; k < kK; ++k) {
        const float* m = x_modes + (static_cast<size_t>(r) * kK + static_cast<size_t>(k)) * kD;
        float* o = x + (static_cast<size_t>(r) * kK + static_cast<size_t>(k)) * kD;
        for (int j = 0; j < kD; ++j) o[j] = m[j] + (pr[j] + te[j]);
      }
      if (trace != nullptr) {
        trace->type_index[r] = type;
        std::memcpy(trace->pos_embed[r], pr, sizeof(float) * kD);
        std::memcpy(trace->tokens[r], x + static_cast<size_t>(r) * kK * kD, sizeof(float) * kK * kD);
      }
    }
  }

  // blocks1: every (row, mode) token of the scene in one sequence.
  static void AttendAcrossScene(const ConsistencyWeights& w, int n, float* x, Scratch s, const Exec& ex,
                                ConsistencyTrace<Cfg>* trace) {
    const int tokens = n * kK;
    for (int i = 0; i < kConsistencyDepth; ++i) {
      SelfAttentionBlock(w.blocks1[i], kDims, x, 1, tokens, nullptr, s.Rest(), ex);
      if (trace != nullptr) std::memcpy(trace->blocks1[i], x, sizeof(float) * static_cast<size_t>(tokens) * kD);
    }
  }

  // blocks2: world k = mode k of every row, then norm -> x_mode (in xt).
  static void AttendWithinWorlds(const ConsistencyWeights& w, int n, const float* x, float* xt, Scratch s,
                                 const Exec& ex, ConsistencyTrace<Cfg>* trace) {
    for (int k = 0; k < kK; ++k) {
      for (int r = 0; r < n; ++r) {
        std::memcpy(xt + (static_cast<size_t>(k) * static_cast<size_t>(n) + static_cast<size_t>(r)) * kD,
                    x + (static_cast<size_t>(r) * kK + static_cast<size_t>(k)) * kD, sizeof(float) * kD);
      }
    }
    for (int i = 0; i < kConsistencyDepth; ++i) {
      SelfAttentionBlock(w.blocks2[i], kDims, xt, kK, n, nullptr, s.Rest(), ex);
      if (trace != nullptr) TraceWorlds(xt, n, &trace->blocks2[i][0][0][0]);
    }
    ops::LayerNorm(xt, kD, n * kK, kD, w.norm.weight, w.norm.bias, xt, kD);
    if (trace != nullptr) TraceWorlds(xt, n, &trace->x_mode[0][0][0]);
  }

  // loc head: y_hat per world and row, own frame ([K][rows][2 T_f]).
  static void DecodeTrajectories(const ConsistencyWeights& w, int tokens, const float* xt, float* hidden,
                                 float* mid, float* traj, ops::GemmScratch* gs) {
    ops::Linear(w.loc[0], xt, kD, tokens, hidden, kH, gs, ops::Activation::kRelu);
    ops::Linear(w.loc[1], hidden, kH, tokens, mid, kD, gs, ops::Activation::kRelu);
    ops::Linear(w.loc[2], mid, kD, tokens, traj, 2 * kTf, gs);
  }

  // pi: the pi head on the mean of x_mode over the rows that move by the
  // module's own endpoints (any world; row 0 always counts).
  static void ScoreWorlds(const ConsistencyWeights& w, int n, const float* xt, const float* traj, float* hidden,
                          float* mid, float* pooled, float* pi, ops::GemmScratch* gs,
                          ConsistencyTrace<Cfg>* trace) {
    bool pooled_row[size_t{kR}];
    int count = 0;
    for (int r = 0; r < n; ++r) {
      const bool standing = r > 0 && AnyEndpointWithinOneMetre(traj + static_cast<size_t>(r) * 2 * kTf, kK,
                                                               n * 2 * kTf, kTf);
      pooled_row[r] = !standing;
      count += pooled_row[r] ? 1 : 0;
      if (trace != nullptr) trace->standing[r] = standing;
    }
    const float divisor = static_cast<float>(count > 1 ? count : 1);
    for (int k = 0; k < kK; ++k) {
      float* p = pooled + static_cast<size_t>(k) * kD;
      for (int j = 0; j < kD; ++j) p[j] = 0.0f;
      for (int r = 0; r < n; ++r) {
        if (!pooled_row[r]) continue;
        const float* xr = xt + (static_cast<size_t>(k) * static_cast<size_t>(n) + static_cast<size_t>(r)) * kD;
        for (int j = 0; j < kD; ++j) p[j] = p[j] + xr[j];
      }
      for (int j = 0; j < kD; ++j) p[j] = p[j] / divisor;
    }
    ops::Linear(w.pi[0], pooled, kD, kK, hidden, kH, gs, ops::Activation::kRelu);
    ops::Linear(w.pi[1], hidden, kH, kK, mid, kD, gs, ops::Activation::kRelu);
    ops::Linear(w.pi[2], mid, kD, kK, pi, 1, gs);
    if (trace != nullptr) {
      trace->pooled_count = count;
      std::memcpy(trace->pooled, pooled, sizeof(float) * kK * kD);
      std::memcpy(trace->pi, pi, sizeof(float) * kK);
    }
  }

  // [K][n] rows -> the outputs' row stride kR.
  static void WriteOutputs(int n, const float* traj, const float* xt, float* y_hat, float* x_mode) {
    for (int k = 0; k < kK; ++k) {
      for (int r = 0; r < n; ++r) {
        const size_t src = static_cast<size_t>(k) * static_cast<size_t>(n) + static_cast<size_t>(r),
                     dst = static_cast<size_t>(k) * kR + static_cast<size_t>(r);
        std::memcpy(y_hat + dst * 2 * kTf, traj + src * 2 * kTf, sizeof(float) * 2 * kTf);
        std::memcpy(x_mode + dst * kD, xt + src * kD, sizeof(float) * kD);
      }
    }
  }

  // [K][n][D] -> [K][kR][D].
  static void TraceWorlds(const float* xt, int n, float* out) {
    for (int k = 0; k < kK; ++k) {
      std::memcpy(out + static_cast<size_t>(k) * kR * kD, xt + static_cast<size_t>(k) * static_cast<size_t>(n) * kD,
                  sizeof(float) * static_cast<size_t>(n) * kD);
    }
  }
  static void TraceWorldTrajectories(const float* traj, int n, float* out) {
    for (int k = 0; k < kK; ++k) {
      std::memcpy(out + static_cast<size_t>(k) * kR * 2 * kTf,
                  traj + static_cast<size_t>(k) * static_cast<size_t>(n) * 2 * kTf,
                  sizeof(float) * static_cast<size_t>(n) * 2 * kTf);
    }
  }
};

}  // namespace sharp::model
